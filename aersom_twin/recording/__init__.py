"""MCAP recordings of runs: the writer and the runner sink (``writer``), Foxglove well-known
message builders and their official JSON Schemas (``foxglove``), the reader with its streaming
fallback and the recorded-state-at-time API (``reader.Recording``), replay with metric
recomputation (``replay``) and the recordings index (``index``). CLI: ``aersom-twin run``,
``aersom-twin replay``, ``aersom-twin recordings``.

Imports mcap, numpy, interfaces, geometry and mission; never mujoco directly.
"""

from aersom_twin.recording.index import list_recordings, update_index
from aersom_twin.recording.reader import Recording
from aersom_twin.recording.writer import McapRecorder, RecordingWriter

__all__ = ["McapRecorder", "Recording", "RecordingWriter", "list_recordings", "update_index"]
