"""``aersom-twin experiment paper``: every reproduced experiment of the paper, side by side.

Runs the bench experiments registered in ``experiments.EXPERIMENTS`` (each its own ``run(seed)``)
and the manipulation missions of issue 8 (``missions/line_grasp*.yaml`` (top and horizontal grasp),
``blade_contact*.yaml``,
``peg_in_hole*.yaml``) over ``N_SEEDS`` seeds (seed .. seed + N_SEEDS - 1; env
``AERSOM_PAPER_SEEDS`` overrides), in parallel worker processes (env ``AERSOM_PAPER_WORKERS``, default
the CPU count), and reports one row per
quantitative or qualitative result of the paper::

    {"experiment": "paper", "seeds": [...], "rows": [{"experiment", "quantity", "unit", "paper",
     "twin", "agrees"}, ...], "missions": {variant: [per-seed summary, ...]}, "bench": {...}}

``agrees`` is the comparison stated in each row's quantity (the paper's tolerance where the issue
gives one; "same order" = within a factor of 2 for Table_Exp1 entries). Env ``AERSOM_PAPER_ONLY``
(comma list of bench names and/or ``missions``) and ``AERSOM_PAPER_VARIANTS`` (mission variants)
restrict what runs (an unknown name is an error, raised before anything runs); ``AERSOM_PAPER_FROM``
(comma list of earlier ``--json`` reports, their shape checked first) reuses their results (split a
long run over several processes, then merge). A report without rows has not passed.

Imports experiments, mission (runner, format) and numpy; the missions run without recording.
"""

from __future__ import annotations

import inspect
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

N_SEEDS = 5
MISSIONS_DIR = Path(__file__).resolve().parents[2] / "missions"
VARIANTS = {
    "line_grasp": "line_grasp.yaml", "line_grasp_unjammed": "line_grasp_unjammed.yaml",
    "line_grasp_rigid": "line_grasp_rigid.yaml",
    "line_grasp_horizontal": "line_grasp_horizontal.yaml", "line_grasp_horizontal_rigid": "line_grasp_horizontal_rigid.yaml",
    "blade_contact": "blade_contact.yaml", "blade_contact_unjammed": "blade_contact_unjammed.yaml",
    "peg_in_hole": "peg_in_hole.yaml", "peg_in_hole_unjammed": "peg_in_hole_unjammed.yaml",
}


class ExperimentInputError(ValueError):
    """Bad input to an experiment: an ``AERSOM_PAPER_*`` setting or an unreadable ``AERSOM_PAPER_FROM``
    report. ``aersom-twin experiment`` prints it as one line (exit 1); any other exception is a bug
    and keeps its traceback."""


# ----------------------------------------------------------------------------- workers


def _bench(name: str, seed: int) -> tuple[str, dict]:
    from aersom_twin import experiments

    try:
        mod = experiments.load(name)
        # already in one of paper's workers: an experiment that can fly in parallel (robust-flight's
        # ablations) runs here, one flight after the other, not in a pool of its own on busy cores
        kw = {"workers": 1} if "workers" in inspect.signature(mod.run).parameters else {}
        rep = mod.run(seed=seed, **kw)
        ok = getattr(mod, "passed", lambda r: True)(rep)
        return name, {"report": rep, "passed": bool(ok)}
    except Exception as exc:  # noqa: BLE001 - one broken experiment must not hide the others
        return name, {"error": f"{type(exc).__name__}: {exc}"}


