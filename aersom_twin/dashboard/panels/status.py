"""Status panel: sim time, real-time factor, battery, recording indicator, scene stream rate."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from aersom_twin.dashboard.context import DashboardContext


def _fmt_duration(s: float) -> str:
    m, sec = divmod(max(0.0, s), 60.0)
    return f"{int(m)} min {sec:04.1f} s"


class StatusPanel:
    def __init__(self, dash: DashboardContext) -> None:
        self.dash = dash
        gui = dash.server.gui
        with gui.add_folder("Status", expand_by_default=True):
            self.text = gui.add_markdown("starting…")
            self.battery_bar = gui.add_progress_bar(100.0, color="green")
            with gui.add_folder("Twin", expand_by_default=False):
                reset = gui.add_button("Reset twin", icon="refresh",
                                       hint="fresh twin at the start pose (manual mode); aborts a running mission")
                recharge = gui.add_button("Swap battery", icon="battery")

        @reset.on_click
        @dash.guarded("Reset twin")
        def _(event) -> None:
            self.reset_twin()

        @recharge.on_click
        @dash.guarded("Swap battery")
        def _(event) -> None:
            with dash.control:
                dash.live.battery.recharge()

        self._last_frames = 0
        self._last_wall = time.perf_counter()
        self.scene_hz = float("nan")
        dash.every(0.25, self.refresh)

    def reset_twin(self) -> None:
        """Twin ▸ Reset twin: a fresh twin at the start pose, manual mode. A running mission is
        aborted first ("twin reset by the operator"), so its recording is finished with that result."""
        dash = self.dash
        with dash.control:
            dash.live.reset()
            manual = dash.panels.manual
            if manual is not None:
                manual.sync_from_twin()

    def recording_text(self) -> str:
        rec = self.dash.panels.recordings
        mission = self.dash.panels.mission
        path = mission.recording_path if mission is not None else None
        if path:
            return f"● **REC** `{path.name}`"
        replay = rec.replaying if rec is not None else None
        if replay:
            return f"▶ replaying `{replay}`"
        return "○ not recording"

    def refresh(self) -> None:
        snap = self.dash.live.snapshot
        now = time.perf_counter()
        if now - self._last_wall >= 1.0:
            frames = self.dash.scene.frames_sent
            self.scene_hz = (frames - self._last_frames) / (now - self._last_wall)
            self._last_frames, self._last_wall = frames, now
        b = snap.battery
        rtf = "–" if math.isnan(snap.rtf) else f"{snap.rtf:.3f}"
        lines = [
            f"**Sim time** {snap.t_s:8.2f} s &nbsp; **RTF** {rtf} &nbsp; **scene** "
            + ("replay" if self.dash.scene.paused else f"{self.scene_hz:.0f} Hz"),
            f"**Battery** {b.voltage_v:.2f} V ({100 * b.charge_fraction:.0f} %), "
            f"**endurance** {_fmt_duration(b.endurance_s)} at {b.power_w:.0f} W",
            f"**Mode** {snap.driver} &nbsp; {self.recording_text()}",
        ]
        if snap.diverged:
            lines.append(f"**Twin stopped**: {snap.diverged} (Twin ▸ Reset twin)")
        if snap.error:
            lines.append(f"last error: {snap.error}")
        if snap.physics_warnings:  # e.g. contacts dropped for want of room: what the twin shows may be wrong
            lines.append("**MuJoCo warned**: " + ", ".join(f"{k.removeprefix('mjWARN_')} x{n}"
                                                           for k, n in snap.physics_warnings.items())
                         + " (the physics since the last reset may be wrong)")
        text = "\n\n".join(lines)
        if text != self.text.content:
            self.text.content = text
        pct = round(100.0 * b.charge_fraction, 1)
        if pct != self.battery_bar.value:
            self.battery_bar.value = pct
            self.battery_bar.color = "green" if pct > 30 else ("yellow" if pct > 10 else "red")
