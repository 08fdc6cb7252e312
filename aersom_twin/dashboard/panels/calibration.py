"""Calibrate (a folder of the Recordings tab): fit chosen parameters of the active robot to the
selected recording's pose (``calibrate``, pose targets) and show the report.

Start builds the spec in memory through the same strict parser as ``aersom-twin calibrate``
(``calibrate.parse_spec``, with the active robot as the base), so bad input gets the same one-line
messages; the calibration runs on a background thread of its own, its rollouts in one worker
process (``ServeConfig.calibration_workers``) so the live twin and the GUI keep the interpreter;
one at a time; Cancel stops it between rollouts. When done it writes the parameter file of the
estimates into ``ServeConfig.robots_dir`` under a new name (atomic, never overwriting; the report
JSON and the figure beside it), where the Robot parameters panel lists it.

Operator controls only: none of them is registered with the firewall's ``allow_viewer``.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from aersom_twin._cli_common import json_safe
from aersom_twin.calibrate import CalibrationCancelled, CalibrationResult, CalibrationSpec, Progress, calibrate
from aersom_twin.calibrate import parse_spec as parse_calibration_spec
from aersom_twin.calibrate.report import params_text, plot, report
from aersom_twin.calibrate.spec import base_value
from aersom_twin.dashboard.contact_mission import write_new_file
from aersom_twin.dashboard.errors import UserError
from aersom_twin.dashboard.markdown import md_code, md_text
from aersom_twin.params import RobotParams

if TYPE_CHECKING:
    from aersom_twin.dashboard.context import DashboardContext
    from aersom_twin.dashboard.panels.recordings import RecordingsPanel

log = logging.getLogger("aersom_twin.dashboard")


@dataclass(frozen=True)
class FitChoice:
    """A parameter the panel offers: ``key`` a parameter-file path; bounds ``lo``..``hi`` times the
    active robot's value (``relative``) or in the parameter's unit."""

    key: str
    label: str
    lo: float
    hi: float
    relative: bool

    def bounds(self, robot: RobotParams) -> tuple[float, float, float]:
        """(min, max, initial) around ``robot``'s value (initial clipped into the bounds)."""
        value = base_value(robot, self.key)
        if value is None:
            raise UserError(f"{md_code(self.key)} is not a parameter of the active robot.")
        lo, hi = (self.lo * value, self.hi * value) if self.relative else (self.lo, self.hi)
        if not lo < hi:
            raise UserError(f"{md_code(self.key)} = {value:g}: no range around it to fit.")
        return lo, hi, min(max(value, lo), hi)


# what a hover or a step of the hover point shows in the pose (the rotor drag only in air)
FIT_CHOICES = (
    FitChoice("vehicle.total_mass_kg", "vehicle mass (±25 %)", 0.75, 1.25, True),
    FitChoice("manipulator.mass_kg", "manipulator mass (±25 %)", 0.75, 1.25, True),
    FitChoice("vehicle.motor_time_constant_s", "motor time constant (0.01-0.2 s)", 0.01, 0.2, False),
    FitChoice("aero.h_force_per_thrust_advance", "rotor H-force k_h (0.25x-4x)", 0.25, 4.0, True),
)
DEFAULT_EVALUATIONS = 10
_NAME_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


def write_new(folder: Path, stem: str, suffix: str, text: str) -> Path:
    """``text`` as a new file ``folder/stem{suffix}`` (``stem-1``, ``-2``, ... when taken), each try
    ``contact_mission.write_new_file``'s atomic, never-overwriting write."""
    folder.mkdir(parents=True, exist_ok=True)
    data = text.encode("utf-8")
    for k in range(1000):
        path = folder / f"{stem}{'' if k == 0 else f'-{k}'}{suffix}"
        try:
            write_new_file(path, data)
            return path
        except FileExistsError:
            continue
    raise OSError(f"{folder}: no free name for {stem}{suffix}")


def report_markdown(spec: CalibrationSpec, result: CalibrationResult, recording: str, params_path: Path | None) -> str:
    """The report as Markdown: per parameter estimate, 95 % interval and initial value; residuals,
    rollouts, wall time, the file written."""
    lines = [f"**Calibration of {md_code(recording)}** ({md_text(result.status)})", "",
             "| parameter | estimate | 95 % interval | initial |", "|---|---|---|---|"]
    for e in result.estimates:
        lines.append(f"| {md_code(e.key)} | {e.estimate:.6g} | [{e.ci95[0]:.6g}, {e.ci95[1]:.6g}] | {e.initial:.6g} |")
    units = f"{100 * spec.position_scale_m:g} cm / {spec.attitude_scale_rad:g} rad"
    lines += ["", f"Residual (RMS, in units of {units}) {result.residual_before:.4g} → {result.residual_after:.4g}"]
    if result.position_rms_m is not None:
        b, a = result.position_rms_m
        lines[-1] += f"; position RMS {1000 * b:.3g} → {1000 * a:.3g} mm"
    lines.append(f"\n{result.rollouts} rollouts, {result.evaluations} evaluations, {result.wall_s:.1f} s wall time.")
    if params_path is not None:
        lines.append(f"\nParameter file: {md_code(params_path.name)} (Robot parameters lists it).")
    return "\n".join(lines)


