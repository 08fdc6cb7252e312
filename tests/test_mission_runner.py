"""The mission runner on the real Twin with recording: short missions (sim time of a few seconds)
so the file stays fast. Replay reproduces the metrics, equal seeds give equal recordings,
failures/aborts end with a readable status and a finished, indexed file; SIGKILL leaves a file
replay reads up to at most 2 s before the kill."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from aersom_twin.mission import load_mission_text
from aersom_twin.mission.runner import MissionRunner
from aersom_twin.recording import McapRecorder, Recording, list_recordings
from aersom_twin.recording import foxglove as fg
from aersom_twin.recording.replay import max_abs_difference, normalized_messages, replay, run_mission

from conftest import ROOT, parse_with_file_schema, wait_until

SHORT = """\
mission: short_flight
seed: 5
robot: {mount: flying, start: {position_m: [0.05, 0.0, 1.5]}}
disturbances:
  - {kind: random_pulls, count: 2, window_s: [0.3, 1.3], force_n: [5, 10], duration_s: [0.1, 0.3]}
phases:
  - {type: hover, position_m: [0.0, 0.0, 1.5], duration_s: 0.8}
  - {type: rotate, eta_deg: -10, tolerance_deg: 2, timeout_s: 3}
  - {type: hover, at_s: 1.4, duration_s: 0.2}
metrics:
  - kind: pose_error_table
    intervals: [{name: all, start_s: 0, end_s: 10}, {name: late, start_s: 1.0, end_s: 10}]
