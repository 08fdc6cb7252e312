"""The mission runner: builds the Twin for a validated mission and robot, attaches the flight and
arm controllers, schedules the disturbances, executes the phases tick by tick (5 ms, the flight
controller's period), builds the recorded rows and hands them to sinks (the MCAP recorder, the
dashboard), and computes the metrics from those same rows when the run ends.

``MissionRunner`` is usable blocking (``run()``) or driven step by step from a UI
(``start() / step() / pause() / resume() / abort()``, ``status``, ``progress``,
``current_phase``, ``state``, listeners). Imports numpy, params, interfaces, sim, control and the
rest of mission; perception only for a scene with a cloud or surface file; never recording
(sinks are passed in).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from aersom_twin.control.arm import ArmController, ArmControllerConfig
from aersom_twin.control.flight import FlightController, FlightControllerConfig
from aersom_twin.interfaces import ExternalForce, FlightReference, TwinState
from aersom_twin.mission import format as F
from aersom_twin.mission import rows as R
from aersom_twin.mission.disturbances import expand_disturbances
from aersom_twin.mission.metrics import compute_metrics
from aersom_twin.mission.outcome import RunResult
from aersom_twin.mission.phases import OK, Ctx, PhaseMemory, executor
from aersom_twin.mission.results import MissionMetrics
from aersom_twin.mission.row_store import ColumnStore, store_for
from aersom_twin.mission.scene import scene_objects
from aersom_twin.mission.sinks import RunSink, SinkClock
from aersom_twin.mission.tasks import perceived_mission
from aersom_twin.mission.wind_specs import wind_config
from aersom_twin.params import RobotParams
from aersom_twin.sim import ModelConfig, SimulationError, TwinConfig, build_spec, build_twin
from aersom_twin.sim.task_objects import task_runtime

TICK_S = 1.0 / R.STATE_HZ
ARM_EVERY = int(round(R.STATE_HZ / R.ARM_HZ))
MAX_SPEED_M_S = 30.0  # runaway: no real flight of this robot comes near it
MAX_RATE_RAD_S = 60.0

EE_TO_SIM = {"gripper": "gripper", "camera_probe": "camera", "bolt_installer": "bolt", "none": "none"}


@dataclass(frozen=True)
class _Drawing:
    """The heavy, once-only drawing data, prepared before the clock starts when there are sinks."""

    meshes: list[tuple[str, str, np.ndarray, np.ndarray, tuple]]
    cloud: np.ndarray | None
    surface: tuple[np.ndarray, np.ndarray] | None


def _default_flight(robot: RobotParams) -> FlightController:
    return FlightController(FlightControllerConfig.for_robot(robot))


def _default_arm(seed: int, robot: RobotParams) -> ArmController:
    # PID on the chamber lengths (the ablation baseline of fig_Exp2_1): the EUPI-feedforward modes need
    # hysteresis models identified on the twin first (experiments.hysteresis), too slow for every run.
    return ArmController(ArmControllerConfig.for_robot(robot, mode="pid"), rng=np.random.default_rng([seed, 2]))


class MissionRunner:
    """Runs one mission on a fresh Twin of ``robot`` (default: the loaded mission's robot). ``sinks`` get every
    recorded row (see ``RunSink``); ``listeners`` are called with the runner after every tick
    (keep them cheap) — or poll ``state``/``progress``/``current_phase`` from another thread.
    ``flight_factory()`` / ``arm_factory(seed)`` override the controllers (default: control.flight
    / control.arm configured for ``robot``)."""

    def __init__(self, loaded: F.LoadedMission, *, seed: int | None = None, sinks: tuple = (), realtime: bool = False,
                 flight_factory: Callable[[], Any] | None = None, arm_factory: Callable[[int], Any] | None = None,
                 listeners: tuple = (), robot: RobotParams | None = None):
        self.loaded = loaded
        self.robot = robot = loaded.robot if robot is None else robot
        self.mission = loaded.mission
        self.seed = int(self.mission.seed if seed is None else seed)
        self.mission = perceived_mission(self.mission, self.seed)  # peg task: approach targets as perceived
        self._task_hooks: list = []
        self.sinks = list(sinks)
        self.listeners = list(listeners)
        self.realtime = bool(realtime)
        self._flight_factory = flight_factory or (lambda: _default_flight(robot))
        self._arm_factory = arm_factory or (lambda seed: _default_arm(seed, robot))
        self.status = "idle"  # idle | running | paused | completed | failed | aborted
        self.reason = ""
        self.result: RunResult | None = None
        # bounded memory: numeric topics as float64 chunks spilled to a temporary file (row_store)
        self.rows: dict[str, ColumnStore | list[dict]] = {t: store_for(t) for t in R.SCHEMAS if t != "/metrics"}
        self.twin = None
        self.state: TwinState | None = None
        self.start_ns = 0
        self._lock = threading.RLock()
        self._abort_reason: str | None = None
        self._phase_i = -1
        self._phase = None
        self._tick = 0
        self._wall0 = 0.0
        self._wall_paused = 0.0
        self._cpu0 = 0.0
        self._sink_clock = SinkClock()
        self._prep_s = 0.0
        self._pending_dist: list[tuple[str, ExternalForce]] = []
        self.memory = PhaseMemory()
        self._started_sinks: list = []
        # what the sinks get, kept in order until the end of the step() call (_deliver): one clocked
        # block per batch of ticks (each reading of the CPU clock is a system call)
        self._pending: list[tuple] = []
        self._drawing: _Drawing | None = None
        self._waiting = False

    # ------------------------------------------------------------------ queries
    @property
    def t_s(self) -> float:
        return self._tick * TICK_S

    @property
    def finished(self) -> bool:
        return self.status in ("completed", "failed", "aborted")

    @property
    def current_phase(self) -> tuple[int, str]:
        """(index, label) of the running phase; (-1, "") before start."""
        if 0 <= self._phase_i < len(self.mission.phases):
            return self._phase_i, F.phase_label(self.mission.phases[self._phase_i], self._phase_i)
        return self._phase_i, ""

    @property
    def progress(self) -> float:
        """0..1: finished phases plus the running one's elapsed share of its expected length."""
        n = len(self.mission.phases)
        if self.finished:
            return 1.0 if self.status == "completed" else min(max(self._phase_i, 0) / n, 1.0)
        if self._phase is None:
            return 0.0
        frac = min((self.t_s - self._phase_t0) / max(self._phase.expected_s(), 1e-6), 0.99)
        return (self._phase_i + frac) / n

    def model_xml(self) -> str:
        """MJCF of the twin's model (for the recording's attachment); "" when it cannot be written."""
        fn = getattr(self.twin, "model_xml", None)
        if callable(fn):
            return fn()
        try:
            return build_spec(self.twin.config.model).to_xml()
        except Exception:  # noqa: BLE001 - an optional attachment must not stop a run
            return ""

    def body_meshes(self) -> list[tuple[str, str, np.ndarray, np.ndarray, tuple]]:
        """(body, geom, vertices (N, 3) in the body frame, faces (M, 3), rgba) of every drawn geom
        (robot and scene objects; the floor is left out)."""
        if self._drawing is not None:
            return self._drawing.meshes
        out = []
        for body, geoms in self.twin.body_meshes().items():
            for g in geoms:
                out.append((body, g.name, np.asarray(g.vertices_m), np.asarray(g.faces),
                            tuple(float(c) for c in g.rgba)))
        return out

    def contact_targets(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(point, unit normal) in I of every approach target, as the run flies to them (perceived)."""
        out = []
        for ph in self.mission.phases:
            if isinstance(ph, F.Approach):
                n = np.asarray(ph.target.normal, float)
                out.append((np.asarray(ph.target.point_m, float), n / np.linalg.norm(n)))
        return out

    def scene_cloud(self) -> np.ndarray | None:
        """(N, 3) points in I of the scene's cloud file (read by perception.load_cloud; a cloud
        stored with its camera pose is moved into I)."""
        if self._drawing is not None:
            return self._drawing.cloud
        rel = self.mission.scene.cloud
        if rel is None:
            return None
        # ~0.8 s; only scenes with a cloud
        from aersom_twin.perception import load_cloud, points_to_inertial  # noqa: PLC0415 - lazy, heavy

        pc = load_cloud(self.loaded.resolve(rel))
        pts = np.asarray(pc.points, float)
        if pc.p_I_m is not None and pc.R_I is not None and pc.frame != "I":
            pts = points_to_inertial(pts, pc.p_I_m, pc.R_I)
        return pts

    def scene_surface_mesh(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(vertices (V, 3) in I, faces (F, 3)) of the scene's fitted NURBS surface file."""
        if self._drawing is not None:
            return self._drawing.surface
        rel = self.mission.scene.surface
        if rel is None:
            return None
        # ~0.8 s; only scenes with a surface
        from aersom_twin.perception import NurbsSurface, surface_mesh_I  # noqa: PLC0415 - lazy, heavy

        surf = NurbsSurface.from_json(json.loads(self.loaded.resolve(rel).read_text()))
        return surface_mesh_I(surf, resolution=40)

    # ------------------------------------------------------------------ control
    def start(self) -> None:
        with self._lock:
            if self.status != "idle":
                raise RuntimeError(f"runner already {self.status}")
            m = self.mission
            rb = m.robot
            flying = rb.mount == "flying"
            cfg = TwinConfig(
                robot=self.robot,
                model=ModelConfig(end_effector=EE_TO_SIM[rb.end_effector], arm_type=rb.arm,
                                  physics_rate_hz=rb.physics_rate_hz, scene=scene_objects(m, self.loaded.base_dir)),
                stiffening_layer=rb.layer != "none", on_stand=not flying,
                p_IB0_m=tuple(rb.start.position_m), yaw0_rad=math.radians(rb.start.yaw_deg),
                eta0_rad=math.radians(rb.start.eta_deg), aerodynamics=m.scene.aerodynamics,
                wind=wind_config(m.scene.wind, rb.start.position_m[2]), wind_ramp_s=m.scene.wind.ramp_s,
            )
            self.twin = twin = build_twin(cfg, seed=self.seed, hover=flying, jammed=rb.layer == "jammed")
            self.flying = flying
            twin.set_command(eta_target_rad=math.radians(rb.start.eta_deg))
            self._task_hooks = task_runtime(twin.model, twin.data, cfg.model.scene)
            flight = self._flight_factory() if flying else None
            arm = self._arm_factory(self.seed) if rb.arm == "soft" else None
            twin.set_loops(flight=flight, arm=arm)
            twin.settle_in_air()  # in air: start in steady air (no-op in vacuum and on the stand)
            self.flight = flight
            self._pending_dist = sorted(expand_disturbances(m, self.seed, self.robot), key=lambda d: d[1].start_s)
            for _, d in self._pending_dist:
                twin.add_disturbance(d)
            self.home_m = np.asarray(rb.start.position_m, float)
            self.reference: FlightReference | None = twin.flight_reference if flying else None
            self.state = twin.state()
            with self._sink_clock:
                if self.sinks:  # the heavy, once-only drawing data before the clock starts (realtime pacing)
                    self._drawing = _Drawing(meshes=self.body_meshes(), cloud=self.scene_cloud(),
                                             surface=self.scene_surface_mesh())
            self.start_ns = time.time_ns()
            self._wall0 = time.perf_counter()
            self._cpu0 = time.process_time() - self._sink_clock.cpu_s
            self._prep_s = self._sink_clock.wall_s  # part of the run's wall time: recording costs it
            self.status = "running"
            with self._sink_clock:
                for s in self.sinks:
                    s.on_start(self)
                    self._started_sinks.append(s)
            self._record(self.state, twin.sensors())
            self._enter(0)
            self._deliver()

    def _set_reference(self, ref: FlightReference) -> None:
        if self.flying:
            self.reference = ref
            self.twin.set_flight_reference(ref)

    def _ctx(self, sensors) -> Ctx:
        return Ctx(twin=self.twin, state=self.state, sensors=sensors, t_s=self.t_s, t0_s=self._phase_t0,
                   reference=self.reference, set_reference=self._set_reference, home_m=self.home_m,
                   flying=self.flying, memory=self.memory, robot=self.robot)

    def _event(self, kind: str, detail: str = "") -> None:
        i, label = self.current_phase
        row = R.event_row(self.t_s, kind, i, label, detail)
        self.rows["/events"].append(row)
        if self._started_sinks:
            self._pending.append((0, self.t_s, ("/events", row)))

    def _enter(self, i: int) -> None:
        self._phase_i = i
        self._phase_t0 = self.t_s
        self._phase = executor(self.mission.phases[i])
        at = self.mission.phases[i].at_s
        if at is not None and self.t_s < at - 1e-9:
            self._waiting = True  # hold the references until at_s
            return
        self._waiting = False
        self._event("phase_start")
        self._phase.enter(self._ctx(self.twin.sensors()))

    def pause(self) -> None:
        with self._lock:
            if self.status == "running":
                self.status = "paused"
                self._pause_t = time.perf_counter()

    def resume(self) -> None:
        with self._lock:
            if self.status == "paused":
                self._wall_paused += time.perf_counter() - self._pause_t
                self.status = "running"

    def abort(self, reason: str = "by the user") -> None:
        """Ask the run to stop; it finishes (aborted) at the next tick (or now if paused/idle)."""
        self._abort_reason = reason
        with self._lock:
            if self.status == "paused":
                self._finish("aborted", reason)

    def record_event(self, kind: str, detail: str = "") -> None:
        """Add one /events row now (``kind`` of the /events schema), e.g. a disturbance applied
        from outside the mission (the dashboard's pull wire). Nothing once the run has finished."""
        with self._lock:
            if self.status in ("running", "paused"):
                self._event(kind, detail)
                self._deliver()

    def step(self, n_ticks: int = 1) -> bool:
        """Advance up to ``n_ticks`` 5 ms ticks; returns False once the run has finished."""
        with self._lock:
            try:
                for _ in range(n_ticks):
                    if self.status != "running":
                        return not self.finished
                    if self._abort_reason is not None:
                        self._finish("aborted", self._abort_reason)
                        return False
                    self._one_tick()
                return not self.finished
            finally:
                self._deliver()

    def _one_tick(self) -> None:
        twin = self.twin
        try:
            for hook in self._task_hooks:
                hook.update(twin)
            state = twin.step(TICK_S)
        except SimulationError as exc:
            self._tick += 1
            self._finish("aborted", f"simulation diverged: {exc}")
            return
        self._tick += 1
        self.state = state
        sensors = twin.sensors()
        v = state.vehicle
        # plain floats: numpy's isfinite/all/norm cost ~1 us each on 3-vectors
        (p0, p1, p2), (v0, v1, v2) = R._l(v.p_IB), R._l(v.v_IB)
        if not math.isfinite(p0 + p1 + p2 + v0 + v1 + v2) and not all(
            math.isfinite(x) for x in (p0, p1, p2, v0, v1, v2)  # the sum may overflow
        ):
            self._finish("aborted", f"simulation diverged: non-finite vehicle state at t = {self.t_s:.3f} s")
            return
        w0, w1, w2 = R._l(v.omega_B)
        speed, rate = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2), math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        if speed > MAX_SPEED_M_S or rate > MAX_RATE_RAD_S:
            self._finish("aborted", f"simulation diverged: runaway speed {speed:.1f} m/s, body rate {rate:.1f} rad/s "
                                    f"at t = {self.t_s:.3f} s")
            return
        while self._pending_dist and self._pending_dist[0][1].start_s <= self.t_s + 1e-9:
            label, d = self._pending_dist.pop(0)
            self._event("disturbance", f"{label}: {np.round(d.force_I_n, 3).tolist()} N for {d.duration_s:.3f} s")
        self._record(state, sensors)
        if self._waiting:
            if self.t_s >= self.mission.phases[self._phase_i].at_s - 1e-9:
                self._waiting = False
                self._phase_t0 = self.t_s
                self._event("phase_start")
                self._phase.enter(self._ctx(sensors))
            self._after_tick()
            return
        res = self._phase.tick(self._ctx(sensors))
        if res is None and self.t_s - self._phase_t0 >= self._phase.timeout_s - 1e-9:
            spec = self.mission.phases[self._phase_i]
            res = f"timed out after {spec.timeout_s:g} s"
        if res is None:
            pass
        elif res == OK:
            self._event("phase_end", "ok")
            if self._phase_i + 1 < len(self.mission.phases):
                self._enter(self._phase_i + 1)
            else:
                self._finish("completed", "")
                return
        else:
            i, label = self.current_phase
            self._event("phase_end", res)
            self._finish("failed", f"phase {i} ({label}): {res}")
            return
        self._after_tick()

    def _after_tick(self) -> None:
        for cb in self.listeners:
            cb(self)

    def _record(self, state: TwinState, sensors) -> None:
        t = self.t_s
        twin = self.twin
        diag = getattr(self.flight, "last", None) if self.flight is not None else None
        arm_target = getattr(twin, "arm_target_S0_m", None) if self.mission.robot.arm == "soft" else None
        rows = self.rows
        out = [
            ("/state", R.state_row(state)),
            ("/command", R.command_row(t, max(self._phase_i, 0), self.reference, twin.command, arm_target)),
            ("/estimate", R.estimate_row(t, sensors, None if diag is None else diag.wrench_e_hat_B)),
        ]
        if twin.aero.enabled:
            out.append(("/wind", R.wind_row(t, twin.aero.telemetry())))
        if self._tick % ARM_EVERY == 0:
            out.append(("/arm", R.arm_row(t, sensors, state, arm_target)))
        for topic, row in out:
            rows[topic].append(row)
        if self._started_sinks:
            pending = self._pending
            pending.append((1, t, out))
            if self._tick % R.TF_EVERY == 0:
                pending.append((2, t, [(name, p, q) for name, (p, q) in twin.body_poses().items()]))

    def _deliver(self) -> None:
        """Hand the sinks what happened since the last call, in order (events, each tick's rows, poses),
        then ``on_tick`` once; one clocked block for all of it."""
        pending = self._pending
        if not pending:
            return
        self._pending = []
        sinks = self._started_sinks
        with self._sink_clock:
            for kind, t, x in pending:
                if kind == 1:
                    for s in sinks:
                        s.on_rows(t, x)
                elif kind == 2:
                    for s in sinks:
                        s.on_poses(t, x)
                else:
                    for s in sinks:
                        s.on_record(x[0], t, x[1])
            for s in sinks:
                s.on_tick(t)

    def _finish(self, status: str, reason: str) -> None:
        if self.finished:
            return
        self.status, self.reason = status, reason
        self._event("status", f"{status}: {reason}" if reason else status)
        try:
            metrics = compute_metrics(self.mission, self.rows)
        except Exception as exc:  # noqa: BLE001 - a metric bug must not lose the recording
            metrics = MissionMetrics.failed(f"{type(exc).__name__}: {exc}")
        row = {"t_s": self.t_s, "status": status, "reason": reason, "metrics": metrics.as_json()}
        self._deliver()
        with self._sink_clock:
            for s in self._started_sinks:
                try:
                    s.on_record("/metrics", self.t_s, row)
                finally:
                    s.on_finish(self, self._result(status, reason, metrics))
        # wall and CPU time up to the finished file (the recorder's close is part of the run's cost)
        self.result = self._result(status, reason, metrics)

    def _result(self, status: str, reason: str, metrics: MissionMetrics) -> RunResult:
        return RunResult(mission=self.mission.mission, status=status, reason=reason, sim_time_s=self.t_s,
                         wall_time_s=time.perf_counter() - self._wall0 - self._wall_paused + self._prep_s,
                         seed=self.seed, metrics=metrics, cpu_time_s=time.process_time() - self._cpu0,
                         sink_time_s=self._sink_clock.wall_s, sink_cpu_s=self._sink_clock.cpu_s,
                         recording=next((str(s.path) for s in self.sinks if getattr(s, "path", None)), None),
                         physics_warnings=self._physics_warnings())

    def _physics_warnings(self) -> dict[str, int]:
        warnings = getattr(self.twin, "warnings", None)  # a stand-in twin (tests, the dashboard's) may have none
        return dict(warnings()) if callable(warnings) else {}

    # ------------------------------------------------------------------ blocking use
    def run(self, *, progress: Callable[[MissionRunner], None] | None = None,
            progress_every_s: float = 0.25) -> RunResult:
        """Start (if needed) and run to the end. Ctrl-C / SIGTERM (as KeyboardInterrupt or
        ``Interrupted``) abort the run; any other exception aborts it and is re-raised. The sinks
        are finished in every case."""
        try:
            if self.status == "idle":
                self.start()
            last = time.perf_counter()
            while not self.finished:
                if self.status == "paused":
                    time.sleep(0.01)
                    continue
                self.step(50 if not self.realtime else 1)  # 50 ticks: one batch to the sinks (_deliver)
                now = time.perf_counter()
                if self.realtime:
                    ahead = self.t_s - (now - self._wall0 - self._wall_paused)
                    if ahead > 0:
                        time.sleep(ahead)
                if progress is not None and now - last >= progress_every_s:
                    last = now
                    progress(self)
        except (KeyboardInterrupt, Interrupted) as exc:
            with self._lock:
                self._finish("aborted", f"interrupted ({exc.args[0] if exc.args else 'SIGINT'})")
        except BaseException as exc:
            with self._lock:
                if self.status != "idle" and not self.finished:
                    self._finish("aborted", f"internal error: {type(exc).__name__}: {exc}")
            raise
        if progress is not None:
            progress(self)
        assert self.result is not None
        return self.result


class Interrupted(Exception):
    """Raised by a signal handler (SIGTERM) to stop a blocking run cleanly."""


__all__ = ["Interrupted", "MissionRunner", "RunResult", "RunSink", "TICK_S", "expand_disturbances"]
