"""Calibration from the dashboard's Recordings tab, in-process (no browser): a short recording of the
twin flown with a heavier vehicle is calibrated (mass only) through the panel's handlers on a
background thread while the live twin runs on; the estimate recovers the recorded mass, the report
shows it and the new parameter file loads through the Robot parameters panel. One calibration at a
time; Cancel ends one between rollouts and writes nothing; a bad file is refused with one line; a
viewer's token cannot press Start or Cancel."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mcap.writer import Writer
from viser import _messages as vm

from aersom_twin.dashboard.access import Role
from aersom_twin.dashboard.errors import UserError
from aersom_twin.params import PAPER_ROBOT
from aersom_twin.params_file import load_params, parse_params
from aersom_twin.recording.replay import run_mission

from conftest import serve_dashboard, wait_until

MASS = "vehicle.total_mass_kg"
TRUE_MASS_KG = round(PAPER_ROBOT.vehicle.total_mass_kg * 1.08, 4)  # inside the panel's +-25 % bounds
# 2 s: the climb of the hover point shows the mass (the thrust feed-forward assumes the nominal one)
CLIMB_MISSION = """mission: calib_climb
robot: {mount: flying, start: {position_m: [0, 0, 1.4]}}
phases:
  - {type: hover, duration_s: 0.3}
  - {type: hover, position_m: [0, 0, 1.7], duration_s: 1.7}
"""


@pytest.fixture(scope="module")
def dash(tmp_path_factory):
    with serve_dashboard(tmp_path_factory.mktemp("dash_calib")) as d:
        yield d


@pytest.fixture(scope="module")
def recorded(dash, tmp_path_factory) -> str:
    """The file name of a recording (in the dashboard's folder) of the climb flown with TRUE_MASS_KG."""
    mission = tmp_path_factory.mktemp("calib_mission") / "climb.yaml"
    mission.write_text(CLIMB_MISSION)
    heavy = parse_params(yaml.safe_dump({"vehicle": {"total_mass_kg": TRUE_MASS_KG}}))
    res = run_mission(mission, seed=0, robot=heavy, out_dir=dash.cfg.recordings_dir)
    assert res.status == "completed", res.reason
    dash.panels.recordings.rescan()
    return Path(res.recording).name


def _robot_files(dash) -> list[str]:
    folder = dash.cfg.robots_dir
    return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []


def test_bad_input_is_refused_with_one_line(dash, recorded):
    cal = dash.panels.recordings.calibration
    (dash.cfg.recordings_dir / "bad.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(UserError, match="not a readable MCAP") as exc:
        cal.start("bad.mcap", (MASS,))
    assert "bad\\.mcap" in str(exc.value) and "\n" not in str(exc.value)  # the file named, escaped Markdown
    with open(dash.cfg.recordings_dir / "chatter.mcap", "wb") as f:  # a valid MCAP without a pose topic
        w = Writer(f)
        w.start()
        ch = w.register_channel("/chatter", "json", w.register_schema("chat", "jsonschema", b"{}"))
        w.add_message(ch, log_time=1, publish_time=1, data=b'{"text": "hello"}')
        w.finish()
    with pytest.raises(UserError, match="no pose topic") as exc:
        cal.start("chatter.mcap", (MASS,))
    assert "\n" not in str(exc.value)
    with pytest.raises(UserError, match="at least one parameter"):
        cal.start(recorded, ())
    with pytest.raises(UserError, match="not a recording"):
        cal.start("../elsewhere.mcap", (MASS,))
    assert not cal.running and _robot_files(dash) == []


def test_one_calibration_at_a_time_and_cancel_ends_it(dash, recorded):
    cal = dash.panels.recordings.calibration
    t0 = dash.live.snapshot.t_s
    cal.start(recorded, (MASS,), max_evaluations=20)
    with pytest.raises(UserError, match="running"):
        cal.start(recorded, (MASS,))
    cal.cancel()
    wait_until(lambda: not cal.running, 120, "the cancelled calibration to end")
    assert "Cancelled" in cal.progress.content
    assert _robot_files(dash) == []  # nothing written
    assert dash.live.snapshot.t_s > t0  # the live twin ran on
    with pytest.raises(UserError, match="No calibration"):
        cal.cancel()


def test_a_viewer_cannot_start_or_cancel(dash, monkeypatch):
    rec = dash.panels.recordings
    cal = rec.calibration
    wall = dash.firewall
    roles = {1: Role.OPERATOR, 2: Role.VIEWER}
    monkeypatch.setattr(wall, "role", lambda cid: roles.get(cid))
    press = vm.GuiUpdateMessage(cal.start_btn._impl.uuid, {"value": True})
    assert not wall.admit(2, press)
    assert not wall.admit(2, vm.GuiUpdateMessage(cal.cancel_btn._impl.uuid, {"value": True}))
    assert not wall.admit(2, vm.GuiUpdateMessage(cal.choices[MASS]._impl.uuid, {"value": False}))
    assert wall.admit(1, vm.GuiUpdateMessage(cal.start_btn._impl.uuid, {"value": True}))
    assert wall.admit(2, vm.GuiUpdateMessage(rec.select._impl.uuid, {"value": rec.select.value}))  # may choose


def test_calibration_recovers_the_mass_and_the_robot_panel_loads_it(dash, recorded):
    cal = dash.panels.recordings.calibration
    t0 = dash.live.snapshot.t_s
    cal.start(recorded, (MASS,), max_evaluations=6)
    wait_until(lambda: not cal.running, 300, "the calibration to finish")
    assert cal.last_error is None, cal.last_error
    path = cal.last_params
    assert path is not None and path.parent == dash.cfg.robots_dir
    est = load_params(path).vehicle.total_mass_kg
    assert est == pytest.approx(TRUE_MASS_KG, rel=2e-3), (est, TRUE_MASS_KG)
    assert f"{est:.6g}" in cal.report.content and "95 % interval" in cal.report.content
    assert f"{PAPER_ROBOT.vehicle.total_mass_kg:.6g}" in cal.report.content  # the initial value
    assert "rollouts" in cal.report.content and "Done" in cal.progress.content
    stem = path.stem
    assert _robot_files(dash) == sorted([path.name, f"{stem}.png", f"{stem}.report.json"])  # no temporary left
    assert cal.figure.visible and cal.figure.image.shape[2] == 3
    assert dash.live.snapshot.t_s > t0  # the live twin ran on meanwhile
    robot = dash.panels.robot
    robot.refresh_options()
    assert path.name in robot.choice.options
    robot.load(path.name)
    assert dash.robot.vehicle.total_mass_kg == pytest.approx(est)
    # a second calibration never overwrites the first file
    first = path.read_text()
    cal.start(recorded, (MASS,), max_evaluations=1)
    wait_until(lambda: not cal.running, 120, "the second calibration to finish")
    assert cal.last_params != path and path.read_text() == first


def test_a_calibration_result_never_replaces_a_file(tmp_path):
    """``write_new`` finds the next free name (stem-1, stem-2, ...) instead of overwriting, atomically."""
    from aersom_twin.dashboard.panels.calibration import write_new

    first = write_new(tmp_path / "robots", "calib_x", ".yaml", "a: 1\n")
    second = write_new(tmp_path / "robots", "calib_x", ".yaml", "a: 2\n")
    assert (first.name, second.name) == ("calib_x.yaml", "calib_x-1.yaml")
    assert first.read_text() == "a: 1\n" and second.read_text() == "a: 2\n"
    # and no temporaries left beside them
    assert sorted(p.name for p in (tmp_path / "robots").iterdir()) == ["calib_x-1.yaml", "calib_x.yaml"]
