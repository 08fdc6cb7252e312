import math

import numpy as np
import pytest

from aersom_twin.arm import arc_from_tip, lengths_from_arc
from aersom_twin.interfaces import ExternalForce
from aersom_twin.sim import ModelConfig, SceneBox, Twin, TwinConfig
from aersom_twin.sim.meshes import body_meshes
from aersom_twin.sim.pneumatics import PneumaticsPlant


@pytest.fixture(scope="module")
def twin():
    return Twin(TwinConfig())


def test_model_mass_and_names(twin):
    m = twin.model
    veh = m.body("vehicle").id
    assert m.body_subtreemass[veh] == pytest.approx(8.875, abs=1e-6)
    rot = m.body("rotary").id
    assert m.body_subtreemass[rot] == pytest.approx(2.497, abs=1e-6)
    for kind, n in ((0, m.nbody), (1, m.njnt), (2, m.ngeom), (3, m.nsite), (4, m.nu), (5, m.ntendon)):
        getter = [m.body, m.joint, m.geom, m.site, m.actuator, m.tendon][kind]
        names = [getter(i).name for i in range(n)]
        assert all(names[1 if kind == 0 else 0:]), "every element is named"
        assert len(set(names)) == len(names)


def test_stability_random_commands_every_actuator():
    tw = Twin(TwinConfig(model=ModelConfig(end_effector="gripper")))
    tw.reset(3)
    rng = np.random.default_rng(7)
    for _ in range(40):  # 2 s of sim, a new random command every 50 ms
        tw.set_command(
            rotor_speed_cmd_rad_s=rng.uniform(0, 690, 6), eta_target_rad=rng.uniform(-2.1, 2.1),
            chamber_pressure_cmd_kpa=rng.uniform(-60, 0, 3), jam=bool(rng.integers(2)),
            gripper_opening_m=rng.uniform(0, 0.042),
        )
        s = tw.step(0.05)
    assert tw.warnings() == {}
    assert np.all(np.isfinite(tw.data.qpos)) and np.all(np.isfinite(tw.data.qvel))
    assert s.t_s == pytest.approx(2.0)
    tb = Twin(TwinConfig(model=ModelConfig(end_effector="bolt")))
    tb.reset(1)
    for _ in range(20):
        tb.set_command(spindle_speed_rad_s=rng.uniform(-12, 12), eta_target_rad=rng.uniform(-2, 2),
                       chamber_pressure_cmd_kpa=rng.uniform(-60, 0, 3), rotor_speed_cmd_rad_s=rng.uniform(0, 690, 6))
        tb.step(0.05)
    assert tb.warnings() == {}


def test_open_loop_hover_with_allocated_wrench(twin):
    twin.reset(0, on_stand=True)
    twin.step(0.5)  # let the arm settle on the stand
    om = twin.hover_rotor_speeds()
    twin.omega = om.copy()
    twin.set_command(rotor_speed_cmd_rad_s=om)
    p0 = twin.state().vehicle.p_IB
    twin.set_on_stand(False)
    for _ in range(10):
        s = twin.step(0.1)
        assert np.linalg.norm(s.vehicle.p_IB - p0) < 0.05
    # and without thrust it falls: the hover really is held by the rotors
    twin.reset(0)
    assert twin.step(0.3).vehicle.p_IB[2] < 1.0 - 0.3


def test_rotor_reaction_torque_sign(twin):
    twin.reset(0, p_IB_m=np.array([0, 0, 2.0]))
    twin.model.opt.gravity[:] = 0
    try:
        w = np.zeros(6)
        w[0] = 400.0  # rotor 1 only: spin sign +1 -> yaw torque along +z_R1 (Eq.FlightDyn.6)
        twin.omega = w.copy()
        twin.set_command(rotor_speed_cmd_rad_s=w)
        twin.step(0.002)
        from aersom_twin.vehicle import Allocation

        A = Allocation()
        expected = A.wrench(w**2)
        f_B = twin.data.qfrc_actuator[:6]  # free joint: force in I, torque in B
        R = twin.state().vehicle.R_IB
        assert np.allclose(R.T @ f_B[:3], expected[:3], rtol=1e-3, atol=1e-3)
        assert np.allclose(f_B[3:6], expected[3:], rtol=1e-2, atol=2e-3)
    finally:
        twin.model.opt.gravity[:] = [0, 0, -9.81]


