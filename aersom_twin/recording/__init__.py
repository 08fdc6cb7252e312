"""MCAP recordings of runs: the writer and the runner sink (``writer``), Foxglove well-known
message builders and their official JSON Schemas (``foxglove``), their protobuf encoding and
decoding (``foxglove_pb``: the recorder's default for the ``foxglove.*`` channels), the robot's parameters as
recording metadata (``params_meta``), the reader with its streaming fallback, the
recorded-state-at-time API and the recorded outcome (``reader.Recording``), replay with metric
recomputation (``replay``) and the recordings index (``index``). CLI: ``aersom-twin run``,
``aersom-twin replay``, ``aersom-twin recordings``.

Imports mcap, msgspec, numpy, params, interfaces, geometry and mission (and, inside functions,
foxglove_schemas_protobuf and google.protobuf); never the sim directly
(``replay.run_mission`` goes through the mission runner).
"""

from aersom_twin._lazy import lazy_exports

_EXPORTS = {  # submodule -> the names it defines, imported on first use
    "index": ("RecordingEntry", "list_recordings", "recording_entries", "update_index"),
    "reader": ("Recording",),
    "writer": ("McapRecorder", "RecordingWriter"),
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

__all__ = ["McapRecorder", "Recording", "RecordingEntry", "RecordingWriter", "list_recordings", "recording_entries",
           "update_index"]
