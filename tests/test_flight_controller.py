"""Robust flight controller (Eq.FlightControl.0-5) against a small numpy rigid-body plant.

The plant integrates Eq.FlightDyn.1 with the manipulator's reaction (Eq.FlightControl.0 solved
with the *true* accelerations, i.e. (M - dW_m/dt') t' = ...), first-order motors and rotor limits
at 1 kHz; the controller runs at 200 Hz on the plant's pose, optionally with noise and delay.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aersom_twin.control.flight import (
    FlightController,
    FlightControllerConfig,
    FlightLog,
    HoverPoint,
    HoverTrajectory,
    HoverTrajectoryConfig,
    WrenchEstimator,
    coupling_wrench_B,
    manipulator_kinematics,
)
from aersom_twin.geometry import attitude_error, hat, matrix_from_rpy, rot_x
from aersom_twin.interfaces import FlightReference, Sensors, VehiclePose
from aersom_twin.params import GRAVITY_M_S2, PAPER_ROBOT
from aersom_twin.vehicle import Allocation, motor_step

VEHICLE, MANIPULATOR = PAPER_ROBOT.vehicle, PAPER_ROBOT.manipulator
M_S = VEHICLE.total_mass_kg
J_B = np.asarray(VEHICLE.inertia_B_kgm2)


def _exp_so3(phi: np.ndarray) -> np.ndarray:
    a = float(np.linalg.norm(phi))
    K = hat(phi)
    if a < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + math.sin(a) / a * K + (1 - math.cos(a)) / a**2 * K @ K


class Plant:
    """Vehicle + rotating manipulator, numpy. ``eta(t)`` gives the joint angle, rate, acceleration."""

    def __init__(self, p0, eta=lambda t: (0.0, 0.0, 0.0), rate_hz: float = 1000.0):
        self.p = np.array(p0, dtype=float)
        self.v = np.zeros(3)
        self.R = np.eye(3)
        self.w = np.zeros(3)
        self.t = 0.0
        self.dt = 1.0 / rate_hz
        self.eta = eta
        self.alloc = Allocation(VEHICLE)
        # rotors start at the true hover speeds (weight + the manipulator's weight torque at eta(0))
        p_cm = manipulator_kinematics(eta(0.0)[0], 0.0, 0.0).p_cm_B
        tau = np.cross(p_cm, [0.0, 0.0, MANIPULATOR.mass_kg * GRAVITY_M_S2])
        self.omega = np.sqrt(self.alloc.solve(np.r_[0, 0, M_S * GRAVITY_M_S2, tau]).omega_sq)
        self.omega_cmd = self.omega.copy()
        self.F_e_I = np.zeros(3)
        self.tau_e_B = np.zeros(3)

    def _accel(self):
        e, de, dde = self.eta(self.t)
        kin = manipulator_kinematics(e, de, dde)
        g_B = self.R[2, :] * GRAVITY_M_S2
        W0 = coupling_wrench_B(kin, self.w, np.zeros(3), np.zeros(3), g_B)
        K = np.zeros((6, 6))
        for i in range(6):
            u = np.zeros(6)
            u[i] = 1.0
            K[:, i] = coupling_wrench_B(kin, self.w, u[3:], u[:3], g_B) - W0
        M = np.diag(np.r_[np.full(3, M_S), J_B])
        Wc = self.alloc.wrench(self.omega**2)
        We = np.r_[self.R.T @ self.F_e_I, self.tau_e_B]
        rhs = Wc + W0 + We - np.r_[M_S * g_B, np.cross(self.w, J_B * self.w)]
        return np.linalg.solve(M - K, rhs)  # [a_B; domega_B]

    def step(self):
        acc = self._accel()
        self.omega = motor_step(self.omega, self.omega_cmd, self.dt)
        self.v = self.v + self.dt * (self.R @ acc[:3])
        self.p = self.p + self.dt * self.v
        self.w = self.w + self.dt * acc[3:]
        self.R = self.R @ _exp_so3(self.w * self.dt)
        self.t += self.dt

    def sensors(self, rng=None, pos_noise=0.0) -> Sensors:
        e, de, _ = self.eta(self.t)
        n = (lambda k: pos_noise * rng.standard_normal(k)) if rng is not None else (lambda k: np.zeros(k))
        pose = VehiclePose(p_IB=self.p + n(3), R_IB=self.R.copy(), v_IB=self.v.copy(), omega_B=self.w.copy())
        return Sensors(
            t_s=self.t, mocap=pose, rotor_speed_rad_s=self.omega.copy(), eta_rad=e, eta_rate_rad_s=de,
            chamber_pressure_kpa=np.zeros(3), chamber_length_m=np.full(3, 0.165), p_S0S1_m=np.zeros(3), jammed=True,
        )


def fly(plant: Plant, ctrl: FlightController, ref, duration_s: float, every=None):
    n_sub = int(round(1.0 / (ctrl.rate_hz * plant.dt)))
    out = []
    for _ in range(int(round(duration_s * ctrl.rate_hz))):
        r = ref(plant.t) if callable(ref) else ref
        plant.omega_cmd = ctrl.update(plant.sensors(), r)
        if every is not None:
            out.append(every(plant, ctrl))
        for _ in range(n_sub):
            plant.step()
    return out


HOVER = np.array([0.0, 0.0, 1.5])


def test_hover_commands_gravity_wrench():
    plant = Plant(HOVER)
    ctrl = FlightController()
    fly(plant, ctrl, FlightReference(p_IB_d=HOVER), 2.0)
    # independent of the controller: weight of the whole robot, and the manipulator's weight torque
    p_cm = np.asarray(MANIPULATOR.p_BM_m) + np.asarray(MANIPULATOR.com_M_m)
    weight = M_S * GRAVITY_M_S2
    G = np.r_[0.0, 0.0, weight, np.cross(p_cm, [0.0, 0.0, MANIPULATOR.mass_kg * GRAVITY_M_S2])]
    W = ctrl.last.wrench_cmd_B
    assert np.linalg.norm(W - G) <= 0.01 * np.linalg.norm(G)
    assert np.linalg.norm(W[3:] - G[3:]) <= 0.01 * np.linalg.norm(G[3:])
    assert np.linalg.norm(plant.p - HOVER) < 1e-3


def test_no_coupling_hover_is_G_of_FlightDyn2():
    ctrl = FlightController(FlightControllerConfig(use_coupling_model=False))
    R = matrix_from_rpy(0.1, -0.2, 0.3)
    G = ctrl.gravity_wrench_B(R, 0.4)
    np.testing.assert_allclose(G, np.r_[M_S * GRAVITY_M_S2 * R.T @ [0, 0, 1], 0, 0, 0], atol=1e-12)


def test_attitude_error_zero_and_antisymmetric():
    rng = np.random.default_rng(3)
    for _ in range(20):
        R = matrix_from_rpy(*rng.uniform(-1.0, 1.0, 3))
        Rd = matrix_from_rpy(*rng.uniform(-1.0, 1.0, 3))
        np.testing.assert_allclose(attitude_error(R, R), 0.0, atol=1e-14)
        np.testing.assert_allclose(attitude_error(R, Rd), -attitude_error(Rd, R), atol=1e-14)
    # small rotation about x_B: error = sin(angle) x_B
    np.testing.assert_allclose(attitude_error(rot_x(0.2), np.eye(3)), [math.sin(0.2), 0, 0], atol=1e-14)


def test_converges_from_offset_like_the_paper():
    """PD of Table_Parameter: w_n = sqrt(20/8.875), zeta = 0.45 -> within 2 cm well before 6 s."""
    plant = Plant(HOVER + np.array([0.17, -0.10, 0.02]))
    ctrl = FlightController()
    errs = fly(plant, ctrl, FlightReference(p_IB_d=HOVER), 6.0, every=lambda pl, c: np.linalg.norm(pl.p - HOVER))
    assert errs[-1] < 0.02
    assert max(errs) < 0.25  # no overshoot beyond the start


def test_constant_external_force_estimated_within_2pct_after_5_time_constants():
    F = np.array([3.0, -2.0, -4.0])
    plant = Plant(HOVER)
    plant.F_e_I = F
    ctrl = FlightController()
    t5 = 5.0 / min(ctrl.config.ke_diag[:3])
    fly(plant, ctrl, FlightReference(p_IB_d=HOVER), t5 + 0.01)
    F_hat = ctrl.estimator.force_I
    assert np.linalg.norm(F_hat - F) <= 0.02 * np.linalg.norm(F)
    # the estimate is fed back: the position error vanishes although the force stays on
    assert np.linalg.norm(plant.p - HOVER) < 0.05


def test_constant_external_wrench_estimated_open_loop():
    """Eq.FlightControl.2 on known momentum: the body is held still (momentum constant) by a control
    wrench that balances weight and an external wrench; the observer recovers the external wrench as
    a first-order lag (1/K_e = 0.83 s force, 4 s torque) and within 2 % after 5 time constants."""
    est = WrenchEstimator()
    W_e = np.array([2.0, -1.0, 3.0, 0.05, -0.08, 0.03])
    W_c = np.r_[0.0, 0.0, M_S * GRAVITY_M_S2, 0.0, 0.0, 0.0] - W_e
    dt = 0.005
    ke = np.asarray(est.config.ke_diag)
    n = int(round(5.0 / ke.min() / dt))
    hist = [est.update(dt, np.zeros(3), np.eye(3), np.zeros(3), W_c, np.zeros(6)) for _ in range(n + 1)]
    assert np.all(np.abs(est.wrench_B - W_e) <= 0.02 * np.abs(W_e))
    # first-order lag: after one time constant 1 - 1/e of the step
    k1 = int(round(1.0 / ke[3] / dt))
    np.testing.assert_allclose(hist[k1][3:], W_e[3:] * (1 - math.exp(-1.0)), rtol=0.01)


def test_coupling_model_cancels_rotary_motion():
    """The joint sweeps 0 -> -45 deg -> 45 deg at 0.48 rad/s; with W_m the pose barely moves,
    without it (estimator only) the error is larger."""
    speed = MANIPULATOR.profile_speed_rad_s

    def eta(t):  # sine sweep of amplitude 45 deg, peak rate 0.48 rad/s
        A = math.radians(45.0)
        om = speed / A
        return -A * math.sin(om * t), -A * om * math.cos(om * t), A * om**2 * math.sin(om * t)

    def run(cfg):
        plant = Plant(HOVER, eta=eta)
        ctrl = FlightController(cfg)
        e = fly(plant, ctrl, FlightReference(p_IB_d=HOVER), 5.0,
                every=lambda pl, c: (np.linalg.norm(pl.p - HOVER), np.linalg.norm(attitude_error(pl.R, np.eye(3)))))
        return np.max(np.array(e), axis=0)

    with_m = run(FlightControllerConfig())
    without = run(FlightControllerConfig(use_coupling_model=False))
    # with W_m: motor lag (40 ms) and the filtered joint acceleration leave cm / degree errors;
    # without it the gravity torque of the swinging mass (~2.4 N m) swamps the soft attitude PD
    # (0.3 N m/rad of Table_Parameter) long before the 4 s torque estimator catches up.
    assert with_m[0] < 0.02 and with_m[1] < math.radians(3.0)
    assert without[1] > 5 * with_m[1]


@settings(max_examples=60, deadline=None)
@given(
    dp=st.lists(st.floats(-5, 5), min_size=3, max_size=3),
    rpy=st.lists(st.floats(-1.2, 1.2), min_size=3, max_size=3),
    vw=st.lists(st.floats(-5, 5), min_size=6, max_size=6),
    eta=st.floats(-2.0, 2.0),
)
def test_rotor_commands_within_limits(dp, rpy, vw, eta):
    ctrl = FlightController()
    R = matrix_from_rpy(*rpy)
    pose = VehiclePose(p_IB=HOVER + np.array(dp), R_IB=R, v_IB=np.array(vw[:3]), omega_B=np.array(vw[3:]))
    s = Sensors(
        t_s=0.0, mocap=pose, rotor_speed_rad_s=np.full(6, 400.0), eta_rad=eta, eta_rate_rad_s=0.48,
        chamber_pressure_kpa=np.zeros(3), chamber_length_m=np.full(3, 0.165), p_S0S1_m=np.zeros(3), jammed=True,
    )
    cmd = ctrl.update(s, FlightReference(p_IB_d=HOVER, a_IB_d=np.array([3.0, -3.0, 5.0])))
    assert cmd.shape == (6,)
    assert np.all(cmd >= VEHICLE.rotor_speed_min_rad_s) and np.all(cmd <= VEHICLE.rotor_speed_max_rad_s)
    # the allocated wrench is what those speeds give
    np.testing.assert_allclose(ctrl.allocation.wrench(cmd**2), ctrl.last.wrench_alloc_B, rtol=1e-6, atol=1e-6)


def test_bad_input_is_rejected():
    ctrl = FlightController()
    pose = VehiclePose(p_IB=np.array([np.nan, 0, 1]), R_IB=np.eye(3), v_IB=np.zeros(3), omega_B=np.zeros(3))
    s = Sensors(
        t_s=0.0, mocap=pose, rotor_speed_rad_s=np.zeros(6), eta_rad=0.0, eta_rate_rad_s=0.0,
        chamber_pressure_kpa=np.zeros(3), chamber_length_m=np.full(3, 0.165), p_S0S1_m=np.zeros(3), jammed=True,
    )
    with pytest.raises(ValueError, match="non-finite"):
        ctrl.update(s, FlightReference(p_IB_d=HOVER))
    bad_eta = Sensors(
        t_s=0.0, mocap=VehiclePose(p_IB=HOVER.copy(), R_IB=np.eye(3), v_IB=np.zeros(3), omega_B=np.zeros(3)),
        rotor_speed_rad_s=np.zeros(6), eta_rad=math.nan, eta_rate_rad_s=0.0, chamber_pressure_kpa=np.zeros(3),
        chamber_length_m=np.full(3, 0.165), p_S0S1_m=np.zeros(3), jammed=True,
    )
    with pytest.raises(ValueError, match="eta_rad must be finite"):
        ctrl.update(bad_eta, FlightReference(p_IB_d=HOVER))
    with pytest.raises(ValueError, match="kp_diag"):
        FlightControllerConfig(kp_diag=(1.0, 2.0))
    with pytest.raises(ValueError, match="wrench_source"):
        FlightControllerConfig(wrench_source="magic")


def test_a_rejected_pose_leaves_the_controller_as_it_was():
    """The compiled update checks its inputs before it touches the state: after a NaN pose is
    refused, the controller goes on exactly as one that never saw it."""
    plant_a, plant_b = Plant(HOVER + 0.05), Plant(HOVER + 0.05)
    a, b = FlightController(), FlightController()
    ref = FlightReference(p_IB_d=HOVER)
    fly(plant_a, a, ref, 0.5)
    fly(plant_b, b, ref, 0.5)
    good = plant_b.sensors()
    nan_pose = VehiclePose(p_IB=np.array([np.nan, 0.0, 1.5]), R_IB=np.eye(3), v_IB=np.zeros(3), omega_B=np.zeros(3))
    with pytest.raises(ValueError, match="non-finite motion-capture pose"):
        b.update(dataclasses.replace(good, mocap=nan_pose), ref)
    assert np.array_equal(a.update(plant_a.sensors(), ref), b.update(good, ref))
    assert np.array_equal(a.estimator.wrench_B, b.estimator.wrench_B)


@pytest.mark.parametrize("variant", [
    dict(wrench_source="command"), dict(use_estimator=False), dict(coupling_dynamic_terms=False),
    dict(twist_filter_tau_s=0.0, actuator_bias_tau_s=0.0),
])
def test_every_variant_of_the_law_holds_hover(variant):
    """The ablations of experiment robust-flight run the same compiled law with branches switched:
    each still brings a 5 cm offset back to the hover point, rotor speeds within limits. (Without
    the coupling model at all, the arm's weight torque is left to the observer, and the paper's soft
    attitude gains tip this plant over before it has converged: that ablation is not a hover.)"""
    plant = Plant(HOVER + np.array([0.05, -0.03, 0.02]))
    ctrl = FlightController(FlightControllerConfig(**variant))
    vp = PAPER_ROBOT.vehicle
    fly(plant, ctrl, FlightReference(p_IB_d=HOVER), 6.0)
    assert np.linalg.norm(plant.p - HOVER) < 0.02
    w = ctrl.last.rotor_speed_cmd_rad_s
    assert np.all(w >= vp.rotor_speed_min_rad_s - 1e-9) and np.all(w <= vp.rotor_speed_max_rad_s + 1e-9)


def test_log_ring_buffer_keeps_latest_in_order():
    plant = Plant(HOVER)
    ctrl = FlightController(FlightControllerConfig(log_capacity=50))
    fly(plant, ctrl, FlightReference(p_IB_d=HOVER), 0.5)  # 100 updates
    a = ctrl.log.arrays()
    assert len(ctrl.log) == 50 and a["t_s"].shape == (50,) and a["wrench_e_hat_B"].shape == (50, 6)
    assert np.all(np.diff(a["t_s"]) > 0) and a["t_s"][-1] == pytest.approx(ctrl.last.t_s)
    with pytest.raises(ValueError):
        FlightLog(0)


def test_min_jerk_trajectory():
    traj = HoverTrajectory(
        HoverTrajectoryConfig(points=(HoverPoint(t_s=0.0, p_IB_m=(0, 0, 1), hold_s=1.0),
                                      HoverPoint(t_s=3.0, p_IB_m=(1, 0, 2), yaw_rad=0.5)))
    )
    np.testing.assert_allclose(traj(0.5).p_IB_d, [0, 0, 1])
    np.testing.assert_allclose(traj(2.0).p_IB_d, [0.5, 0, 1.5])  # half way at mid time
    np.testing.assert_allclose(traj(2.0).v_IB_d, [0.9375, 0, 0.9375])  # 15/8 * dp / T, T = 2 s
    np.testing.assert_allclose(traj(5.0).p_IB_d, [1, 0, 2])
    np.testing.assert_allclose(traj(5.0).v_IB_d, 0)
    # acceleration is the derivative of velocity
    h = 1e-5
    np.testing.assert_allclose((traj(1.7 + h).v_IB_d - traj(1.7 - h).v_IB_d) / (2 * h), traj(1.7).a_IB_d, rtol=1e-5)
    with pytest.raises(ValueError):
        HoverTrajectoryConfig(points=(HoverPoint(t_s=1.0, p_IB_m=(0, 0, 1)), HoverPoint(t_s=0.5, p_IB_m=(0, 0, 1))))


def test_coupling_wrench_is_the_manipulators_reaction():
    """W_m (Eq.FlightControl.0) against Newton-Euler of the rotating assembly by finite
    differences: force on the vehicle -m_m (a_cm - a_B) (the m_s a_B part is in M), torque about B
    -(dh_cm/dt) - p_cm x m_m (a_cm + g e_3), along an arbitrary smooth body/joint motion."""
    from aersom_twin.geometry import rot_y

    m_m = MANIPULATOR.mass_kg
    J_M = np.diag(MANIPULATOR.inertia_kgm2)

    def body(t):
        R = matrix_from_rpy(0.3 * math.sin(1.3 * t), -0.2 * math.cos(0.7 * t), 0.5 * t)
        p = np.array([0.4 * math.sin(t), -0.3 * t**2, 0.2 * math.cos(2 * t)])
        return R, p

    def eta(t):
        return 0.6 * math.sin(1.7 * t) - 0.2

    def cm_I(t):
        R, p = body(t)
        return p + R @ manipulator_kinematics(eta(t), 0.0, 0.0).p_cm_B

    def h_cm_I(t, h=1e-5):  # angular momentum of the assembly about its CoM, in I
        R, _ = body(t)
        R_IM = R @ rot_y(eta(t))
        dR = (body(t + h)[0] @ rot_y(eta(t + h)) - body(t - h)[0] @ rot_y(eta(t - h))) / (2 * h)
        W = R_IM.T @ dR  # [omega_M]x in M
        w_M = np.array([W[2, 1], W[0, 2], W[1, 0]])
        return R_IM @ J_M @ w_M

    t, h = 0.8, 1e-4
    R, p = body(t)
    dRb = (body(t + h)[0] - body(t - h)[0]) / (2 * h)
    ddRb = (body(t + h)[0] - 2 * R + body(t - h)[0]) / h**2
    Om = R.T @ dRb
    w = np.array([Om[2, 1], Om[0, 2], Om[1, 0]])
    dOm = R.T @ ddRb - Om @ Om  # d/dt(R^T dR) = R^T ddR + dR^T dR = R^T ddR - Om Om... for skew Om
    dw = np.array([dOm[2, 1], dOm[0, 2], dOm[1, 0]])
    a_B_I = (body(t + h)[1] - 2 * p + body(t - h)[1]) / h**2
    a_cm_I = (cm_I(t + h) - 2 * cm_I(t) + cm_I(t - h)) / h**2
    dh_I = (h_cm_I(t + h) - h_cm_I(t - h)) / (2 * h)
    de = (eta(t + h) - eta(t - h)) / (2 * h)
    dde = (eta(t + h) - 2 * eta(t) + eta(t - h)) / h**2

    kin = manipulator_kinematics(eta(t), de, dde)
    g_B = R.T @ np.array([0.0, 0.0, GRAVITY_M_S2])
    W = coupling_wrench_B(kin, w, dw, R.T @ a_B_I, g_B)
    F_ref = -m_m * R.T @ (a_cm_I - a_B_I)
    r_I = R @ kin.p_cm_B
    tau_ref = R.T @ (-dh_I - np.cross(r_I, m_m * (a_cm_I + np.array([0.0, 0.0, GRAVITY_M_S2]))))
    np.testing.assert_allclose(W[:3], F_ref, atol=2e-4 * max(1.0, np.abs(F_ref).max()))
    np.testing.assert_allclose(W[3:], tau_ref, atol=2e-4 * max(1.0, np.abs(tau_ref).max()))


def test_controllers_float_coupling_wrench_is_the_checked_one():
    """The 200 Hz loop's plain-float W_m and CoM (``_coupling_wrench_f``) equal
    ``manipulator_kinematics`` + ``coupling_wrench_B`` (checked above against Newton-Euler)."""
    from aersom_twin.control.flight._coupling import _coupling_wrench_f, _manipulator_consts

    rng = np.random.default_rng(3)
    consts = _manipulator_consts(MANIPULATOR)
    for _ in range(50):
        eta, de, dde = rng.uniform(-2, 2), rng.uniform(-1, 1), rng.uniform(-3, 3)
        w, dw, a, g = (rng.normal(size=3) for _ in range(4))
        kin = manipulator_kinematics(eta, de, dde)
        W_f, pk = _coupling_wrench_f(eta, de, dde, w.tolist(), dw.tolist(), a.tolist(), g.tolist(), consts)
        np.testing.assert_allclose(W_f, coupling_wrench_B(kin, w, dw, a, g), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(pk, np.concatenate([kin.p_cm_B, kin.dp_cm_B]), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="eta_rate_rad_s must be finite"):
        _coupling_wrench_f(0.0, math.nan, 0.0, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 9.81), consts)


def test_diagnostics_as_json_round_trip():
    import json

    plant = Plant(HOVER)
    ctrl = FlightController()
    fly(plant, ctrl, FlightReference(p_IB_d=HOVER), 0.05)
    d = json.loads(json.dumps(ctrl.last.as_json()))
    assert len(d["wrench_e_hat_B"]) == 6 and d["t_s"] == pytest.approx(ctrl.last.t_s)
    np.testing.assert_allclose(d["rotor_speed_cmd_rad_s"], ctrl.last.rotor_speed_cmd_rad_s)