def _png_rgb(path: Path) -> np.ndarray:
    import matplotlib.image as mpimg

    img = np.asarray(mpimg.imread(str(path)))
    if img.dtype != np.uint8:
        img = np.clip(np.round(img * 255.0), 0, 255).astype(np.uint8)
    return img[..., :3]


class CalibrationPanel:
    """Built inside the Recordings tab; calibrates the recording its ``recordings`` panel has selected."""

    def __init__(self, dash: DashboardContext, recordings: RecordingsPanel) -> None:
        self.dash = dash
        self.recordings = recordings
        self.workers = dash.cfg.calibration_workers
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self.last_params: Path | None = None  # the parameter file the last calibration wrote
        self.last_result: CalibrationResult | None = None
        self.last_error: str | None = None
        gui = dash.server.gui
        with gui.add_folder("Calibrate", expand_by_default=False):
            gui.add_markdown("Fit parameters of the active robot to the selected recording's pose "
                             "(re-flights of its mission); the result is a new file in the robots folder.")
            self.choices = {c.key: gui.add_checkbox(c.label, c.key == "vehicle.total_mass_kg", hint=c.key)
                            for c in FIT_CHOICES}
            self.targets = gui.add_dropdown("targets", ("pose",), initial_value="pose")
            self.evaluations = gui.add_number("max evaluations", DEFAULT_EVALUATIONS, min=1, max=100, step=1,
                                              hint="residual evaluations of the optimizer (each costs rollouts)")
            self.start_btn = gui.add_button("Start calibration", icon="player-play")
            self.cancel_btn = gui.add_button("Cancel calibration", icon="player-stop", disabled=True)
            self.progress = gui.add_markdown("No calibration yet.")
            self.report = gui.add_markdown("")
            self.figure = gui.add_image(np.zeros((2, 2, 3), dtype=np.uint8), label="recorded vs re-flown",
                                        visible=False)

        @self.start_btn.on_click
        @dash.guarded("Calibrate")
        def _(event) -> None:
            e = self.recordings.selected()
            if e is None:
                raise UserError("No recording selected.")
            keys = tuple(k for k, box in self.choices.items() if box.value)
            self.start(e["file"], keys, max_evaluations=int(self.evaluations.value), client=event.client)

        @self.cancel_btn.on_click
        @dash.guarded("Calibrate")
        def _(event) -> None:
            self.cancel(client=event.client)

    @property
    def running(self) -> bool:
        t = self._thread
        return t is not None and t.is_alive()

    # ---- actions ----------------------------------------------------------------------------
    def build_spec(self, file: str, keys: tuple[str, ...], *, max_evaluations: int) -> CalibrationSpec:
        """The spec of a calibration of ``file`` (in the recordings folder) fitting ``keys``, through the
        strict parser; its errors become one-line ``UserError``s."""
        by_key = {c.key: c for c in FIT_CHOICES}
        if not keys:
            raise UserError("Choose at least one parameter to fit.")
        unknown = [k for k in keys if k not in by_key]
        if unknown:
            raise UserError(f"{md_code(unknown[0])} is not one of the parameters offered.")
        folder = self.recordings.folder
        path = folder / file
        if path.resolve().parent != folder.resolve() or not path.is_file():
            raise UserError(f"{md_code(file)} is not a recording in {md_code(folder)}.")
        robot = self.dash.robot
        params = []
        for k in keys:
            lo, hi, initial = by_key[k].bounds(robot)
            params.append({"key": k, "min": lo, "max": hi, "initial": initial})
        name = _NAME_UNSAFE.sub("_", Path(file).stem)[:70].strip("._-") or "recording"
        data = {"calibrate": f"calib_{name}", "parameters": params, "data": [{"recording": str(path)}],
                "targets": str(self.targets.value), "max_iterations": max(1, min(int(max_evaluations), 100))}
        try:
            return parse_calibration_spec(data, f"calibration of {file}", folder, base=robot,
                                          base_label=self.dash.robot_source)
        except ValueError as exc:  # SpecError, and the parameter file's own
            raise UserError(f"{md_text(str(exc).replace(str(folder) + os.sep, ''))}. Nothing was started.") from None
        except Exception as exc:  # a file the readers choke on
            raise UserError(f"{md_code(file)}: cannot calibrate from it ({md_text(type(exc).__name__)}: "
                            f"{md_text(exc)}). Nothing was started.") from None

    def start(self, file: str, keys: tuple[str, ...], *, max_evaluations: int = DEFAULT_EVALUATIONS,
              client: Any = None) -> None:
        """Start a calibration of ``file`` fitting ``keys`` on a background thread; refused while one runs."""
        with self._lock:
            if self.running:
                raise UserError("A calibration is running: cancel it or wait for it to finish.")
            spec = self.build_spec(file, keys, max_evaluations=max_evaluations)
            self._cancel = threading.Event()
            self.last_error = None
            self.progress.content = f"Starting the calibration of {md_code(file)} …"
            self.report.content = ""
            self.figure.visible = False
            self.start_btn.disabled = True
            self.cancel_btn.disabled = False
            self._thread = threading.Thread(target=self._run, args=(spec, file, self._cancel, client),
                                            name="aersom-calibrate", daemon=True)
            self._thread.start()

    def cancel(self, *, client: Any = None) -> None:
        """Stop the running calibration between rollouts (nothing is written)."""
        if not self.running:
            raise UserError("No calibration is running.")
        self._cancel.set()
        self.progress.content += " — cancelling after this rollout …"

    def close(self) -> None:
        self._cancel.set()
        t = self._thread
        if t is not None:
            t.join(timeout=30.0)

    # ---- the background thread ----------------------------------------------------------------
    def _show_progress(self, file: str, p: Progress) -> None:
        res = "…" if math.isnan(p.residual) else f"{p.residual:.4g}"
        self.progress.content = (f"Calibrating {md_code(file)}: {p.rollouts} rollouts, evaluation {p.evaluations}, "
                                 f"residual {res}, {p.elapsed_s:.0f} s"
                                 + (" — cancelling after this rollout …" if self._cancel.is_set() else ""))

    def _run(self, spec: CalibrationSpec, file: str, cancel: threading.Event, client: Any) -> None:
        t0 = time.perf_counter()
        try:
            result = calibrate(spec, workers=self.workers, in_process=False, cancel=cancel,
                               progress=lambda m: log.info("%s", m),
                               on_progress=lambda p: self._show_progress(file, p))
            out = self._write(spec, result)
            self.last_params, self.last_result = out, result
            self.report.content = report_markdown(spec, result, file, out)
            self.progress.content = (f"Done: {md_code(file)}, {result.rollouts} rollouts, "
                                     f"{result.wall_s:.1f} s; wrote {md_code(out.name)}.")
            self.dash.notify(client, "Calibrate", f"Done: wrote {md_text(out.name)} to the robots folder.",
                             level="success")
        except CalibrationCancelled as exc:
            self.progress.content = (f"Cancelled ({md_text(exc)}, {time.perf_counter() - t0:.0f} s); "
                                     "nothing was written.")
            self.dash.notify(client, "Calibrate", "Cancelled; nothing was written.")
        except Exception as exc:  # a re-flight that cannot run, a full disk: one line, the dashboard runs on
            log.exception("calibration of %s failed", file)
            text = next((ln.strip() for ln in str(exc).splitlines() if ln.strip()), type(exc).__name__)
            self.last_error = text
            self.progress.content = f"Failed: {md_text(text)}"
            self.dash.notify(client, "Calibrate", f"{md_text(file)}: {md_text(text)}", level="error")
        finally:
            self.start_btn.disabled = False
            self.cancel_btn.disabled = True

    def _write(self, spec: CalibrationSpec, result: CalibrationResult) -> Path:
        """The parameter file (new name, atomic), its report JSON and figure beside it; the figure shown."""
        folder = self.dash.cfg.robots_dir
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        path = write_new(folder, f"{spec.name}_{stamp}", ".yaml", params_text(spec, result))
        stem = path.with_suffix("")
        fig = Path(f"{stem}.png")
        tmp_fig = folder / f".{stem.name}.tmp.png"
        try:
            plot(result, tmp_fig)
            os.replace(tmp_fig, fig)
            self.figure.image = _png_rgb(fig)
            self.figure.visible = True
        except Exception:  # the figure is a view; the parameter file is what matters
            log.exception("calibration figure failed")
            fig = None
            tmp_fig.unlink(missing_ok=True)
        rep = report(spec, result, params_file=str(path), figure=None if fig is None else str(fig))
        tmp_rep = folder / f".{stem.name}.report.json.tmp"
        tmp_rep.write_text(json.dumps(json_safe(rep), indent=1), encoding="utf-8")
        os.replace(tmp_rep, Path(f"{stem}.report.json"))
        return path