def test_same_seed_same_trajectory():
    def run(seed):
        tw = Twin(TwinConfig())
        tw.reset(seed)
        om = tw.hover_rotor_speeds() * 1.01
        tw.set_command(rotor_speed_cmd_rad_s=om, chamber_pressure_cmd_kpa=np.array([-30.0, 0, -10]), jam=False,
                       eta_target_rad=0.3)
        out = []
        for _ in range(20):
            tw.step(0.02)
            out.append(np.concatenate([tw.data.qpos, tw.data.qvel, tw.sensors().mocap.p_IB,
                                       tw.sensors().chamber_pressure_kpa]))
        return np.array(out)

    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_tendon_lengths_match_constant_curvature():
    tw = Twin(TwinConfig(model=ModelConfig(gravity=False, end_effector="none"), on_stand=True))
    tw.reset(0, jammed=False)
    tw.set_command(jam=False)
    for cmd in ([-60.0, 0.0, 0.0], [-40.0, -20.0, 0.0], [-15.0, -50.0, -30.0]):
        tw.set_command(chamber_pressure_cmd_kpa=np.array(cmd))
        s = tw.step(2.0)
        arc = arc_from_tip(tw.tip_in_S0())
        expected = lengths_from_arc(arc)
        assert np.max(np.abs(s.chamber_length_m - expected)) < 1e-3, (cmd, s.chamber_length_m, expected)
        assert s.arc[2] > math.radians(10)


def test_jamming_stiffens_and_holds_shape():
    tw = Twin(TwinConfig(model=ModelConfig(end_effector="none"), on_stand=True, eta0_rad=math.pi / 2))
    tw.reset(0, jammed=False)
    tw.set_command(jam=False)
    load = np.array([1.0, 0.0, 0.0])

    def deflection():
        p0 = tw.tip_in_S0()
        tw.set_tip_force(load)
        tw.step(1.0)
        d = np.linalg.norm(tw.tip_in_S0() - p0)
        tw.set_tip_force(np.zeros(3))
        tw.step(1.0)
        return d

    tw.step(0.5)
    d_unjammed = deflection()
    tw.set_command(jam=True)
    tw.step(0.5)
    assert tw.state().jammed
    d_jammed = deflection()
    assert d_unjammed >= 2.0 * d_jammed
    # bend with chamber 1, jam, release the pressure: the bend stays
    tw.set_command(jam=False, chamber_pressure_cmd_kpa=np.array([-50.0, 0, 0]))
    bent = tw.step(2.5).arc[2]
    assert bent > math.radians(25)
    tw.set_command(jam=True)
    tw.step(0.5)
    tw.set_command(chamber_pressure_cmd_kpa=np.zeros(3))
    held = tw.step(2.0).arc[2]
    assert held > 0.85 * bent
    tw.set_command(jam=False)
    released = tw.step(2.0).arc[2]
    assert released < 0.3 * bent


@pytest.mark.parametrize("jammed", [False, True])
def test_layer_stiffness_refresh_fast_path_matches_elementwise(jammed):
    """The (n, 2)-view refresh (hardening unjammed, softening jammed) equals the per-joint form."""
    tw = Twin(TwinConfig(model=ModelConfig(end_effector="none"), on_stand=True))
    tw.reset(0, jammed=jammed)
    lay, m = tw.layer, tw.model
    assert (lay.stiffness.hardening_rad > 0) != jammed
    q = tw.data.qpos.copy()
    q[lay.qadr_x] += np.random.default_rng(1).normal(0, 0.1, lay.n_seg)
    q[lay.qadr_y] -= np.random.default_rng(2).normal(0, 0.1, lay.n_seg)
    lay.update(q)  # contiguous: the fast path
    fast = m.jnt_stiffness.copy()
    m.jnt_stiffness[lay.jnt_x] = 0.0
    m.jnt_stiffness[lay.jnt_y] = 0.0
    lay.update(np.repeat(q, 2)[::2])  # same values, strided: the per-joint path
    slow = m.jnt_stiffness.copy()
    assert np.array_equal(fast, slow) and np.all(slow[lay.jnt_y] > 0)
    k0 = lay._directional()[0]
    k_x = fast[lay.jnt_x]
    assert np.all(k_x > k0) if not jammed else np.all(k_x < k0)  # hardens / softens away from rest


