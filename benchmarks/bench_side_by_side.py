"""Before and after on one machine: the robust-flight costs of another checkout against this one.

    git worktree add /tmp/before COMMIT
    python benchmarks/bench_side_by_side.py --before /tmp/before [--rounds 3]

Each round runs both checkouts in fresh processes (their own ``aersom_twin`` first on the path, this
virtual environment's packages), one after the other, so load that changes over minutes falls on
both; the best of the rounds is reported (a busy machine slows runs, never speeds them up). Figures:
``flight_controller_us`` (CPU per update), the robust_flight mission's real-time factor and process
CPU without and with recording, and ``experiment robust-flight``'s CPU real-time factor. Prints one
JSON object per run on stderr and the best of each side on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

PROBE = r"""
import json
from aersom_twin.control.flight import flight_controller_us
from aersom_twin.experiments import robust_flight
from aersom_twin.recording.bench import realtime_factors

rtf = realtime_factors(repeats=1)  # the robust_flight mission without and with recording
out = {"flight_controller_us": flight_controller_us(),
       "mission_rtf_no_recording": rtf["twin_realtime_factor"], "mission_cpu_s_no_recording": rtf["cpu_time_s"],
       "mission_rtf_recording": rtf["twin_realtime_factor_recording"],
       "mission_cpu_s_recording": rtf["cpu_time_recording_s"],
       "experiment_rtf_cpu": robust_flight.run(seed=0, workers=1)["realtime_factor_cpu"]}
print(json.dumps(out))
"""

def probe(checkout: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    done = subprocess.run([sys.executable, "-c", PROBE], cwd=checkout, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"bench_side_by_side: {checkout}: the probe failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def best(runs: list[dict]) -> dict:
    """Per figure: the highest rate or the lowest cost over the rounds."""
    return {k: (max if "rtf" in k else min)(r[k] for r in runs) for k in runs[0]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", type=Path, required=True, help="a checkout of the commit to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    if not (args.before / "aersom_twin").is_dir():
        ap.error(f"--before {args.before}: no aersom_twin package there")
    sides = {"before": args.before.resolve(), "after": HERE}
    runs: dict[str, list[dict]] = {k: [] for k in sides}
    for _ in range(max(1, args.rounds)):
        for name, path in sides.items():
            runs[name].append(probe(path))
            print(json.dumps({name: runs[name][-1]}), file=sys.stderr, flush=True)
    print(json.dumps({name: best(r) for name, r in runs.items()}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
