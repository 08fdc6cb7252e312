"""``aersom-twin bench [--json] [--quick] [--record] [--history FILE]``: the performance figures of
docs/architecture.md, measured in one run: bare ``mj_step`` rate of the full model, the cost of the
twin's aerodynamics, the robust-flight mission headless without and with MCAP recording, their
ratio to bare physics, per-update controller cost, NURBS fit of 100k points; and how costs grow
(``scaling``): the NURBS fit at 10k / 100k / 1M points, recording bytes and CPU per simulated
second at two mission lengths, the twin's CPU per simulated second with the soft arm in contact
against free flight, sweep wall time with 1 and 2 workers. Each growth figure states its growth
(``exponent``: the slope of a log-log fit of cost against size; ``ratio`` where there are two
kinds, not sizes).

Each single figure comes from the subsystem that owns it; the growth figures run the public entry
points (``run_mission``, ``run_sweep``, ``fit_surface``) on missions written here.

History: ``--record`` appends one line to ``benchmarks/history.jsonl`` (commit, date, machine, the
figures); every run prints its ratio to the last recorded entry per figure (``change``), so that a
regression shows. Timings on a shared machine move with its load (recorded with each entry).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HISTORY = ROOT / "benchmarks" / "history.jsonl"
HISTORY_FORMAT = "aersom-twin/bench-history"


def loglog_exponent(sizes, costs) -> float:
    """Least-squares slope of log(cost) against log(size): cost ~ size^exponent (1: linear)."""
    x = [math.log(float(s)) for s in sizes]
    y = [math.log(float(c)) for c in costs]
    if len(x) < 2 or len(set(x)) < 2:
        raise ValueError("a growth exponent needs at least two different sizes")
    mx, my = sum(x) / len(x), sum(y) / len(y)
    return sum((a - mx) * (b - my) for a, b in zip(x, y, strict=True)) / sum((a - mx) ** 2 for a in x)


# ----------------------------------------------------------------------------- growth figures


def _hover_mission_text(duration_s: float) -> str:
    """A free-flight mission (the hover_smoke robot) hovering for ``duration_s``, as YAML text."""
    return (f"mission: bench_hover_{round(duration_s * 1000)}ms\n"
            "robot: {mount: flying, start: {position_m: [0, 0, 1.5]}}\n"
            f"phases:\n  - {{type: hover, duration_s: {duration_s}}}\n")


def recording_growth(durations_s=(2.0, 8.0)) -> dict:
    """Recorded hover missions of each duration (after a short one that loads what recording
    first needs): MCAP bytes and process CPU seconds per simulated second as the marginal rate
    between the shortest and the longest (the fixed cost of a run, model build and file set-up,
    is ``*_fixed``), the recorder's own CPU share, and the growth exponents over simulated time."""
    from aersom_twin.mission import load_mission_text
    from aersom_twin.recording.replay import MISSIONS_DIR, run_mission

    def one(d: float, tmp: str) -> dict:
        lm = load_mission_text(_hover_mission_text(d), "<bench hover>", base_dir=MISSIONS_DIR)
        res = run_mission(lm, out_dir=tmp, record=True)
        if res.status != "completed":
            raise RuntimeError(f"{res.mission}: {res.status}: {res.reason}")
        return {"sim_s": res.sim_time_s, "bytes": Path(res.recording).stat().st_size,
                "cpu_s": res.cpu_time_s, "recorder_cpu_s": res.sink_cpu_s}

    with tempfile.TemporaryDirectory(prefix="aersom-bench-") as tmp:
        one(0.5, tmp)  # warm-up: imports and caches the first recording loads
        runs = [one(d, tmp) for d in durations_s]
    sims = [r["sim_s"] for r in runs]
    a, b = runs[0], runs[-1]
    ds = b["sim_s"] - a["sim_s"]
    rate = {k: (b[k] - a[k]) / ds for k in ("bytes", "cpu_s", "recorder_cpu_s")}
    return {
        "mission": "hover (hover_smoke's robot), recorded",
        "sim_s": sims,
        "bytes_per_sim_s": rate["bytes"],
        "bytes_fixed": a["bytes"] - rate["bytes"] * a["sim_s"],
        "cpu_s_per_sim_s": rate["cpu_s"],
        "cpu_s_fixed": a["cpu_s"] - rate["cpu_s"] * a["sim_s"],
        "recorder_cpu_s_per_sim_s": rate["recorder_cpu_s"],
        # total cost against simulated time: 1 is proportional; below 1 a fixed cost still weighs
        "bytes_exponent": loglog_exponent(sims, [r["bytes"] for r in runs]),
        "cpu_exponent": loglog_exponent(sims, [r["cpu_s"] for r in runs]),
        "runs": runs,
    }