def test_disturbance_and_stand(twin):
    twin.reset(0, on_stand=True)
    twin.add_disturbance(ExternalForce(force_I_n=np.array([20.0, 0, 0]), point_B_m=np.array([0, 0.3, -0.32]),
                                       start_s=0.1, duration_s=0.3))
    twin.step(0.2)
    s = twin.state()
    assert s.external_wrench_B[0] == pytest.approx(20.0, rel=1e-6)
    assert s.external_wrench_B[4] == pytest.approx(-0.32 * 20.0, rel=1e-6)  # tau_y = z F_x
    assert np.linalg.norm(s.vehicle.p_IB - np.array([0, 0, 1.0])) < 0.005  # held by the stand
    twin.step(0.4)
    assert np.allclose(twin.state().external_wrench_B, 0)


def test_pneumatics_pressure_tracks_and_has_hysteresis():
    plant = PneumaticsPlant()
    dt = 0.001
    for target in (-20.0, -45.0):
        for _ in range(3000):
            plant.step(dt, np.full(3, target), plant.p_chamber_kpa, False)
        assert np.mean(plant.p_chamber_kpa) == pytest.approx(target, abs=3.0)
    # slow triangle sweep: the effective pull differs on suction and release at the same pressure
    plant.reset()
    sweep = np.concatenate([np.linspace(0, -60, 601), np.linspace(-60, 0, 601)])
    y = np.array([plant.hysteresis.update(np.full(3, p))[0] for p in sweep])
    up, down = y[300], y[601 + 300]  # both at -30 kPa
    assert abs(up - down) > 2.0
    assert plant.hysteresis.update(np.full(3, -60.0))[0] < -50


def test_sensors_delayed_and_noisy(twin):
    twin.reset(2)
    twin.step(0.2)
    s = twin.sensors()
    truth = twin.state()
    assert s.t_s == truth.t_s
    assert 0 < np.linalg.norm(s.mocap.p_IB - truth.vehicle.p_IB) < 0.05
    assert np.all(s.chamber_pressure_kpa <= 0.5)
    # the delay: falling with its rotors off the vehicle moves 1-4 mm per ms, so the pose the mocap
    # delivers at t is the true pose at the last sample time t_k (one per 1 / rate_hz, on the first
    # physics step at or after it) with t_k + latency <= t, within the noise; and not the newest sample's
    mc = twin.config.mocap
    sigma = mc.position_noise_m
    twin.reset(4, p_IB_m=np.array([0.0, 0.0, 3.0]))
    t, p_true, p_mocap = [0.0], [twin.vehicle_pose().p_IB], [twin.sensors().mocap.p_IB]
    for _ in range(400):
        twin.step(observe=False)
        t.append(twin.time_s)
        p_true.append(twin.vehicle_pose().p_IB)
        p_mocap.append(twin.sensors().mocap.p_IB)
    t, p_true, p_mocap = np.array(t), np.array(p_true), np.array(p_mocap)
    assert p_true[0, 2] - p_true[-1, 2] > 0.7  # it fell (2.5 m/s at the end)
    sampled = np.unique([np.searchsorted(t, k / mc.rate_hz - 1e-9) for k in range(int(t[-1] * mc.rate_hz) + 1)])
    late = np.flatnonzero(t >= 0.1)

    def last_sample(t_s: float) -> int:
        return sampled[np.searchsorted(t[sampled], t_s + 1e-9, side="right") - 1]

    delayed = [last_sample(t[i] - mc.latency_s) for i in late]
    newest = [last_sample(t[i]) for i in late]
    assert np.all(t[late] - t[delayed] >= mc.latency_s - 1e-9)
    assert np.max(np.linalg.norm(p_mocap[late] - p_true[delayed], axis=1)) < 6 * sigma
    assert np.min(np.linalg.norm(p_mocap[late] - p_true[newest], axis=1)) > 10 * sigma


