"""The record layer of reconstruction.mcap copies any intact MCAP: chunked with or without
message indexes, or with its messages outside chunks; new chunks index their messages."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import IndexType, Writer

from sdanc_ground.ground.products import mcap_records as mr
from sdanc_ground.ground.products.reconstruction_mcap import _Block, _copy_data, _scan


def _write_input(path, **options):
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=2000, **options)
        w.start()
        sid = w.register_schema("s", "jsonschema", b"{}")
        acc = w.register_channel("/sdanc/acc_sample", "json", sid)
        other = w.register_channel("/sdanc/sun_pulse", "json", sid)
        w.add_attachment(0, 5, "sdanc.dbc", "text/plain", b"VERSION \"\"")
        for i in range(300):
            w.add_message(acc, 1_000 + 50 * i, b'{"seq":%d,"sclk_ms":%d}' % (i, 7 + 50 * i),
                          1_000 + 50 * i, i)
            if i % 7 == 0:
                w.add_message(other, 1_010 + 50 * i, b'{"sclk_ms":%d}' % i, 1_011 + 50 * i, i)
        w.finish()


def _messages(path, log_time_order=False):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = [(c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                    for _, c, m in reader.iter_messages(log_time_order=log_time_order)]
        attachments = [a.name for a in reader.iter_attachments()]
    return summary, messages, attachments


@pytest.mark.parametrize("options", [{}, {"index_types": IndexType.NONE},
                                     {"use_chunking": False}])
def test_copies_every_message_and_adds_indexed_chunks(options, tmp_path):
    source, copy = tmp_path / "in.mcap", tmp_path / "out.mcap"
    _write_input(source, **options)
    with open(source, "rb") as f:
        schemas, channels, (sclk, log), _ = _scan(f)
    assert sorted(zip(sclk.tolist(), log.tolist(), strict=True)) == [(7 + 50 * i, 1_000 + 50 * i)
        for i in range(300)]
    ground_times = np.arange(900, 20_000, 100, dtype=np.int64)  # before, among and after
    n = len(ground_times)
    _copy_with_ground(source, copy, ground_times, [b'{"k":%d}' % i for i in range(n)])
    _, original, _ = _messages(source)
    summary, copied, attachments = _messages(copy)
    assert Counter(m for m in copied if m[0] != "/ground") == Counter(original)
    assert [m[1] for m in copied if m[0] == "/ground"] == ground_times.tolist()
    assert attachments == ["sdanc.dbc"]
    assert summary.statistics.message_count == len(copied) == len(original) + n
    assert sum(summary.statistics.channel_message_counts.values()) == len(copied)
    assert summary.statistics.message_start_time == 900
    # the indexed, log-time ordered read (through the chunk and message indexes) sees them all
    _, ordered, _ = _messages(copy, log_time_order=True)
    times = [m[1] for m in ordered]
    assert len(ordered) == len(copied) and times == sorted(times)
    assert all(c.message_index_offsets for c in summary.chunk_indexes)


def _copy_with_ground(source, copy, ground_times, payloads):
    """Copy ``source`` to ``copy`` with ground messages (channel 9, ``payloads`` at
    ``ground_times``) among its chunks, and a metadata record; returns the McapOut used."""
    with open(source, "rb") as f:
        schemas, channels, _, _ = _scan(f)
    n = len(ground_times)
    ground = iter([_Block(np.full(n, 9, dtype=np.uint16), np.arange(n), ground_times,
                          payloads)])
    with open(source, "rb") as f, open(copy, "wb") as stream:
        out = mr.McapOut(stream, library="test")
        for schema in schemas.values():
            out.schema(schema)
        for channel in channels.values():
            out.channel(channel)
        out.channel(mr.Channel(id=9, topic="/ground", message_encoding="json", schema_id=1,
                               metadata={}))
        _copy_data(f, out, ground)
        out.metadata("m", {"a": "b"})
        out.finish()
    return out


def test_chunks_compressed_ahead_keep_the_file_as_written_in_line(tmp_path, monkeypatch):
    """New chunks compressed in the background thread, several in flight, are written exactly
    where the synchronous writer (none in flight) puts them: the same bytes."""
    source = tmp_path / "in.mcap"
    _write_input(source)
    files = {}
    for ahead in (0, 1, 8):
        monkeypatch.setattr(mr, "COMPRESS_AHEAD", ahead)
        files[ahead] = tmp_path / f"out{ahead}.mcap"
        times = np.arange(900, 20_000, 10, dtype=np.int64)
        out = _copy_with_ground(source, files[ahead], times, [
            b'{"k":%d,"pad":"%s"}' % (i, b"x" * 400) for i in range(len(times))])
        assert out._pool is None and not out._queue  # finish stopped the thread
    data = {ahead: path.read_bytes() for ahead, path in files.items()}
    assert data[0] == data[1] == data[8]
    summary, copied, _ = _messages(files[8])
    assert summary.statistics.chunk_count > 5  # new chunks among the copied ones
    assert sum(1 for m in copied if m[0] == "/ground") == len(range(900, 20_000, 10))


def test_a_failed_write_stops_the_compression_thread(tmp_path):
    """close() after a failure ends the thread (a later fork must see one thread only)."""
    import threading

    before = threading.active_count()
    with open(tmp_path / "x.mcap", "wb") as stream:
        out = mr.McapOut(stream, library="test")
        builder = mr.ChunkBuilder()
        builder.add(np.array([1], dtype=np.uint16), np.array([0]), np.array([5]), [b"{}"])
        out.new_chunk(builder)
        assert threading.active_count() == before + 1
        out.close()
    assert threading.active_count() == before and not out._queue
