"""Tip workspace of the soft arm (fig_forwardKin(c): 138 x 158 x 42 mm).

Samples every admissible chamber-length triple through the constant-curvature model and
reports the bounding box of the tip in S0: length along x_S0, width along y_S0, height along z_S0.
"""

from __future__ import annotations

from aersom_twin.arm import kinematic_workspace
from aersom_twin.experiments import render_rows
from aersom_twin.params import PAPER_WORKSPACE_MM, SOFT_ARM

TOLERANCE = 0.10  # issue 2: within 10 % on each axis


def run(seed: int = 0) -> dict:
    del seed  # deterministic grid
    ws = kinematic_workspace(SOFT_ARM, samples_per_chamber=41)
    twin = ws.report_mm()
    return {
        "experiment": "workspace",
        "model": "kinematic",
        **{k: round(v, 2) for k, v in twin.items()},
        "paper": dict(PAPER_WORKSPACE_MM),
        "chamber_radius_h_mm": SOFT_ARM.chamber_radius_h_m * 1000.0,
        "chamber_length_range_mm": [SOFT_ARM.chamber_length_min_m * 1000.0, SOFT_ARM.chamber_length_max_m * 1000.0],
    }


def passed(report: dict) -> bool:
    return all(abs(report[k] / v - 1.0) <= TOLERANCE for k, v in report["paper"].items())


def render(report: dict) -> str:
    rows = [
        (k, f"{v:.0f}", f"{report[k]:.1f} ({100 * (report[k] / v - 1):+.1f} %)") for k, v in report["paper"].items()
    ]
    return render_rows(f"Soft-arm tip workspace ({report['model']} model)", rows)