def contact_cost(mission: str = "blade_contact.yaml") -> dict:
    """The twin's process CPU seconds per simulated second on a contact mission (the soft arm
    pressing the probe on the blade) against free flight: the same robot and scene hovering for
    the same simulated time. Unrecorded, headless."""
    from aersom_twin.mission import load_mission, load_mission_text
    from aersom_twin.recording.replay import MISSIONS_DIR, run_mission
    from aersom_twin.safe_yaml import load_yaml

    path = MISSIONS_DIR / mission
    contact = run_mission(load_mission(path), record=False)
    if contact.status != "completed":
        raise RuntimeError(f"{contact.mission}: {contact.status}: {contact.reason}")
    doc = load_yaml(path.read_text(), source=str(path))
    free_doc = {"mission": f"{doc['mission']}_free_flight", "robot": doc["robot"],
                "phases": [{"type": "hover", "duration_s": round(contact.sim_time_s, 3)}]}
    if "scene" in doc:
        free_doc["scene"] = doc["scene"]
    free = run_mission(load_mission_text(json.dumps(free_doc), "<bench free flight>", base_dir=MISSIONS_DIR),
                       record=False)
    if free.status != "completed":
        raise RuntimeError(f"{free.mission}: {free.status}: {free.reason}")
    c, f = contact.cpu_time_s / contact.sim_time_s, free.cpu_time_s / free.sim_time_s
    return {"contact_mission": f"missions/{mission}", "free_mission": "same robot and scene, hover only",
            "sim_s": contact.sim_time_s, "contact_cpu_s_per_sim_s": c, "free_cpu_s_per_sim_s": f,
            "ratio": c / f}


def sweep_scaling(workers=(1, 2), runs: int = 4, more_runs: int = 12) -> dict:
    """Wall time of a ``run_sweep`` of ``runs`` hover_smoke seeds (pool start, journal, parquet and
    summary included, as the CLI runs it) with each worker count; ``exponent`` of wall against
    workers (-1: ideal), ``efficiency`` T(1) / (w T(w)) at the largest count. Each count also runs
    ``more_runs`` seeds, which splits its wall time into a fixed part (``fixed_s``: the pool's workers
    forked and loaded, journal, summary) and a cost per run (``per_run_s``, the slope between the two
    sweeps): ``per_run_efficiency`` per_run(1) / (w per_run(w)) is how runs scale once the pool is up.
    A sweep of w seeds per count comes first (``first_sweep_s``: imports, caches and the fork server
    that a process starts once, which the CLI's one sweep per process pays)."""
    from aersom_twin.recording.replay import MISSIONS_DIR
    from aersom_twin.sweep import load_sweep, run_sweep

    walls: dict[int, dict[int, float]] = {}
    with tempfile.TemporaryDirectory(prefix="aersom-bench-") as d:
        def sweep_of(n: int):
            spec_path = Path(d) / f"bench{n}.yaml"
            spec_path.write_text(f"sweep: bench\nmission: {MISSIONS_DIR / 'hover_smoke.yaml'}\n"
                                 f"seeds: {{start: 0, count: {n}}}\n")
            return load_sweep(spec_path)

        first = {}  # imports, caches and the pool's fork server (started once per process): only in first_sweep_s
        for w in workers:
            first[w] = run_sweep(sweep_of(w), Path(d) / f"warm-up{w}", workers=w, progress=None).wall_time_s
        for n in (runs, more_runs):
            spec = sweep_of(n)
            for w in workers:
                res = run_sweep(spec, Path(d) / f"out{w}_{n}", workers=w, progress=None)
                if not all(r.status == "completed" for r in res.rows):
                    raise RuntimeError(f"sweep with {w} workers: not every run completed")
                walls.setdefault(w, {})[n] = res.wall_time_s
    w_min, w_max = min(workers), max(workers)
    short = {w: t[runs] for w, t in walls.items()}
    per_run = {w: (t[more_runs] - t[runs]) / (more_runs - runs) for w, t in walls.items()}
    return {"mission": "missions/hover_smoke.yaml", "runs": runs, "more_runs": more_runs, "cpu_count": os.cpu_count(),
            "wall_s": {str(w): t for w, t in short.items()},
            "wall_more_runs_s": {str(w): t[more_runs] for w, t in walls.items()},
            "per_run_s": {str(w): t for w, t in per_run.items()},
            "fixed_s": {str(w): short[w] - runs * per_run[w] for w in walls},
            "first_sweep_s": {str(w): t for w, t in first.items()},  # a sweep of w seeds, the first with w workers
            "exponent": loglog_exponent(list(short), list(short.values())),
            "efficiency": short[w_min] * w_min / (w_max * short[w_max]),
            "per_run_efficiency": per_run[w_min] * w_min / (w_max * per_run[w_max])}


