"""Soak test of the dashboard: ``python benchmarks/soak.py --minutes 60 [--json]``.

Serves ``aersom-twin serve`` (behind its token) and keeps three headless Chromium tabs on it (at
nice 19, their scheduler autogroups too: they stand in for the operators' machines) while a
driver acts as an operator would: a mission launched every few minutes, a point cloud uploaded
and fitted every minute, the stiffening layer toggled, the arm-tip target sent and a pull injected
every ``--act-s`` seconds. Every ``--sample-s`` it reads the server's resident memory and open
file descriptors from /proc and the twin's sim time from the Status panel. It reports the
real-time factor (sim time over wall time per sample, and over the whole run), the resident-memory
slope over the last 50 minutes (least squares, MB per hour), descriptors at start and end, the
actions done, and every error (server tracebacks, error notifications, failed actions).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from aersom_twin.dashboard.browser import ServeProcess, chromium_pages  # noqa: E402

SOAK_MISSION = """mission: soak_hover
robot: {mount: flying, start: {position_m: [0, 0, 1.4]}}
phases:
  - {type: hover, duration_s: 20}
  - {type: rotate, eta_deg: 20, timeout_s: 10}
  - {type: rotate, eta_deg: 0, timeout_s: 10}
"""


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def _browsers_to_background(root_pid: int) -> None:
    """The Chromium processes under ``root_pid`` at nice 19: they stand in for the operators' own
    machines, and software WebGL on the server's cores would otherwise starve the server it measures."""
    parents: dict[int, int] = {}
    names: dict[int, str] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            comm_end = stat.rindex(")")
            names[int(d.name)] = stat[stat.index("(") + 1 : comm_end]
            parents[int(d.name)] = int(stat[comm_end + 2 :].split()[1])

    def under_root(pid: int) -> bool:
        while pid > 1:
            if pid == root_pid:
                return True
            pid = parents.get(pid, 1)
        return False

    for pid, name in names.items():
        if name.startswith("chrom") and under_root(pid):
            try:
                if os.getpriority(os.PRIO_PROCESS, pid) < 19:
                    os.setpriority(os.PRIO_PROCESS, pid, 19)
            except OSError:
                pass
            _autogroup_to_background(pid)


def _autogroup_to_background(pid: int) -> None:
    """Chromium starts each browser in a session of its own, so under the kernel's autogroup
    scheduling its nice only ranks it inside that session's group, which competes with the
    server's group as an equal; the group's own nice is what ranks it below the server."""
    group = Path(f"/proc/{pid}/autogroup")
    try:
        if int(group.read_text().split("nice")[-1]) < 19:
            group.write_text("19")
    except (OSError, ValueError):
        pass  # no autogroups on this kernel, or not allowed: the process nice above still holds


def _fds(pid: int) -> int:
    return len(list(Path(f"/proc/{pid}/fd").iterdir()))


def _sim_time(page) -> float | None:
    m = re.search(r"Sim time\s+([0-9.]+)\s*s", page.inner_text("body"))
    return float(m.group(1)) if m else None


def _patch_xyz(n: int = 60) -> str:
    y, z = np.meshgrid(np.linspace(-0.25, 0.25, n), np.linspace(-0.25, 0.25, n))
    x = 1.0 - np.sqrt(1.0 - y**2)
    P = np.stack([x.ravel() + 0.6, y.ravel(), z.ravel() + 1.2], 1)
    return "\n".join(f"{a:.6f} {b:.6f} {c:.6f}" for a, b, c in P) + "\n"