def _sensor_values(s) -> list:
    m = s.mocap
    return [s.t_s, *m.p_IB, *m.R_IB.ravel(), *m.v_IB, *m.omega_B, *s.rotor_speed_rad_s, s.eta_rad, s.eta_rate_rad_s,
            *s.chamber_pressure_kpa, *s.chamber_length_m, *s.p_S0S1_m, s.jammed]


def test_sensors_reading_is_reused_until_what_it_reads_changes(twin):
    twin.reset(3)
    twin.step(0.05)
    a = twin.sensors()
    assert twin.sensors() is a  # nothing changed: the same snapshot
    twin._sensors_key = None  # a fresh reading of the same state has the same values
    assert _sensor_values(twin.sensors()) == _sensor_values(a)
    twin.set_command(jam=not a.jammed)
    b = twin.sensors()
    assert b.jammed is not a.jammed and b.t_s == a.t_s
    twin.step()
    c = twin.sensors()
    assert c is not b and c.t_s == pytest.approx(a.t_s + twin.dt)
    twin.data.qpos[twin.addr.q_rot] += 0.01  # a joint written from outside: read again
    assert twin.sensors().eta_rad != c.eta_rad
    twin.reset(3)
    assert twin.sensors().t_s == 0.0


def test_body_meshes_and_poses_cover_robot(twin):
    meshes = body_meshes(twin.model)
    poses = twin.body_poses()
    for name in ("vehicle", "rotary", "arm_seg0", "arm_seg10", "gripper_finger_left"):
        assert name in poses and name in meshes
    v = meshes["vehicle"]
    extent = np.ptp(np.concatenate([g.vertices_m for g in v]), axis=0)
    assert extent[0] > 1.2  # 1200 mm frame plus props


def test_end_effectors_and_rigid_arm_and_scene():
    wall = SceneBox(name="wall", half_size_m=(0.1, 0.5, 0.5), p_I_m=(2, 0, 0.5))
    cam = Twin(TwinConfig(model=ModelConfig(end_effector="camera", scene=(wall,))))
    assert cam.model.camera("probe_camera").id >= 0
    assert cam.model.body("scene_wall").id > 0
    rig = Twin(TwinConfig(model=ModelConfig(arm_type="rigid", end_effector="bolt")))
    rig.reset(0, on_stand=True)
    rig.set_command(spindle_speed_rad_s=5.0)
    s = rig.step(0.5)
    assert s.spindle_angle_rad > 1.0
    assert np.allclose(s.chamber_length_m, 0.165)
    g = Twin(TwinConfig(model=ModelConfig(end_effector="gripper")))
    g.reset(0, on_stand=True)
    g.set_command(gripper_opening_m=0.01)
    assert g.step(0.5).gripper_opening_m == pytest.approx(0.01, abs=0.002)
    g.set_command(gripper_opening_m=0.042)
    assert g.step(0.5).gripper_opening_m == pytest.approx(0.042, abs=0.002)
    with pytest.raises(ValueError, match="end_effector"):
        ModelConfig(end_effector="hammer")


def test_servo_profile_limits_rate():
    tw = Twin(TwinConfig(on_stand=True))
    tw.reset(0, on_stand=True)
    tw.set_command(eta_target_rad=-1.0)
    rates = []
    for _ in range(30):
        rates.append(abs(tw.step(0.1).eta_rate_rad_s))
    assert max(rates) < 0.48 * 1.1
    assert tw.state().eta_rad == pytest.approx(-1.0, abs=0.01)