# ----------------------------------------------------------------------------- history


def flatten(report: dict, prefix: str = "") -> dict[str, float]:
    """The report's numeric figures as {"a.b": value} (bools, strings and lists left out)."""
    out: dict[str, float] = {}
    for k, v in report.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out |= flatten(v, key + ".")
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            out[key] = float(v)
    return out


def read_history(path: Path) -> list[dict]:
    """The entries of a history file, oldest first ([] when there is none); a line that is not an
    entry is skipped with a warning on stderr (a hand-edited or truncated file stays usable)."""
    if not path.exists():
        return []
    out = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            e = json.loads(line)
        except json.JSONDecodeError:
            e = None
        if not (isinstance(e, dict) and e.get("format") == HISTORY_FORMAT and isinstance(e.get("figures"), dict)):
            sys.stderr.write(f"bench: {path}:{n}: not a history entry, skipped\n")
            continue
        out.append(e)
    return out


def compare(report: dict, last: dict | None) -> dict | None:
    """Ratio new / last of each numeric figure both have (last > 0), with the entry compared to;
    None without a last entry. Above 1 is slower for times, faster for rates (the key says which)."""
    if last is None:
        return None
    old = flatten(last["figures"])
    ratios = {k: v / old[k] for k, v in flatten(report).items() if k in old and old[k] > 0}
    return {"commit": last.get("commit"), "date": last.get("date"), "quick": last.get("quick"), "ratio": ratios}


def _git(*args: str) -> str | None:
    try:
        r = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() if r.returncode == 0 else None


def _cpu_model() -> str | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def machine() -> dict:
    return {"cpu_count": os.cpu_count(), "cpu_model": _cpu_model(),
            "loadavg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def history_entry(report: dict, *, quick: bool, commit: str | None = None, dirty: bool | None = None,
                  date: str | None = None, machine_info: dict | None = None, note: str | None = None) -> dict:
    """One history line: what was measured, on which commit and machine, when."""
    if commit is None:
        commit = _git("rev-parse", "HEAD")
        status = _git("status", "--porcelain", "--untracked-files=no")
        dirty = None if status is None else bool(status)
    e = {"format": HISTORY_FORMAT, "version": 1, "commit": commit, "dirty": dirty,
         "date": date or datetime.now(UTC).isoformat(timespec="seconds"),
         "machine": machine_info if machine_info is not None else machine(), "quick": quick, "figures": report}
    if note:
        e["note"] = note
    return e


def append_history(path: Path, entry: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps(entry, allow_nan=False, sort_keys=False) + "\n")


# ----------------------------------------------------------------------------- the run


