"""Missions: the strict YAML mission format (``format``: frozen dataclasses, validation, JSON
Schema), phase primitives (``phases``), the runner (``runner.MissionRunner``), the recorded rows
(``rows``) and metrics computed from them (``metrics``). CLI: ``aersom-twin validate``.

Imports geometry, arm, params, interfaces, control and sim; never recording or dashboard
(recorders are passed to the runner as sinks).
"""

from aersom_twin.mission._spec import MissionError
from aersom_twin.mission.format import LoadedMission, Mission, load_mission, load_mission_text, mission_json_schema

__all__ = ["LoadedMission", "Mission", "MissionError", "load_mission", "load_mission_text", "mission_json_schema"]