def test_end_effector_contact_force_points_out_of_the_obstacle():
    probe = Twin(TwinConfig(model=ModelConfig(end_effector="gripper"), on_stand=True, eta0_rad=math.pi / 2))
    probe.reset(0, on_stand=True)
    bottom = min(probe.data.geom_xpos[g][2] for g in range(probe.model.ngeom)
                 if probe.model.body(int(probe.model.geom_bodyid[g])).name.startswith("gripper_finger"))
    top = bottom - 0.022 + 0.01  # 10 mm above the finger tips: the box presses the tool up
    x, y = probe.state().p_IE[:2]
    box = SceneBox(name="block", half_size_m=(0.1, 0.1, 0.05), p_I_m=(float(x), float(y), top - 0.05))
    tw = Twin(TwinConfig(model=ModelConfig(end_effector="gripper", scene=(box,)), on_stand=True, eta0_rad=math.pi / 2))
    tw.reset(0, on_stand=True)
    tw.set_command(eta_target_rad=math.pi / 2)
    s = tw.step(0.5)
    assert s.contact_force_I_n[2] > 0.5
    assert abs(s.contact_force_I_n[2]) > 3 * np.linalg.norm(s.contact_force_I_n[:2])


class _CountingFlight:
    rate_hz = 200.0

    def __init__(self, speeds):
        self.speeds, self.calls = speeds, []

    def update(self, sensors, reference):
        self.calls.append(sensors.t_s)
        return self.speeds


class _CountingArm:
    rate_hz = 20.0

    def __init__(self):
        self.calls = []

    def update(self, sensors, target):
        self.calls.append(sensors.t_s)
        return np.array([-20.0, 0.0, 0.0])


def test_loops_run_at_their_rates_on_sensor_data():
    tw = Twin(TwinConfig(on_stand=True))
    tw.reset(0, on_stand=True)
    fl, arm = _CountingFlight(np.full(6, 300.0)), _CountingArm()
    tw.set_loops(flight=fl, arm=arm)
    s = tw.step(0.5)
    assert len(fl.calls) == 100 and len(arm.calls) == 10
    assert np.allclose(np.diff(fl.calls), 0.005) and np.allclose(np.diff(arm.calls), 0.05)
    assert np.allclose(s.rotor_speed_rad_s, 300.0, atol=1.0)  # motor lag 40 ms settled after 0.5 s
    assert s.chamber_pressure_kpa[0] < -10.0


def test_bench_push_and_load_match_paper():
    from aersom_twin.sim.bench import load_test, push_test

    f = push_test("free_hanging", "unjammed", max_mm=20, step_mm=5.0, settle_s=0.4)["force_n"][-1]
    assert f == pytest.approx(1.491, rel=0.15)
    diff = load_test(0.15, False)["droop_mm"] - load_test(0.15, True)["droop_mm"]
    assert diff == pytest.approx(16.0, rel=0.25)


def test_pneumatics_settled_chambers_skip_exactly():
    """Vented / fully evacuated chambers reach their target exactly and then reuse the hysteresis
    output, which is what a full evaluation of the (idempotent) play operators gives."""
    import copy

    plant = PneumaticsPlant()
    cmd = np.array([-60.0, 0.0, -60.0])
    for _ in range(8000):
        plant.step(1e-3, cmd, plant.p_chamber_kpa, jam=False)
    assert plant.p_chamber_kpa.tolist() == [-60.0, 0.0, -60.0]
    settled = plant.effective_kpa.copy()
    assert settled[0] < 0.0 and settled[1] == 0.0
    full = copy.deepcopy(plant.hysteresis).update(plant.p_chamber_kpa)
    assert np.array_equal(plant.step(1e-3, cmd, plant.p_chamber_kpa, jam=False), full)
    # a new command leaves the settled state within one PWM period
    for _ in range(25):
        out = plant.step(1e-3, np.zeros(3), plant.p_chamber_kpa, jam=False)
    assert plant.p_chamber_kpa[0] > -60.0 and out[0] != settled[0]