def mission_summary(variant: str, metrics: dict, status: str, reason: str) -> dict:
    """The per-seed figures the table uses, from one run's metrics."""
    out: dict = {"status": status, "reason": reason}
    if variant.startswith("line_grasp"):
        for part in ("pushes", "servo_pulls", "vertical_pulls"):
            m = metrics.get(f"line_response_{part}", {})
            s = m.get("summary", {})
            # attitude distributions only from runs that held the line through the whole window
            att = m.get("attitude_error_deg", {}).get("norm", {}) if m.get("window_complete", True) else {}
            out[part] = {"mean_peak_cm": s.get("mean_peak_cm"), "mean_convergence_s": s.get("mean_convergence_s"),
                         "mean_peak_x_cm": s.get("mean_peak_x_cm"), "mean_convergence_x_s": s.get("mean_convergence_x_s"),
                         "events": s.get("events", 0), "window_complete": m.get("window_complete"),
                         "att_std_deg": att.get("std"),
                         "att_q95_deg": att.get("quantiles", {}).get("q95"), "att_mean_deg": att.get("mean")}
    elif variant.startswith("blade"):
        m = metrics.get("blade_contact", {})
        tr = m.get("trials", [])
        out["final_normal_error_deg"] = [t["final_normal_error_deg"] for t in tr]
        out["mean_normal_error_deg"] = [t["normal_error_deg"].get("mean") for t in tr]
        out["contact_force_mean_n"] = [t["contact_force_n"].get("mean") for t in tr]
        out["vehicle_position_error_mean_cm"] = [t["vehicle_position_error_cm"].get("mean") for t in tr]
        out["contacts_within_limit"] = m.get("contacts_within_limit", 0)
        out["contacts_planned"] = m.get("contacts_planned", 3)
    else:
        m = metrics.get("peg_in_hole", {})
        out.update({k: m.get(k) for k in ("inserted", "insertion_lateral_error_mm", "tightened_turns", "success")})
    return out


def _mission(variant: str, seed: int) -> tuple[str, int, dict]:
    from aersom_twin.mission import load_mission
    from aersom_twin.mission.runner import MissionRunner

    try:
        res = MissionRunner(load_mission(MISSIONS_DIR / VARIANTS[variant]), seed=seed).run()
        return variant, seed, mission_summary(variant, res.metrics, res.status, res.reason)
    except Exception as exc:  # noqa: BLE001
        return variant, seed, {"status": "error", "reason": f"{type(exc).__name__}: {exc}"}


# ----------------------------------------------------------------------------- rows


def _row(experiment, quantity, unit, paper, twin, agrees) -> dict:
    return {"experiment": experiment, "quantity": quantity, "unit": unit, "paper": paper, "twin": twin,
            "agrees": bool(agrees)}


def _r(x, nd=2):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else round(float(x), nd)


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
            rows.append(_row("load (fig_load)", f"droop unjammed - jammed, {k}", "mm", v, _r(tw), abs(tw / v - 1) <= 0.25))
    elif name == "robust-flight":
        tab, paper = rep["table"], rep["paper"]
        for iv in paper:
            for stat in ("max", "mean", "std"):
                for axis, pv in paper[iv][stat].items():
                    tv = None if tab is None else tab[iv][stat][axis]
                    unit = axis.split("_")[-1]
                    ok = tv is not None and (pv == 0 or 0.5 <= (tv + 1e-9) / pv <= 2.0)
                    rows.append(_row("robust flight (Table_Exp1)", f"{stat} |e| {axis.rsplit('_', 1)[0]}, interval {iv} "
                                     "(same order: x0.5..x2)", unit, pv, _r(tv, 3), ok))
        from aersom_twin.experiments.robust_flight import checks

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
            rows.append(_row("arm tracking ablation (fig_Exp2_1)", f"{key}: RL < PID+EUPI < PID", unit, "RL < PID+EUPI < PID",
                             " / ".join(f"{m} {_r(v, 3)}" for m, v in vals.items()), ok))
    elif name == "arm-dynamic":
        for k, v in rep["max_deviation_mm"].items():
            rows.append(_row("arm end tracking (fig_Exp2_2)", f"max tip deviation, {k}", "mm",
                             f"<= {rep['paper_max_deviation_mm']}", _r(v), v <= rep["paper_max_deviation_mm"]))
    return rows


def _mean(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.mean(xs)) if xs else None


