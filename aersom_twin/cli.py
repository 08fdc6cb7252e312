"""``aersom-twin`` command line. ``--json`` prints exactly one JSON object on stdout; logs go to
stderr. Exit status: 0 success, 1 ran but failed its goal or invalid input, 2 usage error."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

from aersom_twin import experiments

# Subcommands register here: name -> (add_arguments, handler). Handlers return the exit code.
Handler = Callable[[argparse.Namespace], int]


def _print_json(obj: object) -> None:
    sys.stdout.write(json.dumps(obj, indent=None, allow_nan=False) + "\n")
    sys.stdout.flush()


def _fail(message: str) -> int:
    sys.stderr.write(f"aersom-twin: {message}\n")
    return 1


def _cmd_experiment(args: argparse.Namespace) -> int:
    try:
        module = experiments.load(args.name)
    except KeyError as exc:
        return _fail(str(exc.args[0]))
    report = module.run(seed=args.seed)
    ok = getattr(module, "passed", lambda r: True)(report)
    if args.json:
        _print_json(report)
    else:
        print(module.render(report))
    return 0 if ok else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="aersom-twin", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("experiment", help="reproduce one of the paper's experiments on the twin")
    p.add_argument("name", help="one of: " + ", ".join(sorted(experiments.EXPERIMENTS)))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=_cmd_experiment)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except KeyboardInterrupt:
        return _fail("interrupted")


if __name__ == "__main__":
    raise SystemExit(main())
