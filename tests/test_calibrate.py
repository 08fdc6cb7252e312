"""Calibration (aersom_twin/calibrate/): the spec is strict, pose tracks read from the twin's own
recordings and from Foxglove / ROS 2 logs, and parameters are recovered from recordings of the twin
flown with known, perturbed ones: mass, motor time constant and rotor drag from the pose, turbulence
intensity from statistics of the pose error."""

import json
import math

import numpy as np
import pytest
import yaml

from aersom_twin.calibrate import SpecError, calibrate, load_spec
from aersom_twin.calibrate.report import params_text, summary
from aersom_twin.calibrate.solve import intervals
from aersom_twin.params import PAPER_ROBOT
from aersom_twin.params_file import parse_params
from aersom_twin.recording.poses import PoseTopicError, read_pose_track
from aersom_twin.recording.replay import run_mission

# The paper's attitude gains (0.3 N m/rad) do not hold the attitude in turbulence (`experiment wind`); these can.
AIR_GAINS = {"flight_control": {"kp_diag": [20.0, 20.0, 20.0, 9.0, 9.0, 9.0],
                                "kv_diag": [12.0, 12.0, 12.0, 1.1, 1.1, 1.1]}}
KH = PAPER_ROBOT.aero.h_force_per_thrust_advance
TRUTH = {"vehicle.total_mass_kg": PAPER_ROBOT.vehicle.total_mass_kg * 1.06,
         "vehicle.motor_time_constant_s": 0.060,
         "aero.h_force_per_thrust_advance": 2.0 * KH}

# 3 s in a 4 m/s wind rising over the first 0.5 s (from a start settled in calm air): the step of the
# hover point excites the motor lag, its 0.3 m climb shows the mass,
# the airspeed of the wind and of the step makes the rotors' H-force act
STEP_MISSION = """
mission: calib_step
robot: {mount: flying, start: {position_m: [0, 0, 1.5]}}
scene: {aerodynamics: true, wind: {mean_m_s: [4, 0, 0], ramp_s: 0.5}}
phases:
  - {type: hover, duration_s: 0.5}
  - {type: hover, position_m: [0.3, 0.2, 1.8], duration_s: 2.5}
"""

TURBULENT_MISSION = """
mission: calib_turbulence
robot: {mount: flying, start: {position_m: [0, 0, 1.5]}}
scene:
  aerodynamics: true
  wind: {turbulence: {model: gauss_markov, intensity_m_s: [%s, 0, 0], time_constant_s: [0.5, 0.5, 0.5]}}
phases:
  - {type: hover, duration_s: 2.0}
"""


def _write(path, data) -> str:
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return str(path)


def _record(tmp_path, mission_text: str, params: dict, name: str, seed: int = 0) -> str:
    mission = tmp_path / f"{name}.yaml"
    mission.write_text(mission_text)
    robot = parse_params(yaml.safe_dump(params))
    out = tmp_path / f"{name}.mcap"
    res = run_mission(mission, seed=seed, robot=robot, path=out, out_dir=tmp_path)
    assert res.status == "completed", res.reason
    return str(out)


def _nested(values: dict) -> dict:
    out: dict = {}
    for k, v in values.items():
        sec, field = k.split(".")
        out.setdefault(sec, {})[field] = v
    return out


