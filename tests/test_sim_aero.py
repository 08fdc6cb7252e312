"""The twin in air (sim/aero_plant.py, sim/_aero_kernel.py on the laws of aersom_twin/aero/): ground
effect in closed-loop hover, station keeping in a 5 m/s wind with the recorded aerodynamic force
checked against the laws and against the flight controller's estimate, the rotor wake bending the
arm, seeded turbulence, the /wind channel recorded and replayed, and the vacuum plant unchanged.

The closed-loop tests fly the paper's flight controller with its Table_Parameter gains, from a start
settled in the air (``Twin.settle_in_air``).
"""

import hashlib
import json
import math

import jsonschema
import mujoco
import numpy as np
import pytest

from aersom_twin import experiments
from aersom_twin.aero import WindConfig, aero_coefficients, aero_step, rotor_air_step, rotor_frames_I, wake_velocity_I
from aersom_twin.control.flight import FlightController, FlightControllerConfig
from aersom_twin.geometry import matrix_from_quat
from aersom_twin.mission import MissionError, load_mission_text, mission_json_schema
from aersom_twin.mission.rows import SCHEMAS
from aersom_twin.mission.runner import MissionRunner
from aersom_twin.params import PAPER_ROBOT
from aersom_twin.recording import Recording
from aersom_twin.recording.replay import replay, run_mission
from aersom_twin.sim import TwinConfig, build_twin
from aersom_twin.sim._aero_kernel import P_T_AIR, add_wrench_qfrc
from aersom_twin.sim.aero_plant import AIR_PERIOD_S, drag_elements, last_dof
from aersom_twin.vehicle import rotor_geometry

from conftest import ROOT

# missions/hover_smoke.yaml at seed 0 before the twin had air: its metrics (3 decimals). The rows' last
# bits depend on the processor (numba and MuJoCo compile for the host: the digest of the rows taken
# on an Intel Xeon differs on an AMD EPYC), so the rows are compared run against run on this machine
VACUUM_MAX = {"x_cm": 0.214, "y_cm": 0.177, "z_cm": 0.089, "roll_deg": 0.336, "pitch_deg": 1.023, "yaw_deg": 0.188}


def _rows_digest(rows: dict) -> str:
    h = hashlib.sha256()
    for topic in ("/state", "/command", "/estimate", "/arm"):
        h.update(json.dumps(list(rows[topic])).encode())  # the runner's row store reads back as dicts
    return h.hexdigest()


def test_vacuum_is_todays_plant_bit_for_bit():
    text = (ROOT / "missions" / "hover_smoke.yaml").read_text()
    digests = []
    for extra in ("", "scene: {aerodynamics: false}\n"):  # the default, and said so
        lm = load_mission_text(extra + text, "hover_smoke.yaml", ROOT / "missions")
        r = MissionRunner(lm, seed=0)
        res = r.run()
        assert res.status == "completed"
        assert res.metrics.as_json()["pose_error_table"]["all"]["max"] == VACUUM_MAX
        digests.append(_rows_digest(r.rows))
        assert len(r.rows["/wind"]) == 0  # a vacuum run records no air
    assert digests[0] == digests[1]


def _hover_sum_omega_sq(z_m: float) -> tuple[float, float]:
    cfg = TwinConfig(robot=PAPER_ROBOT, p_IB0_m=(0.0, 0.0, z_m), aerodynamics=True)
    twin = build_twin(cfg, seed=0, flight=FlightController(FlightControllerConfig.for_robot(PAPER_ROBOT)))
    twin.step(1.0)
    w2, f = [], []
    for _ in range(400):
        s = twin.step(0.005)
        w2.append(float(np.sum(s.rotor_speed_rad_s ** 2)))
        f.append(float(np.mean(twin.aero.telemetry().thrust_factor)))
    return float(np.mean(w2)), float(np.mean(f))


