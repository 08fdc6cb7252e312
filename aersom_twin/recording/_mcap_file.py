"""An MCAP writer (format: https://mcap.dev/spec) for the twin's recordings, built for a stream of
many small messages: the record types ``mcap.writer.Writer`` writes, laid out as below (mcap's writer
puts schemas and channels inside chunks and adds a data-section CRC; here they precede the chunks and
the data end's CRC is 0, "not computed"). A message is one ``struct.pack`` into the open chunk (mcap's
writer makes a record object and five buffer writes per message: about 6 us, a fifth of a recorded
run's cost), chunks are compressed with zstd at level 1 (mcap's level 3 cost twice the CPU, and its
robust_flight file came out 7 % larger, its chunks cut differently) and a chunk is written, and handed
to the OS, when ``flush`` is called or it passes ``chunk_size``.

Layout: magic, header; schema and channel records in the data section when registered (a reader of
an unfinished file meets them before any message of theirs); chunks, each followed by its message
indexes; metadata and attachments in the data section; on ``finish`` the data end, the summary
(schemas, channels, statistics, chunk / attachment / metadata indexes), its offsets and the footer.
"""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

import zstandard

MAGIC = b"\x89MCAP0\r\n"
(OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX,
 OP_ATTACHMENT, OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET,
 OP_DATA_END) = range(1, 16)
ZSTD_LEVEL = 1

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log time, publish time
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


def _string(s: str) -> bytes:
    b = s.encode()
    return _U32.pack(len(b)) + b


def _prefixed(b: bytes) -> bytes:
    return _U32.pack(len(b)) + b


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _map(pairs: bytes) -> bytes:
    return _U32.pack(len(pairs)) + pairs


