"""``aersom-twin experiment paper``: every reproduced experiment of the paper, side by side.

Runs the bench experiments registered in ``experiments.EXPERIMENTS`` (each its own ``run(seed)``)
and the manipulation missions (``missions/line_grasp*.yaml`` (top and horizontal grasp),
``blade_contact*.yaml``, ``peg_in_hole*.yaml``; ``experiments.paper_missions``) over ``N_SEEDS``
seeds (seed .. seed + N_SEEDS - 1; env ``AERSOM_PAPER_SEEDS`` overrides), in parallel worker
processes (env ``AERSOM_PAPER_WORKERS``, default the CPU count), and reports one row per
quantitative or qualitative result of the paper::

    {"experiment": "paper", "seeds": [...], "rows": [{"experiment", "quantity", "unit", "paper",
     "twin", "agrees"}, ...], "missions": {variant: [per-seed summary, ...]}, "bench": {...}}

``split`` is ``calibration`` for the rows calibration may fit (``split_of``: Table_Exp1 interval V)
and ``validation`` for every other; ``agree_by_split`` counts the agreeing rows of each.

``agrees`` is the comparison stated in each row's quantity (the paper's tolerance where one is
set; "same order" = within a factor of 2 for Table_Exp1 entries). Env ``AERSOM_PAPER_ONLY``
(comma list of bench names and/or ``missions``) and ``AERSOM_PAPER_VARIANTS`` (mission variants)
restrict what runs (an unknown name is an error, raised before anything runs); ``AERSOM_PAPER_FROM``
(comma list of earlier ``--json`` reports, their shape checked first) reuses their results (split a
long run over several processes, then merge). A report without rows has not passed.

Imports experiments (paper_missions, robust_flight) only; the missions run without recording.
The command ``aersom-twin experiment paper`` runs ``report.paper`` instead: the same bench rows and
quantitative rows, the missions as one sweep, the qualitative claims paired over 20 seeds.
"""

from __future__ import annotations

import functools
import inspect
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from aersom_twin import experiments
from aersom_twin.experiments.paper_missions import (  # the row helpers both halves of the table share
    VARIANTS,
    RunSummary,
    _r,
    _row,
    mission_rows,
    mission_summary,
    run_variant,
    summary_from_json,
    summary_json,
)
from aersom_twin.experiments.robust_flight import checks
from aersom_twin.params import PAPER_ROBOT, RobotParams

N_SEEDS = 5
TABLE_EXP1 = "robust flight (Table_Exp1)"
SPLITS = ("calibration", "validation")
CALIBRATION_INTERVALS = ("V",)  # Table_Exp1 interval V, [73, 77] s: the undisturbed hover


class ExperimentInputError(ValueError):
    """Bad input to an experiment: an ``AERSOM_PAPER_*`` setting or an unreadable ``AERSOM_PAPER_FROM``
    report. ``aersom-twin experiment`` prints it as one line (exit 1); any other exception is a bug
    and keeps its traceback."""


# ----------------------------------------------------------------------------- workers


def _bench(name: str, seed: int, robot: RobotParams = PAPER_ROBOT) -> tuple[str, dict]:
    try:
        mod = experiments.load(name)
        params = inspect.signature(mod.run).parameters
        # already in one of paper's workers: an experiment that can fly in parallel (robust-flight's
        # ablations) runs here, one flight after the other, not in a pool of its own on busy cores
        kw: dict = {"workers": 1} if "workers" in params else {}
        if "robot" in params:  # the bench tests built on the sim's own bench rigs take no robot yet
            kw["robot"] = robot
        rep = mod.run(seed=seed, **kw)
        ok = getattr(mod, "passed", lambda r: True)(rep)
        return name, {"report": rep, "passed": bool(ok)}
    except Exception as exc:  # noqa: BLE001 - one broken experiment must not hide the others
        return name, {"error": f"{type(exc).__name__}: {exc}"}


# ----------------------------------------------------------------------------- rows


def bench_rows(bench: dict) -> list[dict]:
    rows = []
    for name, b in bench.items():
        if "error" in b:
            rows.append(_row(name, "experiment ran", "", "ran", b["error"], False))
            continue
        rep = b["report"]
        try:
            rows += _bench_rows(name, rep)
        except Exception as exc:  # noqa: BLE001 - a report whose keys moved
            rows.append(_row(name, "report readable", "", "rows", f"{type(exc).__name__}: {exc}", False))
        rows.append(_row(name, "the experiment's own goal (passed)", "", True, b["passed"], b["passed"]))
    return rows


