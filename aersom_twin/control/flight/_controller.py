"""The robust flight controller (Section "Robust Dynamic Flight Control").

Feedback linearization (Eq.FlightControl.3) with the PD virtual input (Eq.FlightControl.4) on the
SO(3) pose/twist errors (Eq.FlightControl.5), the manipulator coupling wrench W_m
(Eq.FlightControl.0, ``_coupling``), the momentum-based external wrench estimate
(Eq.FlightControl.1-2, ``_estimator``) and the inverse allocation with rotor limits
(``vehicle.Allocation``). Runs on ``Sensors`` (motion capture, encoder, ESC telemetry), never on
ground truth. Each update leaves a frozen ``FlightDiagnostics`` in ``last`` and, when
``log_capacity`` > 0, a row in the ring buffer ``log``.

Gains: Table_Parameter gives K_p = M^-1 diag(20 I3, 0.3 I3) and K_v = M^-1 diag(12 I3, 0.2 I3), so
M K_p e_p is a wrench with the gains diag(20, 0.3): we store those wrench-level diagonals
(``FlightControlParams.kp_diag``/``kv_diag``) and divide by M once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aersom_twin.control.flight._coupling import (
    _coupling_wrench_f,
    _manipulator_consts,
    coupling_wrench_B,
    manipulator_kinematics,
)
from aersom_twin.control.flight._estimator import WrenchEstimator, WrenchEstimatorConfig
from aersom_twin.control.flight._log import FlightDiagnostics, FlightLog
from aersom_twin.interfaces import FlightReference, Sensors
from aersom_twin.params import (
    GRAVITY_M_S2,
    PAPER_ROBOT,
    ManipulatorParams,
    RobotParams,
    VehicleParams,
)
from aersom_twin.vehicle import Allocation


@dataclass(frozen=True, kw_only=True)
class FlightControllerConfig:
    """``kp_diag``/``kv_diag`` (6,): M K_p and M K_v of Table_Parameter (N/m, N s/m, N m/rad,
    N m s/rad); ``ke_diag`` (6,) K_e (1/s). ``use_estimator`` False: W_e_hat is still computed
    (for plots) but not fed back. ``use_coupling_model`` False: W_m = 0 in the control law and in
    the estimator (the estimator then absorbs the coupling). ``wrench_source`` of the estimator:
    "telemetry" (A Omega^2 of the ESC speeds: the wrench that really acted, so W_e_hat is the
    external wrench; with "command", the allocated wrench, the 40 ms motor lag of the tilted
    rotors during attitude motion shows up as a spurious lateral force of the size of a wire
    pull). With telemetry the mean thrust the motors lose on a jittering command (thrust is
    Omega^2 of a low-passed Omega) is not an external wrench; ``actuator_bias_tau_s`` low-passes
    (allocated - telemetry) wrench and adds it to the command (else a -0.3 cm height bias).
    ``eta_accel_filter_tau_s``: low pass on the differentiated encoder rate."""

    rate_hz: float = PAPER_ROBOT.flight_control.rate_hz
    kp_diag: tuple[float, ...] = PAPER_ROBOT.flight_control.kp_diag
    kv_diag: tuple[float, ...] = PAPER_ROBOT.flight_control.kv_diag
    ke_diag: tuple[float, ...] = PAPER_ROBOT.flight_control.ke_diag
    vehicle: VehicleParams = PAPER_ROBOT.vehicle
    manipulator: ManipulatorParams = PAPER_ROBOT.manipulator
    use_estimator: bool = True
    use_coupling_model: bool = True
    # False: quasi-static coupling (only the weight torque of the assembly at the measured eta,
    # as in earlier rotary-mechanism aerial manipulators the paper contrasts with)
    coupling_dynamic_terms: bool = True
    wrench_source: str = "telemetry"
    # assumed: 2 s, far slower than the 40 ms motors and the attitude loop, so only the mean
    # deficit (not the dynamics) of the rotors is corrected; 0 disables.
    actuator_bias_tau_s: float = 2.0
    # assumed: 20 ms keeps the servo's 0.2 s acceleration ramp (ManipulatorParams) and removes
    # the encoder's step-to-step quantisation noise.
    eta_accel_filter_tau_s: float = 0.020
    # assumed: first-order low pass on the mocap twist (finite differences of a noisy 120 Hz pose
    # put their noise near Nyquist); 0 disables. Adds ~tau of lag, far below the 1.5 rad/s loops.
    twist_filter_tau_s: float = 0.02
    torque_priority: float = 1000.0
    log_capacity: int = 0

    def __post_init__(self) -> None:
        if not (self.rate_hz > 0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"rate_hz must be positive, got {self.rate_hz!r}")
        for name in ("kp_diag", "kv_diag", "ke_diag"):
            g = getattr(self, name)
            if len(g) != 6 or any(not (x > 0.0 and math.isfinite(x)) for x in g):
                raise ValueError(f"{name} must be 6 positive finite gains, got {g!r}")
        if self.wrench_source not in ("telemetry", "command"):
            raise ValueError(f"wrench_source must be 'telemetry' or 'command', got {self.wrench_source!r}")
        if self.eta_accel_filter_tau_s < 0 or self.log_capacity < 0 or self.twist_filter_tau_s < 0:
            raise ValueError("eta_accel_filter_tau_s and log_capacity must be >= 0")

    @classmethod
    def for_robot(cls, robot: RobotParams, **settings) -> FlightControllerConfig:
        """The gains, rate, vehicle and manipulator of ``robot``; ``settings`` for the other fields
        (or to override those)."""
        fc = robot.flight_control
        given = dict(rate_hz=fc.rate_hz, kp_diag=fc.kp_diag, kv_diag=fc.kv_diag, ke_diag=fc.ke_diag,
                     vehicle=robot.vehicle, manipulator=robot.manipulator)
        return cls(**{**given, **settings})


class FlightController:
    """The 200 Hz flight loop (``interfaces.FlightLoop``): ``update(sensors, reference)`` returns
    rotor speed commands (6,) rad/s within the rotor limits."""

    def __init__(self, config: FlightControllerConfig | None = None) -> None:
        self.config = config if config is not None else FlightControllerConfig()
        c = self.config
        self.rate_hz = float(c.rate_hz)
        self._dt = 1.0 / self.rate_hz
        self.allocation = Allocation(c.vehicle, torque_priority=c.torque_priority)
        self._A = self.allocation.A
        self._A_inv = self.allocation.A_inv
        self._wsq_min = c.vehicle.rotor_speed_min_rad_s**2
        self._wsq_max = c.vehicle.rotor_speed_sq_max
        self._m = float(c.vehicle.total_mass_kg)
        self._kpl = [float(x) for x in c.kp_diag]
        self._kvl = [float(x) for x in c.kv_diag]
        self._Jl = [float(x) for x in c.vehicle.inertia_B_kgm2]
        self._mconst = _manipulator_consts(c.manipulator)
        self._w_min = c.vehicle.rotor_speed_min_rad_s
        self._w_max = c.vehicle.rotor_speed_max_rad_s
        self.estimator = WrenchEstimator(
            WrenchEstimatorConfig(ke_diag=c.ke_diag, mass_kg=self._m, inertia_B_kgm2=c.vehicle.inertia_B_kgm2)
        )
        self.log: FlightLog | None = FlightLog(c.log_capacity) if c.log_capacity > 0 else None
        self.reset()

    def reset(self) -> None:
        self.estimator.reset()
        self._t_prev: float | None = None
        self._eta_rate_prev: float | None = None
        self._eta_accel = 0.0
        self._W_m_prev = [0.0] * 6
        self._W_alloc_prev = [0.0] * 6
        self._act_bias = [0.0] * 6
        self._v_f: list[float] | None = None
        self._w_f: list[float] | None = None
        self.last: FlightDiagnostics | None = None
        if self.log is not None:
            self.log.clear()

    def preset_external_wrench(self, force_I_n: np.ndarray, torque_B_nm: np.ndarray) -> None:
        """The external-wrench estimate starts at this wrench (``ObservingFlightLoop``; see
        ``WrenchEstimator.preset``)."""
        self.estimator.preset(force_I_n, torque_B_nm)

    def gravity_wrench_B(self, R_IB: np.ndarray, eta_rad: float) -> np.ndarray:
        """Wrench (6,) in B that holds the robot still at attitude R_IB with the rotary angle eta:
        G of Eq.FlightDyn.2 minus the static part of W_m (the manipulator's weight torque)."""
        g_B = np.asarray(R_IB, dtype=float)[2, :] * GRAVITY_M_S2
        W = np.concatenate([self._m * g_B, np.zeros(3)])
        if self.config.use_coupling_model:
            kin = manipulator_kinematics(eta_rad, 0.0, 0.0, self.config.manipulator)
            W = W - coupling_wrench_B(kin, np.zeros(3), np.zeros(3), np.zeros(3), g_B, self.config.manipulator)
        return W

    def update(self, sensors: Sensors, reference: FlightReference) -> np.ndarray:
        # 3-vectors and 3x3 matrices as plain Python floats (numpy costs ~1 us per op on these)
        c = self.config
        pose = sensors.mocap
        p = _floats(pose.p_IB)
        r = _floats(pose.R_IB, flat=True)  # row-major R_IB
        v = _floats(pose.v_IB)
        w = _floats(pose.omega_B)
        if not math.isfinite(sum(p) + sum(r) + sum(v) + sum(w)):  # one check: NaN/inf propagate
            raise ValueError(f"non-finite motion-capture pose at t={sensors.t_s}")
        t = float(sensors.t_s)
        dt = self._dt if self._t_prev is None or not t > self._t_prev else t - self._t_prev
        self._t_prev = t

        # rotary joint: encoder angle and rate, acceleration by a filtered difference
        eta, eta_rate = float(sensors.eta_rad), float(sensors.eta_rate_rad_s)
        if self._eta_rate_prev is not None:
            raw = (eta_rate - self._eta_rate_prev) / dt
            a = dt / (c.eta_accel_filter_tau_s + dt)
            self._eta_accel += a * (raw - self._eta_accel)
        self._eta_rate_prev = eta_rate
        if c.twist_filter_tau_s > 0:
            if self._v_f is None:
                self._v_f, self._w_f = v, w
            else:
                a_f = dt / (c.twist_filter_tau_s + dt)
                vf, wf = self._v_f, self._w_f
                self._v_f = [vf[i] + a_f * (v[i] - vf[i]) for i in range(3)]
                self._w_f = [wf[i] + a_f * (w[i] - wf[i]) for i in range(3)]
            v, w = self._v_f, self._w_f
        w0, w1, w2 = w

        # errors of Eq.FlightControl.5, in B
        rd = _floats(reference.R_IB_d, flat=True)
        pd = _floats(reference.p_IB_d)
        vd = _floats(reference.v_IB_d)
        e_pos = _rt_mul(r, p[0] - pd[0], p[1] - pd[1], p[2] - pd[2])
        # attitude_error: 1/2 (R_d^T R - R^T R_d)^vee
        e_att = [
            (
                (rd[2] * r[1] + rd[5] * r[4] + rd[8] * r[7]) - (r[2] * rd[1] + r[5] * rd[4] + r[8] * rd[7])
            ) * 0.5,
            (
                (rd[0] * r[2] + rd[3] * r[5] + rd[6] * r[8]) - (r[0] * rd[2] + r[3] * rd[5] + r[6] * rd[8])
            ) * 0.5,
            (
                (rd[1] * r[0] + rd[4] * r[3] + rd[7] * r[6]) - (r[1] * rd[0] + r[4] * rd[3] + r[7] * rd[6])
            ) * 0.5,
        ]
        e_vel = _rt_mul(r, v[0] - vd[0], v[1] - vd[1], v[2] - vd[2])
        wd0, wd1, wd2 = _rt_mul(r, *_r_mul(rd, *_floats(reference.omega_B_d)))
        e_w = [w0 - wd0, w1 - wd1, w2 - wd2]

        # virtual input of Eq.FlightControl.4: absolute acceleration of B (in B) and body angular acc.
        kp, kv, m, J = self._kpl, self._kvl, self._m, self._Jl
        ad = _rt_mul(r, *_floats(reference.a_IB_d))
        a_star = [ad[i] - (kp[i] * e_pos[i] + kv[i] * e_vel[i]) / m for i in range(3)]
        dd = _rt_mul(r, *_r_mul(rd, *_floats(reference.domega_B_d)))
        dw_d = (dd[0] - (w1 * wd2 - w2 * wd1), dd[1] - (w2 * wd0 - w0 * wd2), dd[2] - (w0 * wd1 - w1 * wd0))
        dw_star = [dw_d[i] - (kp[3 + i] * e_att[i] + kv[3 + i] * e_w[i]) / J[i] for i in range(3)]
        g_B = [r[6] * GRAVITY_M_S2, r[7] * GRAVITY_M_S2, r[8] * GRAVITY_M_S2]

        # external wrench estimate with the wrench that acted over the last period
        if c.wrench_source == "telemetry":
            W_c_meas = (self._A @ np.square(np.asarray(sensors.rotor_speed_rad_s, dtype=float))).tolist()
            if c.actuator_bias_tau_s > 0 and self.last is not None:
                a_b = dt / (c.actuator_bias_tau_s + dt)
                ab, wa = self._act_bias, self._W_alloc_prev
                self._act_bias = [ab[i] + a_b * (wa[i] - W_c_meas[i] - ab[i]) for i in range(6)]
        else:
            W_c_meas = self._W_alloc_prev
        dynamic = c.use_coupling_model and c.coupling_dynamic_terms
        if dynamic:
            # W_m of Eq.FlightControl.0 at the commanded accelerations (it needs only a_star, dw_star)
            W_m, pk = _coupling_wrench_f(eta, eta_rate, self._eta_accel, w, dw_star, a_star, g_B, self._mconst)
            mm = self._mconst[1]
            q0 = (w1 * pk[2] - w2 * pk[1]) + pk[3]
            q1 = (w2 * pk[0] - w0 * pk[2]) + pk[4]
            q2 = (w0 * pk[1] - w1 * pk[0]) + pk[5]
            P_rel = [mm * x for x in _r_mul(r, q0, q1, q2)]
        else:
            P_rel = None
            if c.use_coupling_model:
                z = (0.0, 0.0, 0.0)
                W_m, _ = _coupling_wrench_f(eta, 0.0, 0.0, z, z, z, g_B, self._mconst)
            else:
                W_m = [0.0] * 6
        W_e_hat = self.estimator._update_f(dt, v, r, w, W_c_meas, self._W_m_prev, P_rel)  # last tick's W_m

        # feedback linearization, Eq.FlightControl.3 (C t_b + m v_b' = m a_B for the linear part)
        Jw0, Jw1, Jw2 = J[0] * w0, J[1] * w1, J[2] * w2
        W_cmd = [
            m * (a_star[0] + g_B[0]) - W_m[0],
            m * (a_star[1] + g_B[1]) - W_m[1],
            m * (a_star[2] + g_B[2]) - W_m[2],
            J[0] * dw_star[0] + (w1 * Jw2 - w2 * Jw1) - W_m[3],
            J[1] * dw_star[1] + (w2 * Jw0 - w0 * Jw2) - W_m[4],
            J[2] * dw_star[2] + (w0 * Jw1 - w1 * Jw0) - W_m[5],
        ]
        ab = self._act_bias
        if c.use_estimator:
            W_cmd = [W_cmd[i] - W_e_hat[i] + ab[i] for i in range(6)]
        else:
            W_cmd = [W_cmd[i] + ab[i] for i in range(6)]
        W_cmd_a = np.array(W_cmd)
        if not math.isfinite(sum(W_cmd)):
            raise ValueError(f"non-finite commanded wrench at t={t}: {W_cmd_a!r}")
        # inverse allocation: exact A^-1 W inside the rotor box, else the bounded solve of Allocation
        x = self._A_inv @ W_cmd_a
        xl = x.tolist()
        if min(xl) >= self._wsq_min and max(xl) <= self._wsq_max:
            omega_sq, W_alloc, saturated = x, W_cmd_a, False
            self._W_alloc_prev = W_cmd
        else:
            res = self.allocation.solve(W_cmd_a)
            omega_sq, W_alloc, saturated = res.omega_sq, res.wrench_B, True
            self._W_alloc_prev = np.asarray(W_alloc, dtype=float).tolist()
        omega_cmd = np.sqrt(omega_sq)
        if saturated:
            omega_cmd = np.clip(omega_cmd, self._w_min, self._w_max)
        self._W_m_prev = W_m

        self.last = FlightDiagnostics(
            t_s=t,
            e_p_B=np.array(e_pos + e_att),
            e_v_B=np.array(e_vel + e_w),
            wrench_cmd_B=W_cmd_a,
            wrench_alloc_B=W_alloc,
            wrench_m_B=np.array(W_m),
            wrench_e_hat_B=np.array(W_e_hat),
            force_e_hat_I=self.estimator.force_I,
            rotor_speed_cmd_rad_s=omega_cmd,
            eta_accel_rad_s2=self._eta_accel,
            saturated=saturated,
        )
        if self.log is not None:
            self.log.append(self.last)
        return omega_cmd


_F64 = np.dtype(np.float64)  # builtin dtypes are singletons (an ``is`` test; else the slow path)


def _floats(x, flat: bool = False) -> list[float]:
    """A numpy array (or sequence) as a flat list of Python floats."""
    if type(x) is np.ndarray and x.dtype is _F64:
        return x.ravel().tolist() if flat else x.tolist()
    a = np.asarray(x, dtype=float)
    return a.ravel().tolist() if flat else a.tolist()


def _rt_mul(r, x0: float, x1: float, x2: float) -> list[float]:
    """R^T x for row-major R (9 floats)."""
    return [
        r[0] * x0 + r[3] * x1 + r[6] * x2,
        r[1] * x0 + r[4] * x1 + r[7] * x2,
        r[2] * x0 + r[5] * x1 + r[8] * x2,
    ]


def _r_mul(r, x0: float, x1: float, x2: float) -> list[float]:
    """R x for row-major R (9 floats)."""
    return [
        r[0] * x0 + r[1] * x1 + r[2] * x2,
        r[3] * x0 + r[4] * x1 + r[5] * x2,
        r[6] * x0 + r[7] * x1 + r[8] * x2,
    ]


__all__ = ["FlightController", "FlightControllerConfig"]