class McapFile:
    """One MCAP file being written to ``stream`` (positioned at its start). Ids are given in
    registration order from 1 (0 is "no schema")."""

    def __init__(self, stream: BinaryIO, *, profile: str, library: str, chunk_size: int = 4 * 1024 * 1024,
                 compression: str = "zstd"):
        if compression not in ("zstd", "none"):
            raise ValueError(f"compression {compression!r}: zstd or none")
        self._out = stream
        self._pos = 0
        self._chunk_size = chunk_size
        self._compress = zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress if compression == "zstd" else None
        self._compression = "zstd" if compression == "zstd" else ""
        self._schemas: list[bytes] = []  # record bodies, for the summary
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._attachment_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._channel_counts: dict[int, int] = {}
        self._message_count = 0
        self._t0: int | None = None
        self._t1 = 0
        self._new_chunk()
        self._emit(MAGIC)
        self._emit(_record(OP_HEADER, _string(profile) + _string(library)))
        self.finished = False

    # -- writing -----------------------------------------------------------------------------------
    def _emit(self, data: bytes) -> None:
        self._out.write(data)
        self._pos += len(data)

    def _new_chunk(self) -> None:
        self._chunk = bytearray()
        self._index: dict[int, list[int]] = {}  # channel -> flat [log time, offset, ...]
        self._chunk_t0: int | None = None
        self._chunk_t1 = 0

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        body = _U16.pack(sid) + _string(name) + _string(encoding) + _prefixed(data)
        self._schemas.append(body)
        self._emit(_record(OP_SCHEMA, body))
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        cid = len(self._channels) + 1
        pairs = b"".join(_string(k) + _string(v) for k, v in (metadata or {}).items())
        body = _U16.pack(cid) + _U16.pack(schema_id) + _string(topic) + _string(message_encoding) + _map(pairs)
        self._channels.append(body)
        self._channel_counts[cid] = 0
        self._emit(_record(OP_CHANNEL, body))
        return cid

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int | None = None) -> None:
        self.add_messages(log_time, ((channel_id, data),), publish_time)

    def add_messages(self, log_time: int, items, publish_time: int | None = None) -> None:
        """Messages ``items`` ((channel id, data), ...) all at ``log_time`` (ns), in order."""
        pub = log_time if publish_time is None else publish_time
        chunk, index, counts, head = self._chunk, self._index, self._channel_counts, _MESSAGE_HEAD.pack
        n = 0
        for cid, data in items:
            at = index.get(cid)
            if at is None:
                at = index[cid] = []
            at += (log_time, len(chunk))
            chunk += head(OP_MESSAGE, 22 + len(data), cid, 0, log_time, pub)
            chunk += data
            counts[cid] += 1
            n += 1
        if n == 0:
            return
        self._message_count += n
        if self._chunk_t0 is None or log_time < self._chunk_t0:
            self._chunk_t0 = log_time
        self._chunk_t1 = max(self._chunk_t1, log_time)
        if len(chunk) >= self._chunk_size:
            self.flush()

    def flush(self) -> None:
        """Write the open chunk (if it holds a message) and its message indexes."""
        if self._chunk_t0 is None:
            return
        raw = bytes(self._chunk)
        data = self._compress(raw) if self._compress is not None else raw
        t0, t1 = self._chunk_t0, self._chunk_t1
        self._t0 = t0 if self._t0 is None else min(self._t0, t0)
        self._t1 = max(self._t1, t1)
        body = (_U64.pack(t0) + _U64.pack(t1) + _U64.pack(len(raw)) + _U32.pack(zlib.crc32(raw))
                + _string(self._compression) + _U64.pack(len(data)) + data)
        chunk_start = self._pos
        self._emit(_record(OP_CHUNK, body))
        chunk_length = self._pos - chunk_start
        index_start = self._pos
        offsets = b""
        parts = []
        for cid in sorted(self._index):
            flat = self._index[cid]
            offsets += _U16.pack(cid) + _U64.pack(index_start + sum(len(p) for p in parts))
            entries = struct.pack(f"<{len(flat)}Q", *flat)
            parts.append(_record(OP_MESSAGE_INDEX, _U16.pack(cid) + _U32.pack(len(entries)) + entries))
        self._emit(b"".join(parts))
        self._chunk_indexes.append(
            _U64.pack(t0) + _U64.pack(t1) + _U64.pack(chunk_start) + _U64.pack(chunk_length) + _map(offsets)
            + _U64.pack(self._pos - index_start) + _string(self._compression) + _U64.pack(len(data))
            + _U64.pack(len(raw)))
        self._new_chunk()
        self._out.flush()  # to the OS: a process killed after this leaves the chunk readable

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        pairs = b"".join(_string(k) + _string(v) for k, v in data.items())
        record = _record(OP_METADATA, _string(name) + _map(pairs))
        self._metadata_indexes.append(_U64.pack(self._pos) + _U64.pack(len(record)) + _string(name))
        self._emit(record)

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str, data: bytes) -> None:
        fields = _U64.pack(log_time) + _U64.pack(create_time) + _string(name) + _string(media_type) + _U64.pack(
            len(data)) + data
        record = _record(OP_ATTACHMENT, fields + _U32.pack(zlib.crc32(fields)))
        self._attachment_indexes.append(_U64.pack(self._pos) + _U64.pack(len(record)) + _U64.pack(log_time)
                                        + _U64.pack(create_time) + _U64.pack(len(data)) + _string(name)
                                        + _string(media_type))
        self._emit(record)

    def finish(self) -> None:
        """The last chunk, the data end, the summary and the footer."""
        if self.finished:
            return
        self.finished = True
        self.flush()
        self._emit(_record(OP_DATA_END, _U32.pack(0)))  # 0: no data-section CRC
        summary_start = self._pos
        groups = []
        counts = b"".join(_U16.pack(c) + _U64.pack(n) for c, n in self._channel_counts.items())
        statistics = (_U64.pack(self._message_count) + _U16.pack(len(self._schemas)) + _U32.pack(len(self._channels))
                      + _U32.pack(len(self._attachment_indexes)) + _U32.pack(len(self._metadata_indexes))
                      + _U32.pack(len(self._chunk_indexes)) + _U64.pack(self._t0 or 0) + _U64.pack(self._t1)
                      + _map(counts))
        summary = bytearray()
        for op, bodies in ((OP_SCHEMA, self._schemas), (OP_CHANNEL, self._channels), (OP_STATISTICS, [statistics]),
                           (OP_CHUNK_INDEX, self._chunk_indexes), (OP_ATTACHMENT_INDEX, self._attachment_indexes),
                           (OP_METADATA_INDEX, self._metadata_indexes)):
            if not bodies:
                continue
            start = summary_start + len(summary)
            for b in bodies:
                summary += _record(op, b)
            groups.append((op, start, summary_start + len(summary) - start))
        offsets_start = summary_start + len(summary)
        for op, start, length in groups:
            summary += _record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, start, length))
        footer_head = struct.pack("<BQ", OP_FOOTER, 20) + _U64.pack(summary_start) + _U64.pack(offsets_start)
        summary += footer_head
        crc = zlib.crc32(bytes(summary))
        self._emit(bytes(summary) + _U32.pack(crc) + MAGIC)


__all__ = ["McapFile", "ZSTD_LEVEL"]
