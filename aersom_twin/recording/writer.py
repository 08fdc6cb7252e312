"""MCAP writing: ``RecordingWriter`` (JSON and protobuf channels, metadata, attachments, a chunk
flushed about once a second of wall time, always finished; the bytes are ``_mcap_file``'s) and
``McapRecorder``, the mission runner's sink that records a run (layout: docs/architecture.md).

Imports zstandard (through _mcap_file), msgspec, numpy, geometry, mission (rows, outcome) and recording
(foxglove, foxglove_pb, index, params_meta); never the sim (the runner hands over the model and its meshes).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import re
import shutil
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from aersom_twin.geometry import matrix_from_rpy, quat_from_matrix
from aersom_twin.mission.outcome import RunResult
from aersom_twin.mission.rows import SCHEMAS
from aersom_twin.recording import foxglove as fg
from aersom_twin.recording import foxglove_pb as pb
from aersom_twin.recording._mcap_file import McapFile
from aersom_twin.recording.index import update_index
from aersom_twin.recording.params_meta import params_json

log = logging.getLogger("aersom_twin.recording")

PROFILE = ""  # plain MCAP (JSON and protobuf channels): what Foxglove expects for well-known schemas
LIBRARY = "aersom-twin"
# msgspec: ~15x faster than json for float rows, same shortest round-trip float text (a non-finite
# float becomes null; the runner aborts a run before its state goes non-finite)
_dumps = msgspec.json.Encoder().encode


PART_SUFFIX = ".part"  # a recording being written (or left by a killed run): NAME.mcap.part
MIN_FREE_BYTES = 200 * 2**20  # a run needs about 1.2 MB per simulated second; refuse to start below this
FOXGLOVE_ENCODINGS = ("protobuf", "json")  # how McapRecorder writes the foxglove.* channels (json: before protobuf)
FOXGLOVE_TOPICS = (("foxglove.FrameTransforms", "/tf"), ("foxglove.SceneUpdate", "/scene"),
                   ("foxglove.PointCloud", "/cloud"), ("foxglove.PoseInFrame", "/target"))


class RecordingError(OSError):
    """A recording that cannot be started or written (no space, a name taken): one line."""


def recording_name(mission: str, when: datetime | None = None) -> str:
    """``<UTC timestamp>_<mission>.mcap`` (sortable; milliseconds keep parallel runs apart)."""
    when = when or datetime.now(UTC)
    stamp = when.strftime("%Y%m%dT%H%M%S") + f".{when.microsecond // 1000:03d}Z"
    safe = re.sub(r"[^A-Za-z0-9_\-]", "_", mission)
    return f"{stamp}_{safe}.mcap"


def part_path(path: Path) -> Path:
    return path.with_name(path.name + PART_SUFFIX)


def check_free_space(folder: Path, min_bytes: int | None = None) -> None:
    """RecordingError when ``folder`` (created if needed) has less than ``min_bytes`` free
    (default ``MIN_FREE_BYTES``)."""
    min_bytes = MIN_FREE_BYTES if min_bytes is None else min_bytes
    folder.mkdir(parents=True, exist_ok=True)
    free = shutil.disk_usage(folder).free
    if free < min_bytes:
        raise RecordingError(f"{folder}: only {free / 2**20:.0f} MB free, below the {min_bytes / 2**20:.0f} MB "
                             "a recorded run needs (free some space or record elsewhere with --out)")


def _open_exclusive(path: Path):
    """``path``'s ``.part`` opened for writing, created exclusively and locked (a recovery skips a
    locked file: its run is alive). A name already taken, finished or not, gets ``-1``, ``-2``..."""
    stem = path.name[: -len(".mcap")] if path.name.endswith(".mcap") else path.name
    for k in range(1000):
        final = path if k == 0 else path.with_name(f"{stem}-{k}.mcap")
        if final.exists():
            continue
        try:
            f = open(part_path(final), "xb")  # noqa: SIM115 - closed in finish()
        except FileExistsError:
            continue
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        return final, f
    raise RecordingError(f"{path}: no free name for the recording (1000 taken)")


class RecordingWriter:
    """One MCAP file. ``start_ns``: Unix-epoch ns of sim time 0 (log time = start + sim time).

    JSON channels carry a JSON Schema, protobuf channels the FileDescriptorSet of their message;
    ``flush_interval_s`` of wall time closes a chunk and writes it out so that a killed process
    leaves everything up to about that long ago readable. ``compression``: "zstd" or "none".
    """

    def __init__(self, path: str | Path, *, start_ns: int, flush_interval_s: float = 1.0,
                 compression: str = "zstd", chunk_size: int = 4 * 1024 * 1024):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.start_ns = int(start_ns)
        # written as NAME.mcap.part and renamed on finish: a NAME.mcap is always a finished file
        self.path, self._file = _open_exclusive(Path(path))
        try:
            self._w = McapFile(self._file, profile=PROFILE, library=LIBRARY, chunk_size=chunk_size,
                               compression=compression)
        except BaseException:
            self._file.close()
            self.part_path.unlink(missing_ok=True)
            raise
        self._channels: dict[str, int] = {}
        self._encoders: dict[str, Any] = {}  # topic -> dict to bytes
        self._flush_interval_s = flush_interval_s
        self._last_flush = time.monotonic()
        self.finished = False
        self.n_messages = 0

    def add_channel(self, topic: str, schema_name: str, schema: dict) -> int:
        """A JSON channel with its JSON Schema."""
        sid = self._w.register_schema(schema_name, "jsonschema", json.dumps(schema, separators=(",", ":")).encode())
        cid = self._w.register_channel(topic, "json", sid)
        self._channels[topic] = cid
        self._encoders[topic] = _dumps
        return cid

    def add_protobuf_channel(self, topic: str, schema_name: str) -> int:
        """A protobuf channel of the Foxglove well-known message ``schema_name`` (``foxglove.NAME``),
        its schema the message's FileDescriptorSet; ``write`` takes the message's JSON view (a
        ``foxglove`` builder's dict) or its encoded bytes."""
        sid = self._w.register_schema(schema_name, "protobuf", pb.file_descriptor_set(schema_name))
        cid = self._w.register_channel(topic, "protobuf", sid)
        self._channels[topic] = cid
        self._encoders[topic] = lambda d: pb.encode(schema_name, d)
        return cid

    def log_time_ns(self, t_s: float) -> int:
        return self.start_ns + int(round(t_s * 1e9))

    def write(self, topic: str, t_s: float, msg: dict | bytes) -> None:
        """Append one message at sim time ``t_s``: a dict encoded as the channel's encoding says,
        or bytes already encoded so."""
        ns = self.log_time_ns(t_s)
        data = msg if isinstance(msg, bytes) else self._encoders[topic](msg)
        self._w.add_message(self._channels[topic], ns, data)
        self.n_messages += 1

    def write_many(self, t_s: float, items: list[tuple[str, dict]]) -> None:
        """Several messages of JSON channels at the same sim time (one tick's rows)."""
        ch = self._channels
        self._w.add_messages(self.start_ns + int(round(t_s * 1e9)), [(ch[topic], _dumps(msg)) for topic, msg in items])
        self.n_messages += len(items)

    def maybe_flush(self) -> None:
        now = time.monotonic()
        if now - self._last_flush >= self._flush_interval_s:
            self._w.flush()
            self._last_flush = now

    def flush(self) -> None:
        self._w.flush()
        self._last_flush = time.monotonic()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._w.add_metadata(name, {k: str(v) for k, v in data.items()})

    def add_attachment(self, name: str, media_type: str, data: bytes, t_s: float = 0.0) -> None:
        ns = self.log_time_ns(t_s)
        self._w.add_attachment(ns, ns, name, media_type, data)

    @property
    def part_path(self) -> Path:
        return part_path(self.path)

    def finish(self) -> None:
        """Write the summary, fsync, close and rename ``.part`` to the final name (idempotent).
        If writing the summary fails (a full disk) the ``.part`` stays for ``recover_recordings``."""
        if self.finished:
            return
        self.finished = True
        try:
            self._w.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            os.replace(self.part_path, self.path)
            _fsync_dir(self.path.parent)
        finally:
            self._file.close()


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class McapRecorder:
    """Mission-runner sink that writes one MCAP file per run.

    Channels: ``/tf`` foxglove.FrameTransforms (every body, ``rows.TF_EVERY`` ticks), ``/scene``
    foxglove.SceneUpdate (robot geometry once, scene objects, contact targets), ``/cloud``
    foxglove.PointCloud (scene cloud), ``/target`` foxglove.PoseInFrame (contact targets), in
    ``foxglove_encoding`` (protobuf; "json": as recordings were written before), and the JSON
    channels of ``mission.rows.SCHEMAS``. Metadata ``aersom.run`` (mission, seed, start),
    ``aersom.params`` (the run's ``RobotParams``, ``params_meta``), ``aersom.result``; attachments:
    the mission YAML and the MuJoCo model.
    """

    def __init__(self, out_dir: str | Path = "recordings", *, path: str | Path | None = None,
                 flush_interval_s: float = 1.0, compression: str = "zstd", index: bool = True,
                 foxglove_encoding: str = "protobuf"):
        if foxglove_encoding not in FOXGLOVE_ENCODINGS:
            raise ValueError(f"foxglove_encoding {foxglove_encoding!r}: one of {', '.join(FOXGLOVE_ENCODINGS)}")
        self.foxglove_encoding = foxglove_encoding
        self._tf = pb.FrameTransformsEncoder() if foxglove_encoding == "protobuf" else None
        self.out_dir = Path(out_dir)
        self._path = Path(path) if path is not None else None
        self._flush_interval_s = flush_interval_s
        self._compression = compression
        self._index = index
        self.writer: RecordingWriter | None = None
        self.path: Path | None = None
        self.error: str | None = None  # why writing stopped (a full disk), if it did
        self._run: Any = None

    # -- sink protocol (aersom_twin.mission.sinks.RunSink) ---------------------------------------

    def on_start(self, run) -> None:
        lm = run.loaded
        started = datetime.fromtimestamp(run.start_ns / 1e9, tz=UTC)
        wanted = self._path or self.out_dir / recording_name(lm.mission.mission, started)
        check_free_space(wanted.parent)
        w = self.writer = RecordingWriter(wanted, start_ns=run.start_ns, flush_interval_s=self._flush_interval_s,
                                          compression=self._compression)
        self.path = w.path  # the name actually taken (a name in use gets a -1 suffix)
        self._run = run
        for name, topic in FOXGLOVE_TOPICS:
            if self._tf is not None:
                w.add_protobuf_channel(topic, name)
            else:
                w.add_channel(topic, name, fg.SCHEMAS[name])
        for topic, (name, schema) in SCHEMAS.items():
            w.add_channel(topic, name, schema)
        w.add_metadata("aersom.run", {
            "mission": lm.mission.mission, "mission_file": lm.path, "seed": run.seed,
            "start_utc": started.isoformat(), "start_ns": run.start_ns, "realtime": run.realtime,
            "format": "aersom-twin recording 1",
        })
        w.add_metadata("aersom.params", {"json": params_json(run.robot)})
        w.add_attachment("mission.yaml", "application/yaml", lm.text.encode())
        xml = run.model_xml()
        if xml:
            w.add_attachment("model.xml", "application/xml", xml.encode())
        self._write_scene(run)
        w.flush()  # the header, schemas and scene reach the disk at once

    def _write_scene(self, run) -> None:
        w = self.writer
        assert w is not None
        ns = w.log_time_ns(0.0)
        entities = []
        bodies = set()
        for body, geom, verts, faces, rgba in run.body_meshes():
            bodies.add(body)
            entities.append(fg.mesh_entity(ns, f"{body}/{geom}", body, verts, faces, rgba))
        for obj in run.loaded.mission.scene.objects:
            if f"scene_{obj.name}" in bodies:
                continue  # the twin built it: drawn with its geometry above
            q = quat_from_matrix(matrix_from_rpy(*np.radians(obj.rpy_deg)))
            entities.append(fg.primitive_entity(ns, f"scene/{obj.name}", obj.shape, obj.size_m, obj.position_m, q,
                                                obj.rgba))
        surf = run.scene_surface_mesh()
        if surf is not None:
            entities.append(fg.mesh_entity(ns, "scene/surface", fg.ROOT_FRAME, surf[0], surf[1], (0.3, 0.6, 0.9, 0.8)))
        for i, (p, n) in enumerate(run.contact_targets()):
            entities.append(fg.arrow_entity(ns, f"target/{i}", p, n, 0.1, (1.0, 0.3, 0.1, 1.0)))
        w.write("/scene", 0.0, fg.scene_update(entities))
        cloud = run.scene_cloud()
        if cloud is not None:
            w.write("/cloud", 0.0, fg.point_cloud(ns, cloud))
        for p, n in run.contact_targets():
            w.write("/target", 0.0, fg.pose_in_frame(ns, p, _quat_z_to(n)))

    def _write_failed(self, exc: OSError) -> None:
        """A full disk (or a vanished folder) mid-run: stop writing, abort the run with the reason."""
        if self.error is None:
            self.error = f"recording {self.path}: {exc.strerror or type(exc).__name__}"
            self._run.abort(self.error)

    def on_record(self, topic: str, t_s: float, row: dict) -> None:
        if self.error is None:
            try:
                self.writer.write(topic, t_s, row)  # type: ignore[union-attr]
            except OSError as exc:
                self._write_failed(exc)

    def on_rows(self, t_s: float, items: list[tuple[str, dict]]) -> None:
        if self.error is None:
            try:
                self.writer.write_many(t_s, items)  # type: ignore[union-attr]
            except OSError as exc:
                self._write_failed(exc)

    def on_poses(self, t_s: float, poses) -> None:
        w = self.writer
        if self.error is None:
            try:
                ns = w.log_time_ns(t_s)  # type: ignore[union-attr]
                msg = fg.frame_transforms(ns, poses) if self._tf is None else self._tf.encode(ns, poses)
                w.write("/tf", t_s, msg)  # type: ignore[union-attr]
            except OSError as exc:
                self._write_failed(exc)

    def on_tick(self, t_s: float) -> None:
        if self.error is None:
            try:
                self.writer.maybe_flush()  # type: ignore[union-attr]
            except OSError as exc:
                self._write_failed(exc)

    def on_finish(self, run, result: RunResult) -> None:
        w = self.writer
        if w is None or w.finished:
            return
        try:
            w.add_metadata("aersom.result", {
                "status": result.status, "reason": result.reason, "sim_time_s": repr(result.sim_time_s),
                "wall_time_s": repr(result.wall_time_s),
                "metrics": json.dumps(result.metrics.as_json(), allow_nan=False),
                "physics_warnings": json.dumps(result.physics_warnings),
            })
            w.finish()
        except OSError as exc:  # the .part stays; recover_recordings finishes it once there is room
            w.finished = True
            with contextlib.suppress(OSError):
                w._file.close()
            self.error = self.error or f"recording {w.part_path}: {exc.strerror or type(exc).__name__}"
            log.error("%s: the run's recording is left unfinished (recover it with `aersom-twin recordings "
                      "--recover`)", self.error)
            return
        if self._index:
            try:
                update_index(self.path.parent, self.path)  # type: ignore[union-attr]
            except OSError:
                pass


def _quat_z_to(n: Any):
    """wxyz quaternion turning +z onto the unit vector ``n`` (a target pose's normal)."""
    d = np.asarray(n, dtype=float)
    d = d / max(np.linalg.norm(d), 1e-12)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -1.0 + 1e-9:
        return np.array([0.0, 1.0, 0.0, 0.0])
    q = np.array([1.0 + c, *np.cross(z, d)])
    return q / np.linalg.norm(q)


__all__ = ["FOXGLOVE_ENCODINGS", "FOXGLOVE_TOPICS", "McapRecorder", "RecordingWriter", "recording_name"]