@pytest.fixture(scope="module")
def step_recording(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("calib_step")
    truth = {**AIR_GAINS}
    for sec, fields in _nested(TRUTH).items():
        truth[sec] = {**truth.get(sec, {}), **fields}
    return tmp, _record(tmp, STEP_MISSION, truth, "step")


def _step_spec(tmp, recording: str, **extra) -> str:
    _write(tmp / "base.yaml", AIR_GAINS)
    spec = {"calibrate": "step_recovery", "base_params": "base.yaml",
            "parameters": [{"key": "vehicle.total_mass_kg", "min": 7.0, "max": 11.0},
                           {"key": "vehicle.motor_time_constant_s", "min": 0.01, "max": 0.2},
                           {"key": "aero.h_force_per_thrust_advance", "min": 0.5, "max": 8.0}],
            "data": [{"recording": recording}], "targets": "pose", **extra}
    return _write(tmp / "spec.yaml", spec)


def test_pose_targets_recover_mass_motor_lag_and_rotor_drag(step_recording):
    tmp, rec = step_recording
    spec = load_spec(_step_spec(tmp, rec, max_iterations=5))
    assert [p.initial for p in spec.parameters] == [PAPER_ROBOT.vehicle.total_mass_kg,
                                                    PAPER_ROBOT.vehicle.motor_time_constant_s, KH]
    res = calibrate(spec, workers=1, progress=lambda m: None)
    for e in res.estimates:
        truth = TRUTH[e.key]
        assert abs(e.estimate - truth) <= 0.05 * truth, (e.key, e.estimate, truth)
        assert e.ci95[0] <= e.estimate <= e.ci95[1]
    assert res.residual_after < 0.01 * res.residual_before
    assert res.position_rms_m[1] < res.position_rms_m[0]
    # the twin is deterministic for a seed: the re-flight at the truth reproduces the recording
    assert res.residual_after < 0.05
    out = summary(res)
    assert set(out) == {"calibrate", "parameters", "residual_before", "residual_after", "rollouts", "wall_s"}
    assert out["rollouts"] == res.rollouts >= 1 + 3
    text = params_text(spec, res)
    robot = parse_params(text)  # a parameter file the twin reads
    assert math.isclose(robot.vehicle.motor_time_constant_s, res.estimates[1].estimate)
    assert robot.flight_control.kp_diag[3] == 9.0  # the base file's overrides are kept


def test_intervals_follow_the_residual_noise():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(400, 2))
    r = rng.normal(scale=0.5, size=400)
    std, half = intervals(J, r, np.zeros(2))
    expect = np.sqrt(np.diag(np.linalg.inv(J.T @ J)) * (r @ r) / 398)
    assert np.allclose(std, expect)
    assert np.allclose(half / std, 1.966, atol=2e-3)  # Student t, 398 degrees of freedom
    J[:, 1] = 0.0  # a parameter the residual does not see
    assert math.isinf(intervals(J, r, np.zeros(2))[0][1])


def test_statistics_targets_recover_turbulence_intensity(tmp_path):
    sigma = 1.5
    recs = [_record(tmp_path, TURBULENT_MISSION % sigma, AIR_GAINS, f"turb{s}", seed=s) for s in (1, 2)]
    _write(tmp_path / "base.yaml", AIR_GAINS)
    spec = {"calibrate": "turbulence", "base_params": "base.yaml",
            "parameters": [{"key": "mission.scene.wind.turbulence.intensity_m_s[0]", "min": 0.2, "max": 4.0,
                            "initial": 0.6}],
            "data": [{"recording": r} for r in recs], "targets": "statistics",
            "statistics": [{"quantity": "position", "axis": "x", "stat": "std", "interval_s": [0.5, 2.0],
                            "tolerance": 0.001},
                           {"quantity": "attitude", "axis": "pitch", "stat": "std", "interval_s": [0.5, 2.0],
                            "tolerance": 0.001}],
            "max_iterations": 4}
    loaded = load_spec(_write(tmp_path / "spec.yaml", spec))
    assert loaded.seeds == (1, 2)  # common random numbers: every candidate flies the same seeds
    res = calibrate(loaded, workers=1, progress=lambda m: None)
    (est,) = res.estimates
    assert abs(est.estimate - sigma) <= 0.15 * sigma, est
    assert res.residual_after < res.residual_before
    assert res.statistics[0]["after"] == pytest.approx(res.statistics[0]["target"], rel=0.15)


