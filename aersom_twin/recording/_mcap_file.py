"""An MCAP writer (format: https://mcap.dev/spec) for the twin's recordings, built for a stream of
many small messages. Every record but two is ``mcap.records``' own (its ``write``): the header, schemas,
channels, chunks, metadata, attachments and the summary. The two that come per message are packed
here: a message is one ``struct.pack`` into the open chunk (mcap's writer makes a ``Message`` and five
buffer writes per message: about 6 us, a fifth of a recorded run's cost), and a chunk's message
indexes one pack per channel. Chunks are compressed with zstd at level 1 (mcap's writer: level 3,
twice the CPU; its robust_flight file came out 7 % larger, its chunks cut differently) and a chunk is
written, and handed to the OS, when ``flush`` is called or it passes ``chunk_size``.

Layout: magic, header; schema and channel records in the data section when registered (a reader of
an unfinished file meets them before any message of theirs; mcap's writer puts them inside chunks);
chunks, each followed by its message indexes; metadata and attachments in the data section; on
``finish`` the data end (CRC 0: not computed), the summary (schemas, channels, statistics, chunk /
attachment / metadata indexes), its offsets and the footer.
"""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
ZSTD_LEVEL = 1

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log time, publish time
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, entries' byte length


def _record_bytes(record: McapRecord) -> bytes:
    b = RecordBuilder()
    record.write(b)
    return b.end()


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
        self._schemas: list[Schema] = []  # for the summary
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._channel_counts: dict[int, int] = {}
        self._message_count = 0
        self._t0: int | None = None
        self._t1 = 0
        self._new_chunk()
        self._emit(MAGIC)
        self._emit(_record_bytes(Header(profile=profile, library=library)))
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
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._emit(_record_bytes(schema))
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        channel = Channel(id=len(self._channels) + 1, schema_id=schema_id, topic=topic,
                          message_encoding=message_encoding, metadata=dict(metadata or {}))
        self._channels.append(channel)
        self._channel_counts[channel.id] = 0
        self._emit(_record_bytes(channel))
        return channel.id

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
            chunk += head(Opcode.MESSAGE, 22 + len(data), cid, 0, log_time, pub)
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
        """Write the open chunk (if it holds a message) and its message indexes, and hand them to the OS."""
        if self._chunk_t0 is None:
            return
        raw = bytes(self._chunk)
        data = self._compress(raw) if self._compress is not None else raw
        t0, t1 = self._chunk_t0, self._chunk_t1
        self._t0 = t0 if self._t0 is None else min(self._t0, t0)
        self._t1 = max(self._t1, t1)
        chunk_start = self._pos
        self._emit(_record_bytes(Chunk(message_start_time=t0, message_end_time=t1, uncompressed_size=len(raw),
                                       uncompressed_crc=zlib.crc32(raw), compression=self._compression, data=data)))
        chunk_length = self._pos - chunk_start
        index_start, offsets = self._pos, {}
        for cid in sorted(self._index):
            flat = self._index[cid]
            offsets[cid] = self._pos
            entries = struct.pack(f"<{len(flat)}Q", *flat)
            self._emit(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(entries), cid, len(entries)) + entries)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=t0, message_end_time=t1, chunk_start_offset=chunk_start, chunk_length=chunk_length,
            message_index_offsets=offsets, message_index_length=self._pos - index_start,
            compression=self._compression, compressed_size=len(data), uncompressed_size=len(raw)))
        self._new_chunk()
        self._out.flush()  # to the OS: a process killed after this leaves the chunk readable

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        record = _record_bytes(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=self._pos, length=len(record), name=name))
        self._emit(record)

    def add_attachment(self, create_time: int, log_time: int, name: str, media_type: str, data: bytes) -> None:
        record = _record_bytes(Attachment(create_time=create_time, log_time=log_time, name=name,
                                          media_type=media_type, data=data))
        self._attachment_indexes.append(AttachmentIndex(
            offset=self._pos, length=len(record), log_time=log_time, create_time=create_time, data_size=len(data),
            name=name, media_type=media_type))
        self._emit(record)

    def finish(self) -> None:
        """The last chunk, the data end, the summary and the footer."""
        if self.finished:
            return
        self.finished = True
        self.flush()
        self._emit(_record_bytes(DataEnd(data_section_crc=0)))  # 0: no data-section CRC
        summary_start = self._pos
        statistics = Statistics(
            message_count=self._message_count, schema_count=len(self._schemas), channel_count=len(self._channels),
            attachment_count=len(self._attachment_indexes), metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes), message_start_time=self._t0 or 0, message_end_time=self._t1,
            channel_message_counts=dict(self._channel_counts))
        summary = bytearray()
        offsets = []
        for op, records in ((Opcode.SCHEMA, self._schemas), (Opcode.CHANNEL, self._channels),
                            (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, self._chunk_indexes),
                            (Opcode.ATTACHMENT_INDEX, self._attachment_indexes),
                            (Opcode.METADATA_INDEX, self._metadata_indexes)):
            if records:
                start = summary_start + len(summary)
                summary += b"".join(_record_bytes(r) for r in records)
                offsets.append(SummaryOffset(group_opcode=op, group_start=start,
                                             group_length=summary_start + len(summary) - start))
        offsets_start = summary_start + len(summary)
        summary += b"".join(_record_bytes(o) for o in offsets)
        # the footer's CRC covers the summary up to and including summary_offset_start
        summary += _record_bytes(Footer(summary_start=summary_start, summary_offset_start=offsets_start,
                                        summary_crc=0))[:-4]
        self._emit(bytes(summary) + struct.pack("<I", zlib.crc32(summary)) + MAGIC)


__all__ = ["McapFile", "ZSTD_LEVEL"]