def _bench_rows(name: str, rep: dict) -> list[dict]:
    rows = []
    if name == "workspace":
        for k, v in rep["paper"].items():
            rows.append(_row("workspace (fig_forwardKin(c))", k.replace("_mm", ""), "mm", v, _r(rep[k]),
                             abs(rep[k] / v - 1) <= 0.10))
    elif name == "stiffness":
        for s, d in rep["paper"].items():
            for layer, v in d.items():
                tw = rep["force_n"][s][layer]
                rows.append(_row("stiffness (fig_stiffness)", f"push force at 20 mm, {s}, {layer}", "N", v, _r(tw, 3),
                                 abs(tw / v - 1) <= 0.15))
    elif name == "load":
        for k, v in rep["paper"].items():
            tw = rep["droop_difference_mm"][k]
            rows.append(_row("load (fig_load)", f"droop unjammed - jammed, {k}", "mm", v, _r(tw),
                             abs(tw / v - 1) <= 0.25))
    elif name == "robust-flight":
        tab, paper = rep["table"], rep["paper"]
        for iv in paper:
            for stat in ("max", "mean", "std"):
                for axis, pv in paper[iv][stat].items():
                    tv = None if tab is None else tab[iv][stat][axis]
                    unit = axis.split("_")[-1]
                    ok = tv is not None and (pv == 0 or 0.5 <= (tv + 1e-9) / pv <= 2.0)
                    row = _row(TABLE_EXP1, f"{stat} |e| {axis.rsplit('_', 1)[0]}, interval {iv} (same order: x0.5..x2)",
                               unit, pv, _r(tv, 3), ok)
                    rows.append({**row, "table_interval": iv})
        for k, v in checks(rep).items():
            rows.append(_row("robust flight (issue goals)", k, "", True, bool(v), bool(v)))
    elif name == "hysteresis":
        rows.append(_row("hysteresis (EUPI, Eq.ArmControl.1)", "held-out RMS error of the EUPI model", "mm",
                         "hysteresis captured (no figure)", _r(rep["rms_error_mm"], 3), True))
        rows.append(_row("hysteresis (EUPI, Eq.ArmControl.1)", "EUPI better than a linear model (RMS)", "mm",
                         "EUPI < linear", f"{_r(rep['rms_error_mm'], 3)} < {_r(rep['linear_model_rms_error_mm'], 3)}",
                         rep["rms_error_mm"] < rep["linear_model_rms_error_mm"]))
    elif name == "arm-ablation":
        c = rep["controllers"]
        for key, unit in (("rms_error_mm", "mm"), ("settling_time_s", "s")):
            vals = {m: c[m][key] for m in ("rl_adaptive", "pid_eupi", "pid")}
            ok = vals["rl_adaptive"] < vals["pid_eupi"] < vals["pid"]
            rows.append(_row("arm tracking ablation (fig_Exp2_1)", f"{key}: RL < PID+EUPI < PID", unit,
                             "RL < PID+EUPI < PID", " / ".join(f"{m} {_r(v, 3)}" for m, v in vals.items()), ok))
    elif name == "arm-dynamic":
        for k, v in rep["max_deviation_mm"].items():
            rows.append(_row("arm end tracking (fig_Exp2_2)", f"max tip deviation, {k}", "mm",
                             f"<= {rep['paper_max_deviation_mm']}", _r(v), v <= rep["paper_max_deviation_mm"]))
    return rows


# ----------------------------------------------------------------------------- calibration / validation


def split_of(row: dict) -> str:
    """``"calibration"`` or ``"validation"``: the one place that decides which rows of ``experiment
    paper`` calibration may see. The calibration subset, fixed before any calibration result was
    looked at, is the 18 Table_Exp1 rows of interval V ([73, 77] s, the undisturbed hover: max, mean
    and std of |e| for x y z roll pitch yaw; ``missions/robots/lab_calibration.yaml`` fits them).
    Every other row (Table_Exp1 I-IV, the other experiments, the missions and the paired claims) is
    validation: a calibration is judged on those, which it never saw."""
    if row.get("experiment") == TABLE_EXP1 and row.get("table_interval") in CALIBRATION_INTERVALS:
        return "calibration"
    return "validation"


def with_splits(rows: list[dict]) -> list[dict]:
    """``rows`` with each row's ``split`` (``split_of``; a reused row's earlier label is recomputed)."""
    return [{**r, "split": split_of(r)} for r in rows]


