"""The dashboard application: one viser server, one shared live twin, the panels.

``Dashboard(cfg, robot)`` starts everything (server on ``cfg.host``, sim thread, scene stream, GUI
refresh thread) for ``robot`` (the paper's robot unless told otherwise); ``stop()`` ends it. The
panels get the app as their ``context.DashboardContext`` and reach each other through its typed
``panels``. Every browser tab sees the same twin; control actions go
through ``Dashboard.control`` (the live twin's single lock); a GUI callback's exception is
caught at this boundary (``guarded``) and shown to the user who caused it as a notification,
leaving the twin running.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

import viser

from aersom_twin.dashboard import _viser_threads
from aersom_twin.dashboard.access import AccessConfig, Gatekeeper, MessageFirewall, guarded_serve
from aersom_twin.dashboard.battery import BatteryModel
from aersom_twin.dashboard.config import ServeConfig
from aersom_twin.dashboard.context import GuiCallback, Panels
from aersom_twin.dashboard.errors import UserError
from aersom_twin.dashboard.panels import plots
from aersom_twin.dashboard.panels.contacts import ContactsPanel
from aersom_twin.dashboard.panels.manual import ManualPanel
from aersom_twin.dashboard.panels.missions import MissionPanel
from aersom_twin.dashboard.panels.perception import PerceptionPanel
from aersom_twin.dashboard.panels.recordings import RecordingsPanel
from aersom_twin.dashboard.panels.robot import RobotPanel
from aersom_twin.dashboard.panels.status import StatusPanel
from aersom_twin.dashboard.panels.sweeps import SweepsPanel
from aersom_twin.dashboard.panels.wind import WindPanel
from aersom_twin.dashboard.runtime import History, LiveTwin
from aersom_twin.dashboard.scene import SceneSync
from aersom_twin.dashboard.twin_setup import LiveSetup
from aersom_twin.params import PAPER_ROBOT, RobotParams

log = logging.getLogger("aersom_twin.dashboard")

P = TypeVar("P")


class Dashboard:
    """Implements ``context.DashboardContext`` for the panels."""

    def __init__(self, cfg: ServeConfig, robot: RobotParams = PAPER_ROBOT, *,
                 robot_source: str = "the paper's robot (built in)") -> None:
        self.cfg = cfg
        self.robot = robot
        self.robot_source = robot_source
        access = cfg.access or AccessConfig(host=cfg.host, port=cfg.port, require_token=False)
        self.gate = Gatekeeper(access)
        _viser_threads.install()  # before the server makes its message buffers
        with guarded_serve(self.gate):  # token, Origin and Host checked before viser sees a request
            self.server = viser.ViserServer(host=cfg.host, port=cfg.port, label="AeRSoM twin", verbose=False)
        self.port = self.server.get_port()
        self.firewall = MessageFirewall(self.server, self.gate, notify=self._notify_client_id)
        self.firewall.install()
        self.setup = LiveSetup(robot, default_scene=cfg.default_scene)
        self.history = History(plots.CHANNELS, int(cfg.plot_window_s * cfg.history_rate_hz))
        self.live = LiveTwin(
            self.setup.make_twin,
            battery=BatteryModel(robot.battery, robot.vehicle),
            tick_s=cfg.sim_tick_s,
            max_lag_s=cfg.max_lag_s,
            history=self.history,
            history_rate_hz=cfg.history_rate_hz,
            sampler=plots.sample,
        )
        self.live.on_event(lambda level, msg: self.notify_all("Twin", msg, level=level))
        self.scene = SceneSync(self.server, self.live, rate_hz=cfg.scene_rate_hz, trail_length=cfg.trail_length)
        try:
            self.scene.build(self.live.twin)
        except Exception:
            log.exception("robot meshes unavailable; the scene shows no robot")
        self.server.scene.set_up_direction("+z")
        self.server.scene.add_grid("/ground", width=10.0, height=10.0, cell_size=0.5, position=(0.0, 0.0, 0.0))

        @self.server.on_client_connect
        def _(client: viser.ClientHandle) -> None:
            client.camera.position = self.setup.camera_position
            client.camera.look_at = self.setup.camera_look_at
            client.camera.up_direction = (0.0, 0.0, 1.0)

        self._tickers: list[tuple[float, Callable[[], None]]] = []
        self.panels = Panels()
        self.status = StatusPanel(self)
        try:
            self.panels.robot = RobotPanel(self)
        except Exception:  # the dashboard runs on without it
            log.exception("robot parameters panel failed to build")
        tabs = self.server.gui.add_tab_group()
        # in tab order; each is in ``panels`` before the next is built (a later one is None meanwhile)
        p = self.panels
        p.mission = self._build_tab(tabs, "Mission", "rocket", MissionPanel)
        p.manual = self._build_tab(tabs, "Manual", "hand-grab", ManualPanel)
        p.perception = self._build_tab(tabs, "Perception", "cloud", PerceptionPanel)
        p.contacts = self._build_tab(tabs, "Contacts", "target", ContactsPanel)
        p.plots = self._build_tab(tabs, "Plots", "chart-line", plots.PlotsPanel)
        p.recordings = self._build_tab(tabs, "Recordings", "video", RecordingsPanel)
        p.wind = self._build_tab(tabs, "Wind", "wind", WindPanel)
        if p.recordings is not None:  # a viewer may watch, replay and download
            self.firewall.allow_viewer(*p.recordings.viewer_controls())
        p.sweeps = self._build_tab(tabs, "Sweeps", "chart-dots", SweepsPanel)
        if p.sweeps is not None:
            self.firewall.allow_viewer(*p.sweeps.viewer_controls())
        if p.plots is not None:
            self.firewall.allow_viewer(p.plots.enabled)
        self._stop = threading.Event()
        if cfg.default_scene:
            self._load_default_cloud()
        self.live.start()
        self.scene.start()
        self._ui_thread = threading.Thread(target=self._ui_loop, name="aersom-twin-ui", daemon=True)
        self._ui_thread.start()

    def use_robot(self, robot: RobotParams, source: str) -> None:
        """Fly ``robot`` from now on: a fresh twin of it replaces the live one (manual mode).
        Refused while a mission runs; a robot whose twin cannot be built changes nothing."""
        with self.control:
            mission = self.panels.mission
            if mission is not None and mission.busy:
                raise UserError("A mission is running: pause or abort it first.")
            setup = LiveSetup(robot, default_scene=self.cfg.default_scene)
            try:
                twin = setup.make_twin()
            except Exception as exc:
                raise UserError(f"cannot build a twin of these parameters ({type(exc).__name__}: {exc}). "
                                "Nothing was changed.") from exc
            self.robot, self.robot_source, self.setup = robot, source, setup
            self.live.use_twin_factory(setup.make_twin, BatteryModel(robot.battery, robot.vehicle), twin,
                                       reason="robot parameters changed")
            if self.panels.manual is not None:
                self.panels.manual.use_robot(robot)
                self.panels.manual.sync_from_twin()

    def _build_tab(self, tabs: Any, title: str, icon: str, factory: Callable[[Dashboard], P]) -> P | None:
        """``factory(self)`` inside a new tab; None (and a note in the tab) if it fails to build."""
        with tabs.add_tab(title, icon=icon):
            try:
                return factory(self)
            except Exception:  # a panel whose subsystem is broken must not take the dashboard down
                log.exception("panel %s failed to build", title)
                self.server.gui.add_markdown(f"**{title} unavailable**: see the server log.")
                return None

    def _load_default_cloud(self) -> None:
        """The default scene shows the shipped sample capture of the blade, fitted."""
        perception = self.panels.perception
        if perception is None:
            return
        try:
            perception.load_sample()
            perception.start_fit()
        except Exception:
            log.exception("sample cloud not loaded")

    # ---- plumbing shared by panels ----------------------------------------------------------
    @property
    def control(self) -> threading.RLock:
        """The one lock every control action takes (serialises tabs, panels and the sim step)."""
        return self.live.lock

    def every(self, period_s: float, fn: Callable[[], None]) -> None:
        """Run ``fn`` about every ``period_s`` on the GUI refresh thread."""
        self._tickers.append((period_s, fn))

    def notify(self, client: Any, title: str, body: str, *, level: str = "info") -> None:
        color = {"error": "red", "warning": "yellow", "success": "green"}.get(level, "blue")
        if client is None:
            self.notify_all(title, body, level=level)
            return
        try:
            client.add_notification(title, body, color=color, auto_close_seconds=None if level == "error" else 8.0)
        except Exception:
            log.exception("notification failed")

    def _notify_client_id(self, client_id: int, text: str) -> None:
        client = self.server.get_clients().get(client_id)
        if client is not None:
            self.notify(client, "Refused", text, level="warning")

    def notify_all(self, title: str, body: str, *, level: str = "info") -> None:
        for client in list(self.server.get_clients().values()):
            self.notify(client, title, body, level=level)

    def guarded(self, title: str) -> Callable[[GuiCallback], GuiCallback]:
        """Decorator for GUI callbacks: a ``UserError`` or any exception becomes a notification
        to the client who acted; nothing propagates into viser or the sim thread."""

        def deco(fn: GuiCallback) -> GuiCallback:
            @functools.wraps(fn)
            def wrapper(event: Any) -> None:
                client = getattr(event, "client", None)
                try:
                    fn(event)
                except UserError as exc:
                    self.notify(client, title, str(exc), level="error")
                except Exception as exc:
                    log.exception("%s failed", title)
                    self.notify(client, title, f"{type(exc).__name__}: {exc}", level="error")

            return wrapper

        return deco

    def _ui_loop(self) -> None:
        last: dict[int, float] = {}
        while not self._stop.wait(0.05):
            now = time.perf_counter()
            for i, (period, fn) in enumerate(list(self._tickers)):
                if now - last.get(i, 0.0) >= period:
                    last[i] = now
                    try:
                        fn()
                    except Exception:
                        log.exception("GUI refresh failed")

    def stop(self) -> None:
        self._stop.set()
        for p in self.panels.built():
            close = getattr(p, "close", None)
            if callable(close):
                try:
                    close()
                except Exception:
                    log.exception("panel close failed")
        self.scene.stop()
        self.live.stop()
        self.server.stop()
