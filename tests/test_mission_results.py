"""Typed metric results and run outcomes: the JSON they write is the JSON the recordings and
``--json`` outputs carry, they read it back strictly, and the recordings index keeps its entries
typed; phase memory says when a phase has no contact target."""

import json

import pytest

from aersom_twin.mission.outcome import RunOutcome, RunResult
from aersom_twin.mission.phases import PhaseMemory
from aersom_twin.mission.results import Distribution, MissionMetrics, PegInHoleResult, PoseAxes, PoseErrorRow, to_json
from aersom_twin.recording.index import RecordingEntry

AXES = dict(x_cm=1.0, y_cm=2.0, z_cm=0.5, roll_deg=0.1, pitch_deg=0.2, yaw_deg=0.3)
LINE = {"responses": [{"event": "line push 0.0", "t_s": 12.0, "peak_cm": {"x": 2.0, "y": 0.5, "z": 0.25, "norm": 2.1},
                       "convergence_s": 1.5, "convergence_x_s": 1.25, "settled": True}],
        "summary": {"mean_peak_cm": 2.1, "max_peak_cm": 2.1, "mean_convergence_s": 1.5, "mean_peak_x_cm": 2.0,
                    "mean_convergence_x_s": 1.25, "events": 1},
        "window_complete": False,
        "attitude_error_deg": {k: {"n": 0} for k in ("roll", "pitch", "yaw", "norm")},
        "position_error_cm": {"n": 2, "mean": 1.0, "std": 0.5, "quantiles": {"min": 0.5, "q05": 0.55, "q25": 0.75,
                                                                             "median": 1.0, "q75": 1.25, "q95": 1.45,
                                                                             "max": 1.5}}}
METRICS = {"pose_error_table": {"all": {"max": AXES, "mean": AXES, "std": AXES, "samples": 10}, "late": {"samples": 0}},
           "line_response_pushes": LINE, "peg_in_hole": {"inserted": False, "success": False}, "phases_completed": 2}


def test_metrics_json_round_trips_exactly_and_reads_by_attribute():
    m = MissionMetrics.from_json(json.loads(json.dumps(METRICS)))
    assert json.dumps(m.as_json()) == json.dumps(METRICS)  # same keys, same order, same numbers
    assert m.pose_error_table["all"] == PoseErrorRow(max=PoseAxes(**AXES), mean=PoseAxes(**AXES),
                                                     std=PoseAxes(**AXES), samples=10)
    assert m.pose_error_table["late"].max is None and m.phases_completed == 2
    assert m.line_response("pushes").responses[0].peak_cm.norm == 2.1 and m.line_response("servo_pulls") is None
    assert m.peg_in_hole == PegInHoleResult(inserted=False, success=False) and m.peg_in_hole.tightened_turns is None
    assert m.blade_contact is None and m.arm_targets is None
    assert to_json(Distribution(n=0)) == {"n": 0}


@pytest.mark.parametrize("bad, words", [
    ({**METRICS, "surprise": {}}, "unknown metric key 'surprise'"),
    ({**METRICS, "peg_in_hole": {"inserted": "yes", "success": False}}, "metrics.peg_in_hole"),
    ({**METRICS, "line_response_pushes": {**LINE, "extra": 1}}, "extra"),
    ({**METRICS, "pose_error_table": {"all": {"max": AXES}}}, "samples"),
])
def test_metrics_that_do_not_fit_are_refused(bad, words):
    with pytest.raises(ValueError, match=words):
        MissionMetrics.from_json(bad)


def test_failed_and_empty_metrics():
    assert MissionMetrics.failed("KeyError: 'x'").as_json() == {"error": "KeyError: 'x'"}
    assert MissionMetrics.from_json({"error": "boom"}).error == "boom"
    assert MissionMetrics.from_json({}).as_json() == {} and MissionMetrics().phases_completed is None


def test_run_result_is_a_run_outcome_with_its_costs():
    metrics = MissionMetrics.from_json(METRICS)
    res = RunResult(mission="m", status="failed", reason="why", sim_time_s=2.0, seed=3, metrics=metrics,
                    wall_time_s=0.5, recording="r.mcap")
    assert isinstance(res, RunOutcome) and not res.ok and res.realtime_factor == 4.0
    assert list(res.as_json()) == ["mission", "status", "reason", "sim_time_s", "wall_time_s", "realtime_factor",
                                   "recording", "metrics", "seed", "cpu_time_s", "sink_time_s", "sink_cpu_s",
                                   "physics_warnings"]
    assert res.as_json()["metrics"] == METRICS and res.as_json()["physics_warnings"] == {}


def test_index_entries_round_trip_their_json():
    e = RecordingEntry(file="a.mcap", date_utc="2026-01-01T00:00:00+00:00", finished=False, size_bytes=10, mtime_ns=7,
                       outcome=RunOutcome(mission="m", status="unfinished", reason="killed", sim_time_s=1.5, seed=2))
    j = e.as_json()
    assert list(j) == ["file", "mission", "date_utc", "status", "reason", "duration_s", "seed", "finished",
                       "size_bytes", "mtime_ns"]
    assert RecordingEntry.from_json(json.loads(json.dumps(j))) == e
    with pytest.raises(KeyError):
        RecordingEntry.from_json({k: v for k, v in j.items() if k != "seed"})


def test_phase_memory_without_an_approach_says_so():
    with pytest.raises(RuntimeError, match="earlier approach"):
        PhaseMemory().contact_target()
