"""Load capacity of the soft arm (fig_softPerformance(a)), reproduced on the twin.

The arm is a horizontal cantilever (rotary joint at 0, vehicle on the stand). Unloaded, it
settles under its own weight; for the jammed case the layer is jammed there; then 0, 150 or 350 g
hangs at the tip. Droop = tip below the straight arm's axis (in S0). The paper's height
difference (jammed vs unjammed) is 16 mm at 150 g and 20 mm at 350 g (within 25 %).
"""

from __future__ import annotations

from aersom_twin.experiments import render_rows
from aersom_twin.params import PAPER_ROBOT, RobotParams
from aersom_twin.sim.bench import load_test
from aersom_twin.sim.calibrate import PAPER_DROOP_DIFF_MM

TOLERANCE = 0.25  # within 25 %
MASSES_KG = {"0g": 0.0, "150g": 0.15, "350g": 0.35}


def run(seed: int = 0, robot: RobotParams = PAPER_ROBOT) -> dict:
    del seed  # deterministic
    droop = {"unjammed": {}, "jammed": {}}
    for key, m in MASSES_KG.items():
        for state in droop:
            droop[state][key] = round(load_test(m, state == "jammed", robot=robot)["droop_mm"], 2)
    diff = {k: round(droop["unjammed"][k] - droop["jammed"][k], 2) for k in ("150g", "350g")}
    return {
        "experiment": "load",
        "droop_difference_mm": diff,
        "paper": dict(PAPER_DROOP_DIFF_MM),
        "droop_mm": droop,
        "error_pct": {k: round(100 * (diff[k] / PAPER_DROOP_DIFF_MM[k] - 1), 1) for k in diff},
    }


def passed(report: dict) -> bool:
    return all(abs(e) <= 100 * TOLERANCE for e in report["error_pct"].values())


def render(report: dict) -> str:
    rows = [(f"droop difference {k} (mm)", f"{v:.0f}",
             f"{report['droop_difference_mm'][k]:.1f} ({report['error_pct'][k]:+.1f} %)")
            for k, v in report["paper"].items()]
    for state, d in report["droop_mm"].items():
        rows += [(f"droop {state} {k} (mm)", "-", f"{v:.1f}") for k, v in d.items()]
    return render_rows("Soft-arm load test (fig_softPerformance)", rows)