def test_free_flight_solves_no_constraints_and_fingers_stay_coupled():
    """In the air nothing touches anything: no constraint rows (gripper coupling and gear friction
    are passive forces), and the rack-and-pinion keeps the fingers symmetric."""
    from aersom_twin.control.flight import FlightController, FlightControllerConfig
    from aersom_twin.interfaces import FlightReference

    tw = Twin(TwinConfig(model=ModelConfig(end_effector="gripper"), p_IB0_m=(0.0, 0.0, 1.5)))
    tw.reset(0, rotor_speed_rad_s=tw.hover_rotor_speeds())
    tw.set_loops(flight=FlightController(FlightControllerConfig()))
    tw.set_flight_reference(FlightReference(p_IB_d=np.array([0.0, 0.0, 1.5])))
    tw.set_command(gripper_opening_m=0.03, eta_target_rad=0.3)
    st = tw.step(1.5)
    assert tw.data.nefc == 0
    ql = tw.data.qpos[tw.model.jnt_qposadr[tw.model.joint("gripper_finger_left").id]]
    qr = tw.data.qpos[tw.model.jnt_qposadr[tw.model.joint("gripper_finger_right").id]]
    assert abs(ql - qr) < 1e-4 and st.gripper_opening_m == pytest.approx(0.03, abs=5e-4)
    assert not tw.warnings()


def test_loop_outputs_keep_the_other_command_fields():
    """The controllers' outputs replace only their own Command fields (the twin builds the new
    Command without dataclasses.replace, which relies on Command having no __post_init__)."""
    from aersom_twin.control.flight import FlightController, FlightControllerConfig
    from aersom_twin.interfaces import Command, FlightReference

    assert not hasattr(Command, "__post_init__")
    tw = Twin(TwinConfig(p_IB0_m=(0.0, 0.0, 1.5)))
    tw.reset(0, rotor_speed_rad_s=tw.hover_rotor_speeds())
    tw.set_loops(flight=FlightController(FlightControllerConfig()))
    tw.set_flight_reference(FlightReference(p_IB_d=np.array([0.0, 0.0, 1.5])))
    tw.set_command(eta_target_rad=0.2, gripper_opening_m=0.02, jam=False,
                   chamber_pressure_cmd_kpa=np.array([-5.0, 0, 0]))
    tw.step(0.05)
    c = tw.command
    assert isinstance(c, Command) and c.eta_target_rad == 0.2 and c.gripper_opening_m == 0.02 and c.jam is False
    assert c.chamber_pressure_cmd_kpa.tolist() == [-5.0, 0.0, 0.0]
    assert np.all(c.rotor_speed_cmd_rad_s > 300.0)  # the flight loop's output


def test_pressure_sensor_reading_noise_range_and_resolution():
    """ZSE30A model: noise sigma as specified, clipped to the sensor range, 0.1 kPa steps."""
    from aersom_twin.params import PAPER_ROBOT
    from aersom_twin.sim import _kernels as K

    rng = np.random.default_rng(0)
    noise = rng.standard_normal((4000, 3))
    SOFT_ARM = PAPER_ROBOT.soft_arm
    lo, hi = SOFT_ARM.pressure_sensor_range_kpa
    pr_f = np.array([0.0, 0.02, SOFT_ARM.pressure_sensor_noise_kpa, lo, hi, 1.0])
    pr_i = np.zeros(1, np.int64)
    reads = np.zeros((4000, 3))
    p = np.array([-30.0, 0.0, -200.0])  # mid-range, at the top of the range, below the bottom
    for r in reads:
        K.pressure_sample(p, r, pr_i, pr_f, noise)
    assert pr_i[0] == 4000
    assert np.allclose(reads * 10, np.round(reads * 10), atol=1e-9)  # 0.1 kPa display steps
    assert abs(reads[:, 0].mean() + 30.0) < 0.02 and abs(reads[:, 0].std() - SOFT_ARM.pressure_sensor_noise_kpa) < 0.02
    assert reads[:, 1].max() <= hi and reads[:, 2].min() >= lo and np.all(reads[:, 2] == lo)
    pr_f[5] = 0.0  # noise off: the exact pressure
    K.pressure_sample(p, reads[0], pr_i, pr_f, noise)
    assert reads[0].tolist() == p.tolist() and pr_i[0] == 4000