def test_ground_effect_lowers_the_hover_thrust():
    """Landing gear 0.3 m above the floor (hubs 0.66 m, 3 rotor radii) against 2 m: Cheeseman-Bennett
    gives 1 / (1 - (R / 4z)^2) = +0.68 % thrust at equal speed there, +0.07 % at 2 m; along the 30 deg
    tilted axes (z / cos 30) +0.52 % and +0.05 %."""
    low_z = 0.30 - PAPER_ROBOT.vehicle.landing_gear_foot_B_m[2]
    w2_low, f_low = _hover_sum_omega_sq(low_z)
    w2_high, f_high = _hover_sum_omega_sq(2.0)
    assert 1.004 < f_low < 1.010 and 1.0 < f_high < 1.002
    assert 0.988 < w2_low / w2_high < 0.997  # the controller holds the weight on less speed


def _predicted_wrench_I(state: dict, wind_I: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """aero_step at a recorded state, plus the rotors' thrust beyond c_F omega^2 (no speed noise, no
    vibration: their means are zero), as /wind's aero force and torque are defined."""
    vp, g = PAPER_ROBOT.vehicle, rotor_geometry(PAPER_ROBOT.vehicle)
    R, p, v, w = (matrix_from_quat(np.array(state["q_IB"])), np.array(state["p_IB"]), np.array(state["v_IB"]),
                  np.array(state["omega_B"]))
    om = np.array(state["rotor_speed_rad_s"])
    p_IR, z_IR = np.empty((6, 3)), np.empty((6, 3))
    rotor_frames_I(p, R, np.ascontiguousarray(g.p_BR), np.ascontiguousarray(g.z_B), p_IR, z_IR)
    f, vi, wake, wrench = np.empty(6), np.empty(6), np.empty((6, 3)), np.empty(6)
    far = np.full(6, np.inf)
    aero_step(coef, p_IR, z_IR, om, g.spin.astype(float), np.zeros(6), p, v, w, R, np.tile(wind_I, (6, 1)), wind_I,
              far, far, f, vi, wake, wrench)
    F = (vp.thrust_coeff_N_s2 * om ** 2 * (f - 1.0))[:, None] * z_IR
    wrench[:3] += F.sum(0)
    return wrench


@pytest.fixture(scope="module")
def wind_run():
    text = """
mission: wind_hover
robot: {mount: flying, start: {position_m: [0, 0, 1.5]}}
scene: {aerodynamics: true, wind: {mean_m_s: [5, 0, 0], ramp_s: 20}}
phases:
  - {type: hover, duration_s: 24}
"""
    r = MissionRunner(load_mission_text(text, "wind.yaml", robot=PAPER_ROBOT), seed=0)
    return r.run(), r.rows


def test_station_keeping_in_a_5_m_s_wind(wind_run):
    res, rows = wind_run
    assert res.status == "completed", res.reason
    p = np.array([s["p_IB"] for s in rows["/state"]])
    assert np.max(np.linalg.norm(p - [0.0, 0.0, 1.5], axis=1)) < 0.10
    late = [k for k, s in enumerate(rows["/state"]) if s["t_s"] > 21.0]
    wind = np.array([rows["/wind"][k]["wind_I_m_s"] for k in late])
    assert np.allclose(wind, [5.0, 0.0, 0.0])  # full strength after the ramp, uniform (no shear)


def test_recorded_aero_force_is_the_drag_model_and_what_the_estimator_sees(wind_run):
    _, rows = wind_run
    late = [k for k, s in enumerate(rows["/state"]) if s["t_s"] > 21.0]
    F = np.mean([rows["/wind"][k]["aero_force_I_n"] for k in late], axis=0)
    arm = np.mean([rows["/wind"][k]["arm_force_I_n"] for k in late], axis=0)
    assert F[0] > 8.0 and abs(F[1]) < 0.1 * F[0]  # along +x: with the wind, against the airspeed
    coef = aero_coefficients(PAPER_ROBOT, imbalance=False, blade_pass=False, ground_effect=False, ceiling_effect=False)
    pred = np.mean([_predicted_wrench_I(rows["/state"][k], np.array(rows["/wind"][k]["wind_I_m_s"]), coef)
                    for k in late], axis=0)
    assert np.linalg.norm(F - pred[:3]) < 0.15 * np.linalg.norm(pred[:3])
    # the paper's momentum observer, which sees the air only through the physics: its force in I
    est = np.mean([matrix_from_quat(np.array(rows["/estimate"][k]["q_IB"])) @ rows["/estimate"][k]["wrench_hat_B"][:3]
                   for k in late], axis=0)
    assert np.linalg.norm(est - (F + arm)) < 0.30 * np.linalg.norm(F + arm)


def test_the_rotor_wake_bends_the_soft_arm_along_itself():
    """Arm horizontal (eta = 0) under rotor 1's wake, unjammed, vehicle on the stand, rotors at hover
    speed: the tip moves along the local wake against the same run in vacuum."""
    tips, wake = {}, None
    for on in (False, True):
        twin = build_twin(TwinConfig(p_IB0_m=(0.0, 0.0, 1.5), on_stand=True, aerodynamics=on), hover=False,
                          jammed=False)
        twin.set_command(jam=False, rotor_speed_cmd_rad_s=twin.hover_rotor_speeds())
        twin.step(1.5)
        tips[on] = np.mean([twin.step(0.01).p_IS1 for _ in range(50)], axis=0)
        if on:
            ar, a = twin.aero._tel, twin.robot.aero
            wake = np.zeros(3)
            wake_velocity_I(tips[on], ar.p_IR, ar.z_IR, ar.wake_axis, ar.induced, a.rotor_radius_m,
                            a.wake_core_length_radii, a.wake_half_width_growth, wake)
    d = tips[True] - tips[False]
    assert np.linalg.norm(wake) > 3.0  # the tip sits in the wake (m/s)
    assert np.linalg.norm(d) > 0.002 and d @ wake > 0.8 * np.linalg.norm(d) * np.linalg.norm(wake)


def test_the_wake_on_the_arm_is_refreshed_at_its_period_and_tracks_the_rotors():
    """The wake at each arm element is computed every AIR_PERIOD_S (its drag on the element's velocity
    every step): after any number of steps the held wake differs from a fresh evaluation by little
    (the rotors and the arm move little in 5 ms), and the next refresh is due within one period."""
    twin = build_twin(TwinConfig(p_IB0_m=(0.0, 0.0, 1.5), on_stand=True, aerodynamics=True), hover=False,
                      jammed=False)
    twin.set_command(jam=False, rotor_speed_cmd_rad_s=twin.hover_rotor_speeds())
    ar, a = twin.aero._tel, twin.robot.aero
    twin.step(1.0)
    fresh = np.zeros(3)
    for _ in range(23):  # odd counts of 1 ms steps: held values from 0 to 4 ms old
        twin.step(0.003)
        next_refresh = ar.prm[P_T_AIR] - twin.time_s
        assert -1e-9 < next_refresh <= AIR_PERIOD_S + 1e-9
        for e in range(ar.el_body.shape[0]):
            b = ar.el_body[e]
            R = twin.data.xmat[b].reshape(3, 3)
            p = twin.data.xpos[b] + R @ ar.el_p[e]
            wake_velocity_I(p, ar.p_IR, ar.z_IR, ar.wake_axis, ar.induced, a.rotor_radius_m,
                            a.wake_core_length_radii, a.wake_half_width_growth, fresh)
            held = ar.el_wake[e]
            assert np.linalg.norm(held) > 0.5  # every element sits in some wake (m/s)
            assert np.linalg.norm(held - fresh) < 0.02 * np.linalg.norm(fresh)


def test_vibration_acts_every_step_and_the_held_air_tracks_a_fresh_evaluation():
    """In a 5 m/s wind: the unbalance and blade pass change the wrench and the thrust every physics step,
    while what follows the airspeed is held between refreshes (AIR_PERIOD_S) and differs from a fresh
    ``rotor_air_step`` on the current state by a small fraction of itself."""
    twin = build_twin(TwinConfig(p_IB0_m=(0.0, 0.0, 1.5), on_stand=True, aerodynamics=True,
                                 wind=WindConfig(mean_m_s=(5.0, 0.0, 0.0))), hover=False)
    twin.set_command(rotor_speed_cmd_rad_s=twin.hover_rotor_speeds())
    ar = twin.aero._tel
    twin.step(0.5)
    coef = ar.coef
    held_changes = vibration_changes = 0
    for _ in range(40):
        before_air, before = ar.wrench_air_I.copy(), ar.wrench_I.copy()
        twin.step()
        vibration_changes += not np.array_equal(before - before_air, ar.wrench_I - ar.wrench_air_I)
        held_changes += not np.array_equal(before_air, ar.wrench_air_I)
        # a fresh evaluation of the held part on this step's state
        d, a = twin.data, twin.addr
        R = twin.data.xmat[a.vehicle].reshape(3, 3).copy()
        p_IB, v_IB = d.qpos[a.q_free:a.q_free + 3], d.qvel[a.d_free:a.d_free + 3]
        w_B = d.qvel[a.d_free + 3:a.d_free + 6]
        p_IR, z_IR = np.empty((6, 3)), np.empty((6, 3))
        rotor_frames_I(p_IB, R, ar.p_BR, ar.z_BR, p_IR, z_IR)
        f, vi, e, w = np.empty(6), ar.induced.copy(), np.empty((6, 3)), np.empty(6)
        rotor_air_step(coef, p_IR, z_IR, ar.omega_eff, ar.spin, p_IB, v_IB, w_B, R, np.tile(ar.wind_body_I, (6, 1)),
                       ar.wind_body_I, ar.d_below, ar.d_above, f, vi, e, w, np.empty((8, 3)))
        assert np.linalg.norm(w[:3] - ar.wrench_air_I[:3]) < 0.01 * np.linalg.norm(w[:3])  # ~13 N of drag
        assert np.max(np.abs(f - ar.thrust_factor_air)) < 1e-3
    assert vibration_changes == 40  # every step
    assert 40 * 0.001 / AIR_PERIOD_S - 1 <= held_changes <= 40 * 0.001 / AIR_PERIOD_S + 1  # once a period


TURBULENT = """
mission: turbulent_stand
robot: {{mount: stand, start: {{position_m: [0, 0, 1.5]}}}}
scene:
  aerodynamics: true
  wind:
    mean_m_s: [3, 1, 0]
    turbulence: {{model: dryden, intensity_m_s: [1.0, 1.0, 0.5], length_scale_m: [5, 5, 2]}}
    gusts: [{{at_s: 0.2, peak_m_s: [0, 0, 2], duration_s: 0.3}}]
phases:
  - {{type: jam, settle_s: {settle}}}
"""


def test_turbulence_is_seeded_and_the_wind_channel_replays(tmp_path):
    lm = load_mission_text(TURBULENT.format(settle=0.6), "turbulent.yaml")
    a, b = (MissionRunner(lm, seed=3) for _ in range(2))
    a.run(), b.run()
    c = MissionRunner(lm, seed=4)
    c.run()
    wa, wb, wc = (np.array([r["wind_I_m_s"] for r in x.rows["/wind"]]) for x in (a, b, c))
    assert len(wa) > 100 and np.array_equal(wa, wb)
    assert np.max(np.abs(wa - wc)) > 0.1  # another seed, other turbulence (the mean and the gust are the same)
    res = run_mission(lm, seed=3, out_dir=tmp_path)
    rec = Recording.open(res.recording)
    rows = rec.rows("/wind")
    assert [r["wind_I_m_s"] for r in rows] == wa.tolist()  # as run: JSON keeps float64 exactly
    jsonschema.validate(rows[0], SCHEMAS["/wind"][1])
    assert replay(res.recording)["metrics_max_abs_diff"] == 0.0


def test_scene_wind_keys_are_strict():
    def load(scene: str):
        return load_mission_text(f"mission: m\nscene: {scene}\nphases: [{{type: hover, duration_s: 1}}]\n", "m.yaml")

    assert load("{aerodynamics: true, wind: {preset: light}}").mission.scene.wind.preset == "light"
    for scene, what in [
        ("{aerodynamics: true, wind: {mean_m_s: [1, 0, 0], speed: 3}}", "scene.wind.speed: unknown key"),
        ("{wind: {mean_m_s: [5, 0, 0]}}", "needs scene.aerodynamics: true"),
        ("{aerodynamics: true, wind: {preset: light, mean_m_s: [1, 0, 0]}}", "scene.wind.preset"),
        ("{aerodynamics: true, wind: {turbulence: {model: dryden, intensity_m_s: [1, 1, 1], "
         "length_scale_m: [9, 9, 9]}}}", "Dryden turbulence needs a mean wind"),
        ("{aerodynamics: true, wind: {turbulence: {model: gauss_markov, intensity_m_s: [1, 0, 0]}}}",
         "time_constant_s"),
        ("{aerodynamics: true, wind: {preset: strong}}", "scene.wind.preset: 'strong' is not allowed"),
    ]:
        with pytest.raises(MissionError, match=what):
            load(scene)
    schema = mission_json_schema()["$defs"]
    assert {"mean_m_s", "turbulence", "gusts", "preset", "shear_exponent", "reference_height_m"} <= set(
        schema["Wind"]["properties"])
    assert schema["Scene"]["properties"]["aerodynamics"]["default"] is False


def test_arm_drag_elements_cover_the_arm_and_the_tool():
    twin = build_twin(TwinConfig(on_stand=True, aerodynamics=True), hover=False)
    body, centre, axis, length, diam = drag_elements(twin.model, twin.robot, "gripper")
    assert math.isclose(float(np.sum(length[:-1])), PAPER_ROBOT.soft_arm.length_m)
    assert twin.model.body(int(body[-1])).name == "ee_mount"
    assert np.all(diam > 0.03) and np.allclose(np.linalg.norm(axis, axis=1), 1.0) and np.all(centre[:, 2] >= 0)


def test_the_airs_generalized_forces_are_the_wrenches_mujoco_would_apply():
    """The air's forces go into qfrc_applied as J_p^T F + J_r^T T (walking each body's chain of dofs): on
    every body of the robot, in a bent pose, what mj_applyFT adds for the same force at the same point and
    torque; a body with no dof of its own (the tool's mount on the last segment) takes its parent's chain."""
    twin = build_twin(TwinConfig(aerodynamics=True, p_IB0_m=(0.3, -0.2, 1.5), yaw0_rad=0.7), hover=False)
    m, d = twin.model, twin.data
    rng = np.random.default_rng(4)
    q = twin.addr.q_free
    others = np.r_[0:q, q + 7:m.nq]
    d.qpos[others] += rng.uniform(-0.2, 0.2, others.size)  # the rotary joint and the arm's bend off zero
    d.qpos[q + 3:q + 7] = rng.normal(size=4) / 3 + [1, 0, 0, 0]
    mujoco.mj_normalizeQuat(m, d.qpos)
    mujoco.mj_forward(m, d)
    parent, com = m.dof_parentid.astype(np.int64), d.subtree_com[twin.addr.vehicle]
    bodies = [b for b in range(1, m.nbody) if m.body_rootid[b] == twin.addr.vehicle]
    assert len(bodies) > 10 and any(m.body_dofnum[b] == 0 for b in bodies)
    for b in bodies:
        F, T = rng.normal(size=3) * 5, rng.normal(size=3)
        p = d.xipos[b] + rng.normal(size=3) * 0.1
        want = np.zeros(m.nv)
        mujoco.mj_applyFT(m, d, F, T, p, b, want)
        got = np.zeros(m.nv)
        add_wrench_qfrc(last_dof(m, b), parent, d.cdof, com, p, *F, *T, got)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg=m.body(b).name)
        assert np.count_nonzero(want) > 0


