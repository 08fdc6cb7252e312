"""The paper's experiments reproduced on the twin, one module each.

Each module named in ``EXPERIMENTS`` defines ``run(seed: int) -> dict`` (a JSON-able report
with the keys its docstring names, including ``"experiment"``; most also take ``robot:
RobotParams``, default the paper's) and ``render(report: dict) -> str`` (a short human table,
paper beside twin). ``passed(report) -> bool`` is optional: when present and false,
``aersom-twin experiment`` exits 1.
"""

from __future__ import annotations

import importlib
from types import ModuleType

EXPERIMENTS: dict[str, str] = {
    "workspace": "aersom_twin.experiments.workspace",
    "robust-flight": "aersom_twin.experiments.robust_flight",
    "hysteresis": "aersom_twin.experiments.hysteresis",
    "arm-ablation": "aersom_twin.experiments.arm_ablation",
    "arm-dynamic": "aersom_twin.experiments.arm_dynamic",
    "stiffness": "aersom_twin.experiments.stiffness",
    "load": "aersom_twin.experiments.load_capacity",  # not .load: importing it would shadow load() here
    "wind": "aersom_twin.experiments.wind",  # the twin in air: station keeping in wind, ground effect
    "paper": "aersom_twin.experiments.paper",  # all of the above + the manipulation missions, side by side
}


def load(name: str) -> ModuleType:
    if name not in EXPERIMENTS:
        raise KeyError(f"unknown experiment {name!r}; known: {', '.join(sorted(EXPERIMENTS))}")
    return importlib.import_module(EXPERIMENTS[name])


def render_rows(title: str, rows: list[tuple[str, str, str]],
                header: tuple[str, str, str] = ("quantity", "paper", "twin")) -> str:
    """A plain fixed-width table: one row per (quantity, paper, twin)."""
    w0 = max(len(header[0]), *(len(r[0]) for r in rows))
    w1 = max(len(header[1]), *(len(r[1]) for r in rows))
    lines = [title, f"  {header[0]:<{w0}}  {header[1]:>{w1}}  {header[2]}"]
    lines += [f"  {a:<{w0}}  {b:>{w1}}  {c}" for a, b, c in rows]
    return "\n".join(lines)


__all__ = ["EXPERIMENTS", "load", "render_rows"]
