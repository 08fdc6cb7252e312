"""The twin's own MCAP writer (recording/_mcap_file.py) against the reference implementation's readers:
every record it writes reads back through mcap's seeking reader (summary, chunk and message indexes,
CRCs validated) and its streaming reader, equal to what was written, and against what mcap's own
writer makes of the same input."""

from __future__ import annotations

import io
import struct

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

    def streamed(data: bytes) -> list[bytes]:
        out = []
        try:
            for r in StreamReader(io.BytesIO(data), validate_crcs=True).records:
                if isinstance(r, Message):
                    out.append(r.data)
        except (EndOfFile, McapError, struct.error):  # the cut
            pass
        return out

    assert streamed(full) == [d for _, _, d in msgs]
    last_indexes = 3 * (9 + 2 + 4) + 100 * 16  # the last chunk's message indexes: 3 channels, 100 messages
    assert streamed(full[: len(full) - last_indexes - 50]) == [d for _, _, d in msgs[:200]]  # cut in the last chunk
