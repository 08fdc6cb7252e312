"""The twin's own MCAP writer (recording/_mcap_file.py) against the reference implementation's readers:
every record it writes reads back through mcap's seeking reader (summary, chunk and message indexes,
CRCs validated) and its streaming reader, equal to what was written, and against what mcap's own
writer makes of the same input."""

from __future__ import annotations

import io
import struct
import zlib

import pytest
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from aersom_twin.recording._mcap_file import McapFile

CHANNELS = (("/a", "json", "A"), ("/b", "protobuf", "B"), ("/c", "json", "A"))


def _messages(n: int):
    """(channel index, log time ns, bytes): three channels interleaved, ticks sharing a time, sizes varied."""
    out = []
    for k in range(n):
        t = 1_000_000_000 + 5_000_000 * (k // 3)
        out.append((k % 3, t, (f"{{\"k\": {k}}}" + "x" * (k % 97)).encode()))
    return out


def streamed(data: bytes) -> list[bytes]:
    """The messages a streaming reader gets from ``data`` before it ends (a file without its summary, or cut)."""
    out = []
    try:
        for r in StreamReader(io.BytesIO(data), validate_crcs=True).records:
            if isinstance(r, Message):
                out.append(r.data)
    except (EndOfFile, McapError, struct.error):  # where the file stops
        pass
    return out


def _write_ours(stream, msgs, *, chunk_size: int, flush_every: int | None = None, compression: str = "zstd"):
    f = McapFile(stream, profile="", library="test", chunk_size=chunk_size, compression=compression)
    schema = {"A": f.register_schema("A", "jsonschema", b"{}"), "B": f.register_schema("B", "protobuf", b"\x01\x02")}
    ids = [f.register_channel(topic, enc, schema[s], {"k": "v"} if topic == "/b" else None)
           for topic, enc, s in CHANNELS]
    f.add_metadata("run", {"seed": "3"})
    f.add_attachment(7, 8, "model.xml", "application/xml", b"<mujoco/>")
    for i, (c, t, data) in enumerate(msgs):
        f.add_message(ids[c], t, data)
        if flush_every and i % flush_every == flush_every - 1:
            f.flush()
    return f


def _write_reference(stream, msgs):
    w = Writer(stream, chunk_size=1 << 30, compression=CompressionType.ZSTD)
    w.start(profile="", library="test")
    schema = {"A": w.register_schema("A", "jsonschema", b"{}"), "B": w.register_schema("B", "protobuf", b"\x01\x02")}
    ids = [w.register_channel(topic, enc, schema[s], {"k": "v"} if topic == "/b" else {}) for topic, enc, s in CHANNELS]
    w.add_metadata("run", {"seed": "3"})
    w.add_attachment(create_time=7, log_time=8, name="model.xml", media_type="application/xml", data=b"<mujoco/>")
    for c, t, data in msgs:
        w.add_message(channel_id=ids[c], log_time=t, data=data, publish_time=t)
    w.finish()


def _read(buf: bytes):
    reader = make_reader(io.BytesIO(buf), validate_crcs=True)
    summary = reader.get_summary()
    msgs = [(ch.topic, m.log_time, m.publish_time, m.data) for _, ch, m in reader.iter_messages(log_time_order=False)]
    meta = [(m.name, m.metadata) for m in reader.iter_metadata()]
    att = [(a.name, a.media_type, a.create_time, a.log_time, a.data) for a in reader.iter_attachments()]
    channels = sorted((c.topic, c.message_encoding, summary.schemas[c.schema_id].name, c.metadata)
                      for c in summary.channels.values())
    return summary, msgs, meta, att, channels


@pytest.mark.parametrize("chunk_size, flush_every, compression", [(1 << 30, None, "zstd"), (4096, None, "zstd"),
                                                                  (1 << 30, 50, "none")])
def test_what_it_writes_reads_back_through_mcap_as_mcap_writes_it(chunk_size, flush_every, compression):
    msgs = _messages(600)
    ours, ref = io.BytesIO(), io.BytesIO()
    f = _write_ours(ours, msgs, chunk_size=chunk_size, flush_every=flush_every, compression=compression)
    f.finish()
    _write_reference(ref, msgs)
    s_ours, *got = _read(ours.getvalue())
    s_ref, *want = _read(ref.getvalue())
    assert got == want
    assert [(c, t, d) for c, t, d in msgs] == [(int(topic[-1] == "b") + 2 * int(topic[-1] == "c"), t, d)
                                               for topic, t, _, d in got[0]]
    st, rt = s_ours.statistics, s_ref.statistics
    assert (st.message_count, st.message_start_time, st.message_end_time, dict(st.channel_message_counts)) == (
        rt.message_count, rt.message_start_time, rt.message_end_time, dict(rt.channel_message_counts))
    assert (st.schema_count, st.channel_count, st.attachment_count, st.metadata_count) == (2, 3, 1, 1)
    assert st.chunk_count == len(s_ours.chunk_indexes) > (1 if chunk_size == 4096 or flush_every else 0)
    # the message indexes point at the messages: a time window read by seeking gives exactly its messages
    t_lo, t_hi = msgs[150][1], msgs[300][1]
    window = [m.data for _, _, m in make_reader(io.BytesIO(ours.getvalue())).iter_messages(
        starting_at=t_lo, ending_before=t_hi)]
    assert window == [d for _, t, d in msgs if t_lo <= t < t_hi]


def test_an_unfinished_file_streams_back_every_flushed_message_and_a_cut_one_what_precedes_the_cut():
    msgs = _messages(300)
    buf = io.BytesIO()
    f = _write_ours(buf, msgs, chunk_size=1 << 30, flush_every=100)
    assert not f.finished  # three chunks flushed, no summary: as a killed run leaves its file
    full = buf.getvalue()

    assert streamed(full) == [d for _, _, d in msgs]
    last_indexes = 3 * (9 + 2 + 4) + 100 * 16  # the last chunk's message indexes: 3 channels, 100 messages
    assert streamed(full[: len(full) - last_indexes - 50]) == [d for _, _, d in msgs[:200]]  # cut in the last chunk


def _records(buf: bytes, start: int, end: int):
    """(offset, opcode, body) of the records in buf[start:end]."""
    out, at = [], start
    while at < end:
        op, n = struct.unpack_from("<BQ", buf, at)
        out.append((at, op, buf[at + 9: at + 9 + n]))
        at += 9 + n
    return out


def test_the_footer_summary_offsets_and_message_indexes_point_where_they_say():
    """What mcap's Python reader does not check itself: the footer's CRC, each summary offset's group and
    every message-index entry (time, offset into the chunk's records)."""
    import zstandard

    msgs = _messages(400)
    buf = io.BytesIO()
    f = _write_ours(buf, msgs, chunk_size=1 << 30, flush_every=150)
    f.finish()
    raw = buf.getvalue()
    assert raw[:8] == raw[-8:] == b"\x89MCAP0\r\n"
    summary_start, offsets_start, crc = struct.unpack_from("<QQI", raw, len(raw) - 8 - 20)
    assert crc == zlib.crc32(raw[summary_start: len(raw) - 8 - 4])
    groups = [struct.unpack("<BQQ", body) for _, op, body in _records(raw, offsets_start, len(raw) - 8 - 29)
              if op == 14]
    # schemas, channels, statistics, chunk / attachment / metadata indexes (the spec's opcodes)
    assert [g[0] for g in groups] == [3, 4, 11, 8, 10, 13]
    for op, start, length in groups:
        assert {o for _, o, _ in _records(raw, start, start + length)} == {op}
    seen = []
    for at, op, body in _records(raw, 8, summary_start):
        if op != 6:  # chunks
            continue
        t0, t1, size, crc32 = struct.unpack_from("<QQQI", body)
        (n_comp,) = struct.unpack_from("<I", body, 28)
        (n_rec,) = struct.unpack_from("<Q", body, 32 + n_comp)
        records = zstandard.ZstdDecompressor().decompress(body[40 + n_comp: 40 + n_comp + n_rec], max_output_size=size)
        assert len(records) == size and zlib.crc32(records) == crc32
        after = at + 9 + len(body)
        while raw[after] == 7:  # the chunk's message indexes follow it
            (n,) = struct.unpack_from("<Q", raw, after + 1)
            cid, nbytes = struct.unpack_from("<HI", raw, after + 9)
            entries = struct.unpack_from(f"<{nbytes // 8}Q", raw, after + 15)
            for t, off in zip(entries[::2], entries[1::2]):
                op_m, _, ch, _, log_time, _ = struct.unpack_from("<BQHIQQ", records, off)
                assert (op_m, ch, log_time) == (5, cid, t) and t0 <= t <= t1
                seen.append((t, cid))
            after += 9 + n
    assert sorted(seen) == sorted((t, c + 1) for c, t, _ in msgs)  # every message indexed once


def test_a_flush_hands_the_chunk_to_the_os(tmp_path):
    """After ``flush`` another reader of the file sees every message so far: nothing waits in a buffer
    of this process (a run killed a second later keeps it)."""
    path = tmp_path / "live.mcap"
    msgs = _messages(90)
    with open(path, "wb") as fh:
        _write_ours(fh, msgs, chunk_size=1 << 30, flush_every=90)
        got = streamed(path.read_bytes())  # another reader, while this one still holds the file open
    assert got == [d for _, _, d in msgs]