# ------------------------------------------------------------------------------------------------ strictness
def test_spec_refuses_bad_keys_bounds_and_files(step_recording, tmp_path):
    tmp, rec = step_recording
    good = yaml.safe_load(open(_step_spec(tmp, rec)))
    good["base_params"] = str(tmp / "base.yaml")

    def refused(change, what):
        spec = json.loads(json.dumps(good))
        change(spec)
        with pytest.raises(SpecError, match=what):
            load_spec(_write(tmp_path / "bad.yaml", spec))

    refused(lambda s: s["parameters"][0].update(key="vehicle.total_mass"),
            r"parameters\[0\]\.key: vehicle\.total_mass: not a numeric field")
    refused(lambda s: s["parameters"][1].update(min=0.3), r"parameters\[1\]\.min: .*must be below max")
    refused(lambda s: s["parameters"][0].update(min=0.1), r"parameters\[0\]\.min: .*outside the allowed range")
    refused(lambda s: s["parameters"][0].update(step=1), r"parameters\[0\]\.step: unknown key")
    refused(lambda s: s.update(target="pose"), r"target: unknown key")
    refused(lambda s: s.update(targets="poses"), r"targets: 'poses' is not allowed")
    refused(lambda s: s.update(statistics=[]), r"statistics: only with targets: statistics")
    refused(lambda s: s["parameters"].append(dict(s["parameters"][0])), "listed twice")
    refused(lambda s: s["data"][0].update(recording=str(tmp_path / "none.mcap")), r"data\[0\]\.recording: .*none")
    refused(lambda s: s["parameters"].append({"key": "mission.scene.wind.mean_m_s[0]", "min": 0, "max": 99}),
            r"parameters\[3\]\.key: mission\.scene\.wind\.mean_m_s\[0\] = 99")
    # a recording without a pose topic
    from mcap.writer import Writer

    bare = tmp_path / "bare.mcap"
    with open(bare, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x.Other", "jsonschema", b"{}")
        cid = w.register_channel("/other", "json", sid)
        w.add_message(cid, 1, b"{}", 1)
        w.finish()
    refused(lambda s: s["data"][0].update(recording=str(bare)), r"data\[0\]\.recording: .*no pose topic.*/other")


# ------------------------------------------------------------------------------------------------ foreign logs
def _foreign_logs(tmp_path, track):
    """The track written as JSON PoseInFrame, protobuf FrameTransforms and ROS 2 PoseStamped logs."""
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from mcap.writer import Writer
    from mcap_ros2.writer import Writer as Ros2Writer

    from aersom_twin.recording.foxglove import SCHEMAS

    t0 = 1_700_000_000 * 10**9
    stamps = [t0 + int(round(t * 1e9)) for t in track.t_s]
    paths = {}
    paths["json"] = tmp_path / "pose_json.mcap"
    with open(paths["json"], "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("foxglove.PoseInFrame", "jsonschema",
                                json.dumps(SCHEMAS["foxglove.PoseInFrame"]).encode())
        cid = w.register_channel("/body_pose", "json", sid)
        for ns, p, q in zip(stamps, track.p_I_m, track.q_IB):
            msg = {"timestamp": {"sec": ns // 10**9, "nsec": ns % 10**9}, "frame_id": "world",
                   "pose": {"position": dict(zip("xyz", p.tolist())),
                            "orientation": {"w": q[0], "x": q[1], "y": q[2], "z": q[3]}}}
            w.add_message(cid, ns, json.dumps(msg).encode(), ns)
        w.finish()
    paths["protobuf"] = tmp_path / "pose_pb.mcap"
    with open(paths["protobuf"], "wb") as f:
        w = Writer(f)
        w.start()
        from google.protobuf.descriptor_pb2 import FileDescriptorSet

        fds = FileDescriptorSet()
        FrameTransforms.DESCRIPTOR.file.CopyToProto(fds.file.add())
        for dep in FrameTransforms.DESCRIPTOR.file.dependencies:
            dep.CopyToProto(fds.file.add())
            for dep2 in dep.dependencies:
                dep2.CopyToProto(fds.file.add())
        sid = w.register_schema("foxglove.FrameTransforms", "protobuf", fds.SerializeToString())
        cid = w.register_channel("/tf", "protobuf", sid)
        for ns, p, q in zip(stamps, track.p_I_m, track.q_IB):
            m = FrameTransforms()
            for child, off in (("arm", 1.0), ("vehicle", 0.0)):
                tf = m.transforms.add()
                tf.timestamp.seconds, tf.timestamp.nanos = ns // 10**9, ns % 10**9
                tf.parent_frame_id, tf.child_frame_id = "world", child
                tf.translation.x, tf.translation.y, tf.translation.z = (p + off).tolist()
                tf.rotation.w, tf.rotation.x, tf.rotation.y, tf.rotation.z = q.tolist()
            w.add_message(cid, ns, m.SerializeToString(), ns)
        w.finish()
    paths["ros2"] = tmp_path / "pose_ros2.mcap"
    with open(paths["ros2"], "wb") as f:
        w = Ros2Writer(f)
        schema = w.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_STAMPED_MSGDEF)
        for ns, p, q in zip(stamps, track.p_I_m, track.q_IB):
            msg = {"header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "world"},
                   "pose": {"position": dict(zip("xyz", p.tolist())),
                            "orientation": {"x": q[1], "y": q[2], "z": q[3], "w": q[0]}}}
            w.write_message("/mocap/pose", schema, msg, log_time=ns)
        w.finish()
    return paths


POSE_STAMPED_MSGDEF = """std_msgs/Header header
geometry_msgs/Pose pose
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Pose
Point position
Quaternion orientation
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
"""


def test_pose_tracks_of_foreign_logs_read_like_the_twins_own(step_recording, tmp_path):
    pytest.importorskip("foxglove_schemas_protobuf")
    pytest.importorskip("mcap_ros2")
    _, rec = step_recording
    own = read_pose_track(rec)
    assert own.topic == "/state" and own.t_s[0] == 0.0
    sub = type(own)(t_s=own.t_s[::7], p_I_m=own.p_I_m[::7], q_IB=own.q_IB[::7], topic="", schema="")
    for kind, path in _foreign_logs(tmp_path, sub).items():
        got = read_pose_track(path)
        assert np.allclose(got.t_s, sub.t_s - sub.t_s[0], atol=1e-9), kind
        assert np.allclose(got.p_I_m, sub.p_I_m, atol=1e-12), kind
        assert np.allclose(got.q_IB, sub.q_IB, atol=1e-12), kind
    with pytest.raises(PoseTopicError, match="pose"):
        read_pose_track(rec, topic="/command")


def test_a_foreign_log_needs_its_mission(step_recording, tmp_path):
    pytest.importorskip("foxglove_schemas_protobuf")
    pytest.importorskip("mcap_ros2")
    tmp, rec = step_recording
    paths = _foreign_logs(tmp_path, read_pose_track(rec))
    spec = yaml.safe_load(open(_step_spec(tmp, rec)))
    spec["base_params"] = str(tmp / "base.yaml")
    spec["data"] = [{"recording": str(paths["ros2"])}]
    with pytest.raises(SpecError, match=r"data\[0\]\.mission: .*no attached mission\.yaml"):
        load_spec(_write(tmp_path / "foreign.yaml", spec))
    spec["data"][0]["mission"] = _write(tmp_path / "m.yaml", STEP_MISSION)
    loaded = load_spec(_write(tmp_path / "foreign.yaml", spec))
    assert loaded.data[0].topic == "/mocap/pose" and loaded.data[0].seed == 0


def test_cli_calibrates_in_worker_processes_and_writes_file_report_and_figure(step_recording, tmp_path, capsys):
    from aersom_twin.cli import main

    tmp, rec = step_recording
    spec = _step_spec(tmp, rec, max_iterations=2)
    out = tmp_path / "est.yaml"
    assert main(["calibrate", spec, "--json", "--out", str(out), "--workers", "2"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert list(got) == ["calibrate", "parameters", "residual_before", "residual_after", "rollouts", "wall_s"]
    assert list(got["parameters"]) == list(TRUTH)
    assert got["residual_after"] < got["residual_before"]
    assert got["rollouts"] >= 8  # the start and a trial step, each with its three neighbours beside it
    assert parse_params(out.read_text()).vehicle.total_mass_kg == got["parameters"]["vehicle.total_mass_kg"]["estimate"]
    report = json.loads((tmp_path / "est.report.json").read_text())
    assert report["workers"] == 2 and report["position_rms_m"]["after"] < report["position_rms_m"]["before"]
    assert (tmp_path / "est.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------------------------------------------ missions alone
HOVER_1S = """
mission: hover_1s
seed: 4
robot: {mount: flying, start: {position_m: [0, 0, 1.5]}}
phases:
  - {type: hover, duration_s: 1.0}
"""


def test_statistics_of_absolute_errors():
    """mean_abs / std_abs are of |e| (Table_Exp1's), mean / std of the signed error, max of |e|."""
    from aersom_twin.calibrate.rollout import statistic
    from aersom_twin.calibrate.spec import StatTarget

    t = np.arange(6) * 0.5
    e = np.zeros((6, 3))
    e[:, 1] = [1.0, -1.0, 2.0, -2.0, 9.0, 9.0]  # the last two outside [0, 1.5] s

    def stat(name):
        st = StatTarget(name="s", quantity="position", axis="y", stat=name, start_s=0.0, end_s=1.5, value=None,
                        tolerance=1.0)
        return statistic(st, t, e, np.zeros((6, 3)))

    assert stat("mean") == 0.0 and stat("std") == pytest.approx(math.sqrt(2.5))
    assert stat("mean_abs") == 1.5 and stat("std_abs") == pytest.approx(0.5) and stat("max") == 2.0


def test_a_mission_alone_calibrates_against_given_statistics(tmp_path):
    """A data item without a recording: the candidates fly its mission at the spec's seeds, the targets
    are given values; the parameter file says where the estimates came from. Refused without a value,
    with pose targets, or with a recording's keys."""
    _write(tmp_path / "hover.yaml", HOVER_1S)
    spec = {"calibrate": "alone", "parameters": [{"key": "mocap.position_noise_m", "min": 1e-5, "max": 0.01,
                                                  "initial": 3e-4}],
            "data": [{"mission": "hover.yaml"}], "targets": "statistics", "max_iterations": 2,
            "statistics": [{"quantity": "position", "axis": "x", "stat": "std_abs", "interval_s": [0.5, 1.0],
                            "value": 0.002, "tolerance": 0.0005}]}
    loaded = load_spec(_write(tmp_path / "spec.yaml", spec))
    assert loaded.data[0].recording is None and loaded.seeds == (4,)  # the mission's seed
    res = calibrate(loaded, workers=1, progress=lambda m: None)
    assert res.rollouts >= 2 and math.isfinite(res.residual_after) and res.residual_after <= res.residual_before
    assert res.statistics[0]["target"] == 0.002
    assert "hover.yaml (mission)" in params_text(loaded, res).splitlines()[0]

    def refused(change, what):
        bad = json.loads(json.dumps(spec))
        change(bad)
        with pytest.raises(SpecError, match=what):
            load_spec(_write(tmp_path / "bad.yaml", bad))

    refused(lambda s: s["statistics"][0].pop("value"), r"statistics\[0\]\.value: a mission without a recording")
    refused(lambda s: (s.update(targets="pose"), s.pop("statistics")), r"data\[0\]\.recording: targets: pose needs")
    refused(lambda s: s["data"][0].update(topic="/pose"), r"data\[0\]\.topic: only with a recording")
    refused(lambda s: s["data"][0].pop("mission"), r"data\[0\]\.recording: is required")
    refused(lambda s: s["data"][0].update(seed=-1), r"data\[0\]\.seed: must be an integer")
