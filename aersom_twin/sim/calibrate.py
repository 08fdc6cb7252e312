"""Calibration of the soft-arm chain against the paper, by running the bench tests on the twin.

``python -m aersom_twin.sim.calibrate [--rounds N]`` prints (stderr: progress; stdout: one JSON
object) the calibrated ``SimArmParams`` fields; they are then written into params.py with this
module as their source. Bounded: each round is 9 push tests + 4 load tests + a chamber test.

Method: each push force is dominated by one hinge stiffness (free-hanging: straight; axial 90:
in-plane at 90 deg; tangential 90: out-of-plane at 90 deg), so each is rescaled by the ratio
paper / twin (secant iteration). The hardening angles of the unjammed and jammed layers are
picked from a small grid to fit the two load droop differences; the chamber pull is rescaled so
one chamber at -60 kPa reaches the kinematic 145 mm in the unjammed arm.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, replace

from aersom_twin.params import SIM_ARM, SOFT_ARM, SimArmParams
from aersom_twin.sim.bench import LAYERS, chamber_contraction_test, load_test, push_test, with_layer

PAPER_FORCE_N = {
    "free_hanging": {"none": 0.511, "unjammed": 1.491, "jammed": 4.583},
    "axial_90": {"none": 1.373, "unjammed": 4.542, "jammed": 8.817},
    "tangential_90": {"none": 0.879, "unjammed": 6.063, "jammed": 11.671},
}
PAPER_DROOP_DIFF_MM = {"150g": 16.0, "350g": 20.0}
FIELD = {"free_hanging": "bend_straight_Nm_rad", "axial_90": "bend_in_plane_90_Nm_rad", "tangential_90": "bend_out_plane_90_Nm_rad"}


def force_20mm(state: str, layer: str, params: SimArmParams) -> float:
    return push_test(state, layer, params, max_mm=20, step_mm=5.0, settle_s=0.4)["force_n"][-1]


def droop_differences(params: SimArmParams) -> dict[str, float]:
    out = {}
    for key, m in (("150g", 0.15), ("350g", 0.35)):
        out[key] = load_test(m, False, params)["droop_mm"] - load_test(m, True, params)["droop_mm"]
    return out


def fit_forces(params: SimArmParams, iters: int = 3) -> SimArmParams:
    for it in range(iters):
        worst = 0.0
        for state in FIELD:
            for layer in LAYERS:
                f = force_20mm(state, layer, params)
                target = PAPER_FORCE_N[state][layer]
                worst = max(worst, abs(f / target - 1))
                k = getattr(getattr(params, layer), FIELD[state])
                params = with_layer(params, layer, **{FIELD[state]: k * target / max(f, 1e-3)})
        print(f"  force iteration {it}: worst error before update {100 * worst:.1f} %", file=sys.stderr)
        if worst < 0.02:
            break
    return params


def calibrate(rounds: int = 2) -> SimArmParams:
    params = SIM_ARM
    grid_u = (math.inf, 0.3, 0.2)
    grid_j = (math.inf, -0.08, -0.06, -0.05)
    for r in range(rounds):
        params = fit_forces(params)
        best = None
        for qu in grid_u:
            for qj in grid_j:
                p = with_layer(with_layer(params, "unjammed", hardening_rad=qu), "jammed", hardening_rad=qj)
                dd = droop_differences(p)
                err = max(abs(dd[k] / v - 1) for k, v in PAPER_DROOP_DIFF_MM.items())
                print(f"  round {r} q_u={qu} q_j={qj}: {dd} err {100 * err:.0f} %", file=sys.stderr)
                if best is None or err < best[0]:
                    best = (err, qu, qj)
        params = with_layer(with_layer(params, "unjammed", hardening_rad=best[1]), "jammed", hardening_rad=best[2])
    params = fit_forces(params)
    # chamber pull: one chamber at full vacuum -> kinematic minimum length
    target_dl = SOFT_ARM.chamber_length_max_m * 1000 - SOFT_ARM.chamber_length_min_m * 1000
    for _ in range(3):
        dl = SOFT_ARM.chamber_length_max_m * 1000 - chamber_contraction_test(params)["chamber_length_mm"][0]
        params = replace(params, chamber_force_max_n=params.chamber_force_max_n * target_dl / max(dl, 1e-3))
    return params


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    p = calibrate(args.rounds)
    out = {k: asdict(getattr(p, k)) for k in LAYERS}
    out["chamber_force_max_n"] = p.chamber_force_max_n
    sys.stdout.write(json.dumps(out, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