def test_contact_skip_far_above_the_floor_is_exact_and_switches_back():
    """Out of the robot's reach of a bare floor MuJoCo's collision detection is skipped: the
    trajectory is the same to the bit as with it, and a falling vehicle still lands on the floor."""
    from aersom_twin.control.flight import FlightController, FlightControllerConfig
    from aersom_twin.interfaces import FlightReference

    def hover(skip: bool) -> np.ndarray:
        tw = Twin(TwinConfig(p_IB0_m=(0.1, 0.0, 1.5)))
        if not skip:
            tw.contacts.free_z_m = math.inf
        tw.reset(0, rotor_speed_rad_s=tw.hover_rotor_speeds())
        tw.set_loops(flight=FlightController(FlightControllerConfig()))
        tw.set_flight_reference(FlightReference(p_IB_d=np.array([0.0, 0.0, 1.5])))
        tw.set_command(eta_target_rad=-0.5)
        tw.step(1.0)
        assert tw.contacts.off == skip
        return tw.data.qpos.copy()

    assert 0.6 < Twin(TwinConfig()).contacts.free_z_m < 1.2  # ~0.8 m rotor / arm reach + margin
    assert np.array_equal(hover(True), hover(False))
    drop = Twin(TwinConfig(p_IB0_m=(0.0, 0.0, 2.0)))
    drop.reset(0)  # rotors off: it falls
    st = drop.step(1.5)
    assert not drop.contacts.off and drop.data.ncon > 0
    assert 0.0 < st.vehicle.p_IB[2] < 0.6 and abs(st.vehicle.v_IB[2]) < 0.5  # on its landing gear, at rest
    # anything collidable besides the floor: collisions always run
    crate = SceneBox(name="crate", half_size_m=(0.2, 0.2, 0.2), p_I_m=(3.0, 0.0, 0.2))
    assert Twin(TwinConfig(model=ModelConfig(scene=(crate,)))).contacts.free_z_m == math.inf


def test_bad_reset_and_rotor_inputs_are_refused_and_lose_nothing():
    tw = Twin(TwinConfig(p_IB0_m=(0.0, 0.0, 1.5)))
    tw.reset(0, rotor_speed_rad_s=tw.hover_rotor_speeds())
    tw.step(0.2)
    t0, q0 = tw.time_s, tw.data.qpos.copy()
    for kwargs, words in ((dict(rotor_speed_rad_s=np.full(6, np.nan)), "rotor_speed_rad_s must be 6 finite"),
                          (dict(rotor_speed_rad_s=np.ones(5)), "rotor_speed_rad_s must be 6 finite"),
                          (dict(p_IB_m=(0.0, np.inf, 1.0)), "p_IB_m must be 3 finite"),
                          (dict(eta_rad=float("nan")), "eta_rad must be finite")):
        with pytest.raises(ValueError, match=words):
            tw.reset(1, **kwargs)
        assert tw.time_s == t0 and np.array_equal(tw.data.qpos, q0)  # the running twin is untouched
    with pytest.raises(ValueError, match="rotor speeds must be 6 finite"):
        tw.omega = np.zeros(4)
    assert np.all(tw.omega > 0)
    held = tw.command
    for field in ("gripper_opening_m", "spindle_speed_rad_s", "eta_target_rad"):
        with pytest.raises(ValueError, match=f"{field} must be finite"):
            tw.set_command(**{field: float("nan")})
        assert tw.command is held  # the held command is kept
    tw.step(0.1)  # and it runs on
    assert tw.time_s > t0 and tw.warnings() == {}


@pytest.mark.parametrize("corrupt", ["qvel", "qpos"])
def test_a_state_mujoco_resets_is_an_error_not_a_silent_restart(corrupt):
    """MuJoCo resets its data (time 0, the model's default pose) when a step meets a huge or NaN qpos /
    qvel: the twin reports that as an instability naming the quantity and the last good time, instead
    of flying on from the reset state."""
    from aersom_twin.sim import SimulationError

    twin = Twin(TwinConfig(p_IB0_m=(0.0, 0.0, 5.0)))
    twin.set_command(rotor_speed_cmd_rad_s=twin.hover_rotor_speeds())
    twin.step(0.1)
    a = twin.addr
    if corrupt == "qvel":
        twin.data.qvel[a.d_free] = 1e12
    else:
        twin.data.qpos[a.q_free] = np.nan
    with pytest.raises(SimulationError, match=rf"after t = 0\.1000 s \(bad {corrupt}: NaN, Inf or beyond 1e10; "
                                              "MuJoCo reset its state"):
        twin.step(0.01)
