"""``aersom-twin experiment NAME [--seed N] [--json]`` (``paper`` also ``--seeds N --backend local|ray
--address ADDR --workers N --sweep-out DIR --resume --report DIR``: on the sweep engine, ``report.paper``)
and ``aersom-twin report DIR`` (a sweep folder's or a paper report's HTML page with figures). The
experiments are imported in the handlers, not here (``--help`` stays fast: they import the sim).
This module sits above the sweep layer because ``experiment paper`` runs a sweep."""

from __future__ import annotations

import argparse
import inspect
import json
import sys
from pathlib import Path

from aersom_twin import experiments
from aersom_twin._cli_common import add_params_argument, fail, print_json, robot_from_args
from aersom_twin.params_file import ParamsFileError

PAPER_OPTIONS = ("seeds", "backend", "address", "workers", "sweep_out", "resume", "report")
PLOTTED = ("wind",)  # the experiments whose module has plots(report, folder)


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {n}")
    return n


def _flies_in_air(module) -> bool:
    run = getattr(module, "run", None)
    return callable(run) and "aerodynamics" in inspect.signature(run).parameters


def _run(args: argparse.Namespace) -> int:
    try:
        module = experiments.load(args.name)
    except KeyError as exc:
        return fail(str(exc.args[0]))
    from aersom_twin.experiments.paper import ExperimentInputError

    given = [o for o in PAPER_OPTIONS if getattr(args, o) not in (None, False)]
    if args.name != "paper" and given:
        sys.stderr.write(f"aersom-twin experiment: --{given[0].replace('_', '-')} is an option of "
                         "'experiment paper' only\n")
        return 2
    if args.address is not None and args.backend != "ray":
        sys.stderr.write("aersom-twin experiment: --address joins a Ray cluster: give --backend ray\n")
        return 2
    if args.air and not _flies_in_air(module):
        airborne = sorted(n for n in experiments.EXPERIMENTS if _flies_in_air(experiments.load(n)))
        return fail(f"experiment {args.name} has no --air (it works for: {', '.join(airborne)})")
    if args.plots is not None and args.name not in PLOTTED:
        return fail(f"experiment {args.name} has no plots (--plots works for: {', '.join(PLOTTED)})")
    if args.resume and args.sweep_out is None:
        sys.stderr.write("aersom-twin experiment: --resume continues the sweep in --sweep-out DIR: give it\n")
        return 2
    try:
        robot = robot_from_args(args)
    except ParamsFileError as exc:
        return fail(str(exc))
    if args.name == "paper":
        from aersom_twin.report import paper as module  # the paper on the sweep engine
        from aersom_twin.sweep.spec import SweepError
    import signal

    def on_term(signum, frame):  # a kill ends like Ctrl-C: the sweep stops its workers, its journal keeps the runs
        raise KeyboardInterrupt(signal.Signals(signum).name)

    old = signal.signal(signal.SIGTERM, on_term) if args.name == "paper" else None
    try:
        if args.name == "paper":
            report = module.run(seed=args.seed, robot=robot, n_seeds=args.seeds, backend=args.backend or "local",
                                address=args.address, workers=args.workers, sweep_dir=args.sweep_out,
                                resume=args.resume)
        elif args.air:
            report = module.run(seed=args.seed, robot=robot, aerodynamics=True)
        else:
            report = module.run(seed=args.seed, robot=robot)
    except ExperimentInputError as exc:  # bad input (an environment setting, a report file): one line, no
        return fail(f"experiment {args.name}: {exc}")  # traceback; any other error is a bug and keeps it
    except KeyboardInterrupt:
        return fail(f"experiment {args.name} interrupted: the finished mission runs are in the sweep folder's "
                    "rows.jsonl; run again with --sweep-out DIR --resume")
    except Exception as exc:
        if args.name == "paper" and isinstance(exc, SweepError):
            return fail(f"experiment paper: {exc.errors[-1]}")
        raise
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
    if args.name == "paper" and args.report:
        from aersom_twin.report.html import write_paper_report

        path = write_paper_report(report, args.report)
        print(f"aersom-twin: report written to {path}", file=sys.stderr)
    ok = getattr(module, "passed", lambda r: True)(report)
    if args.plots is not None:
        try:
            write_plots(module, args.name, report, args.plots)
        except OSError as exc:
            return fail(f"experiment {args.name}: cannot write plots to {args.plots}: {exc}")
    if args.json:
        print_json(report)
    else:
        print(module.render(report))
    return 0 if ok else 1


def write_plots(module, name: str, report: dict, folder: Path) -> list[Path]:
    """The report as ``folder/NAME.json`` and, beside it, the module's PNGs (``plots(report, folder)``)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.json"
    path.write_text(json.dumps(report, allow_nan=False, indent=1) + "\n")
    return [path, *module.plots(report, folder)]


def _report(args: argparse.Namespace) -> int:
    from aersom_twin.report.html import ReportError, write_report

    try:
        path = write_report(args.dir)
    except ReportError as exc:
        return fail(str(exc))
    if args.json:
        print_json({"report": str(path)})
    else:
        print(path)
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("experiment", help="reproduce one of the paper's experiments on the twin")
    p.add_argument("name", help="one of: " + ", ".join(sorted(experiments.EXPERIMENTS)))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--air", action="store_true",
                   help="fly in calm air (wake, ground effect, vibration; the start settled in it), not in vacuum")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plots", type=Path, metavar="DIR",
                   help="also write the report as DIR/NAME.json and a PNG per curve beside it (experiments with plots: "
                        + ", ".join(sorted(PLOTTED)) + ")")
    add_params_argument(p)
    g = p.add_argument_group("experiment paper")
    g.add_argument("--seeds", type=_positive, default=None, metavar="N",
                   help="seeds of the quantitative rows (default AERSOM_PAPER_SEEDS or 5); the paired claims use "
                        "max(N, 20) seeds from the same start")
    g.add_argument("--backend", choices=("local", "ray"), default=None, help="the missions' sweep backend (local)")
    g.add_argument("--address", default=None, metavar="ADDR", help="with --backend ray: join a running cluster")
    g.add_argument("--workers", type=_positive, default=None, metavar="N", help="sweep workers (default: CPU count)")
    g.add_argument("--sweep-out", default=None, metavar="DIR",
                   help="the missions' sweep folder (default: a new recordings/sweeps/paper_<UTC time>_seeds...)")
    g.add_argument("--resume", action="store_true", help="continue the sweep in --sweep-out")
    g.add_argument("--report", default=None, metavar="DIR", help="write DIR/report.html with the paper's figures")
    p.set_defaults(handler=_run)
    r = sub.add_parser("report", help="HTML report with figures of a sweep folder (or an experiment paper report)")
    r.add_argument("dir", help="a sweep's output folder (summary.json), or a folder with paper.json")
    r.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    r.set_defaults(handler=_report)
