"""The dashboard server in-process (no browser): bad inputs are refused with a message and leave
the running twin untouched; one mission at a time, recorded and replayable; the twin is paced by
the wall clock; a click ray on the fitted surface becomes the contact point it hits; a saved
contact mission loads back. Speed figures (real-time factor, click latency): bench_dashboard.py."""

from __future__ import annotations

import dataclasses
import io
import threading
import time
import types
from pathlib import Path

import numpy as np
import pytest
import yaml

import aersom_twin.dashboard.ghost as ghost_mod
from aersom_twin.dashboard.errors import UserError
from aersom_twin.dashboard.panels.missions import MissionPanel
from aersom_twin.mission import load_mission
from aersom_twin.perception import ContactTarget
from aersom_twin.recording import Recording

from conftest import serve_dashboard, wait_until

SHORT_MISSION = """mission: short_hover
robot: {mount: flying, start: {position_m: [0, 0, 1.4]}}
phases:
  - {type: hover, duration_s: 0.6}
  - {type: rotate, eta_deg: 10, timeout_s: 5}
"""

BROKEN_MISSION = """mission: broken
phases:
  - {type: hover, duration_s: -1}
  - {type: fly_to_moon}
"""


def curved_patch_xyz(center, n: int = 50, size_m: float = 0.6, seed: int = 0) -> bytes:
    """A gently curved patch (cylinder of radius 1 m) facing -x at ``center``, as XYZ text (m)."""
    rng = np.random.default_rng(seed)
    y, z = np.meshgrid(np.linspace(-size_m / 2, size_m / 2, n), np.linspace(-size_m / 2, size_m / 2, n))
    x = 1.0 - np.sqrt(1.0 - y**2) + 0.0005 * rng.standard_normal(y.shape)
    P = np.stack([x.ravel(), y.ravel(), z.ravel()], 1) + np.asarray(center)
    return "\n".join(f"{a:.6f} {b:.6f} {c:.6f}" for a, b, c in P).encode()


@pytest.fixture(scope="module")
def dash(tmp_path_factory):
    root = tmp_path_factory.mktemp("dash")
    (root / "missions").mkdir()
    (root / "missions" / "a_short.yaml").write_text(SHORT_MISSION)
    (root / "missions" / "z_broken.yaml").write_text(BROKEN_MISSION)
    with serve_dashboard(root, max_upload_bytes=64 * 1024) as d:
        yield d


def test_bad_inputs_are_refused_and_the_twin_keeps_running(dash, tmp_path):
    perception = dash.panels.perception
    missions = dash.panels.mission
    recordings = dash.panels.recordings
    twin_before = dash.live.twin
    t0 = dash.live.snapshot.t_s

    with pytest.raises(UserError, match="bad.ply"):
        perception.load_uploaded("bad.ply", b"this is not a ply file\n\x00\x01")
    with pytest.raises(UserError, match="bad.npy"):
        perception.load_uploaded("bad.npy", np.zeros((5, 2)).tobytes())
    with pytest.raises(UserError, match="over the"):
        perception.load_uploaded("big.xyz", b"0 0 0\n" * 20000)
    assert perception.state.cloud is None  # nothing was loaded

    missions.rescan()
    missions.select.value = "z_broken.yaml"
    with pytest.raises(UserError, match="fly_to_moon"):
        missions.launch_selected()
    assert "has errors" in missions.validity.content and "duration_s" in missions.validity.content
    assert not missions.busy

    fake = Path(dash.cfg.recordings_dir) / "fake.mcap"
    fake.write_text("not an mcap file")
    recordings.rescan()
    assert "fake.mcap" in recordings.select.options
    with pytest.raises(UserError, match="not an MCAP file"):
        recordings.open(fake)
    assert not dash.scene.paused
    fake.unlink()

    # still the same twin, advancing (how fast a loaded machine runs it is bench_dashboard.py's figure)
    snap = wait_until(lambda: (s := dash.live.snapshot).t_s > t0 + 0.3 and s, 30.0, "the twin to advance")
    assert dash.live.twin is twin_before and dash.live.running
    assert snap.driver == "manual" and snap.diverged is None


def test_the_sweeps_tab_is_built_on_the_recordings_folder(dash):
    assert dash.panels.sweeps is not None and dash.panels.sweeps in dash.panels.built()
    assert dash.panels.sweeps.folder == Path(dash.cfg.recordings_dir) / "sweeps"  # serve's default, no --sweeps