def mission_rows(missions: dict) -> list[dict]:
    rows = []
    n = {v: len(r) for v, r in missions.items()}

    def agg(variant, part, key):
        return _mean([r.get(part, {}).get(key) for r in missions.get(variant, []) if r.get("status") != "error"])

    if all(v in missions for v in ("line_grasp", "line_grasp_unjammed", "line_grasp_rigid")):
        E = "line grasping (fig_Exp3)"
        for key, unit, q in (("mean_peak_x_cm", "cm", "peak e_x deviation (the paper's curve) after ~15 N pushes"),
                             ("mean_convergence_x_s", "s", "e_x convergence time (1 cm band) after ~15 N pushes"),
                             ("mean_peak_cm", "cm", "peak position deviation (norm) after ~15 N pushes"),
                             ("mean_convergence_s", "s", "convergence time (norm, 1 cm band) after ~15 N pushes")):
            j, u = agg("line_grasp", "pushes", key), agg("line_grasp_unjammed", "pushes", key)
            rows.append(_row(E, f"{q}: unjammed < jammed (mean over {n['line_grasp']} seeds x 3 pushes)", unit,
                             "unjammed smaller", f"jammed {_r(j)} / unjammed {_r(u)}", j is not None and u is not None and u < j))
        held = [i for i, (a, b) in enumerate(zip(missions["line_grasp"], missions["line_grasp_unjammed"]))
                if a.get("status") == "completed" and b.get("status") == "completed"]
        for key, unit, q in (("mean_peak_x_cm", "cm", "peak e_x deviation after ~15 N pushes"),
                             ("mean_convergence_x_s", "s", "e_x convergence time (1 cm band) after ~15 N pushes")):
            j = _mean([missions["line_grasp"][i]["pushes"].get(key) for i in held])
            u = _mean([missions["line_grasp_unjammed"][i]["pushes"].get(key) for i in held])
            rows.append(_row(E, f"{q}: unjammed < jammed, paired over the {len(held)} seeds where both held the line", unit,
                             "unjammed smaller", f"jammed {_r(j)} / unjammed {_r(u)}", j is not None and u is not None and u < j))
        E2 = "line grasping, top grasp, fig_Exp3_2 disturbances"
        for part, label in (("pushes", "15 N pushes"), ("servo_pulls", "10 servo pulls (pulley)"),
                            ("vertical_pulls", "vertical pulls 5/10/16 cm")):
            r = agg("line_grasp_rigid", part, "att_std_deg")
            for soft in ("line_grasp", "line_grasp_unjammed"):
                s = agg(soft, part, "att_std_deg")
                state = "jammed" if soft == "line_grasp" else "unjammed"
                ns = sum(1 for x in missions[soft] if x.get(part, {}).get("att_std_deg") is not None)
                nr = sum(1 for x in missions["line_grasp_rigid"] if x.get(part, {}).get("att_std_deg") is not None)
                rows.append(_row(E2 if part != "pushes" else E, f"vehicle attitude error spread (std of |e_R|), {label}: "
                                 f"soft ({state}) < rigid (mean over the runs that held the line through the window)", "deg", "soft smaller",
                                 f"soft {_r(s, 3)} (n={ns}) / rigid {_r(r, 3)} (n={nr})", s is not None and r is not None and s < r))
            for soft in ("line_grasp",):
                s, rr = agg(soft, part, "att_q95_deg"), agg("line_grasp_rigid", part, "att_q95_deg")
                rows.append(_row(E2 if part != "pushes" else E, f"vehicle attitude error 95th percentile, {label}: soft (jammed) "
                                 "< rigid", "deg", "soft smaller", f"soft {_r(s, 3)} / rigid {_r(rr, 3)}",
                                 s is not None and rr is not None and s < rr))
        for v in ("line_grasp", "line_grasp_unjammed", "line_grasp_rigid"):
            done = sum(1 for r in missions[v] if r.get("status") == "completed")
            rows.append(_row(E, f"{v}: line held through all disturbances (runs completed)", "runs", "all",
                             f"{done}/{n[v]}", done == n[v]))
    if all(v in missions for v in ("line_grasp_horizontal", "line_grasp_horizontal_rigid")):
        E = "line grasping, horizontal grasp (fig_Exp3_2)"
        hs, hr = missions["line_grasp_horizontal"], missions["line_grasp_horizontal_rigid"]
        for part, label in (("servo_pulls", "10 servo pulls (pulley), fig_Exp3_2(a6)"),
                            ("vertical_pulls", "vertical pulls 5/10/16 cm, fig_Exp3_2(b6)")):
            s = agg("line_grasp_horizontal", part, "att_std_deg")
            r = agg("line_grasp_horizontal_rigid", part, "att_std_deg")
            ns = sum(1 for x in hs if x.get(part, {}).get("att_std_deg") is not None)
            nr = sum(1 for x in hr if x.get(part, {}).get("att_std_deg") is not None)
            rows.append(_row(E, f"vehicle attitude error spread (std of |e_R|), {label}: soft (gravity-bent, unjammed) < rigid "
                             "(mean over the runs that held the line through the window)", "deg", "soft smaller",
                             f"soft {_r(s, 3)} (n={ns}) / rigid {_r(r, 3)} (n={nr})", s is not None and r is not None and s < r))
        for v in ("line_grasp_horizontal", "line_grasp_horizontal_rigid"):
            done = sum(1 for r in missions[v] if r.get("status") == "completed")
            rows.append(_row(E, f"{v}: line held through all disturbances (runs completed)", "runs", "all",
                             f"{done}/{n[v]}", done == n[v]))
    if "blade_contact" in missions:
        E = "blade contact (fig_Exp4)"
        runs = missions["blade_contact"]
        fin = [x for r in runs for x in r.get("final_normal_error_deg", [])]
        within = sum(r.get("contacts_within_limit", 0) for r in runs)
        planned = sum(r.get("contacts_planned", 3) for r in runs)
        rows.append(_row(E, f"contacts ending within 5 deg of the surface normal, jammed ({len(runs)} seeds x 3)", "contacts",
                         "all (three trials)", f"{within}/{planned} (max {_r(max(fin) if fin else None)} deg)", within == planned))
        rows.append(_row(E, "end-effector attitude error vs normal in contact, mean", "deg", "< 5",
                         _r(_mean([x for r in runs for x in r.get("mean_normal_error_deg", [])])),
                         all(x < 5 for r in runs for x in r.get("mean_normal_error_deg", []) if x is not None)))
        rows.append(_row(E, "vehicle position tracking error in contact, mean", "cm", "a few cm (violin, fig_Exp4)",
                         _r(_mean([x for r in runs for x in r.get("vehicle_position_error_mean_cm", [])])), True))
        rows.append(_row(E, "contact force in contact, mean", "N", "not given",
                         _r(_mean([x for r in runs for x in r.get("contact_force_mean_n", [])])), True))
        if "blade_contact_unjammed" in missions:
            ru = missions["blade_contact_unjammed"]
            fu = [x for r in ru for x in r.get("final_normal_error_deg", [])]
            wu = sum(r.get("contacts_within_limit", 0) for r in ru)
            pu = sum(r.get("contacts_planned", 3) for r in ru)
            mj, mu = _mean(fin), _mean(fu)
            rows.append(_row(E, "unjammed during contact: shearing -> larger final attitude error than jammed", "deg",
                             "larger (shearing)", f"jammed {_r(mj)} / unjammed {_r(mu)} ({wu}/{pu} within 5 deg)",
                             mj is not None and mu is not None and mu > mj))
    if "peg_in_hole" in missions:
        E = "peg-in-hole and screwing (fig_Exp5)"
        rj = missions["peg_in_hole"]
        sj = sum(1 for r in rj if r.get("success"))
        rows.append(_row(E, f"jam-then-unjam success (inserted and tightened) over {len(rj)} seeds, >= 4/5", "runs",
                         "3/3 in the video", f"{sj}/{len(rj)}", sj >= math.ceil(0.8 * len(rj))))
        ins = sum(1 for r in rj if r.get("inserted"))
        rows.append(_row(E, "jammed insertion into the 35.6 mm hole (+-8.8 mm play)", "runs", "all", f"{ins}/{len(rj)}",
                         ins == len(rj)))
        rows.append(_row(E, "insertion lateral error, jammed (mean)", "mm", "< 8.8 (play)",
                         _r(_mean([r.get("insertion_lateral_error_mm") for r in rj])),
                         all((r.get("insertion_lateral_error_mm") or 99) < 8.8 for r in rj)))
        if "peg_in_hole_unjammed" in missions:
            ru = missions["peg_in_hole_unjammed"]
            su = sum(1 for r in ru if r.get("success"))
            rows.append(_row(E, "unjammed throughout succeeds on fewer seeds than jam-then-unjam", "runs",
                             "fewer (docking fails)", f"unjammed {su}/{len(ru)} vs jammed {sj}/{len(rj)}", su < sj))
            lj = _mean([r.get("insertion_lateral_error_mm") for r in rj])
            lu = _mean([r.get("insertion_lateral_error_mm") for r in ru])
            rows.append(_row(E, "insertion lateral error: unjammed larger than jammed (low end-effector accuracy)", "mm",
                             "larger", f"jammed {_r(lj)} / unjammed {_r(lu)}", lj is not None and lu is not None and lu > lj))
    return rows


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
    from aersom_twin import experiments

    names = [n for n in experiments.EXPERIMENTS if n != "paper"]
    want = _names("AERSOM_PAPER_ONLY", names + ["missions"])
    if want is None:
        return names, True
    return [n for n in names if n in want], "missions" in want


