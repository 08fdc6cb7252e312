"""The live twin behind the dashboard: one shared ``Twin`` stepped in real time by a background
thread, whatever the browsers do.

``LiveTwin`` owns the thread, the single control lock (every control action from any tab or
panel runs under it, so actions are serialised and never interleave with a physics step), the
pacing against the wall clock, the real-time factor, the battery model, the latest snapshot the
scene/GUI threads read, and the history ring buffer the live charts draw. A ``Driver`` decides
what one step means: the manual driver just steps the twin; a mission driver (mission runner)
steps its phases. A callback or driver error is caught here and reported, never allowed to end
the thread.
"""

from __future__ import annotations

import logging
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from aersom_twin.dashboard.battery import BatteryModel, BatteryReading
from aersom_twin.interfaces import FlightReference, Sensors, TwinState

log = logging.getLogger("aersom_twin.dashboard")


@dataclass(frozen=True, kw_only=True)
class DriverProgress:
    """Where a driver that runs phases is: ``phase_index``/``phase`` the current phase (index
    -1 before the first), ``progress`` 0..1, ``status`` its runner's status in words."""

    phase: str
    phase_index: int
    progress: float
    status: str


class Driver(Protocol):
    """What the real-time loop advances. ``step(duration_s)`` must advance the twin by that much
    sim time, in multiples of ``quantum_s`` (0: the twin's physics step); ``done`` tells the loop
    to hand control back to the manual driver, and then to call ``on_done()``; while ``paused``
    the world is frozen; ``abort(reason)`` ends it (the twin failed, was reset or replaced: ``LiveTwin.end_driver``);
    ``progress()``
    says where it is (None: nothing to say)."""

    name: str

    @property
    def quantum_s(self) -> float: ...

    def step(self, duration_s: float) -> None: ...

    @property
    def done(self) -> bool: ...

    @property
    def paused(self) -> bool: ...

    def abort(self, reason: str) -> None: ...

    def on_done(self) -> None: ...

    def progress(self) -> DriverProgress | None: ...


class ManualDriver:
    """Steps the twin with whatever references and commands the Manual panel set."""

    name = "manual"
    done = False
    paused = False

    def __init__(self, twin: Any) -> None:
        self.twin = twin

    @property
    def quantum_s(self) -> float:
        """The flight controller's period when the twin flies one (else the physics step): whole
        controller periods per step, so each compiled run of physics ends at a controller tick
        rather than at an arbitrary millisecond (~1.3 runs per controller update before)."""
        rate = getattr(getattr(self.twin, "flight", None), "rate_hz", None)
        return 1.0 / float(rate) if rate else 0.0

    def step(self, duration_s: float) -> None:
        self.twin.step(duration_s)

    def abort(self, reason: str) -> None:
        """Nothing to end: the manual driver only steps the twin."""

    def on_done(self) -> None:
        """Never called: the manual driver is never done."""

    def progress(self) -> DriverProgress | None:
        return None


BodyPose = tuple[str, np.ndarray, np.ndarray]


@dataclass(frozen=True, kw_only=True)
class LiveSnapshot:
    """What the scene and panels draw; taken by the sim thread right after a step.

    ``wall_s`` the perf_counter time it was taken; ``poses``: [(body, p_I (3,), quat_wxyz (4,))];
    ``rtf`` real-time factor over the last few seconds (nan until measured); ``driver`` name of
    the active driver; ``diverged`` why the twin stopped, or None; ``error`` the last loop error
    in words (or None); ``reference_p_IB`` the flight reference position (3,) in I the flight
    controller tracks now (None without a flight controller); ``progress`` the driver's;
    ``physics_warnings`` MuJoCo's warning counts since the twin's last reset (name -> count)."""

    t_s: float
    wall_s: float
    poses: list[BodyPose]
    state: TwinState
    sensors: Sensors
    rtf: float
    battery: BatteryReading
    driver: str
    diverged: str | None
    error: str | None
    reference_p_IB: np.ndarray | None = None
    progress: DriverProgress | None = None
    physics_warnings: dict[str, int] = field(default_factory=dict)


class History:
    """Fixed-length ring buffer of named scalar channels sampled at sim time (for uPlot)."""

    def __init__(self, channels: list[str], length: int) -> None:
        self.channels = list(channels)
        self._index = {c: i for i, c in enumerate(self.channels)}
        self._data = np.full((len(channels) + 1, length), np.nan)
        self._n = 0
        self._length = length
        self._lock = threading.Lock()

    def append(self, t_s: float, values: dict[str, float]) -> None:
        with self._lock:
            col = self._n % self._length
            self._data[:, col] = np.nan
            self._data[0, col] = t_s
            for k, v in values.items():
                i = self._index.get(k)
                if i is not None:
                    self._data[i + 1, col] = v
            self._n += 1

    def clear(self) -> None:
        with self._lock:
            self._data[:] = np.nan
            self._n = 0

    def arrays(self) -> dict[str, np.ndarray]:
        """Chronological copies: ``{"t": (n,), channel: (n,)}``."""
        with self._lock:
            n = min(self._n, self._length)
            start = self._n % self._length if self._n > self._length else 0
            idx = (np.arange(n) + start) % self._length
            out = self._data[:, idx].copy()
        return {"t": out[0], **{c: out[i + 1] for i, c in enumerate(self.channels)}}