def test_the_twin_advances_paced_by_the_clock_and_the_scene_streams(dash):
    f0, s0, w0 = dash.scene.frames_sent, dash.live.snapshot.t_s, time.perf_counter()
    wait_until(lambda: dash.live.snapshot.t_s > s0 + 0.5 and dash.scene.frames_sent > f0 + 5, 30.0,
               "the twin and the scene")
    f1, s1, w1 = dash.scene.frames_sent, dash.live.snapshot.t_s, time.perf_counter()
    # Paced by the wall clock, not free-running: never more than the catch-up allowance ahead of
    # it (how close behind it keeps, and the stream's rate, are bench_dashboard.py's figures).
    assert s1 - s0 <= (w1 - w0) + dash.cfg.max_lag_s + 0.05
    assert f1 > f0 and dash.live.snapshot.driver == "manual"


def test_click_on_fitted_surface_adds_contact_point(dash):
    perception = dash.panels.perception
    contacts = dash.panels.contacts
    # the upload limit is 64 KiB here; the patch is ~57 kB as text, ~19 kB as float32 npy
    patch = np.loadtxt(curved_patch_xyz((0.8, 0.0, 1.3), n=40).decode().splitlines())
    buf = io.BytesIO()
    np.save(buf, patch.astype(np.float32))
    perception.load_uploaded("patch.npy", buf.getvalue())
    perception.start_fit()
    wait_until(lambda: perception.state.picker is not None, 30.0, "the fit")
    assert perception.state.fit.report.rms_residual_mm < 2.0
    ray = types.SimpleNamespace(ray_origin=(-1.0, 0.05, 1.35), ray_direction=(1.0, 0.0, 0.0), client=None)
    t0 = time.perf_counter()
    contacts.on_click(ray, t0)
    assert len(contacts.targets) == 1
    t = contacts.targets[0]
    # the ray hits the patch where its surface is: x = 0.8 + 1 - sqrt(1 - y^2) at y = 0.05
    assert t.p_I[1] == pytest.approx(0.05, abs=1e-3) and t.p_I[2] == pytest.approx(1.35, abs=1e-3)
    assert t.p_I[0] == pytest.approx(0.8 + 1.0 - np.sqrt(1 - 0.05**2), abs=2e-3)
    assert t.n_I[0] < -0.9  # outward normal faces the ray's origin side (-x)
    assert len(contacts.latencies_ms) == 1 and "Added point 1" in contacts.latency_text.content
    # a ray that misses adds nothing
    miss = types.SimpleNamespace(ray_origin=(-1, 3, 1.35), ray_direction=(1, 0, 0), client=None)
    contacts.on_click(miss, time.perf_counter())
    assert len(contacts.targets) == 1


def test_one_mission_at_a_time_recorded_and_replayable(dash):
    missions = dash.panels.mission
    recordings = dash.panels.recordings
    missions.rescan()
    missions.select.value = "a_short.yaml"
    missions.launch_selected()
    assert missions.busy
    # pause at once, while the mission surely runs (its 0.6 s hover has barely begun): pause
    # freezes the mission's world; resume continues it without catching up the paused time
    missions.toggle_pause()
    assert missions.runner.status == "paused", missions.runner.status
    with dash.control:
        t_paused, twin_paused = missions.runner.t_s, dash.live.twin.time_s
    time.sleep(0.5)
    with dash.control:
        assert missions.runner.t_s == t_paused and missions.runner.status == "paused"
        assert dash.live.twin.time_s == twin_paused
        # the last paused tick re-synced the real-time clock at its snapshot (no tick runs under the lock)
        w_resume = min(dash.live.snapshot.wall_s, time.perf_counter())
        missions.toggle_pause()
    assert missions.runner.status == "running"
    time.sleep(0.3)
    advanced, wall = missions.runner.t_s - t_paused, time.perf_counter() - w_resume
    # caught up, the 0.5 s pause would put the mission 0.5 s ahead of the clock since resuming
    # (an upper bound only: a slow machine falls behind, which is bench_dashboard.py's figure)
    assert advanced < wall + 0.25, f"{advanced:.3f} s of sim in {wall:.3f} s: the 0.5 s pause was caught up"
    with pytest.raises(UserError, match="still running"):
        missions.launch_selected()
    assert dash.live.driver.name.startswith("mission") or missions.runner.finished
    # last_result is set by the sim thread once the runner has finished (and its recording closed)
    wait_until(lambda: missions.last_result is not None, 30.0, "the mission to end")
    res = missions.last_result
    assert res.status == "completed", res.reason
    rec_path = Path(res.recording)
    assert rec_path.exists() and rec_path.parent == Path(dash.cfg.recordings_dir)
    # the sim continues (manual) on the mission's twin after the run
    t = dash.live.snapshot.t_s
    time.sleep(0.3)
    assert dash.live.snapshot.t_s > t and dash.live.snapshot.driver == "manual"
    recordings.rescan()
    assert rec_path.name in recordings.select.options
    recordings.open(rec_path)
    assert dash.scene.paused and recordings.rec.duration_s == pytest.approx(res.sim_time_s, abs=0.02)
    recordings.stop_replay()
    assert not dash.scene.paused