"""


def loaded(text=SHORT, name="t.yaml"):
    return load_mission_text(text, name)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec")
    res = run_mission(loaded(), out_dir=out)
    return res, Recording.open(res.recording)


def test_short_mission_completes_and_replay_reproduces_its_metrics(short_run):
    res, rec = short_run
    assert res.status == "completed", res.reason
    assert res.sim_time_s >= 1.6 and res.metrics.phases_completed == 3
    table = res.metrics.pose_error_table
    assert table["all"].samples > table["late"].samples > 0
    assert table["all"].max.x_cm >= 4.9  # the 5 cm initial offset is in the table
    rep = replay(res.recording)
    assert rep["finished"] and rep["status"] == "completed"
    assert rep["metrics"] == res.metrics.as_json() and rep["metrics_max_abs_diff"] == 0.0
    assert rec.outcome.metrics == res.metrics and rec.outcome.status == res.status  # the recorded outcome, typed


def test_recording_content_rates_and_schemas(short_run):
    res, rec = short_run
    t_state = np.array([r["t_s"] for r in rec.rows("/state")])
    assert np.allclose(np.diff(t_state), 0.005)  # 200 Hz
    assert np.allclose(np.diff([r["t_s"] for r in rec.rows("/arm")]), 0.05)  # 20 Hz
    tf = rec.topic_messages("/tf")
    assert np.max(np.diff([m.log_time_ns for m in tf])) <= 1e9 / 30  # drawing poses at >= 30 Hz
    bodies = {t["child_frame_id"] for t in tf[0].data["transforms"]}
    assert {"vehicle", "arm_base"} <= bodies
    scene = rec.rows("/scene")[0]
    drawn = {e["frame_id"] for e in scene["entities"] if e["triangles"]}
    assert "vehicle" in drawn and drawn <= bodies | {"world"}  # every mesh hangs on a /tf frame
    validators = {}
    for m in rec.messages:  # every message, with the schema stored beside it in the file
        if m.schema_name.startswith("foxglove."):  # protobuf: parses with the file's descriptor
            assert (m.encoding, m.schema_encoding) == ("protobuf", "protobuf")
            parse_with_file_schema(m)
        else:
            assert (m.encoding, m.schema_encoding) == ("json", "jsonschema")
        if m.schema_name not in validators:
            if m.schema_name.startswith("foxglove."):
                assert m.schema == fg.SCHEMAS[m.schema_name]
            strict = fg.strict_schema(m.schema) if m.schema_name.startswith("foxglove.") else m.schema
            validators[m.schema_name] = jsonschema.Draft202012Validator(strict)
        validators[m.schema_name].validate(m.data)
    assert len(validators) == 2 + 6  # /tf, /scene + the JSON channels (no cloud or targets here)
    kinds = [e["kind"] for e in rec.rows("/events")]
    assert kinds.count("phase_start") == 3 and kinds.count("disturbance") == 2 and kinds[-1] == "status"
    assert rec.mission_yaml == SHORT and "aersom.params" in rec.metadata
    assert b"<mujoco" in rec.attachments["model.xml"] and b"rotary_hinge" in rec.attachments["model.xml"]
    assert json.loads(rec.metadata["aersom.params"]["json"])["MANIPULATOR"]["angle_limit_deg"] == 120.0
    st = rec.state_at(1.0)
    assert st.t_s == pytest.approx(1.0) and st.vehicle.p_IB.shape == (3,)


def test_same_seed_same_recording_other_seed_other_pulls(short_run, tmp_path):
    res, rec = short_run
    time.sleep(0.01)
    again = Recording.open(run_mission(loaded(), out_dir=tmp_path).recording)
    assert again.start_ns != rec.start_ns
    assert normalized_messages(again) == normalized_messages(rec)
    other = run_mission(loaded(), seed=6, record=False)
    assert max_abs_difference(other.metrics.as_json(), res.metrics.as_json()) > 0


def test_timeout_fails_with_readable_reason_and_cli_exit_1(tmp_path):
    text = ("mission: too_quick\nrobot: {mount: stand}\nphases:\n"
            "  - {type: rotate, name: swing, eta_deg: 90, timeout_s: 0.3}\n")
    path = tmp_path / "m.yaml"
    path.write_text(text)
    r = subprocess.run([sys.executable, "-m", "aersom_twin.cli", "run", str(path), "--out", str(tmp_path / "rec"),
                        "--json"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    out = json.loads(r.stdout)
    assert out["status"] == "failed" and out["reason"] == "phase 0 (swing): timed out after 0.3 s"
    assert set(out) >= {"mission", "status", "reason", "sim_time_s", "wall_time_s", "realtime_factor", "recording",
                        "metrics"}
    assert abs(out["sim_time_s"] - 0.3) < 0.011 and "Traceback" not in r.stderr
    idx = list_recordings(tmp_path / "rec")
    assert [(e["status"], e["finished"]) for e in idx] == [("failed", True)]


def test_runaway_simulation_aborts():
    text = ("mission: shove\nrobot: {start: {position_m: [0, 0, 3]}}\n"
            "disturbances: [{kind: pull, start_s: 0.0, duration_s: 3, force_n: [500, 0, 0], point_m: [0, 0, 0]}]\n"
            "phases: [{type: hover, duration_s: 3}]\n")
    res = run_mission(loaded(text), record=False)
    assert res.status == "aborted" and res.reason.startswith("simulation diverged")


def test_a_state_mujoco_had_to_reset_aborts_the_run_and_its_warnings_are_kept(tmp_path):
    """A huge velocity mid-run (MuJoCo resets its data rather than step it): the run aborts naming it,
    and the result, its JSON and the recording's metadata carry MuJoCo's warning counts."""
    r = MissionRunner(loaded(), sinks=[McapRecorder(tmp_path)])
    r.start()
    r.step(20)
    assert r.result is None and r.twin.warnings() == {}
    r.twin.data.qvel[r.twin.addr.d_free] = 1e12
    r.step(5)
    res = r.result
    assert res.status == "aborted" and "after t = 0.1000 s (bad qvel" in res.reason, res.reason
    assert res.reason.startswith("simulation diverged")
    assert res.physics_warnings == {"mjWARN_BADQVEL": 1} == res.as_json()["physics_warnings"]
    md = Recording.open(res.recording).metadata["aersom.result"]
    assert json.loads(md["physics_warnings"]) == {"mjWARN_BADQVEL": 1} and md["status"] == "aborted"


def test_runner_api_for_the_dashboard():
    seen = []
    r = MissionRunner(loaded(), listeners=(lambda run: seen.append(run.progress),))
    assert r.status == "idle" and r.progress == 0.0
    r.start()
    assert r.current_phase == (0, "hover")
    r.step(40)
    assert r.t_s == pytest.approx(0.2) and r.state.t_s == pytest.approx(0.2)
    r.pause()
    assert r.status == "paused" and r.step(10) and r.t_s == pytest.approx(0.2)
    r.resume()
    r.step(10)
    assert r.t_s == pytest.approx(0.25)
    assert seen == sorted(seen) and 0 < seen[-1] < 1
    r.abort("operator stop")
    assert not r.step(1) and r.status == "aborted" and r.result.reason == "operator stop"


def _spawn(args, out):
    return subprocess.Popen([sys.executable, "-m", "aersom_twin.cli", "run", *args, "--out", str(out), "--json",
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_file(out, timeout=60):
    """The recording being written (``NAME.mcap.part`` until the run finishes it)."""
    return wait_until(lambda: next(Path(out).glob("*.mcap.part"), None), timeout, "a recording to appear")


LONG = ("mission: long_hover\nrobot: {mount: flying}\nphases:\n  - {type: hover, duration_s: 600}\n")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_and_sigterm_leave_a_finished_indexed_file(tmp_path, sig):
    path = tmp_path / "long.yaml"
    path.write_text(LONG)
    p = _spawn([str(path)], tmp_path / "rec")
    _wait_for_file(tmp_path / "rec")
    time.sleep(1.0)
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 1
    out = json.loads(stdout)
    assert out["status"] == "aborted" and out["reason"] == f"interrupted ({sig.name})"
    rec = Recording.open(out["recording"])
    assert rec.finished and rec.result["status"] == "aborted"
    idx = list_recordings(tmp_path / "rec")
    assert idx[0]["status"] == "aborted" and idx[0]["finished"]


def test_sigkill_leaves_a_file_readable_up_to_2s_before_the_kill(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(LONG)
    p = _spawn([str(path), "--realtime"], tmp_path / "rec")
    f = _wait_for_file(tmp_path / "rec")
    time.sleep(4.0)
    kill_ns = time.time_ns()
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    rec = Recording.open(f)
    assert not rec.finished
    assert rec.rows("/state"), "nothing readable"
    lag_s = (kill_ns - rec.last_log_time_ns) / 1e9
    assert lag_s <= 2.0, lag_s
    assert [e["finished"] for e in list_recordings(tmp_path / "rec")] == [False]
    r = subprocess.run([sys.executable, "-m", "aersom_twin.cli", "replay", str(f), "--json"], capture_output=True,
                       text=True, timeout=60)
    rep = json.loads(r.stdout)
    assert r.returncode == 0 and not rep["finished"] and rep["status"] == "unfinished"
    assert rep["sim_time_s"] == rec.duration_s and rep["metrics_max_abs_diff"] is None
    # the next start (or `recordings --recover`) rewrites it as a finished recording under its own name
    r = subprocess.run([sys.executable, "-m", "aersom_twin.cli", "recordings", str(tmp_path / "rec"), "--recover",
                        "--json"], capture_output=True, text=True, timeout=60)
    final = f.with_name(f.name.removesuffix(".part"))
    assert r.returncode == 0 and json.loads(r.stdout)["recovered"] == [str(final)]
    assert not f.exists() and [e["finished"] for e in list_recordings(tmp_path / "rec")] == [True]
    done = Recording.open(final)
    assert done.finished and done.duration_s == rec.duration_s and len(done.messages) == len(rec.messages)
    rep = replay(final)
    assert rep["status"] == "aborted" and "recovered" in rep["reason"] and rep["metrics_max_abs_diff"] == 0.0


def test_stand_arm_mission_ships_and_completes(tmp_path):
    res = run_mission(ROOT / "missions" / "stand_arm_tracking.yaml", out_dir=tmp_path)
    assert res.status == "completed", res.reason
    targets = res.metrics.arm_targets
    assert [t.ok for t in targets] == [True, True] and all(t.final_error_mm < 4.0 for t in targets)
    assert replay(res.recording)["metrics_max_abs_diff"] == 0.0
    assert os.path.getsize(res.recording) > 0


class _CallLog:
    """A sink that writes down every call it gets, in order."""

    def __init__(self):
        self.calls = []

    def on_start(self, run):
        self.calls.append(("start", run.t_s))

    def on_record(self, topic, t_s, row):
        self.calls.append(("record", topic, t_s, json.dumps(row)))

    def on_rows(self, t_s, rows):
        self.calls.append(("rows", t_s, json.dumps(rows)))

    def on_poses(self, t_s, poses):
        self.calls.append(("poses", t_s, [(n, p.tolist(), q.tolist()) for n, p, q in poses]))

    def on_tick(self, t_s):
        pass

    def on_finish(self, run, result):
        self.calls.append(("finish", result.status, result.sim_time_s))


def test_sinks_get_the_same_calls_in_the_same_order_whatever_the_batch():
    # run() hands the sinks 50 ticks at a time; one tick per step() call (the dashboard, --realtime)
    # must give the same sequence: rows, poses and events in the order they happened
    batched, single = _CallLog(), _CallLog()
    MissionRunner(loaded(), sinks=(batched,)).run()
    r = MissionRunner(loaded(), sinks=(single,))
    r.start()
    while r.step(1):
        pass
    assert batched.calls == single.calls
    kinds = [c[0] for c in batched.calls]
    assert kinds[0] == "start" and kinds[-1] == "finish" and "poses" in kinds and "record" in kinds
    rows_t = [c[1] for c in batched.calls if c[0] == "rows"]
    assert rows_t == sorted(rows_t) and len(rows_t) == len(set(rows_t))


def test_exception_in_the_run_still_finishes_the_file(tmp_path):
    def boom(run):
        if run.t_s >= 0.1:
            raise RuntimeError("listener bug")

    rec_sink = McapRecorder(tmp_path)
    r = MissionRunner(loaded(), sinks=(rec_sink,), listeners=(boom,))
    with pytest.raises(RuntimeError, match="listener bug"):
        r.run()
    assert r.status == "aborted" and r.reason == "internal error: RuntimeError: listener bug"
    rec = Recording.open(rec_sink.path)
    assert rec.finished and rec.outcome.status == "aborted"
    assert rec.duration_s == pytest.approx(0.1)


def test_flying_phases_take_off_go_return_and_land():
    text = ("mission: pattern\nrobot: {mount: flying, start: {position_m: [0, 0, 0.33]}}\nphases:\n"
            "  - {type: takeoff, height_m: 1.0, speed_m_s: 0.8}\n"
            "  - {type: goto, position_m: [0.5, 0.0, 1.0], yaw_deg: 20, speed_m_s: 0.8}\n"
            "  - {type: gripper, action: close}\n  - {type: gripper, action: open}\n"
            "  - {type: return, speed_m_s: 0.8}\n  - {type: land, speed_m_s: 0.5}\n")
    r = MissionRunner(loaded(text))
    res = r.run()
    assert res.status == "completed", res.reason
    ends = {e["phase_index"]: e for e in r.rows["/events"] if e["kind"] == "phase_end"}
    assert [ends[i]["detail"] for i in range(6)] == ["ok"] * 6
    by_t = {round(s["t_s"], 3): s for s in r.rows["/state"]}
    at_goto_end = by_t[round(ends[1]["t_s"], 3)]
    assert np.linalg.norm(np.subtract(at_goto_end["p_IB"], [0.5, 0.0, 1.0])) < 0.05
    final = r.rows["/state"][-1]
    assert final["p_IB"][2] < 0.35 and np.hypot(*final["p_IB"][:2]) < 0.05  # back on the ground at home
