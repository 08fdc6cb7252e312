"""Dashboard pieces that need no browser or server: battery model, history buffer, config, contact mission."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
import types
from pathlib import Path

import numpy as np
import pytest
import yaml

from aersom_twin.dashboard.battery import BatteryModel, hover_rotor_power_w
from aersom_twin.dashboard.config import ServeConfig
from aersom_twin.dashboard.contact_mission import contact_mission, mission_yaml, validated_mission
from aersom_twin.dashboard.runtime import History, LiveTwin
from aersom_twin.dashboard.scene import SceneSync
from aersom_twin.dashboard.twin_setup import LiveSetup
from aersom_twin.mission import MissionError, load_mission, load_mission_text
from aersom_twin.params import PAPER_ROBOT
from aersom_twin.perception import ContactTarget
from aersom_twin.sim import ModelConfig, Twin, TwinConfig
from aersom_twin.vehicle import Allocation

VEHICLE, BATTERY = PAPER_ROBOT.vehicle, PAPER_ROBOT.battery


def _battery() -> BatteryModel:
    return BatteryModel(BATTERY, VEHICLE)


def _hover_speeds() -> np.ndarray:
    return Allocation(VEHICLE).solve(np.array([0.0, 0.0, VEHICLE.weight_n, 0, 0, 0])).omega_rad_s


def test_hover_power_is_positive_and_physical():
    p = hover_rotor_power_w(VEHICLE)
    # 8.9 kg on six 17 in props: a few hundred watts of shaft power (ideal induced power ~ 0.5 kW).
    assert 200.0 < p < 2000.0


def test_battery_at_hover_reproduces_paper_discharge():
    """At the paper's operating point the pack falls 25.0 -> 22.5 V in 8.4 min."""
    b = _battery()
    w = _hover_speeds()
    t = 0.0
    b.update(t, w)
    half = None
    while t < BATTERY.endurance_s - 1e-9:
        t += 0.5
        b.update(t, w)
        if half is None and t >= BATTERY.endurance_s / 2:
            half = b.reading()
    end = b.reading()
    assert half.voltage_v == pytest.approx((BATTERY.voltage_full_v + BATTERY.voltage_end_v) / 2, abs=0.01)
    assert half.endurance_s == pytest.approx(BATTERY.endurance_s / 2, rel=0.02)
    assert end.voltage_v == pytest.approx(BATTERY.voltage_end_v, abs=0.01)
    assert end.endurance_s == pytest.approx(0.0, abs=2.0)


def test_battery_drains_faster_at_higher_power_and_not_when_idle():
    hard, idle = _battery(), _battery()
    w = 1.2 * _hover_speeds()  # 1.2^3 = 1.728 x hover power
    for k in range(0, 601):
        hard.update(k * 0.1, w)
        idle.update(k * 0.1, np.zeros(6))
    used = 1.0 - hard.reading().charge_fraction
    assert used == pytest.approx(60.0 * 1.728 / BATTERY.endurance_s, rel=1e-6)
    assert idle.reading().charge_fraction == 1.0
    # Endurance left at the recent (hard) power is shorter than at hover by the power ratio.
    r = hard.reading()
    assert r.endurance_s == pytest.approx(r.charge_fraction * BATTERY.endurance_s / 1.728, rel=0.05)


def test_history_is_chronological_after_wrapping():
    h = History(["a", "b"], length=5)
    for k in range(12):
        h.append(float(k), {"a": 10.0 * k} if k % 2 else {"a": 10.0 * k, "b": -k})
    arr = h.arrays()
    assert list(arr["t"]) == [7.0, 8.0, 9.0, 10.0, 11.0]
    assert list(arr["a"]) == [70.0, 80.0, 90.0, 100.0, 110.0]
    assert np.isnan(arr["b"][0]) and arr["b"][1] == -8.0


def test_serve_config_defaults_to_loopback_and_rejects_bad_port():
    assert ServeConfig().host == "127.0.0.1"
    with pytest.raises(ValueError, match="port"):
        ServeConfig(port=70000)


TARGETS = [ContactTarget(p_I=np.array([0.98, 0.01, 1.20]), n_I=np.array([-1.0, 0.0, 0.0]), uv=np.array([0.5, 0.5])),
           ContactTarget(p_I=np.array([1.0100012, -0.40, 1.32]), n_I=np.array([-0.9057, 0.0044, 0.424]),
                         uv=np.array([0.2, 0.7]))]
STL = Path(__file__).resolve().parents[1] / "web_assets" / "blade.stl"
SETTINGS = dict(start_m=(0.0, 0.0, 1.38), standoff_m=0.08, speed_m_s=0.04, force_n=1.0, hold_s=3.0,
                end_effector="camera_probe", cloud_file=None, eta_deg=[0.5, 25.14])