def test_ghost_planned_before_a_launch_or_new_surface_is_not_drawn_after_it(dash, monkeypatch):
    """The ghost is planned on a worker thread after clicks pause: a mission launched, or the
    points cleared by a new surface, while it plans must not leave it drawn afterwards."""
    contacts = dash.panels.contacts
    with contacts._ghost_lock:  # no plan of an earlier click in flight
        pass
    real_plan = ghost_mod.plan

    def one_point() -> None:
        with contacts._lock:
            contacts.targets[:] = [ContactTarget(p_I=np.array([0.98, 0.01, 1.20]), n_I=np.array([-1.0, 0.0, 0.0]),
                                      uv=np.array([0.5, 0.5]))]
        contacts._redraw(select_last=True)

    one_point()
    contacts.update_ghost()
    assert contacts.ghost._nodes, "the plan for the selected point is drawn"

    # a new surface arrives (on another thread) while the plan is computed
    def plan_during_new_surface(target, ee, robot):
        out = real_plan(target, ee, robot)
        other = threading.Thread(target=contacts.on_new_surface)
        other.start()
        wait_until(lambda: not contacts.targets, 10.0, "the points to be cleared")
        planning_done.append(other)
        return out

    planning_done: list = []
    monkeypatch.setattr(ghost_mod, "plan", plan_during_new_surface)
    contacts.update_ghost()
    planning_done[0].join(10.0)
    assert not contacts.ghost._nodes and not contacts.ghost_text.content

    # a mission is launched while the plan is computed (busy flips; launch hides the ghost)
    busy = [False]
    monkeypatch.setattr(MissionPanel, "busy", property(lambda self: busy[0]))

    def plan_during_launch(target, ee, robot):
        out = real_plan(target, ee, robot)
        busy[0] = True
        other = threading.Thread(target=contacts.hide_ghost)
        other.start()
        other.join(0.2)
        assert other.is_alive(), "hide_ghost waits for the plan in progress"
        planning_done.append(other)
        return out

    monkeypatch.setattr(ghost_mod, "plan", real_plan)
    one_point()
    contacts.update_ghost()
    assert contacts.ghost._nodes
    monkeypatch.setattr(ghost_mod, "plan", plan_during_launch)
    contacts.update_ghost()
    planning_done[1].join(10.0)
    assert not contacts.ghost._nodes and not contacts.ghost_text.content
    busy[0] = False
    with contacts._lock:
        contacts.targets.clear()
    contacts._redraw()


