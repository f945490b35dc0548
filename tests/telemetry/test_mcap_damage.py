"""MCAP reader on damaged files: keep every intact frame, count every lost one, never raise
(DESIGN.md principle 4); a file with no frame at all is InputUnreadableError."""

from __future__ import annotations

import json
import random
from dataclasses import asdict

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, MessageIndex
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from sdanc_ground.errors import InputUnreadableError
from sdanc_ground.telemetry.frames import FRAME_TYPES, AccSample
from sdanc_ground.telemetry.mcap_reader import read_mcap
from telemetry_schemas import schema_path

from .test_mcap_roundtrip import realistic_run, write


class Layout:
    """Where the chunks of an intact file are, and which frames (stream indexes) each holds."""

    def __init__(self, path):
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
        self.chunks = sorted(
            (ci.chunk_start_offset, ci.chunk_length) for ci in summary.chunk_indexes
        )
        counts: list[int] = []
        with open(path, "rb") as f:
            for record in StreamReader(f, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    counts.append(0)
                elif isinstance(record, MessageIndex):
                    counts[-1] += len(record.records)
        self.counts = counts
        self.first = [sum(counts[:k]) for k in range(len(counts))]
        with open(path, "rb") as f:
            data = f.read()
        footer_summary_start = int.from_bytes(data[-8 - 20 : -8 - 12], "little")
        self.data_end = footer_summary_start - 13  # the DataEnd record (9 + 4 bytes)
        self.size = len(data)

    def frames_of(self, k: int) -> slice:
        return slice(self.first[k], self.first[k] + self.counts[k])

    def compressed_at(self, k: int) -> int:
        """Offset of chunk k's compressed bytes (9 header + 40 fixed fields + "zstd")."""
        return self.chunks[k][0] + 9 + 40 + 4


@pytest.fixture(scope="module")
def intact(tmp_path_factory):
    frames = realistic_run(1500)
    path = write(tmp_path_factory.mktemp("dmg") / "intact.mcap", frames, chunk_size=8192)
    layout = Layout(path)
    assert len(layout.chunks) >= 6
    assert sum(layout.counts) == len(frames)
    return path, frames, layout


def damaged(tmp_path, intact_path, edit, name="d.mcap"):
    data = bytearray(intact_path.read_bytes())
    data = edit(data)
    out = tmp_path / name
    out.write_bytes(bytes(data))
    return out


def issues(rec, kind=None):
    return [i for i in rec.report.issues if kind is None or i.kind == kind]


def without(frames, sl: slice):
    return frames[: sl.start] + frames[sl.stop :]


# ----------------------------------------------------------------------------- truncation


@pytest.mark.parametrize("fraction", [0.15, 0.4, 0.63, 0.9, 0.999])
def test_mcap_truncated_keeps_frames_before_the_cut(tmp_path, intact, fraction):
    path, frames, layout = intact
    cut = int(layout.size * fraction)
    rec = read_mcap(damaged(tmp_path, path, lambda d: d[:cut]))
    n = len(rec.frames)
    assert rec.frames == frames[:n]
    assert rec.log_times_ns == read_mcap(path).log_times_ns[:n]
    # every chunk that ends before the cut is kept whole
    pairs = zip(layout.chunks, layout.counts, strict=True)
    whole = sum(c for (start, length), c in pairs if start + length <= cut)
    assert n >= whole
    (trunc,) = issues(rec, "truncated")
    assert trunc.where.startswith("byte ")
    if cut < layout.data_end:
        assert "unknown" in trunc.detail
    assert rec.report.frames_kept == n


def test_mcap_truncated_mid_chunk_recovers_its_intact_start(tmp_path):
    """zstd decodes a prefix of a chunk block by block (128 KiB): a big chunk cut in two gives
    back the messages of its intact blocks."""
    frames = realistic_run(4000)
    path = write(tmp_path / "big.mcap", frames)  # default 1 MiB chunks
    layout = Layout(path)
    start, length = layout.chunks[0]
    cut = start + int(length * 0.8)
    rec = read_mcap(damaged(tmp_path, path, lambda d: d[:cut]))
    n = len(rec.frames)
    assert rec.frames == frames[:n]
    assert 0 < n < layout.counts[0]  # part of the first chunk recovered
    (trunc,) = issues(rec, "truncated")
    assert trunc.where == f"byte {start}"
    assert f"{n} messages recovered" in trunc.detail


def test_mcap_truncated_in_summary_loses_nothing(tmp_path, intact):
    path, frames, layout = intact
    rec = read_mcap(damaged(tmp_path, path, lambda d: d[: layout.size - 40]))
    assert rec.frames == frames
    (trunc,) = issues(rec, "truncated")
    assert "no message lost" in trunc.detail and trunc.frames_lost == 0


def test_mcap_cut_before_any_message_is_unreadable(tmp_path, intact):
    path, _, layout = intact
    p = damaged(tmp_path, path, lambda d: d[: layout.chunks[0][0] + 30])
    with pytest.raises(InputUnreadableError) as err:
        read_mcap(p)
    assert str(p) in str(err.value) and "\n" not in str(err.value)


def test_mcap_never_finished_keeps_everything_written(tmp_path, intact):
    """A writer killed after its last chunk: no DataEnd, no summary, no footer."""
    path, frames, layout = intact
    rec = read_mcap(damaged(tmp_path, path, lambda d: d[: layout.data_end]))
    assert rec.frames == frames
    (trunc,) = issues(rec, "truncated")
    assert "without a footer" in trunc.detail and "unknown" in trunc.detail
    assert trunc.frames_lost == 0


def test_mcap_killed_at_a_chunk_boundary(tmp_path, intact):
    path, frames, layout = intact
    rec = read_mcap(damaged(tmp_path, path, lambda d: d[: layout.chunks[4][0]]))
    assert rec.frames == frames[: layout.first[4]]
    assert [i.kind for i in rec.report.issues] == ["truncated"]


# ----------------------------------------------------------------------------- bad CRC


def _flip(at: int):
    def edit(d):
        d[at] ^= 0x5A
        return d

    return edit


@pytest.mark.parametrize("k", [0, 2, -1])
def test_mcap_flipped_byte_in_chunk_loses_that_chunk_only(tmp_path, intact, k):
    path, frames, layout = intact
    k = k % len(layout.chunks)
    start, length = layout.chunks[k]
    at = layout.compressed_at(k) + (start + length - layout.compressed_at(k)) // 2
    rec = read_mcap(damaged(tmp_path, path, _flip(at)))
    assert rec.frames == without(frames, layout.frames_of(k))
    (bad,) = issues(rec, "bad_crc")
    assert bad.where == f"byte {start}"
    assert bad.frames_lost == layout.counts[k]
    assert rec.report.frames_lost == layout.counts[k]
    assert rec.report.frames_kept + rec.report.frames_lost == len(frames)


def test_mcap_flipped_bytes_in_two_chunks(tmp_path, intact):
    path, frames, layout = intact

    def edit(d):
        for k in (1, 4):
            d[layout.compressed_at(k) + 100] ^= 0xFF
        return d

    rec = read_mcap(damaged(tmp_path, path, edit))
    expected = without(without(frames, layout.frames_of(4)), layout.frames_of(1))
    assert rec.frames == expected
    assert [i.frames_lost for i in issues(rec, "bad_crc")] == [layout.counts[1], layout.counts[4]]


def test_mcap_bad_summary_crc_keeps_everything(tmp_path, intact):
    path, frames, layout = intact
    rec = read_mcap(damaged(tmp_path, path, _flip(layout.data_end + 13 + 30)))
    assert rec.frames == frames
    assert [i.kind for i in rec.report.issues] == ["bad_crc"]
    assert rec.report.frames_lost == 0


def test_mcap_flipped_byte_in_message_index_is_a_data_crc_issue_only(tmp_path, intact):
    path, frames, layout = intact
    start, length = layout.chunks[2]
    at = start + length + 9 + 2 + 4 + 3  # inside the first entry of chunk 2's first index
    rec = read_mcap(damaged(tmp_path, path, _flip(at)))
    assert rec.frames == frames
    (bad,) = rec.report.issues
    assert bad.kind == "bad_crc" and "data section" in bad.detail and bad.frames_lost == 0


def test_mcap_damaged_data_section_channel_does_not_override_the_summary(tmp_path, intact):
    path, frames, _ = intact

    def edit(d):
        at = d.find(b"/sdanc/acc_sample\x04\x00\x00\x00json")  # the Channel record's topic
        assert 0 < at < 20000
        d[at + 3] ^= 0x20
        return d

    rec = read_mcap(damaged(tmp_path, path, edit))
    assert rec.frames == frames
    assert [i.kind for i in rec.report.issues] == ["bad_crc"]  # the data section CRC


# ----------------------------------------------------------------------------- garbage


def test_mcap_garbage_inserted_between_chunks(tmp_path, intact):
    path, frames, layout = intact
    at = layout.chunks[3][0]
    junk = bytes(random.Random(1).randrange(256) for _ in range(333))
    rec = read_mcap(damaged(tmp_path, path, lambda d: d[:at] + junk + d[at:]))
    assert rec.frames == frames
    garbage = issues(rec, "garbage")
    assert garbage[0].where == f"byte {at}" and "333 bytes" in garbage[0].detail
    assert rec.report.frames_lost == 0


def test_mcap_garbage_inserted_inside_a_chunk(tmp_path, intact):
    path, frames, layout = intact
    at = layout.compressed_at(2) + 500
    rec = read_mcap(damaged(tmp_path, path, lambda d: d[:at] + b"\x00garbage!" * 20 + d[at:]))
    assert rec.frames == without(frames, layout.frames_of(2))
    chunk_issues = [i for i in issues(rec, "bad_crc") if i.detail.startswith("chunk")]
    assert [i.where for i in chunk_issues] == [f"byte {layout.chunks[2][0]}"]
    assert chunk_issues[0].frames_lost == layout.counts[2]
    assert rec.report.frames_lost == layout.counts[2]


def test_mcap_garbage_over_a_chunk_header(tmp_path, intact):
    path, frames, layout = intact
    at = layout.chunks[3][0]

    def edit(d):
        d[at : at + 24] = b"\xee" * 24
        return d

    rec = read_mcap(damaged(tmp_path, path, edit))
    assert rec.frames == without(frames, layout.frames_of(3))
    (g,) = issues(rec, "garbage")
    assert g.where == f"byte {at}"
    assert g.frames_lost == layout.counts[3]  # from the chunk's surviving message indexes


def test_mcap_garbage_over_a_chunk_and_its_indexes_counted_from_statistics(tmp_path, intact):
    path, frames, layout = intact
    start = layout.chunks[2][0]
    stop = layout.chunks[3][0]  # chunk 2 and its message indexes

    def edit(d):
        d[start:stop] = bytes(random.Random(2).randrange(256) for _ in range(stop - start))
        return d

    rec = read_mcap(damaged(tmp_path, path, edit))
    assert rec.frames == without(frames, layout.frames_of(2))
    assert rec.report.frames_lost == layout.counts[2]
    assert issues(rec, "garbage")[0].where == f"byte {start}"


def test_mcap_garbage_file_is_unreadable(tmp_path):
    p = tmp_path / "junk.mcap"
    p.write_bytes(bytes(random.Random(3).randrange(256) for _ in range(5000)))
    with pytest.raises(InputUnreadableError, match="junk.mcap"):
        read_mcap(p)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(InputUnreadableError):
        read_mcap(empty)
    with pytest.raises(InputUnreadableError):
        read_mcap(tmp_path / "missing.mcap")


def test_mcap_damaged_magic_still_read(tmp_path, intact):
    path, frames, _ = intact
    rec = read_mcap(damaged(tmp_path, path, _flip(2)))
    assert rec.frames == frames
    assert [i.where for i in issues(rec, "garbage")] == ["byte 0"]


@pytest.mark.parametrize("seed", range(6))
def test_mcap_random_damage_never_raises_and_keeps_a_subsequence(tmp_path, intact, seed):
    path, frames, layout = intact
    rnd = random.Random(seed)

    def edit(d):
        for _ in range(rnd.randrange(1, 5)):
            at = rnd.randrange(len(d))
            if rnd.random() < 0.5:
                d[at] ^= 1 << rnd.randrange(8)
            else:
                d[at:at] = bytes(rnd.randrange(256) for _ in range(rnd.randrange(1, 64)))
        return d

    rec = read_mcap(damaged(tmp_path, path, edit))
    it = iter(frames)
    assert all(any(f == g for g in it) for f in rec.frames)  # kept frames: intact, in order
    assert rec.report.frames_kept == len(rec.frames)


# ----------------------------------------------------------------------------- messages


def _foreign_file(path, messages):
    """An MCAP written by the mcap library (channels inside the chunk), our channels plus
    ``messages``: (topic, json bytes)."""
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=1 << 20)
        w.start()
        ids = {}
        for cls in FRAME_TYPES:
            sid = w.register_schema(
                f"sdanc.{cls.KIND}", "jsonschema", schema_path(cls.KIND).read_bytes()
            )
            ids[f"/sdanc/{cls.KIND}"] = w.register_channel(f"/sdanc/{cls.KIND}", "json", sid)
        ids["/other/topic"] = w.register_channel("/other/topic", "json", 0)
        ids["/sdanc/acc_sample_cbor"] = w.register_channel("/sdanc/acc_sample", "cbor", 1)
        for i, (topic, data) in enumerate(messages):
            w.add_message(
                ids[topic], log_time=1000 + i, data=data, publish_time=1000 + i, sequence=i
            )
        w.finish()
    return path


