"""The dashboard's GUI panels, one module each; ``TABS`` is their order in the tab group:
(title, icon, factory(dashboard) -> panel). Status sits above the tabs."""

from __future__ import annotations

from aersom_twin.dashboard.panels import manual, plots, status

TABS: list = [
    ("Manual", "hand-grab", manual.ManualPanel),
    ("Plots", "chart-line", plots.PlotsPanel),
]

__all__ = ["TABS", "manual", "plots", "status"]
