"""The dashboard's Robot parameters: the live twin flies the robot it was given, a parameter file
from the robots folder replaces it with a fresh twin of that robot (which hovers on the thrust its
weight needs, and which missions that name no robot fly), and bad choices change nothing."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from aersom_twin.dashboard.errors import UserError
from aersom_twin.params import PAPER_ROBOT

from conftest import serve_dashboard, wait_until

HEAVY_KG = 9.5
SHORT_MISSION = """mission: short_hover
robot: {mount: flying, start: {position_m: [0, 0, 1.4]}}
phases:
  - {type: hover, duration_s: 30}
"""


@pytest.fixture(scope="module")
def dash(tmp_path_factory):
    root = tmp_path_factory.mktemp("dash_robot")
    robots = root / "missions" / "robots"
    robots.mkdir(parents=True)
    (root / "recordings").mkdir()
    (root / "missions" / "a_short.yaml").write_text(SHORT_MISSION)
    (robots / "heavy.yaml").write_text(f"vehicle: {{total_mass_kg: {HEAVY_KG}}}\n")
    (robots / "bad.yaml").write_text("vehicle: {total_mass_kgs: 9.0}\n")
    with serve_dashboard(root) as d:
        yield d


def hover_omega_sq(dash, settle_s: float = 3.0, window_s: float = 1.0) -> float:
    """Mean over rotors and ``window_s`` of Omega^2 (rad^2/s^2) once the live twin has hovered
    ``settle_s``: proportional to the thrust it needs."""
    twin = dash.live.twin
    t0 = float(twin.time_s)
    wait_until(lambda: dash.live.twin.time_s > t0 + settle_s, 60.0, "the twin to settle")
    samples = []
    while dash.live.twin.time_s < t0 + settle_s + window_s:
        samples.append(np.mean(np.asarray(dash.live.snapshot.state.rotor_speed_rad_s) ** 2))
        time.sleep(0.02)
    assert dash.live.twin is twin, "the twin was replaced while it was measured"
    return float(np.mean(samples))


def test_a_parameter_file_gives_a_fresh_twin_of_that_robot_which_missions_fly(dash):
    panel = dash.panels.robot
    assert dash.robot is PAPER_ROBOT and "paper" in dash.robot_source
    assert "All values are the paper's" in panel.text.content
    assert set(panel.choice.options) >= {"heavy.yaml", "bad.yaml"}
    paper_omega_sq = hover_omega_sq(dash)
    before = dash.live.twin
    panel.load("heavy.yaml")
    twin = dash.live.twin
    assert twin is not before and twin.robot.vehicle.total_mass_kg == HEAVY_KG
    assert "heavy.yaml" in dash.robot_source
    assert "| `vehicle.total_mass_kg` | 9\\.5 | 8\\.875 |" in panel.text.content  # Markdown-escaped dots
    # hover thrust equals weight: Omega^2 grows with the mass
    ratio = hover_omega_sq(dash) / paper_omega_sq
    assert ratio == pytest.approx(HEAVY_KG / PAPER_ROBOT.vehicle.total_mass_kg, rel=0.02)
    # a mission that names no robot flies the dashboard's
    missions = dash.panels.mission
    missions.rescan()
    missions.select.value = "a_short.yaml"
    missions.launch_selected()
    runner = missions.runner
    wait_until(lambda: runner.t_s > 0.1, 60.0, "the mission to run")
    assert runner.twin.robot.vehicle.total_mass_kg == HEAVY_KG
    # ... and no robot change while it runs
    with pytest.raises(UserError, match="A mission is running"):
        panel.load(panel.choice.options[0])
    assert dash.robot.vehicle.total_mass_kg == HEAVY_KG
    dash.status.reset_twin()
    wait_until(lambda: not missions.busy, 30.0, "the mission to end")
    panel.load(panel.choice.options[0])  # back to the paper's robot
    assert dash.robot is PAPER_ROBOT and dash.live.twin.robot.vehicle.total_mass_kg == PAPER_ROBOT.vehicle.total_mass_kg


@pytest.mark.parametrize(("choice", "match"), [
    ("bad.yaml", r"bad\\\.yaml: vehicle\\\.total\\_mass\\_kgs: unknown field"),
    ("../a_short.yaml", "is not a parameter file in"),
    ("gone.yaml", "is no longer in"),
])
def test_a_bad_choice_changes_nothing(dash, choice, match):
    twin, robot = dash.live.twin, dash.robot
    with pytest.raises(UserError, match=match):
        dash.panels.robot.load(choice)
    assert dash.live.twin is twin and dash.robot is robot
    assert Path(dash.cfg.robots_dir, "heavy.yaml").exists()
