"""How a run ended, one type for every place that reports it: the runner's result
(``RunResult``, which adds what the run cost), the recorded result a recording reader gives back
and the entries of the recordings index (``RunOutcome``).

Imports mission.results only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from aersom_twin.mission.results import MissionMetrics

STATUSES = ("completed", "failed", "aborted", "unfinished")  # unfinished: a recording without its result


@dataclass(frozen=True, kw_only=True)
class RunOutcome:
    """Mission, seed, status (``STATUSES``), reason ("" when completed), simulated time and the
    metrics (None where they are not read: recordings index entries)."""

    mission: str
    status: str
    reason: str
    sim_time_s: float
    seed: int
    metrics: MissionMetrics | None = None

    @property
    def ok(self) -> bool:
        return self.status == "completed"


@dataclass(frozen=True, kw_only=True)
class RunResult(RunOutcome):
    """The outcome of a run of ``MissionRunner`` and what it cost: the JSON report of
    ``aersom-twin run`` (``as_json``)."""

    metrics: MissionMetrics
    wall_time_s: float
    recording: str | None = None
    cpu_time_s: float = 0.0  # CPU time of this process over the run
    # wall time spent in the sinks (recording: drawing data, file writes, flushes, close) within wall_time_s
    sink_time_s: float = 0.0
    sink_cpu_s: float = 0.0  # CPU time spent in the sinks, within cpu_time_s
    # MuJoCo's warnings over the run (name -> count, e.g. mjWARN_CONTACTFULL: contacts dropped for want of
    # room, physics not to be trusted); empty for a clean run
    physics_warnings: dict[str, int] = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else 0.0

    def as_json(self) -> dict[str, Any]:
        return {"mission": self.mission, "status": self.status, "reason": self.reason,
                "sim_time_s": self.sim_time_s, "wall_time_s": self.wall_time_s,
                "realtime_factor": self.realtime_factor, "recording": self.recording,
                "metrics": self.metrics.as_json(), "seed": self.seed, "cpu_time_s": self.cpu_time_s,
                "sink_time_s": self.sink_time_s, "sink_cpu_s": self.sink_cpu_s,
                "physics_warnings": dict(self.physics_warnings)}


__all__ = ["RunOutcome", "RunResult", "STATUSES"]
