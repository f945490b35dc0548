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
        schemas, channels, (sclk, log) = _scan(f)
    assert sorted(zip(sclk.tolist(), log.tolist(), strict=True)) == [(7 + 50 * i, 1_000 + 50 * i)
        for i in range(300)]
    ground_times = np.arange(900, 20_000, 100, dtype=np.int64)  # before, among and after
    n = len(ground_times)
    ground = iter([_Block(np.full(n, 9, dtype=np.uint16), np.arange(n), ground_times,
                          [b'{"k":%d}' % i for i in range(n)])])
    with open(source, "rb") as f, open(copy, "wb") as stream:
        out = mr.McapOut(stream, library="test")
        for schema in schemas.values():
            out.schema(schema)
        for channel in channels.values():
            out.channel(channel)
        out.channel(mr.Channel(id=9, topic="/ground", message_encoding="json", schema_id=1,
                               metadata={}))
        _copy_data(f, out, ground)
        out.finish()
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