_ROW_KEYS = ("experiment", "quantity", "unit", "paper", "twin", "agrees")


def _report(f: str, seeds: list[int]) -> tuple[dict, set]:
    """The ``--json`` report in file ``f``, its shape checked (an ExperimentInputError naming the file),
    and the experiments of the rows its missions give (recomputed on merging)."""
    import json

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
        raise bad(f"seeds {rep.get('seeds')} differ from {seeds} (give --seed and AERSOM_PAPER_SEEDS as for that report)")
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
        mission_exps = {r["experiment"] for r in mission_rows(missions)}
    except (AttributeError, KeyError, TypeError, IndexError, ValueError) as exc:
        raise bad(f"'missions' holds summaries this version cannot read ({type(exc).__name__}: {exc})") from None
    return rep, mission_exps


def _previous(seeds: list[int]) -> tuple[dict, list[dict], set]:
    """Mission summaries and bench rows of earlier reports named in env ``AERSOM_PAPER_FROM``
    (comma list of JSON files written by ``--json``; same seeds), reused instead of rerun."""
    missions, rows, benches = {}, [], set()
    for f in filter(None, (x.strip() for x in os.environ.get("AERSOM_PAPER_FROM", "").split(","))):
        rep, mission_exps = _report(f, seeds)
        missions.update(rep.get("missions", {}))
        benches.update(rep.get("bench", {}))
        rows += [r for r in rep.get("rows", []) if r["experiment"] not in mission_exps]
    return missions, rows, benches


