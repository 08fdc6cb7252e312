"""The controllers the twin runs on its own sensor data: the flight loop (``FlightLoop``, rotor
speeds) and the arm loop (``ArmLoop``, chamber pressures), each at its ``rate_hz`` from the time it
was attached, both on the same ``Sensors`` reading when their ticks coincide.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from aersom_twin.interfaces import ArmLoop, FlightLoop, FlightReference, Sensors
from aersom_twin.sim.config import SimulationError

_EPS_S = 1e-9  # a tick is due this close to its time (float sums of 1 / rate)


class LoopSchedule:
    """``flight`` / ``arm`` (None: not run) and their next tick times ``next_flight_s`` /
    ``next_arm_s``; a loop without ``rate_hz`` runs at the default rate given here."""

    def __init__(self, flight: FlightLoop | None, arm: ArmLoop | None, *, flight_rate_hz: float,
                 arm_rate_hz: float) -> None:
        self.flight, self.arm = flight, arm
        self.flight_rate_hz, self.arm_rate_hz = flight_rate_hz, arm_rate_hz
        self.next_flight_s = self.next_arm_s = 0.0

    def reset(self) -> None:
        """First ticks at time 0 (a reset twin)."""
        self.next_flight_s = self.next_arm_s = 0.0

    def attach(self, flight: FlightLoop | None, arm: ArmLoop | None, t: float) -> None:
        """These loops from ``t`` on (their first ticks at ``t``)."""
        self.flight, self.arm = flight, arm
        self.next_flight_s = self.next_arm_s = t

    def due(self, t: float) -> bool:
        return (self.flight is not None and t + _EPS_S >= self.next_flight_s) or \
            (self.arm is not None and t + _EPS_S >= self.next_arm_s)

    def deadlines(self) -> tuple[float, float]:
        """The next flight and arm tick times (inf for a loop not attached)."""
        return (self.next_flight_s if self.flight is not None else math.inf,
                self.next_arm_s if self.arm is not None else math.inf)

    def run(self, t: float, sensors: Callable[[], Sensors], reference: FlightReference,
            p_S0S1_target_m: np.ndarray) -> dict | None:
        """The loops due at ``t`` run once on one ``sensors()`` reading; returns the Command fields
        they set (None when none was due). Raises ``SimulationError`` on a non-finite output."""
        flight_due = self.flight is not None and t + _EPS_S >= self.next_flight_s
        arm_due = self.arm is not None and t + _EPS_S >= self.next_arm_s
        if not (flight_due or arm_due):
            return None
        reading = sensors()  # pure: both loops of a tick see the same reading
        changes = {}
        if flight_due:
            self.next_flight_s += 1.0 / getattr(self.flight, "rate_hz", self.flight_rate_hz)
            cmd = np.asarray(self.flight.update(reading, reference), float)
            # one sum: NaN/inf propagate into it (Python's over 6 floats: a fifth of numpy's call)
            if cmd.shape != (6,) or not math.isfinite(sum(cmd.tolist())):
                raise SimulationError(f"flight loop returned invalid rotor speeds {cmd!r}")
            changes["rotor_speed_cmd_rad_s"] = cmd
        if arm_due:
            self.next_arm_s += 1.0 / getattr(self.arm, "rate_hz", self.arm_rate_hz)
            pc = np.asarray(self.arm.update(reading, p_S0S1_target_m), float)
            if pc.shape != (3,) or not math.isfinite(sum(pc.tolist())):
                raise SimulationError(f"arm loop returned invalid chamber pressures {pc!r}")
            changes["chamber_pressure_cmd_kpa"] = pc
        return changes


__all__ = ["LoopSchedule"]
