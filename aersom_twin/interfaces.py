"""Typed boundaries between the subsystems. numpy only; nothing here imports mujoco.

Data flows one way (docs/architecture.md): the ``Twin`` (sim/) steps physics, produces ``Sensors`` (what a
real robot's controllers would see: motion capture with noise and latency, encoders, pressure
sensors) and a ground-truth ``TwinState``; controllers (control/) turn ``Sensors`` plus a
reference into their part of a ``Command``; the mission runner (mission/) sets references and
discrete commands; the recorder and the dashboard read ``TwinState`` / ``Sensors`` / outputs.

Arrays are numpy float64. Names carry frame and unit (docs/architecture.md conventions): ``p_IB`` position
of B in I (m), ``R_IB`` rotation B->I, ``v_IB`` velocity of B in I (m/s), ``omega_B`` body rate
in B (rad/s). All dataclasses here are frozen; build a new one instead of mutating.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


def _zeros(n: int):
    return field(default_factory=lambda: np.zeros(n))


def c_float64(x) -> np.ndarray:
    """``x`` itself when a C-contiguous float64 array (the usual case), else such a copy: what the
    compiled kernels take, without a copy per call."""
    if type(x) is np.ndarray and x.dtype == np.float64 and x.flags.c_contiguous:
        return x
    return np.ascontiguousarray(x, dtype=float)


def frozen_new(cls: type, **fields):
    """A frozen dataclass ``cls`` with every field given, built without its ``__init__`` (which sets
    each field through ``object.__setattr__``: ~4 us for a TwinState, at 200 Hz). For frozen
    dataclasses without ``__post_init__`` (these here, the arm's ArcParams), every field given."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


@dataclass(frozen=True, kw_only=True)
class VehiclePose:
    """Rigid-body state of the vehicle frame B. p_IB (3,), R_IB (3, 3), v_IB (3,) in I, omega_B (3,) in B."""

    p_IB: np.ndarray
    R_IB: np.ndarray
    v_IB: np.ndarray
    omega_B: np.ndarray


@dataclass(frozen=True, kw_only=True)
class Sensors:
    """What the onboard software sees at time ``t_s`` (never ground truth).

    ``mocap``: OptiTrack pose/twist estimate, delayed and noisy (twist by finite differences
    of the delayed pose, as a real mocap bridge does); ``rotor_speed_rad_s`` (6,) ESC telemetry;
    ``eta_rad``/``eta_rate_rad_s`` rotary joint from the servo encoder through the 1:5 gear;
    ``chamber_pressure_kpa`` (3,) ZSE30A readings (gauge, <= 0); ``chamber_length_m`` (3,)
    chamber lengths from the arm tip measurement through Eq.IKArm; ``p_S0S1_m`` (3,) measured tip
    in S0; ``jammed`` stiffening layer state as commanded to its valve.
    """

    t_s: float
    mocap: VehiclePose
    rotor_speed_rad_s: np.ndarray
    eta_rad: float
    eta_rate_rad_s: float
    chamber_pressure_kpa: np.ndarray
    chamber_length_m: np.ndarray
    p_S0S1_m: np.ndarray
    jammed: bool


@dataclass(frozen=True, kw_only=True)
class Command:
    """Everything the robot's actuators accept, held until changed.

    ``rotor_speed_cmd_rad_s`` (6,) ESC commands (the motor model lags and clips them);
    ``eta_target_rad`` rotary servo goal (the servo model applies its own velocity/acceleration
    profile, Remark 1); ``chamber_pressure_cmd_kpa`` (3,) desired chamber pressures (the valve
    driver turns them into ON/OFF PWM); ``jam`` stiffening layer vacuum (Eq.StiffeningLayer.1);
    ``gripper_opening_m`` 0..0.042; ``spindle_speed_rad_s`` bolt-installer spindle.
    """

    rotor_speed_cmd_rad_s: np.ndarray = _zeros(6)
    eta_target_rad: float = 0.0
    chamber_pressure_cmd_kpa: np.ndarray = _zeros(3)
    jam: bool = True
    gripper_opening_m: float = 0.042
    spindle_speed_rad_s: float = 0.0

    def check(self) -> None:
        """Raise ValueError naming the first field of the wrong shape or not finite (no
        ``__post_init__``: the twin builds the controllers' Commands at 200 Hz without it)."""
        r = np.asarray(self.rotor_speed_cmd_rad_s, float)
        pc = np.asarray(self.chamber_pressure_cmd_kpa, float)
        if r.shape != (6,) or not np.all(np.isfinite(r)):
            raise ValueError(f"rotor_speed_cmd_rad_s must be 6 finite numbers, got {r!r}")
        if pc.shape != (3,) or not np.all(np.isfinite(pc)):
            raise ValueError(f"chamber_pressure_cmd_kpa must be 3 finite numbers, got {pc!r}")
        for name in ("eta_target_rad", "gripper_opening_m", "spindle_speed_rad_s"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")


@dataclass(frozen=True, kw_only=True)
class TwinState:
    """Ground-truth snapshot of the twin at ``t_s`` (for metrics, recording and drawing).

    ``vehicle``: true pose/twist of B; ``rotor_speed_rad_s`` (6,); ``eta_rad``,
    ``eta_rate_rad_s`` rotary joint; ``chamber_length_m`` (3,) true chamber (tendon) lengths;
    ``chamber_pressure_kpa`` (3,) true pressures; ``arc`` = (rho 1/m, phi rad, theta rad, L m) of
    the simulated arm fitted by Eq.ForwardKin.2-4; ``p_IS1``/``R_IS1`` arm tip; ``p_IE``/``R_IE``
    end-effector; ``contact_force_I_n`` (3,) total contact force on the end-effector in I;
    ``external_wrench_B`` (6,) disturbance wrench applied on the vehicle this instant, about B's
    origin, in B (ground truth for the estimator); ``jammed``; ``gripper_opening_m``;
    ``spindle_angle_rad``; ``on_stand`` vehicle fixed to the test stand.
    """

    t_s: float
    vehicle: VehiclePose
    rotor_speed_rad_s: np.ndarray
    eta_rad: float
    eta_rate_rad_s: float
    chamber_length_m: np.ndarray
    chamber_pressure_kpa: np.ndarray
    arc: tuple[float, float, float, float]
    p_IS1: np.ndarray
    R_IS1: np.ndarray
    p_IE: np.ndarray
    R_IE: np.ndarray
    contact_force_I_n: np.ndarray
    external_wrench_B: np.ndarray
    jammed: bool
    gripper_opening_m: float
    spindle_angle_rad: float
    on_stand: bool


@dataclass(frozen=True, kw_only=True)
class FlightReference:
    """Desired vehicle motion at one instant (Eq.FlightControl.4-5): p_IB_d (3,), R_IB_d (3, 3),
    v_IB_d (3,) in I, omega_B_d (3,) in the desired body frame, a_IB_d (3,) in I,
    domega_B_d (3,)."""

    p_IB_d: np.ndarray
    R_IB_d: np.ndarray = field(default_factory=lambda: np.eye(3))
    v_IB_d: np.ndarray = _zeros(3)
    omega_B_d: np.ndarray = _zeros(3)
    a_IB_d: np.ndarray = _zeros(3)
    domega_B_d: np.ndarray = _zeros(3)


@dataclass(frozen=True, kw_only=True)
class ExternalForce:
    """A disturbance: ``force_I_n`` (3,) applied at ``point_B_m`` (3,) of body ``body`` (a MuJoCo
    body name, default the vehicle) from ``start_s`` for ``duration_s``; ``ramp_s`` smooths on/off."""

    force_I_n: np.ndarray
    point_B_m: np.ndarray = _zeros(3)
    start_s: float = 0.0
    duration_s: float = 0.0
    ramp_s: float = 0.05
    body: str = "vehicle"


@runtime_checkable
class FlightLoop(Protocol):
    """The 200 Hz flight controller as the twin schedules it."""

    rate_hz: float

    def update(self, sensors: Sensors, reference: FlightReference) -> np.ndarray:
        """Return rotor speed commands (6,) in rad/s."""
        ...


@runtime_checkable
class ObservingFlightLoop(FlightLoop, Protocol):
    """A flight loop with an external-wrench observer whose start the twin can settle: a twin that
    starts hovering in air starts with the observer converged on the air's steady wrench."""

    def reset(self) -> None:
        """Forget all state (the observer included), as a fresh controller."""
        ...

    def preset_external_wrench(self, force_I_n: np.ndarray, torque_B_nm: np.ndarray) -> None:
        """Start the observer's estimate at this wrench (force (3,) in I, torque (3,) about B's origin,
        in B) at its next first update, as if it had long converged there."""
        ...


@runtime_checkable
class ArmLoop(Protocol):
    """The 20 Hz soft-arm controller as the twin schedules it."""

    rate_hz: float

    def update(self, sensors: Sensors, p_S0S1_target_m: np.ndarray) -> np.ndarray:
        """Return chamber pressure commands (3,) in kPa (gauge, <= 0)."""
        ...


__all__ = [
    "ArmLoop",
    "Command",
    "ExternalForce",
    "FlightLoop",
    "FlightReference",
    "ObservingFlightLoop",
    "Sensors",
    "TwinState",
    "VehiclePose",
    "c_float64",
    "frozen_new",
]
