"""``aersom-twin run MISSION.yaml [--seed N] [--out DIR] [--json] [--realtime]``,
``aersom-twin replay FILE.mcap [--json]`` and ``aersom-twin recordings [DIR] [--recover] [--json]``.
Mission and recording are imported in the handlers, not here (``--help`` stays fast: the runner
imports the sim)."""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path

from aersom_twin._cli_common import add_params_argument, fail, print_json, robot_from_args
from aersom_twin.params_file import ParamsFileError


def _bar(runner) -> None:
    i, label = runner.current_phase
    n = len(runner.mission.phases)
    p = runner.progress
    filled = int(round(p * 30))
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {p * 100:5.1f}%  t={runner.t_s:7.2f} s  "
                     f"phase {i + 1}/{n} {label:<16.16}")
    sys.stderr.flush()


def _out_problem(out: str) -> str | None:
    """Why the recording folder ``out`` cannot be used (None: it is a writable folder, made if absent)."""
    try:
        Path(out).mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        return "is not a folder (it is a file)" if Path(out).exists() else "is not a folder (a path above it is a file)"
    except OSError as exc:
        return f"cannot create the folder ({exc.strerror or type(exc).__name__})"
    if not os.access(out, os.W_OK | os.X_OK):
        return "cannot write in this folder (permission denied)"
    return None


def _run(args: argparse.Namespace) -> int:
    from aersom_twin.mission import MissionError, load_mission
    from aersom_twin.mission.runner import MissionRunner
    from aersom_twin.recording.writer import McapRecorder, RecordingError

    try:
        robot = robot_from_args(args) if args.params else None
        lm = load_mission(args.mission, robot=robot)
    except ParamsFileError as exc:
        return fail(str(exc))
    except MissionError as exc:
        for line in exc.errors[:-1]:
            sys.stderr.write(f"aersom-twin: {line}\n")
        return fail(exc.errors[-1])
    bad_out = _out_problem(args.out)
    if bad_out:
        return fail(f"--out {args.out}: {bad_out}")
    runner = MissionRunner(lm, seed=args.seed, sinks=(McapRecorder(args.out),), realtime=args.realtime)

    def on_signal(signum, frame):  # stop at the next tick; the recorder then finishes the file
        name = signal.Signals(signum).name
        if runner._abort_reason is not None and signum == signal.SIGINT:
            raise KeyboardInterrupt(name)  # a second Ctrl-C: stop now (the file is still finished)
        runner.abort(f"interrupted ({name})")

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        res = runner.run(progress=None if args.no_progress else _bar)
    except RecordingError as exc:  # no space to start the recording: nothing ran
        return fail(str(exc))
    except Exception as exc:  # noqa: BLE001 - the recording is finished by run(); one line, no traceback
        return fail(f"{args.mission}: internal error: {type(exc).__name__}: {exc}")
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if not args.no_progress:
            sys.stderr.write("\n")
    if args.json:
        print_json(res.as_json())
    else:
        print(f"{res.mission}: {res.status}{': ' + res.reason if res.reason else ''}  sim {res.sim_time_s:.2f} s, "
              f"wall {res.wall_time_s:.2f} s ({res.realtime_factor:.1f}x real time)  recording {res.recording}")
    if res.physics_warnings:  # on stderr with --json too: the physics of this run is not to be trusted
        sys.stderr.write(f"{res.mission}: MuJoCo warned during the run: "
                         + ", ".join(f"{k} x{n}" for k, n in res.physics_warnings.items()) + "\n")
    if not res.ok:
        return fail(f"{res.mission}: {res.status}: {res.reason}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from aersom_twin.mission import MissionError
    from aersom_twin.mission.metrics import POSE_AXES
    from aersom_twin.mission.results import MissionMetrics
    from aersom_twin.recording.replay import replay

    try:
        robot = robot_from_args(args) if args.params else None
    except ParamsFileError as exc:
        return fail(str(exc))
    try:
        rep = replay(args.file, robot=robot)
    except FileNotFoundError:
        return fail(f"{args.file}: no such file")
    except OSError as exc:  # a folder, no permission, an I/O error: one line, no traceback
        return fail(f"{args.file}: cannot read it ({exc.strerror or type(exc).__name__})")
    except (MissionError, ValueError, KeyError) as exc:
        return fail(f"{args.file}: not a readable aersom-twin recording: {str(exc).splitlines()[0]}")
    if args.json:
        print_json(rep)
        return 0
    print(f"{rep['recording']}: mission {rep['mission']!r}, {rep['status']}"
          f"{': ' + rep['reason'] if rep['reason'] else ''}, {rep['sim_time_s']:.2f} s, "
          f"{'finished' if rep['finished'] else 'UNFINISHED (streamed)'}, {rep['messages']} messages")
    table = MissionMetrics.from_json(rep["metrics"]).pose_error_table
    if table:
        print(f"  {'':8}{'':5}" + "".join(f"{a:>12}" for a in POSE_AXES))
        for stat in ("max", "mean", "std"):
            for name, row in table.items():
                axes = getattr(row, stat)
                if axes is not None:  # an interval the run never reached has no statistics
                    print(f"  {stat:<8}{name:<5}" + "".join(f"{getattr(axes, a):12.3f}" for a in POSE_AXES))
    others = {k: v for k, v in rep["metrics"].items() if k != "pose_error_table"}
    if others:
        print("  " + json.dumps(others))
    if rep["metrics_max_abs_diff"] is not None:
        print(f"  recomputed vs recorded metrics: max |difference| = {rep['metrics_max_abs_diff']:.3g}")
    return 0


def _recordings(args: argparse.Namespace) -> int:
    from aersom_twin.recording.index import list_recordings

    recovered = []
    if args.recover:
        from aersom_twin.recording.recover import recover_recordings

        recovered = recover_recordings(args.dir)
        for r in recovered:
            sys.stderr.write(f"aersom-twin: recovered {r.path.name}: {r.messages} messages\n")
    rows = list_recordings(args.dir)
    if args.json:
        print_json({"dir": args.dir, "recordings": rows, "recovered": [str(r.path) for r in recovered]})
        return 0
    for e in rows:
        print(f"{e['date_utc'][:19]:19}  {e['mission']:<24} {e['status']:<10} {e['duration_s']:8.2f} s  "
              f"{'' if e['finished'] else '(unfinished) '}{e['file']}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run a mission headless and record it (MCAP)")
    p.add_argument("mission", help="MISSION.yaml")
    p.add_argument("--seed", type=int, default=None, help="override the mission's seed")
    p.add_argument("--out", default="recordings", help="folder for the recording (default: recordings)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--realtime", action="store_true", help="pace the simulation to the wall clock")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_params_argument(p)
    p.set_defaults(handler=_run)
    p = sub.add_parser("replay", help="read a recording and recompute its mission metrics")
    p.add_argument("file", help="FILE.mcap")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_params_argument(p)  # default: the parameters the recording carries
    p.set_defaults(handler=_replay)
    p = sub.add_parser("recordings", help="list recorded runs (mission, date, status, duration)")
    p.add_argument("dir", nargs="?", default="recordings")
    p.add_argument("--recover", action="store_true",
                   help="first rewrite each NAME.mcap.part a killed run left as a finished NAME.mcap")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(handler=_recordings)


