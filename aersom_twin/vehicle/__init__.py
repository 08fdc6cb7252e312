"""The tilted hexarotor: rotor poses (Eq.FlightDyn.3-4), per-rotor wrench (Eq.FlightDyn.5-6),
allocation A (Eq.FlightDyn.7), inverse allocation with rotor limits, first-order motor model.

Imports numpy, scipy, geometry and params only.
"""

from aersom_twin.vehicle._allocation import Allocation, AllocationResult
from aersom_twin.vehicle._rotors import (
    RotorGeometry,
    motor_step,
    rotor_geometry,
    rotor_wrench_B,
)

__all__ = [
    "Allocation",
    "AllocationResult",
    "RotorGeometry",
    "motor_step",
    "rotor_geometry",
    "rotor_wrench_B",
]