# What the Contacts panel wrote for TARGETS and SETTINGS before it built the mission as data (the
# f-string generator): the mission it saves now must load to the same mission.
EARLIER_YAML = """mission: picked
description: 2 contact point(s) picked on a fitted surface in the dashboard
robot:
  end_effector: camera_probe
  mount: flying
  start: {position_m: [0.0000, 0.0000, 1.3800]}
scene:
  task: {kind: blade, mesh: BLADE}
phases:
  - {type: hover, name: settle, duration_s: 1.0}
  - {type: rotate, name: tool axis to contact 1, eta_deg: 0.5, tolerance_deg: 1.0, timeout_s: 8}
  - type: approach
    name: approach contact 1
    target: {point_m: [0.98000, 0.01000, 1.20000], normal: [-1.00000, 0.00000, 0.00000]}
    standoff_m: 0.08
    speed_m_s: 0.04
    force_threshold_n: 1
    timeout_s: 20
  - {type: hold_contact, name: contact 1, duration_s: 3, push_m: 0.02, min_force_n: 0.2}
  - {type: release, name: leave contact 1, retreat_m: 0.10, speed_m_s: 0.1}
  - {type: rotate, name: tool axis to contact 2, eta_deg: 25.1, tolerance_deg: 1.0, timeout_s: 8}
  - type: approach
    name: approach contact 2
    target: {point_m: [1.01000, -0.40000, 1.32000], normal: [-0.90570, 0.00440, 0.42400]}
    standoff_m: 0.08
    speed_m_s: 0.04
    force_threshold_n: 1
    timeout_s: 20
  - {type: hold_contact, name: contact 2, duration_s: 3, push_m: 0.02, min_force_n: 0.2}
  - {type: release, name: leave contact 2, retreat_m: 0.10, speed_m_s: 0.1}
metrics:
  - kind: blade_contact
    max_normal_error_deg: 5.0
"""


def assert_written_values_load_back(written, loaded, where: str = "") -> None:
    """Every value in the plain mission data ``written`` comes back from the loader, in
    ``loaded`` (``dataclasses.asdict`` of the loaded mission); normals are normalised on load."""
    if isinstance(written, dict):
        for key, value in written.items():
            assert key in loaded, f"{where}.{key}: not in the loaded mission"
            assert_written_values_load_back(value, loaded[key], f"{where}.{key}")
    elif isinstance(written, list):
        assert len(written) == len(loaded), where
        for i, (w, ld) in enumerate(zip(written, loaded, strict=True)):
            assert_written_values_load_back(w, ld, f"{where}[{i}]")
    elif isinstance(written, float) and where.endswith("normal]"):
        assert loaded == pytest.approx(written, rel=1e-4), where
    else:
        assert loaded == written, where


def test_contact_mission_loads_to_the_same_mission_as_before(tmp_path):
    data = contact_mission("picked", TARGETS, blade_mesh=str(STL), **SETTINGS)
    text, lm = validated_mission(data, str(tmp_path / "picked.yaml"), str(tmp_path))
    earlier = load_mission_text(EARLIER_YAML.replace("BLADE", str(STL)), "earlier.yaml", tmp_path)
    assert lm.mission == earlier.mission
    m = lm.mission
    assert [ph.type for ph in m.phases] == ["hover"] + ["rotate", "approach", "hold_contact", "release"] * 2
    assert m.scene.task is not None and m.scene.task.kind == "blade" and m.scene.task.mesh == str(STL)
    assert np.allclose(m.phases[6].target.point_m, (1.01, -0.40, 1.32)) and m.phases[5].eta_deg == 25.1
    assert yaml.safe_load(text) == data


def test_saved_contact_mission_round_trips_through_the_mission_loader(tmp_path):
    """Written with yaml.safe_dump, read by load_mission: every value comes back as written, and a
    path the old f-string YAML would have broken (': ', ' #', quotes) is a plain string."""
    odd = tmp_path / "my: blades #2 'x'"
    odd.mkdir()
    (odd / "blade.stl").write_bytes(STL.read_bytes())
    cloud = tmp_path / "picked_cloud.ply"
    cloud.write_text("ply\n")
    settings = {**SETTINGS, "cloud_file": cloud.name}
    data = contact_mission("picked", TARGETS, blade_mesh=str(odd / "blade.stl"), **settings)
    path = tmp_path / "picked.yaml"
    path.write_text(mission_yaml(data))
    m = load_mission(path).mission
    assert m.scene.task.mesh == str(odd / "blade.stl") and m.scene.cloud == "picked_cloud.ply"
    assert_written_values_load_back(data, dataclasses.asdict(m))
    # and the loader is what refuses a bad one (an end effector the format does not know)
    with pytest.raises(MissionError, match="end_effector"):
        validated_mission({**data, "robot": {**data["robot"], "end_effector": "drill: 3"}}, "bad.yaml", str(tmp_path))


class _FakeScene:
    def __init__(self) -> None:
        self.nodes: dict = {}

    def add_icosphere(self, name: str, **kw):
        self.nodes[name] = h = types.SimpleNamespace(visible=True, position=kw.get("position"), **kw)
        return h


