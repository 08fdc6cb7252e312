"""The dashboard's GUI panels, one module each; ``TABS`` is their order in the tab group:
(title, icon, factory(dashboard) -> panel). Status sits above the tabs."""

from __future__ import annotations

from aersom_twin.dashboard.panels import contacts, manual, missions, perception, plots, recordings, status

TABS: list = [
    ("Mission", "rocket", missions.MissionPanel),
    ("Manual", "hand-grab", manual.ManualPanel),
    ("Perception", "cloud", perception.PerceptionPanel),
    ("Contacts", "target", contacts.ContactsPanel),
    ("Plots", "chart-line", plots.PlotsPanel),
    ("Recordings", "video", recordings.RecordingsPanel),
]

__all__ = ["TABS", "contacts", "manual", "missions", "perception", "plots", "recordings", "status"]