def test_switching_the_air_off_leaves_no_aerodynamic_force_behind():
    """In air the aerodynamic forces are generalized forces (qfrc_applied) renewed every step; the vacuum loop
    never writes them, so switching the air off must clear them, and a vacuum twin must hover as one built so."""
    twin = build_twin(TwinConfig(aerodynamics=True, wind=WindConfig(mean_m_s=(3.0, 0.0, 0.0))))
    twin.step(0.05)
    assert np.abs(twin.data.qfrc_applied).max() > 0.1  # the wind's drag and the rotors' wake, N / N m
    twin.set_wind(WindConfig(), aerodynamics=False)
    assert not twin.aero.enabled and np.all(twin.data.qfrc_applied == 0.0)
    twin.step(0.05)
    assert np.all(twin.data.qfrc_applied == 0.0)
    twin.set_wind(WindConfig(mean_m_s=(3.0, 0.0, 0.0)), aerodynamics=True)
    twin.step(0.005)
    assert np.abs(twin.data.qfrc_applied).max() > 0.1


def test_wind_experiment_ground_effect_follows_cheeseman_bennett():
    """On the stand at hub heights 1.7 .. 12 R: the ray casts find the floor along each tilted rotor's
    axis, and the thrust factor is the curve's there (the station-keeping part is too slow for a test)."""
    wind = experiments.load("wind")
    rows = wind.ground_effect()
    assert wind.passed({"ground_effect": rows}), rows
    assert rows[0]["thrust_ratio"] > 1.015 > rows[-1]["thrust_ratio"] > 1.0  # strong near the floor, fading
    assert all(r["thrust_ratio"] < r["cheeseman_bennett_at_hub_height"] for r in rows[:3])  # inclined: weaker