def run_bench(quick: bool = False) -> dict:
    """All figures; ``quick`` shortens the physics timing, takes one fit per size and leaves the
    1M-point fit out (for smoke tests), never the missions."""
    from aersom_twin.control.arm import arm_controller_us
    from aersom_twin.control.flight import flight_controller_us
    from aersom_twin.params import PAPER_ROBOT
    from aersom_twin.perception._bench import nurbs_fit_times_s
    from aersom_twin.recording.bench import realtime_factors
    from aersom_twin.sim.timing import aero_overhead_pct, mj_step_rates

    t0 = time.perf_counter()
    log = lambda msg: sys.stderr.write(f"bench: {msg} ({time.perf_counter() - t0:.0f} s)\n")  # noqa: E731
    steps, steps_cpu = mj_step_rates(duration_s=0.5 if quick else 2.0)  # wall and CPU time, the same bursts
    log(f"mj_step {steps:.0f}/s ({steps_cpu:.0f} per CPU second)")
    aero = aero_overhead_pct(duration_s=1.0 if quick else 4.0)
    log(f"aerodynamics +{aero:.1f} % plant cost")
    rtf = realtime_factors(repeats=1)
    log(f"robust_flight x{rtf['twin_realtime_factor']:.1f} / "
        f"with recording x{rtf['twin_realtime_factor_recording']:.1f}")
    sizes = (10_000, 100_000) if quick else (10_000, 100_000, 1_000_000)
    fits = nurbs_fit_times_s(sizes, repeats=1 if quick else 3)
    log("NURBS fit " + ", ".join(f"{n}: {t:.3f} s" for n, t in fits.items()))
    rec = recording_growth()
    log(f"recording {rec['bytes_per_sim_s'] / 1e3:.0f} kB and {rec['cpu_s_per_sim_s']:.3f} CPU s per sim s")
    contact = contact_cost()
    log(f"contact / free flight CPU per sim s x{contact['ratio']:.2f}")
    sweep = sweep_scaling()
    log("sweep " + ", ".join(f"{w} workers {t:.1f} s ({sweep['per_run_s'][w]:.2f} s a run beyond "
                             f"{sweep['fixed_s'][w]:.1f} s)" for w, t in sweep["wall_s"].items()))
    out = {
        "mj_step_per_s": steps,
        "twin_realtime_factor": rtf["twin_realtime_factor"],
        "twin_realtime_factor_recording": rtf["twin_realtime_factor_recording"],
        # physics steps the recording twin completes per wall second over bare mj_step's rate
        "ratio_to_bare_physics": rtf["twin_realtime_factor_recording"] * PAPER_ROBOT.sim.physics_rate_hz / steps,
        # the same in process CPU time on both sides: what other load on a shared machine disturbs least
        "ratio_to_bare_physics_cpu": rtf["sim_time_s"] * PAPER_ROBOT.sim.physics_rate_hz
        / rtf["cpu_time_recording_s"] / steps_cpu,
        "mj_step_per_cpu_s": steps_cpu,
        "recording_overhead_pct": rtf["recording_overhead_pct"],
        "recording_overhead_cpu_pct": rtf["recording_overhead_cpu_pct"],
        # plant cost with aerodynamics on over off, same run, side by side (sim.timing.aero_overhead_pct)
        "aero_overhead_pct": aero,
        "flight_controller_us": flight_controller_us(),
        "arm_controller_us": arm_controller_us(),
        "nurbs_fit_100k_s": fits[100_000],
        "scaling": {
            # best wall time per cloud size; exponent of time against points (1: linear)
            "nurbs_fit_s": {str(n): t for n, t in fits.items()} | {"exponent": loglog_exponent(list(fits),
                                                                                                 list(fits.values()))},
            "recording": rec,
            "twin_contact": contact,
            "sweep": sweep,
        },
    }
    log("done")
    return out


def _print_change(change: dict | None, stream) -> None:
    if change is None:
        stream.write("bench: no recorded entry to compare with\n")
        return
    stream.write(f"bench: against {change['commit'] or '?'} of {change['date']} (new / last):\n")
    width = max(map(len, change["ratio"]), default=0)
    for k, r in change["ratio"].items():
        stream.write(f"  {k:<{width}}  x{r:.3f}\n")


def _handler(args: argparse.Namespace) -> int:
    from aersom_twin._cli_common import fail, print_json

    history = Path(args.history) if args.history else HISTORY
    if args.history and history.is_dir():
        return fail(f"--history {history}: is a folder, not a history file")
    report = run_bench(quick=args.quick)
    entries = read_history(history)
    change = compare(report, entries[-1] if entries else None)
    if args.record:
        append_history(history, history_entry(report, quick=args.quick, note=args.note))
        sys.stderr.write(f"bench: recorded in {history}\n")
    if args.json:
        print_json(report | {"change": change})
    else:
        for k, v in flatten(report).items():
            print(f"{k:<48}  {v:,.3f}")
        _print_change(change, sys.stdout)
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="performance figures (physics, missions, controllers, NURBS fit, scaling)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--quick", action="store_true", help="shorter physics timing, one fit per size, no 1M-point fit")
    p.add_argument("--record", action="store_true", help="append the figures to the benchmark history")
    p.add_argument("--history", metavar="FILE", help=f"history file (default {HISTORY.relative_to(ROOT)})")
    p.add_argument("--note", help="a note stored with the recorded entry (e.g. that the machine was shared)")
    p.set_defaults(handler=_handler)