def test_reference_marker_hidden_while_no_flight_controller_tracks_one():
    """A stand-mounted twin (no flight controller) has no reference to draw: the orange marker
    must not stay at the last hover reference; it comes back with the next flying twin."""
    setup = LiveSetup(PAPER_ROBOT, default_scene=False)
    live = LiveTwin(setup.make_twin, battery=_battery())
    scene = _FakeScene()
    sync = SceneSync(types.SimpleNamespace(scene=scene), live)

    def draw() -> None:  # what the scene loop does with each new snapshot
        snap = live._take_snapshot(time.perf_counter(), 1.0)
        sync._show_reference(snap.reference_p_IB)

    draw()
    marker = scene.nodes["/targets/reference"]
    assert marker.visible and np.allclose(marker.position, setup.hover_p_IB)

    stand = Twin(TwinConfig(model=ModelConfig(end_effector="gripper", arm_type="soft")))
    stand.reset(0, on_stand=True)
    assert stand.flight is None and stand.flight_reference is not None  # a reference nobody tracks
    live.replace_twin(stand)
    draw()
    assert not marker.visible

    live.replace_twin(setup.make_twin())
    draw()
    assert marker.visible and list(scene.nodes) == ["/targets/reference"]


def test_panels_import_without_the_app():
    """The app imports the panels, never the other way round: every panel module (and the
    context they are given) imports in a fresh interpreter without loading dashboard.app."""
    import subprocess
    import sys

    code = ("import sys\n"
            "import aersom_twin.dashboard.context\n"
            "for m in ('contacts', 'manual', 'missions', 'perception', 'plots', 'recordings', 'status'):\n"
            "    __import__('aersom_twin.dashboard.panels.' + m)\n"
            "print('aersom_twin.dashboard.app' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.strip() == "False", out.stderr


def test_user_text_is_shown_literally_in_markdown():
    from aersom_twin.dashboard.markdown import md_code, md_text

    evil = "x](javascript:alert(1)) <img src=x onerror=alert(1)> **b** `c`\n# h"
    t = md_text(evil)
    assert "<img" not in t and "&lt;img" in t and "\n" not in t
    assert "\\]\\(" in t and "\\*\\*b\\*\\*" in t and "\\`c\\`" in t and "\\# h" in t
    c = md_code("a`b.ply")
    assert c == "`a'b.ply`" and c.count("`") == 2
    assert len(md_text("y" * 5000)) <= 200 and md_text("y" * 5000).endswith("…")


class _CountingHandle:
    """A scene node that counts the pose properties a client would be sent."""

    def __init__(self) -> None:
        self.sets = 0
        self.position, self.wxyz = None, None

    def __setattr__(self, name, value):
        if name in ("position", "wxyz") and value is not None:
            object.__setattr__(self, "sets", self.sets + 1)
        object.__setattr__(self, name, value)


def test_the_scene_stream_sends_a_pose_only_once_it_moved_a_visible_amount():
    """Moves under 0.5 mm / 0.5 mrad (sub-pixel in the default view) are not sent; they add up against
    the pose last sent, so what a browser shows stays within the tolerance; q and -q are one pose."""
    from aersom_twin.dashboard import scene as scene_mod

    live = types.SimpleNamespace()
    server = types.SimpleNamespace(atomic=contextlib.nullcontext, scene=_FakeScene())
    sync = SceneSync(server, live)
    h = sync._handles["vehicle"] = _CountingHandle()
    q0 = np.array([1.0, 0.0, 0.0, 0.0])
    sync.show_poses([("vehicle", np.array([0.0, 0.0, 1.0]), q0)])
    assert h.sets == 2 and sync.poses_sent == 1
    step = 0.4 * scene_mod.POSE_TOLERANCE_M
    sync.show_poses([("vehicle", np.array([step, 0.0, 1.0]), q0)])
    sync.show_poses([("vehicle", np.array([2 * step, 0.0, 1.0]), -q0)])  # the same rotation
    assert h.sets == 2 and sync.poses_skipped == 2
    sync.show_poses([("vehicle", np.array([3 * step, 0.0, 1.0]), q0)])  # 1.2 x the tolerance from the last sent
    assert h.sets == 4 and h.position == [3 * step, 0.0, 1.0]
    tilt = np.array([math.cos(1e-3 / 2), math.sin(1e-3 / 2), 0.0, 0.0])  # 1 mrad about x
    sync.show_poses([("vehicle", np.array([3 * step, 0.0, 1.0]), tilt)])
    assert h.sets == 6 and np.allclose(h.wxyz, tilt)


def test_manual_flight_steps_whole_controller_periods():
    """The live loop advances the manual driver by multiples of its quantum: the flight controller's
    5 ms with a flight loop (each compiled run ends at a controller tick), the physics step without."""
    from aersom_twin.dashboard.runtime import ManualDriver

    flying = LiveSetup(PAPER_ROBOT, default_scene=False).make_twin()
    assert ManualDriver(flying).quantum_s == 1.0 / PAPER_ROBOT.flight_control.rate_hz
    assert ManualDriver(types.SimpleNamespace(flight=None)).quantum_s == 0.0
    live = LiveTwin(lambda: flying, battery=_battery())
    live._resync()
    t0 = flying.time_s
    for _ in range(5):
        time.sleep(0.012)
        live._tick()
    periods = (flying.time_s - t0) / ManualDriver(flying).quantum_s
    assert periods >= 2 and abs(periods - round(periods)) < 1e-6