def physics_dt(twin: Any) -> float:
    """The twin's physics step (s)."""
    dt = getattr(twin, "dt", None)
    return float(dt) if dt else 1.0 / float(twin.config.model.physics_rate_hz)


def body_pose_list(twin: Any) -> list[BodyPose]:
    """[(body, p_I (3,), quat_wxyz (4,))] of every drawn body."""
    poses = twin.body_poses()
    if isinstance(poses, dict):
        return [(name, p, q) for name, (p, q) in poses.items()]
    return list(poses)


def flight_reference_now(twin: Any, t_s: float | None = None) -> FlightReference | None:
    """The flight reference ``twin`` holds at ``t_s`` (default: its own time), a callable
    reference evaluated there; None when it has none."""
    ref = getattr(twin, "flight_reference", None)
    if callable(ref):
        ref = ref(float(twin.time_s if t_s is None else t_s))
    return ref


Sampler = Callable[[Any, TwinState, Sensors], dict[str, float]]


class LiveTwin:
    """A twin stepped in real time by a daemon thread.

    ``make_twin()`` builds the configured twin (controllers attached, reset to its start pose);
    ``battery`` the model of the robot's pack, fed the twin's rotor speeds;
    ``sampler(twin, state, sensors)`` returns the chart values of one instant.
    """

    def __init__(
        self,
        make_twin: Callable[[], Any],
        *,
        battery: BatteryModel,
        tick_s: float = 0.01,
        max_lag_s: float = 0.25,
        history: History | None = None,
        history_rate_hz: float = 25.0,
        sampler: Sampler | None = None,
    ) -> None:
        self.lock = threading.RLock()
        self._make_twin = make_twin
        self.tick_s = tick_s
        self.max_lag_s = max_lag_s
        self.history = history
        self._history_dt = 1.0 / history_rate_hz
        self._sampler = sampler
        self.battery = battery
        self.twin = make_twin()
        self.driver: Driver = ManualDriver(self.twin)
        self.error: str | None = None
        self.halted: str | None = None
        self.dropped_s = 0.0
        self._listeners: list[Callable[[str, str], None]] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._rtf_window: deque[tuple[float, float]] = deque()
        self._next_sample_t = -1.0
        self.snapshot: LiveSnapshot = self._take_snapshot(time.perf_counter(), 1.0)
        self.steps = 0

    # ---- life cycle -------------------------------------------------------------------------
    def start(self) -> None:
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._loop, name="aersom-twin-sim", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._thread = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def on_event(self, fn: Callable[[str, str], None]) -> None:
        """``fn(level, message)`` for loop events (driver finished, errors); level info|warning|error."""
        self._listeners.append(fn)

    def _emit(self, level: str, message: str) -> None:
        for fn in list(self._listeners):
            try:
                fn(level, message)
            except Exception:  # a listener must not kill the loop
                log.exception("event listener failed")

    # ---- control ----------------------------------------------------------------------------
    def set_driver(self, driver: Driver | None) -> None:
        """Hand stepping to ``driver`` (None: back to manual). Call under ``lock``."""
        with self.lock:
            self.driver = driver if driver is not None else ManualDriver(self.twin)
            self._resync()

    def end_driver(self, reason: str) -> None:
        """End the active driver now and hand stepping back to the manual driver: a driver still
        running (a mission) is aborted with ``reason`` (its runner finishes, so its recording gets
        its result), then its ``on_done()`` runs (the Mission panel shows the end). Under ``lock``."""
        with self.lock:
            driver = self.driver
            self.driver = ManualDriver(self.twin)
            self._resync()
            if isinstance(driver, ManualDriver):
                return
            if not driver.done:
                try:
                    driver.abort(reason)
                except Exception:
                    log.exception("driver abort failed")
            try:
                driver.on_done()
            except Exception:
                log.exception("driver on_done failed")

    def replace_twin(self, twin: Any, *, reason: str = "twin replaced") -> None:
        """Swap in a new twin (a mission builds its own); manual driver on it. A mission still
        running on the old twin is aborted first (``reason``), which finishes its recording."""
        with self.lock:
            self.end_driver(reason)
            self.twin = twin
            self.driver = ManualDriver(twin)
            self.halted = None  # a held twin stays held; a new one runs
            self._next_sample_t = -1.0
            if self.history is not None:
                self.history.clear()
            self._resync()

    def use_twin_factory(self, make_twin: Callable[[], Any], battery: BatteryModel, twin: Any, *,
                         reason: str) -> None:
        """From now on build twins (reset) with ``make_twin`` and feed ``battery``; ``twin`` (one
        ``make_twin`` built) replaces the live one."""
        with self.lock:
            self._make_twin = make_twin
            self.battery = battery
            self.replace_twin(twin, reason=reason)

    def reset(self) -> None:
        """A fresh twin from ``make_twin`` (after a divergence or on request); a running mission
        is aborted ("twin reset by the operator")."""
        with self.lock:
            self.end_driver("twin reset by the operator")
            self.replace_twin(self._make_twin())
            self.error = None
            self.halted = None

    def _resync(self) -> None:
        self._wall0 = time.perf_counter()
        self._sim0 = float(self.twin.time_s)

    # ---- loop -------------------------------------------------------------------------------
    def _loop(self) -> None:
        with self.lock:
            self._resync()
        next_wall = time.perf_counter()
        while not self._stop.is_set():
            next_wall += self.tick_s
            try:
                self._tick()
            except Exception as exc:  # never let one bad step end the real-time loop
                self.error = f"{type(exc).__name__}: {exc}"
                log.error("sim loop error: %s\n%s", self.error, traceback.format_exc())
                self._emit("error", f"Twin step failed: {self.error}; back to manual control.")
                self.end_driver(f"twin failed: {self.error}")  # a running mission ends (aborted), recorded
            now = time.perf_counter()
            delay = next_wall - now
            if delay > 0:
                self._stop.wait(delay)
            else:
                # Overrun (catching up): still yield the GIL a moment so the websocket and GUI
                # threads are served while the twin catches up over the next ticks.
                next_wall = now
                self._stop.wait(0.001)

    def _tick(self) -> None:
        with self.lock:
            twin = self.twin
            now = time.perf_counter()
            target = self._sim0 + (now - self._wall0)
            behind = target - twin.time_s
            if behind > self.max_lag_s:
                # Too slow to keep up: drop the time rather than spiral; shows as RTF < 1.
                self.dropped_s += behind - self.tick_s
                self._sim0 = twin.time_s + self.tick_s - (now - self._wall0)
                behind = self.tick_s
            if self.driver.paused:
                self._resync()  # a paused mission freezes the world; the clock does not run away
                behind = 0.0
            if self.halted is None and behind > 0:
                dt_phys = float(self.driver.quantum_s) or physics_dt(twin)
                # at most a few ticks of sim per tick: catch-up is spread out, the lock is held briefly
                n = int(min(behind, 4.0 * self.tick_s) / dt_phys + 1e-9)
                if n > 0:
                    try:
                        self.driver.step(n * dt_phys)
                    except Exception as exc:
                        # The twin itself failed (MuJoCo instability...): hold it where it is, keep
                        # serving, and say so; Reset twin starts a fresh one.
                        self.halted = f"{type(exc).__name__}: {exc}"
                        self.end_driver(f"twin failed: {self.halted}")
                        self._emit("error", f"The twin stopped ({self.halted}). "
                                   "Status ▸ Twin ▸ Reset twin starts a fresh one.")
                    self.steps += 1
                    if self.driver.done:
                        self.end_driver("finished")  # done: nothing to abort; its on_done() runs
            if self.halted is not None:
                self._resync()  # a held twin is not "behind"
            self.snapshot = self._take_snapshot(now, self._measure_rtf(now, twin.time_s))

    def _measure_rtf(self, wall_s: float, sim_s: float, window_s: float = 5.0) -> float:
        w = self._rtf_window
        if w and sim_s < w[-1][1]:
            w.clear()  # twin replaced or reset: start a new window
        w.append((wall_s, sim_s))
        while len(w) > 2 and wall_s - w[0][0] > window_s:
            w.popleft()
        dw = w[-1][0] - w[0][0]
        return (w[-1][1] - w[0][1]) / dw if dw > 0.5 else float("nan")

    def _take_snapshot(self, wall_s: float, rtf: float) -> LiveSnapshot:
        twin = self.twin
        state = twin.state()
        sensors = twin.sensors()
        self.battery.update(state.t_s, state.rotor_speed_rad_s)
        if self.history is not None and self._sampler is not None and state.t_s >= self._next_sample_t:
            self._next_sample_t = state.t_s + self._history_dt
            try:
                self.history.append(state.t_s, self._sampler(twin, state, sensors))
            except Exception as exc:
                log.warning("chart sampler failed: %s", exc)
        # only a flight controller tracks a reference (a stand-mounted twin has none to draw)
        ref = flight_reference_now(twin, state.t_s) if getattr(twin, "flight", None) is not None else None
        return LiveSnapshot(
            t_s=float(state.t_s),
            wall_s=wall_s,
            poses=body_pose_list(twin),
            state=state,
            sensors=sensors,
            rtf=rtf,
            battery=self.battery.reading(),
            driver=self.driver.name,
            diverged=self.halted or getattr(twin, "diverged", None),
            error=self.error,
            reference_p_IB=None if ref is None else np.asarray(ref.p_IB_d, dtype=float),
            progress=self.driver.progress(),
            physics_warnings=warnings() if callable(warnings := getattr(twin, "warnings", None)) else {},
        )
