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

from aersom_twin.control.flight import _kernel as _k
from aersom_twin.control.flight._coupling import (
    _manipulator_consts,
    coupling_wrench_B,
    manipulator_kinematics,
)
from aersom_twin.control.flight._estimator import WrenchEstimator, WrenchEstimatorConfig
from aersom_twin.control.flight._log import FlightDiagnostics, FlightLog
from aersom_twin.interfaces import FlightReference, Sensors, c_float64, frozen_new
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
        self._wsq_min = c.vehicle.rotor_speed_min_rad_s**2
        self._wsq_max = c.vehicle.rotor_speed_sq_max
        self._m = float(c.vehicle.total_mass_kg)
        self._manipulator, mc = _manipulator_consts(c.manipulator)
        self._w_min = c.vehicle.rotor_speed_min_rad_s
        self._w_max = c.vehicle.rotor_speed_max_rad_s
        self._packed = np.zeros(_k.PK_SIZE)
        self._state = np.zeros(_k.SK_SIZE)
        self._st = self._state[:_k.SK_EST]
        self.estimator = WrenchEstimator(
            WrenchEstimatorConfig(ke_diag=c.ke_diag, mass_kg=self._m, inertia_B_kgm2=c.vehicle.inertia_B_kgm2),
            state=self._state[_k.SK_EST:_k.SK_WORK], prm=self._packed[_k.PK_EST:_k.PK_MC],
        )
        self._packed[_k.PK_MC:_k.PK_A] = mc
        self._packed[_k.PK_A:_k.PK_A_INV] = np.asarray(self.allocation.A, dtype=float).ravel()
        self._packed[_k.PK_A_INV:] = np.asarray(self.allocation.A_inv, dtype=float).ravel()
        prm = self._packed[:_k.P_SIZE]
        prm[_k.P_DT], prm[_k.P_TAU_ETA], prm[_k.P_TAU_TWIST] = self._dt, c.eta_accel_filter_tau_s, c.twist_filter_tau_s
        prm[_k.P_TAU_BIAS], prm[_k.P_MASS], prm[_k.P_G] = c.actuator_bias_tau_s, self._m, GRAVITY_M_S2
        prm[_k.P_TELEMETRY] = c.wrench_source == "telemetry"
        prm[_k.P_ESTIMATOR], prm[_k.P_COUPLING] = c.use_estimator, c.use_coupling_model
        prm[_k.P_DYNAMIC] = c.coupling_dynamic_terms
        prm[_k.P_WSQ_MIN], prm[_k.P_WSQ_MAX] = self._wsq_min, self._wsq_max
        prm[_k.P_KP:_k.P_KP + 6] = [float(x) for x in c.kp_diag]
        prm[_k.P_KV:_k.P_KV + 6] = [float(x) for x in c.kv_diag]
        prm[_k.P_J:_k.P_J + 3] = [float(x) for x in c.vehicle.inertia_B_kgm2]
        self._out = np.zeros(_k.O_SIZE)
        self._ref = np.zeros(_k.R_SIZE)
        self._ref_of: FlightReference | None = None  # the reference packed in _ref
        self.log: FlightLog | None = FlightLog(c.log_capacity) if c.log_capacity > 0 else None
        self.reset()

    def reset(self) -> None:
        self.estimator.reset()
        self._st[:] = 0.0
        self._ref_of = None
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
        # the control law runs compiled (_kernel.flight_update); only a saturated allocation (the
        # bounded solve) comes back to Python
        pose = sensors.mocap
        t = float(sensors.t_s)
        eta, eta_rate = float(sensors.eta_rad), float(sensors.eta_rate_rad_s)
        out, st = self._out, self._st
        if reference is not self._ref_of:  # frozen, its arrays never written (interfaces): pack each once
            self._ref_of = reference
            self._ref[:] = np.concatenate([np.asarray(x, dtype=float).ravel() for x in (
                reference.R_IB_d, reference.p_IB_d, reference.v_IB_d, reference.omega_B_d, reference.a_IB_d,
                reference.domega_B_d)])
        code = _k.flight_update(
            self._state, self._packed, c_float64(pose.p_IB), c_float64(pose.R_IB), c_float64(pose.v_IB),
            c_float64(pose.omega_B), t, eta, eta_rate, c_float64(sensors.rotor_speed_rad_s), self._ref, out,
        )
        o = out.copy()
        W_cmd = o[_k.O_W_CMD:_k.O_W_CMD + 6]
        if code == _k.OK:
            omega_cmd, W_alloc, saturated = o[_k.O_OMEGA:], W_cmd, False
        elif code == _k.SATURATED:
            res = self.allocation.solve(W_cmd)
            W_alloc, saturated = res.wrench_B, True
            st[_k.S_W_ALLOC_PREV:_k.S_W_ALLOC_PREV + 6] = W_alloc
            omega_cmd = np.clip(np.sqrt(res.omega_sq), self._w_min, self._w_max)
        elif code == _k.BAD_POSE:
            raise ValueError(f"non-finite motion-capture pose at t={sensors.t_s}")
        elif code == _k.BAD_JOINT:
            manipulator_kinematics(eta, eta_rate, float(st[_k.S_ETA_ACCEL]), self._manipulator)  # names the input
            raise ValueError(f"non-finite rotary joint state at t={t}")
        else:
            raise ValueError(f"non-finite commanded wrench at t={t}: {W_cmd!r}")
        d = frozen_new(
            FlightDiagnostics, t_s=t, e_p_B=o[_k.O_E_POS:_k.O_E_POS + 6], e_v_B=o[_k.O_E_VEL:_k.O_E_VEL + 6],
            wrench_cmd_B=W_cmd, wrench_alloc_B=W_alloc, wrench_m_B=o[_k.O_W_M:_k.O_W_M + 6],
            wrench_e_hat_B=o[_k.O_W_E_HAT:_k.O_W_E_HAT + 6],
            force_e_hat_I=self.estimator.state[_k.E_F_I:_k.E_F_I + 3].copy(), rotor_speed_cmd_rad_s=omega_cmd,
            eta_accel_rad_s2=float(st[_k.S_ETA_ACCEL]), saturated=saturated,
        )
        self.last = d
        if self.log is not None:
            self.log.append(d)
        return omega_cmd


__all__ = ["FlightController", "FlightControllerConfig"]