def test_saved_contact_mission_loads_back_to_the_points_and_settings(dash):
    """Contacts ▸ Save mission YAML: the file in the missions folder is what load_mission reads
    back to the same mission, with the picked points, the GUI's settings and the chosen tool."""
    contacts, missions = dash.panels.contacts, dash.panels.mission
    targets = [ContactTarget(p_I=np.array([0.98, 0.01, 1.20]), n_I=np.array([-1.0, 0.0, 0.0]), uv=np.array([0.5, 0.5])),
               ContactTarget(p_I=np.array([1.01, -0.40, 1.32]), n_I=np.array([-0.9057, 0.0044, 0.424]),
                             uv=np.array([0.2, 0.7]))]
    with contacts._lock:
        contacts.targets[:] = targets
    contacts.m_name.value = "picked_here"
    contacts.m_ee.value = "bolt_installer"
    contacts.m_hold.value = 2.5
    try:
        path = contacts.save_mission()
    finally:
        with contacts._lock:
            contacts.targets.clear()
        contacts._redraw()
    assert path == Path(dash.cfg.missions_dir) / "picked_here.yaml"
    assert "picked_here.yaml" in missions.select.options  # the Mission panel rescanned
    lm = load_mission(path)
    m = lm.mission
    assert m.mission == "picked_here" and m.robot.end_effector == "bolt_installer"
    approaches = [ph for ph in m.phases if ph.type == "approach"]
    holds = [ph for ph in m.phases if ph.type == "hold_contact"]
    assert [ph.type for ph in m.phases] == ["hover"] + ["rotate", "approach", "hold_contact", "release"] * 2
    for ph, t in zip(approaches, targets, strict=True):
        assert np.allclose(ph.target.point_m, t.p_I, atol=1e-5) and np.allclose(ph.target.normal, t.n_I, atol=1e-4)
        assert ph.standoff_m == contacts.m_standoff.value and ph.force_threshold_n == contacts.m_force.value
    assert all(h.duration_s == 2.5 for h in holds)
    # the file holds the mission format's own data: the loaded mission has every value it holds
    written = yaml.safe_load(path.read_text())
    for w, ld in zip(written["phases"], dataclasses.asdict(m)["phases"], strict=True):
        assert {k: v for k, v in w.items() if k != "target"} == {k: ld[k] for k in w if k != "target"}
    # saving under a taken name (this one, or a shipped mission's) overwrites nothing
    before = path.read_bytes()
    with contacts._lock:
        contacts.targets[:] = targets
    try:
        with pytest.raises(UserError, match="picked_here.yaml exists already"):
            contacts.save_mission()
    finally:
        with contacts._lock:
            contacts.targets.clear()
    assert path.read_bytes() == before
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]


LONG_MISSION = """mission: long_hover
robot: {mount: flying, start: {position_m: [0, 0, 1.4]}}
phases:
  - {type: hover, duration_s: 120}
"""


def _launch_long(dash):
    """Launch a 2-minute hover and wait until it runs; its runner."""
    missions = dash.panels.mission
    (Path(dash.cfg.missions_dir) / "b_long.yaml").write_text(LONG_MISSION)
    missions.rescan()
    missions.select.value = "b_long.yaml"
    missions.launch_selected()
    runner = missions.runner
    wait_until(lambda: runner.t_s > 0.1, 60.0, "the mission to run")
    assert missions.busy and runner.status == "running"
    return runner


def _assert_ended_aborted(dash, runner, reason: str) -> Recording:
    """The mission ended aborted with ``reason``, through the runner's finish path: its recording is
    a finished NAME.mcap (no .part) with that result, the Mission panel shows it and manual is back."""
    missions = dash.panels.mission
    wait_until(lambda: missions.last_result is runner.result is not None, 30.0, "the mission to end")
    res = missions.last_result
    assert res.status == "aborted" and reason in res.reason, res
    path = Path(res.recording)
    assert path.suffix == ".mcap" and path.exists() and not path.with_name(path.name + ".part").exists()
    rec = Recording.open(path)
    assert rec.finished and rec.outcome.status == "aborted" and reason in rec.outcome.reason
    assert not missions.busy and "aborted" in missions.result_text.content
    assert dash.live.driver.name == "manual"
    return rec


def _launch_again_runs(dash):
    """A new launch is accepted after the abort and runs; reset it away again."""
    runner = _launch_long(dash)
    dash.status.reset_twin()
    _assert_ended_aborted(dash, runner, "twin reset by the operator")


def test_reset_aborts_a_running_mission_and_finishes_its_recording(dash):
    runner = _launch_long(dash)
    dash.status.reset_twin()  # what Status ▸ Twin ▸ Reset twin calls
    _assert_ended_aborted(dash, runner, "twin reset by the operator")
    assert dash.live.twin is not runner.twin
    _launch_again_runs(dash)


def test_replacing_the_twin_aborts_a_running_mission(dash):
    runner = _launch_long(dash)
    dash.live.replace_twin(dash.live._make_twin())
    _assert_ended_aborted(dash, runner, "twin replaced")
    _launch_again_runs(dash)


def _fail_once(monkeypatch, obj, name: str, message: str) -> None:
    """``obj.name`` raises RuntimeError(message) on its next call, then is itself again."""
    real = getattr(obj, name)

    def fails_once(*args, **kwargs):
        monkeypatch.setattr(obj, name, real)
        raise RuntimeError(message)

    monkeypatch.setattr(obj, name, fails_once)


