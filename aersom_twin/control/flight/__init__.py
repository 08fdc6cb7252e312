"""Robust flight control (Section "Robust Dynamic Flight Control", Eq.FlightControl.0-5).

Owns: the flight controller (feedback linearization + PD on SO(3), manipulator coupling wrench,
momentum-based external wrench estimator, inverse allocation with rotor limits), its per-update
diagnostics and ring-buffer log, and the trajectory input (hover points, minimum-jerk segments).
Imports numpy, numba (the compiled 200 Hz law, ``_kernel``), geometry, vehicle, params and interfaces
only (never mujoco), so it runs on the twin, on recorded data or on hardware alike.
"""

import time

import numpy as np

from aersom_twin.control.flight._controller import FlightController, FlightControllerConfig
from aersom_twin.control.flight._coupling import ManipulatorKinematics, coupling_wrench_B, manipulator_kinematics
from aersom_twin.control.flight._estimator import WrenchEstimator, WrenchEstimatorConfig
from aersom_twin.control.flight._log import FlightDiagnostics, FlightLog
from aersom_twin.control.flight._trajectory import HoverPoint, HoverTrajectory, HoverTrajectoryConfig
from aersom_twin.interfaces import FlightReference, Sensors, VehiclePose


def flight_controller_us(n_updates: int = 2000) -> float:
    """Microseconds per ``FlightController.update`` at hover with a moving rotary joint (for
    ``aersom-twin bench``); measured by running the controller, best of three batches, in CPU
    time of this process (the machine is shared, so wall time would count the others' load)."""
    ctrl = FlightController()
    hover = np.sqrt(ctrl.allocation.solve(ctrl.gravity_wrench_B(np.eye(3), 0.0)).omega_sq)
    ref = FlightReference(p_IB_d=np.array([0.0, 0.0, 1.5]))
    rng = np.random.default_rng(0)
    sensors = []
    for k in range(n_updates):
        t = k / ctrl.rate_hz
        pose = VehiclePose(
            p_IB=np.array([0.0, 0.0, 1.5]) + 1e-3 * rng.standard_normal(3),
            R_IB=np.eye(3),
            v_IB=1e-2 * rng.standard_normal(3),
            omega_B=1e-2 * rng.standard_normal(3),
        )
        sensors.append(
            Sensors(
                t_s=t, mocap=pose, rotor_speed_rad_s=hover, eta_rad=0.3 * np.sin(t), eta_rate_rad_s=0.3 * np.cos(t),
                chamber_pressure_kpa=np.zeros(3), chamber_length_m=np.full(3, 0.165), p_S0S1_m=np.zeros(3), jammed=True,
            )
        )
    best = float("inf")
    for _ in range(3):
        ctrl.reset()
        t0 = time.process_time()
        for s in sensors:
            ctrl.update(s, ref)
        best = min(best, (time.process_time() - t0) / n_updates * 1e6)
    return best


__all__ = [
    "FlightController",
    "FlightControllerConfig",
    "FlightDiagnostics",
    "FlightLog",
    "HoverPoint",
    "HoverTrajectory",
    "HoverTrajectoryConfig",
    "ManipulatorKinematics",
    "WrenchEstimator",
    "WrenchEstimatorConfig",
    "coupling_wrench_B",
    "flight_controller_us",
    "manipulator_kinematics",
]