def agree_by_split(rows: list[dict]) -> dict[str, dict[str, int]]:
    """{split: {"agree": rows that agree, "total": rows}} for every split in ``SPLITS``."""
    return {sp: {"agree": sum(bool(r["agrees"]) for r in rows if split_of(r) == sp),
                 "total": sum(1 for r in rows if split_of(r) == sp)} for sp in SPLITS}


# ----------------------------------------------------------------------------- experiment API


def _env_int(name: str, default: int, minimum: int) -> int:
    raw = os.environ.get(name)
    if raw is None:
        return default
    try:
        value = int(raw)
    except ValueError:
        value = minimum - 1
    if value < minimum:
        raise ExperimentInputError(f"environment variable {name} must be an integer >= {minimum}, got {raw!r}")
    return value


def _names(var: str, allowed: list[str]) -> list[str] | None:
    """The comma list in env ``var`` (None when unset or empty); an unknown or no name is an error."""
    raw = os.environ.get(var)
    if not raw:
        return None
    want = [x.strip() for x in raw.split(",") if x.strip()]
    bad = [x for x in want if x not in allowed]
    if bad or not want:
        what = f"unknown name(s) {', '.join(map(repr, bad))}" if bad else f"no name in {raw!r}"
        raise ExperimentInputError(f"environment variable {var}: {what}; allowed: {', '.join(allowed)}")
    return want


def _selected() -> tuple[list[str], bool]:
    names = [n for n in experiments.EXPERIMENTS if n not in ("paper", "wind")]  # wind: no figure of the paper
    want = _names("AERSOM_PAPER_ONLY", names + ["missions"])
    if want is None:
        return names, True
    return [n for n in names if n in want], "missions" in want


_ROW_KEYS = ("experiment", "quantity", "unit", "paper", "twin", "agrees")


def _report(f: str, seeds: list[int]) -> tuple[dict, dict[str, list[RunSummary]], set]:
    """The ``--json`` report in file ``f``, its shape checked (an ExperimentInputError naming the file),
    its mission summaries and the experiments of the rows they give (recomputed on merging)."""

    def bad(what: str) -> ExperimentInputError:
        return ExperimentInputError(f"AERSOM_PAPER_FROM: {f}: {what}")

    try:
        rep = json.loads(Path(f).read_text())
    except (OSError, ValueError) as exc:
        raise ExperimentInputError(f"AERSOM_PAPER_FROM: cannot read the report {f}: {exc}") from None
    if not isinstance(rep, dict) or rep.get("experiment") != "paper":
        got = f"a JSON {type(rep).__name__}" if not isinstance(rep, dict) else f"experiment {rep.get('experiment')!r}"
        raise bad(f"not an 'aersom-twin experiment paper --json' report (got {got})")
    if rep.get("seeds") != seeds:
        raise bad(f"seeds {rep.get('seeds')} differ from {seeds} "
                  "(give --seed and AERSOM_PAPER_SEEDS as for that report)")
    missions = rep.get("missions", {})
    if not isinstance(missions, dict):
        raise bad(f"'missions' must be an object of variant: [per-seed summary, ...], got a {type(missions).__name__}")
    for v, runs in missions.items():
        if not isinstance(runs, list) or len(runs) != len(seeds) or not all(isinstance(r, dict) for r in runs):
            raise bad(f"'missions'[{v!r}] must be a list of {len(seeds)} per-seed summaries (objects)")
    if not isinstance(rep.get("bench", {}), dict):
        raise bad("'bench' must be an object of experiment name: result")
    rows = rep.get("rows", [])
    if not isinstance(rows, list) or not all(isinstance(r, dict) and all(k in r for k in _ROW_KEYS)
                                             and isinstance(r["experiment"], str) and isinstance(r["agrees"], bool)
                                             for r in rows):
        raise bad(f"'rows' must be a list of objects with the keys {', '.join(_ROW_KEYS)} (experiment a string, "
                  "agrees true/false)")
    try:
        typed = {v: [summary_from_json(v, r) for r in runs] for v, runs in missions.items() if v in VARIANTS}
        if set(typed) != set(missions):
            raise ValueError(f"unknown variant(s) {sorted(set(missions) - set(typed))}")
        mission_exps = {r["experiment"] for r in mission_rows(typed)}
    except (AttributeError, KeyError, TypeError, IndexError, ValueError) as exc:
        raise bad(f"'missions' holds summaries this version cannot read ({type(exc).__name__}: {exc})") from None
    return rep, typed, mission_exps