def test_a_sim_loop_exception_aborts_the_mission_and_a_new_launch_runs(dash, monkeypatch):
    runner = _launch_long(dash)
    _fail_once(monkeypatch, runner.twin, "step", "injected step failure")
    _assert_ended_aborted(dash, runner, "twin failed: RuntimeError: injected step failure")
    assert dash.live.halted is not None  # the failed twin is held until reset or replaced
    _launch_again_runs(dash)  # the launch replaces the held twin: the new mission runs


def _fire(handle, event=None) -> None:
    """Run the callbacks a browser's update of ``handle`` runs."""
    state = getattr(handle, "_impl_aux", None) or handle._impl  # scene gizmo | GUI element
    for cb in list(state.update_cb):
        cb(event or types.SimpleNamespace(client=None, target=handle))


def test_manual_commands_are_refused_during_a_mission_but_a_pull_is_applied_and_recorded(dash, monkeypatch):
    manual = dash.panels.manual
    notes: list[tuple[str, str, str]] = []
    monkeypatch.setattr(dash, "notify", lambda client, title, body, *, level="info": notes.append((title, body, level)))
    runner = _launch_long(dash)
    twin = runner.twin
    # what the manual controls would set (the controllers replace the command object every tick)
    manual_fields = ("eta_target_rad", "jam", "gripper_opening_m", "spindle_speed_rad_s")

    def manual_view():
        return {f: getattr(twin.command, f) for f in manual_fields}, twin.arm_target_S0_m.tolist()

    before, ref_before = manual_view(), twin.flight_reference
    for handle in (manual.gizmo, manual.eta, manual.tip_apply, manual.jam, manual.gripper, manual.spindle):
        notes.clear()
        _fire(handle)
        assert notes and notes[-1][2] == "error" and "A mission is running: pause or abort it first" in notes[-1][1], \
            (handle, notes)
    assert manual_view() == before and twin.flight_reference is ref_before  # nothing reached the twin
    # the pull wire disturbs the mission: applied to its twin and recorded in its /events
    applied: list = []
    real_add = twin.add_disturbance
    monkeypatch.setattr(twin, "add_disturbance", lambda d: (applied.append(d), real_add(d)))
    notes.clear()
    _fire(manual.pull)
    assert notes and notes[-1][0] == "Pull wire" and notes[-1][2] == "info", notes
    assert len(applied) == 1 and applied[0].force_I_n[1] == -20.0
    dash.status.reset_twin()
    rec = _assert_ended_aborted(dash, runner, "twin reset by the operator")
    pulls = [e for e in rec.rows("/events") if e["kind"] == "disturbance" and "manual pull wire" in e["detail"]]
    assert len(pulls) == 1 and "-20.0" in pulls[0]["detail"] and pulls[0]["t_s"] > 0.1
    # back in manual mode the same commands reach the twin
    notes.clear()
    _fire(manual.spindle)
    assert not [n for n in notes if n[2] == "error"], notes


def test_an_exception_outside_the_step_also_aborts_the_mission(dash, monkeypatch):
    """An error the loop catches around a whole tick (here: taking the snapshot) ends the mission too."""
    runner = _launch_long(dash)
    _fail_once(monkeypatch, dash.live, "_take_snapshot", "injected snapshot failure")
    _assert_ended_aborted(dash, runner, "twin failed: RuntimeError: injected snapshot failure")
    _launch_again_runs(dash)


def test_mujocos_warnings_on_the_live_twin_show_in_the_status_panel(dash):
    """A warning MuJoCo counts on the live twin (here: contacts it had no room for) is named in the
    Status panel, since what the twin shows may then be wrong; with the count back at zero (as after
    a reset) the line goes."""
    import mujoco

    live = dash.live
    with dash.control:
        live.twin.data.warning[mujoco.mjtWarning.mjWARN_CONTACTFULL].number = 3
    wait_until(lambda: live.snapshot.physics_warnings == {"mjWARN_CONTACTFULL": 3}, 30, "the warning in a snapshot")
    dash.status.refresh()
    assert "**MuJoCo warned**: CONTACTFULL x3" in dash.status.text.content
    with dash.control:
        live.twin.data.warning[mujoco.mjtWarning.mjWARN_CONTACTFULL].number = 0
    wait_until(lambda: live.snapshot.physics_warnings == {}, 30, "a clean snapshot")
    dash.status.refresh()
    assert "MuJoCo warned" not in dash.status.text.content