class Soak:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.root = Path(tempfile.mkdtemp(prefix="aersom-soak-"))
        (self.root / "missions").mkdir()
        (self.root / "recordings").mkdir()
        (self.root / "missions" / "a_soak.yaml").write_text(SOAK_MISSION)
        self.cloud = self.root / "patch.xyz"
        self.cloud.write_text(_patch_xyz())
        self.errors: list[str] = []
        self.actions: dict[str, int] = {"launch": 0, "upload_fit": 0, "jam_toggle": 0, "tip_target": 0, "pull": 0}
        self.samples: list[tuple[float, float | None, float, int]] = []  # wall s, sim s, rss MB, fds

    def _act(self, name: str, fn) -> None:
        try:
            fn()
            self.actions[name] += 1
        except Exception as exc:  # noqa: BLE001 - a failed action is a finding, the soak goes on
            self.errors.append(f"{time.strftime('%H:%M:%S')} {name}: {type(exc).__name__}: {str(exc)[:200]}")

    def run(self) -> dict:
        sp = ServeProcess(missions=self.root / "missions", recordings=self.root / "recordings")
        try:
            sp.wait_ready()
            # one browser per tab (chromium_pages: every page stays live)
            with chromium_pages(sp.url, 3, width=1000, height=650) as pages:
                for pg in pages:
                    pg.get_by_text("Sim time").first.wait_for(timeout=90_000)
                self._loop(sp, pages[0], pages[1:])
        finally:
            log = sp.log()
            sp.stop()
            shutil.rmtree(self.root, ignore_errors=True)
            if self.args.server_log is not None:  # the whole log: a traceback's last line rarely says where
                try:
                    Path(self.args.server_log).write_text(log)
                except OSError as exc:  # an hour's figures are not lost to a bad log path
                    self.errors.append(f"--server-log {self.args.server_log}: cannot write it ({exc.strerror or exc})")
        for block in log.split("Traceback (most recent call last)")[1:]:
            self.errors.append("server traceback: " + block.strip().splitlines()[-1][:200])
        return self._report()

    def _loop(self, sp: ServeProcess, ops, others) -> None:
        a = self.args
        t0 = time.monotonic()
        end = t0 + a.minutes * 60.0
        next_sample = next_mission = next_upload = next_act = t0
        k = 0
        while time.monotonic() < end:
            now = time.monotonic()
            if now >= next_sample:
                _browsers_to_background(os.getpid())
                self.samples.append((now - t0, _sim_time(others[0]), _rss_mb(sp.proc.pid), _fds(sp.proc.pid)))
                next_sample += a.sample_s
            # the most overdue action first, so a slow one (an upload on a busy machine) starves no other
            when, what = min((next_mission, "launch"), (next_upload, "upload"), (next_act, "act"))
            if now < when:
                pass
            elif what == "launch":
                self._act("launch", lambda: self._launch(ops))
                next_mission += a.mission_every_s
            elif what == "upload":
                self._act("upload_fit", lambda: self._upload_fit(ops))
                next_upload += a.upload_every_s
            else:
                k += 1
                self._act("jam_toggle", lambda: self._jam(ops))
                if k % 2:
                    self._act("tip_target", lambda: self._tip(ops))
                else:
                    self._act("pull", lambda: self._pull(ops))
                next_act += a.act_s
            if sp.proc.poll() is not None:
                self.errors.append(f"server exited with {sp.proc.returncode}")
                return
            body = ops.inner_text("body")
            if "Traceback" in body:
                self.errors.append("a notification showed a traceback")
            time.sleep(0.5)

    @staticmethod
    def _tab(page, name: str) -> None:
        page.get_by_role("tab", name=name).click(timeout=30_000)

    def _launch(self, page) -> None:
        self._click_if_enabled(page, "Mission", "Launch")

    def _upload_fit(self, page) -> None:
        self._tab(page, "Perception")
        with page.expect_file_chooser(timeout=30_000) as fc:
            page.get_by_role("button", name="Upload cloud").click(timeout=30_000)
        fc.value.set_files(str(self.cloud))
        page.get_by_text("upload patch.xyz").first.wait_for(timeout=60_000)
        page.get_by_role("button", name="Fit NURBS").click(timeout=30_000)

    def _jam(self, page) -> None:
        self._tab(page, "Manual")
        page.get_by_text("Stiffening layer jammed").first.click(timeout=30_000)

    def _tip(self, page) -> None:
        self._click_if_enabled(page, "Manual", "Send tip target")

    def _pull(self, page) -> None:
        self._click_if_enabled(page, "Manual", "Pull")

    def _click_if_enabled(self, page, tab: str, button: str) -> None:
        self._tab(page, tab)
        btn = page.get_by_role("button", name=button)
        if btn.is_enabled(timeout=30_000):
            btn.click(timeout=30_000)

    def _report(self) -> dict:
        rows = [(w, s, r, f) for w, s, r, f in self.samples if s is not None]
        w = np.array([r[0] for r in rows])
        sim = np.array([r[1] for r in rows])
        rss = np.array([r[2] for r in rows])
        fds = [r[3] for r in rows]
        rtf = np.diff(sim) / np.diff(w) if len(w) > 1 else np.array([])
        rtf = rtf[np.isfinite(rtf) & (rtf >= 0)]  # a twin reset sets sim time back: not a speed
        tail = w >= max(w[-1] - 50 * 60.0, 0.0) if len(w) else w
        slope = float(np.polyfit(w[tail] / 3600.0, rss[tail], 1)[0]) if tail.sum() > 2 else float("nan")
        return {
            "minutes": self.args.minutes,
            "samples": len(rows),
            "rtf_mean": float(np.mean(rtf)) if rtf.size else None,
            "rtf_median": float(np.median(rtf)) if rtf.size else None,
            "rtf_p5": float(np.percentile(rtf, 5)) if rtf.size else None,
            "rtf_min": float(np.min(rtf)) if rtf.size else None,
            "rss_mb_start": float(rss[0]) if rss.size else None,
            "rss_mb_end": float(rss[-1]) if rss.size else None,
            "rss_mb_max": float(rss.max()) if rss.size else None,
            "rss_slope_last_50min_mb_per_h": slope,
            "rss_growth_last_50min_mb": float(rss[tail][-1] - rss[tail][0]) if tail.sum() > 1 else None,
            "fds_start": fds[0] if fds else None,
            "fds_end": fds[-1] if fds else None,
            "fds_max": max(fds) if fds else None,
            "actions": self.actions,
            "errors": self.errors,
        }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=60.0)
    p.add_argument("--mission-every-s", type=float, default=180.0)
    p.add_argument("--upload-every-s", type=float, default=60.0)
    p.add_argument("--act-s", type=float, default=20.0)
    p.add_argument("--sample-s", type=float, default=10.0)
    p.add_argument("--json", action="store_true")
    p.add_argument("--server-log", type=Path, default=None, metavar="FILE", help="keep the server's whole log here")
    args = p.parse_args()
    if args.server_log is not None and not args.server_log.parent.resolve().is_dir():
        p.error(f"--server-log {args.server_log}: no folder {args.server_log.parent}")  # before an hour is spent
    report = Soak(args).run()
    if args.json:
        print(json.dumps(report, allow_nan=True))
    else:
        for k, v in report.items():
            print(f"{k:32} {v}")
    return 0 if not report["errors"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