def _acc(i, **change):
    obj = asdict(AccSample(i, 50 * i, i, i, True, False))
    obj.update(change)
    return json.dumps(obj).encode()


def test_mcap_bad_messages_are_reported_one_by_one(tmp_path):
    messages = [("/sdanc/acc_sample", _acc(i)) for i in range(10)]
    messages[2] = ("/sdanc/acc_sample", b'{"seq": 2, "sclk_ms": 100, "acc1"')  # not JSON
    messages[4] = ("/sdanc/acc_sample", b'{"seq": 4, "sclk_ms": 200}')  # lacks fields
    messages[6] = ("/sdanc/acc_sample", _acc(6, acc1="6"))  # wrong type
    messages[7] = ("/sdanc/acc_sample", _acc(7, healthy1=1))  # int for bool
    messages.append(("/other/topic", b'{"x": 1}'))
    messages.append(("/other/topic", b'{"x": 2}'))
    messages.append(("/sdanc/acc_sample_cbor", b"\xa0"))
    rec = read_mcap(_foreign_file(tmp_path / "foreign.mcap", messages))
    assert [f.seq for f in rec.frames] == [0, 1, 3, 5, 8, 9]
    assert rec.frames[2] == AccSample(3, 150, 3, 3, True, False)
    counts = rec.report.counts()
    assert counts == {"garbage": 1, "wrong_length": 3, "unknown_id": 2}
    (garbage,) = issues(rec, "garbage")
    assert "log_time 1002" in garbage.detail and garbage.frames_lost == 1
    lacks = [i for i in issues(rec, "wrong_length") if "lacks" in i.detail]
    assert lacks[0].sclk_ms == 200 and "acc1" in lacks[0].detail
    unknown = issues(rec, "unknown_id")
    assert sorted(i.frames_lost for i in unknown) == [1, 2]
    assert rec.report.frames_lost == 7


def test_mcap_foreign_writer_file_round_trips(tmp_path):
    frames = realistic_run(50)
    messages = [(f"/sdanc/{f.KIND}", json.dumps(asdict(f)).encode()) for f in frames]
    rec = read_mcap(_foreign_file(tmp_path / "lib.mcap", messages))
    assert rec.frames == frames and rec.report.issues == []


def test_mcap_integer_written_for_a_float_field_is_accepted(tmp_path):
    from sdanc_ground.telemetry.frames import Housekeeping

    hk = Housekeeping(1, 2.0, 0.0, 0.0, 0.0, 0.0, 5.0, 1, 2, 3)
    obj = asdict(hk)
    obj.update(spin_rate_hat=2, deadband_mrad=5)
    rec = read_mcap(
        _foreign_file(tmp_path / "int.mcap", [("/sdanc/housekeeping", json.dumps(obj).encode())])
    )
    assert rec.frames == [hk] and type(rec.frames[0].spin_rate_hat) is float