def _previous(seeds: list[int]) -> tuple[dict[str, list[RunSummary]], list[dict], set]:
    """Mission summaries and bench rows of earlier reports named in env ``AERSOM_PAPER_FROM``
    (comma list of JSON files written by ``--json``; same seeds), reused instead of rerun."""
    missions, rows, benches = {}, [], set()
    for f in filter(None, (x.strip() for x in os.environ.get("AERSOM_PAPER_FROM", "").split(","))):
        rep, typed, mission_exps = _report(f, seeds)
        missions.update(typed)
        benches.update(rep.get("bench", {}))
        rows += [r for r in rep.get("rows", []) if r["experiment"] not in mission_exps]
    return missions, rows, benches


def run(seed: int = 0, robot: RobotParams = PAPER_ROBOT) -> dict:
    """Every experiment and mission variant on ``robot`` (see the module docstring)."""
    n_seeds = _env_int("AERSOM_PAPER_SEEDS", N_SEEDS, 1)
    seeds = list(range(seed, seed + n_seeds))
    names, with_missions = _selected()
    only_variants = _names("AERSOM_PAPER_VARIANTS", list(VARIANTS))
    prev_missions, prev_rows, prev_bench = _previous(seeds)
    variants = [v for v in VARIANTS if v not in prev_missions and (only_variants is None or v in only_variants)]
    names = [n for n in names if n not in prev_bench]
    jobs = [("mission", v, s) for v in variants for s in seeds] if with_missions else []
    jobs = [("bench", n, seed) for n in names] + jobs
    bench = {}
    missions: dict[str, list] = {v: [None] * len(seeds) for v in variants} if with_missions else {}
    workers = min(len(jobs), _env_int("AERSOM_PAPER_WORKERS", os.cpu_count() or 1, 1))
    with ProcessPoolExecutor(max_workers=max(workers, 1)) as pool:
        bench_job, mission_job = functools.partial(_bench, robot=robot), functools.partial(run_variant, robot=robot)
        futs = [pool.submit(bench_job if kind == "bench" else mission_job, n, s) for kind, n, s in jobs]
        for f in futs:
            out = f.result()
            if len(out) == 2:
                bench[out[0]] = out[1]
                print(f"paper: {out[0]} done", file=sys.stderr, flush=True)
            else:
                v, s, summ = out
                missions[v][seeds.index(s)] = summ
                print(f"paper: {v} seed {s}: {summ.status}", file=sys.stderr, flush=True)
    missions = {**prev_missions, **missions}
    missions = {v: missions[v] for v in VARIANTS if v in missions}
    rows = with_splits(prev_rows + bench_rows(bench) + mission_rows(missions))
    bench_out = {k: ({"passed": b["passed"]} if "error" not in b else b) for k, b in bench.items()}
    bench_out.update({k: {"reused": True} for k in prev_bench})
    return {"experiment": "paper", "seeds": seeds, "rows": rows,
            "missions": {v: [summary_json(r) for r in runs] for v, runs in missions.items()}, "bench": bench_out,
            "agree": sum(r["agrees"] for r in rows), "total": len(rows), "agree_by_split": agree_by_split(rows)}


def passed(report: dict) -> bool:
    """Every row agrees, and there is at least one (a run that compared nothing has not passed)."""
    return bool(report["rows"]) and all(r["agrees"] for r in report["rows"])


def render(report: dict) -> str:
    rows = report["rows"]
    head = ("experiment", "quantity", "unit", "paper", "twin", "agrees", "split")
    def cell(r: dict, k: str) -> str:
        if k == "agrees":
            return "yes" if r["agrees"] else "NO"
        return split_of(r) if k == "split" else str(r[k])

    cells = [[cell(r, k) for k in head] for r in rows]
    w = [max([len(head[i])] + [len(c[i]) for c in cells]) for i in range(len(head))]
    w[1] = min(w[1], 90)
    lines = [f"The paper beside the twin (seeds {report['seeds'][0]}..{report['seeds'][-1]}): "
             f"{report['agree']}/{report['total']} rows agree",
             "by split: " + ", ".join(f"{sp} {c['agree']}/{c['total']}" for sp, c in agree_by_split(rows).items())
             + " (calibration: Table_Exp1 interval V, the rows a calibration may fit; validation: every other)",
             "  ".join(h.ljust(w[i]) for i, h in enumerate(head))]
    lines += ["  ".join(c[i][: w[i]].ljust(w[i]) for i in range(len(head))) for c in cells]
    return "\n".join(lines)


__all__ = ["CALIBRATION_INTERVALS", "ExperimentInputError", "N_SEEDS", "SPLITS", "TABLE_EXP1", "VARIANTS",
           "agree_by_split", "bench_rows", "split_of", "with_splits", "mission_rows", "mission_summary", "passed",
           "render", "run"]