def test_wind_experiment_plots_are_written_as_pngs_beside_the_json(tmp_path):
    """``experiment wind --plots DIR`` on a small configuration (two winds, 1 s hovers, two hub heights):
    the report as wind.json and one valid PNG per curve."""
    from aersom_twin.report._cli import write_plots

    wind = experiments.load("wind")
    report = wind.run(0, winds_m_s=(0.0, 4.0), hover_s=1.0, ramp_s=0.5, measure_from_s=0.5,
                      hub_heights_radii=(2.0, 6.0))
    assert len(report["cases"]) == 8 and len(report["ground_effect"]) == 2
    assert [(c["turbulence"], c["jammed"], c["wind_m_s"]) for c in report["cases"]] == [
        (t, j, w) for t in ("light", "none") for j in (True, False) for w in (0.0, 4.0)]
    assert set(report["held_5cm_steady_m_s"]) == {"jammed", "unjammed"}
    paths = write_plots(wind, "wind", report, tmp_path / "plots")
    assert [p.name for p in paths] == ["wind.json", "wind_position_error.png", "wind_attitude_error.png",
                                       "wind_saturation.png", "wind_ground_effect.png"]
    assert json.loads(paths[0].read_text()) == report
    for p in paths[1:]:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR" and data[-8:-4] == b"IEND", p
        width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        assert (width, height) == (600, 400), p


def test_the_compiled_loop_recompiles_when_what_it_calls_changes():
    """twin_steps carries the compiled aero laws and kernels of other modules: their sources are in its
    cache stamp (numba itself checks only _kernels.py), so an edit there cannot load a stale loop."""
    from aersom_twin.sim import _kernels

    stamp = _kernels.twin_steps._cache._cache_file._source_stamp
    sim_dir = ROOT / "aersom_twin" / "sim"
    files = sorted((ROOT / "aersom_twin" / "aero").glob("*.py")) + [
        sim_dir / f"{n}.py" for n in ("_aero_kernel", "_dist_kernel", "_mjlib", "_views")]
    assert stamp[1] == hashlib.sha256(b"".join(f.read_bytes() for f in files)).hexdigest()