def run(seed: int = 0) -> dict:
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
    missions = {v: [None] * len(seeds) for v in variants} if with_missions else {}
    workers = min(len(jobs), _env_int("AERSOM_PAPER_WORKERS", os.cpu_count() or 1, 1))
    with ProcessPoolExecutor(max_workers=max(workers, 1)) as pool:
        futs = [pool.submit(_bench, n, s) if kind == "bench" else pool.submit(_mission, n, s) for kind, n, s in jobs]
        for f in futs:
            out = f.result()
            if len(out) == 2:
                bench[out[0]] = out[1]
                print(f"paper: {out[0]} done", file=sys.stderr, flush=True)
            else:
                v, s, summ = out
                missions[v][seeds.index(s)] = summ
                print(f"paper: {v} seed {s}: {summ.get('status')}", file=sys.stderr, flush=True)
    missions = {**prev_missions, **missions}
    missions = {v: missions[v] for v in VARIANTS if v in missions}
    rows = prev_rows + bench_rows(bench) + mission_rows(missions)
    bench_out = {k: ({"passed": b["passed"]} if "error" not in b else b) for k, b in bench.items()}
    bench_out.update({k: {"reused": True} for k in prev_bench})
    return {"experiment": "paper", "seeds": seeds, "rows": rows, "missions": missions, "bench": bench_out,
            "agree": sum(r["agrees"] for r in rows), "total": len(rows)}


def passed(report: dict) -> bool:
    """Every row agrees, and there is at least one (a run that compared nothing has not passed)."""
    return bool(report["rows"]) and all(r["agrees"] for r in report["rows"])


def render(report: dict) -> str:
    rows = report["rows"]
    head = ("experiment", "quantity", "unit", "paper", "twin", "agrees")
    cells = [[str(r[k]) if k != "agrees" else ("yes" if r["agrees"] else "NO") for k in head] for r in rows]
    w = [max([len(head[i])] + [len(c[i]) for c in cells]) for i in range(len(head))]
    w[1] = min(w[1], 90)
    lines = [f"The paper beside the twin (seeds {report['seeds'][0]}..{report['seeds'][-1]}): "
             f"{report['agree']}/{report['total']} rows agree",
             "  ".join(h.ljust(w[i]) for i, h in enumerate(head))]
    lines += ["  ".join(c[i][: w[i]].ljust(w[i]) for i in range(len(head))) for c in cells]
    return "\n".join(lines)


__all__ = ["ExperimentInputError", "N_SEEDS", "VARIANTS", "bench_rows", "mission_rows", "mission_summary", "passed", "render", "run"]
