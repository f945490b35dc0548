"""Hostile and unusual inputs to the readers: pipes, FIFOs, devices, decompression bombs, and valid
MCAP files of every shape the spec allows (built with the mcap library and by hand)."""

from __future__ import annotations

import os
import struct
import threading
import time
import tracemalloc
import zlib
from pathlib import Path

import lz4.frame
import pytest
import zstandard
from can.io import blf as pcblf
from mcap.data_stream import RecordBuilder
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, MessageIndex, Schema
from mcap.writer import CompressionType, IndexType, Writer

from sdanc_ground.errors import InputUnreadableError
from sdanc_ground.telemetry import blf_reader, can_text, stream
from sdanc_ground.telemetry.blf_writer import write_blf
from sdanc_ground.telemetry.can_codec import default_codec
from sdanc_ground.telemetry.can_formats import can_messages
from sdanc_ground.telemetry.can_text import MAX_LINE_BYTES
from sdanc_ground.telemetry.frames import AccSample, ClockCorrelation, frame_sclk_ms
from sdanc_ground.telemetry.inputs import InputLimits
from sdanc_ground.telemetry.mcap_channels import channel_specs
from sdanc_ground.telemetry.mcap_codec import encode_texts
from sdanc_ground.telemetry.mcap_reader import MAGIC
from sdanc_ground.telemetry.stream import open_stream, scan_stream, write_stream

BOMB = 64 << 20  # inflated size of every bomb: far over the 1 MiB cap used here
CAP_MB = 1
FAST = InputLimits(stall_timeout_s=0.3, max_stream_bytes=1 << 20)


def acc(n: int, first: int = 0) -> list[AccSample]:
    return [AccSample((first + i) % 256, 1000 + 50 * (first + i), i % 1024, 7, True, True)
            for i in range(n)]


def texts(frames) -> list[bytes]:
    return encode_texts(frames, [0] * len(frames), channel_specs())


# -- inputs that are not regular files ---------------------------------------------------------


def test_a_pipe_is_read_once_and_loses_nothing(tmp_path) -> None:
    frames = acc(400)  # ~20 kB as candump text: several times the sniffed head
    path = tmp_path / "pass.log"
    write_stream(frames, path)
    data = path.read_bytes()
    r, w = os.pipe()

    def feed() -> None:
        with os.fdopen(w, "wb") as fh:
            fh.write(data)

    thread = threading.Thread(target=feed)
    thread.start()
    try:
        rec = open_stream(f"/dev/fd/{r}", limits=FAST)
    finally:
        thread.join()
        os.close(r)
    assert rec.format == "log"
    assert rec.frames == open_stream(path).frames == frames


def test_a_fifo_without_writer_is_not_waited_on(tmp_path) -> None:
    fifo = tmp_path / "f.log"
    os.mkfifo(fifo)
    t0 = time.monotonic()
    with pytest.raises(InputUnreadableError, match="no data") as info:
        open_stream(fifo, limits=FAST)
    assert time.monotonic() - t0 < 5 and "\n" not in str(info.value)


def test_a_fifo_writer_that_stays_open_is_timed_out(tmp_path) -> None:
    frames = acc(50)
    path = tmp_path / "pass.log"
    write_stream(frames, path)
    fifo = tmp_path / "f.log"
    os.mkfifo(fifo)
    release = threading.Event()

    def writer() -> None:
        with open(fifo, "wb") as fh:  # blocks until the reader opens the FIFO
            fh.write(path.read_bytes())
            fh.flush()
            release.wait(10)

    thread = threading.Thread(target=writer)
    thread.start()
    try:
        rec = open_stream(fifo, limits=FAST)
    finally:
        release.set()
        thread.join()
    assert rec.frames == frames
    assert [i.kind for i in rec.report.issues] == ["truncated"]
    assert "nothing more arrived" in rec.report.issues[0].detail


@pytest.mark.parametrize("suffix", ["blf", "log", "mcap"])
def test_dev_zero_is_read_with_a_bound(tmp_path, suffix) -> None:
    link = tmp_path / f"zero.{suffix}"
    link.symlink_to("/dev/zero")
    with pytest.raises(InputUnreadableError) as info:
        open_stream(link, limits=FAST)
    assert "\n" not in str(info.value) and str(link) in str(info.value)


# -- decompression bombs -----------------------------------------------------------------------


def _record(record) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


def _padded(record_bytes: bytes, pad: int) -> bytes:
    """A record with ``pad`` bytes of fields a later spec might append (readers skip them)."""
    opcode, length = struct.unpack_from("<BQ", record_bytes)
    return struct.pack("<BQ", opcode, length + pad) + record_bytes[9:] + b"\x00" * pad


def _chunk(frames, first_seq: int, pad: int = 0) -> bytes:
    inner = b"".join(_padded(_record(Message(channel_id=1, sequence=first_seq + i,
                                             log_time=first_seq + i, publish_time=first_seq + i,
                                             data=t)), 0)
                     for i, t in enumerate(texts(frames)))
    chunk = _record(Chunk(message_start_time=first_seq, message_end_time=first_seq + len(frames),
                          uncompressed_size=len(inner), uncompressed_crc=zlib.crc32(inner),
                          compression="", data=inner))
    index = _record(MessageIndex(channel_id=1, records=[(first_seq, 0)] * len(frames)))
    return _padded(chunk, pad) + _padded(index, pad)


def _mcap(tmp_path, middle: bytes, pad: int = 0, name: str = "x.mcap"):
    spec = channel_specs()[0]
    parts = [
        MAGIC,
        _padded(_record(Header(profile="", library="hand-built")), pad),
        _padded(_record(Schema(id=1, name=spec.schema_name, encoding="jsonschema",
                               data=spec.schema_data)), pad),
        _padded(_record(Channel(id=1, schema_id=1, topic=spec.topic, message_encoding="json",
                                metadata={})), pad),
        _chunk(acc(10), 0, pad),
        middle,
        _chunk(acc(10, 10), 100, pad),
        _padded(_record(DataEnd(data_section_crc=0)), pad),
        _record(Footer(summary_start=0, summary_offset_start=0, summary_crc=0)),
        MAGIC,
    ]
    path = tmp_path / name
    path.write_bytes(b"".join(parts))
    return path


def _bomb_chunk(compression: str, data: bytes, declared: int) -> bytes:
    return _record(Chunk(message_start_time=50, message_end_time=60, uncompressed_size=declared,
                         uncompressed_crc=0, compression=compression, data=data))


ZEROS = b"\x00" * BOMB
BOMBS = {
    "zstd honest": ("zstd", lambda: zstandard.ZstdCompressor().compress(ZEROS), BOMB, "oversized"),
    "zstd lying": ("zstd", lambda: zstandard.ZstdCompressor().compress(ZEROS), 1000, "bad_crc"),
    "zstd no size": ("zstd", lambda: zstandard.ZstdCompressor(write_content_size=False)
                     .compress(ZEROS), 1000, "bad_crc"),
    "lz4 lying": ("lz4", lambda: lz4.frame.compress(ZEROS), 1000, "bad_crc"),
    "lz4 honest": ("lz4", lambda: lz4.frame.compress(ZEROS), BOMB, "oversized"),
}


@pytest.mark.parametrize("case", sorted(BOMBS))
def test_mcap_chunk_bombs_are_skipped_never_inflated(tmp_path, case) -> None:
    compression, make, declared, kind = BOMBS[case]
    path = _mcap(tmp_path, _bomb_chunk(compression, make(), declared))
    tracemalloc.start()
    try:
        rec = open_stream(path, max_chunk_mb=CAP_MB)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rec.frames == acc(10) + acc(10, 10)
    assert rec.report.counts() == {kind: 1}
    assert peak < 4 * (CAP_MB << 20)  # the 64 MiB never materialise


@pytest.mark.parametrize("declared", [BOMB, 1000])
def test_blf_container_bomb_is_skipped(tmp_path, declared) -> None:
    frames = acc(40)
    path = tmp_path / "x.blf"
    write_blf(can_messages(frames, default_codec()), path)
    payload = zlib.compress(ZEROS)
    base = pcblf.OBJ_HEADER_BASE_STRUCT
    container = pcblf.LOG_CONTAINER_STRUCT
    size = base.size + container.size + len(payload)
    bomb = (base.pack(b"LOBJ", base.size, 1, size, pcblf.LOG_CONTAINER)
            + container.pack(pcblf.ZLIB_DEFLATE, declared) + payload + b"\x00" * (size % 4))
    path.write_bytes(path.read_bytes() + bomb)
    tracemalloc.start()
    try:
        rec = open_stream(path, max_chunk_mb=CAP_MB)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rec.frames == frames
    assert rec.report.counts()["oversized"] == 1
    assert peak < 4 * (CAP_MB << 20)


def test_max_chunk_mb_must_be_a_size(tmp_path) -> None:
    from sdanc_ground.errors import UsageError

    path = _mcap(tmp_path, b"")
    with pytest.raises(UsageError, match="max-chunk-mb"):
        open_stream(path, max_chunk_mb=-1)


# -- MCAP conformance: valid files are never called damaged -------------------------------------


VARIANTS = {
    "default": {},
    "no chunking": {"use_chunking": False},
    "uncompressed": {"compression": CompressionType.NONE},
    "lz4": {"compression": CompressionType.LZ4},
    "tiny chunks": {"chunk_size": 256},
    "no summary extras": {"use_statistics": False, "use_summary_offsets": False,
                          "index_types": IndexType.NONE, "repeat_channels": False,
                          "repeat_schemas": False},
    "no CRCs": {"enable_crcs": False},
    "data CRC": {"enable_data_crcs": True},
    "no chunking, no index": {"use_chunking": False, "index_types": IndexType.NONE},
}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_mcap_library_variants_read_clean(tmp_path, variant) -> None:
    frames = acc(200)
    path = tmp_path / "v.mcap"
    spec = channel_specs()[0]
    with open(path, "wb") as fh:
        writer = Writer(fh, **VARIANTS[variant])
        writer.start(profile="", library="mcap-python")
        schema = writer.register_schema(spec.schema_name, "jsonschema", spec.schema_data)
        channel = writer.register_channel(spec.topic, "json", schema)
        for i, text in enumerate(texts(frames)):
            writer.add_message(channel, log_time=i, data=text, publish_time=i, sequence=i)
        writer.finish()
    rec = open_stream(path)
    assert rec.frames == frames
    assert rec.report.issues == []


def test_mcap_without_summary_or_footer_offsets_reads_clean(tmp_path) -> None:
    rec = open_stream(_mcap(tmp_path, b""))
    assert rec.frames == acc(10) + acc(10, 10)
    assert rec.report.issues == []


def test_mcap_records_with_trailing_fields_and_unknown_opcodes_read_clean(tmp_path) -> None:
    unknown = struct.pack("<BQ", 0x42, 5) + b"later" + struct.pack("<BQ", 0x99, 0)
    rec = open_stream(_mcap(tmp_path, unknown, pad=7))
    assert rec.frames == acc(10) + acc(10, 10)
    assert rec.report.issues == []


# -- long inputs: read in bounded blocks, inspected without keeping frames ---------------------

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"
RECORDINGS = sorted(p for p in FIXTURES.glob("*/*")
                    if len(p.suffixes) == 1 and p.suffix.lstrip(".") in stream.FORMATS
                    and p.name != "frames.csv")


@pytest.mark.parametrize("path", RECORDINGS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_scan_gives_what_open_stream_gives(path) -> None:
    rec = open_stream(path)
    scan = scan_stream(path)
    assert scan.report == rec.report
    sclks = [frame_sclk_ms(f) for f in rec.frames]
    assert (scan.sclk_first_ms, scan.sclk_last_ms) == (min(sclks), max(sclks))
    assert scan.clock == next((f for f in rec.frames if isinstance(f, ClockCorrelation)), None)


def _peak_bytes(fn) -> int:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize("fmt", ["log", "blf"])
def test_scan_memory_is_bounded_per_frame(tmp_path, fmt, monkeypatch) -> None:
    # The pass timeline places every accelerometer sample against both neighbours, so scanning
    # and opening hold the frames' payloads as columns while they check the sequence (what the
    # replay needs anyway); the reader's own buffers (hand-over batches, made small here) and the
    # frame objects of one batch stay flat.
    monkeypatch.setattr(can_text, "PAUSE_FRAMES", 500)
    monkeypatch.setattr(blf_reader, "PAUSE_FRAMES", 500)
    one = tmp_path / f"one.{fmt}"
    many = tmp_path / f"many.{fmt}"
    write_stream(acc(2_000), one)
    write_stream(acc(40_000), many)  # 20x longer
    small, large = _peak_bytes(lambda: scan_stream(one)), _peak_bytes(lambda: scan_stream(many))
    per_frame = (large - small) / 38_000
    assert per_frame < 600, per_frame  # bytes a frame: payload and placement, nothing more
    opened = (_peak_bytes(lambda: open_stream(many)) - _peak_bytes(lambda: open_stream(one)))
    assert opened / 38_000 < 600, opened / 38_000  # columns, not one object a frame


def test_a_line_too_long_and_blank_lines_are_bounded(tmp_path) -> None:
    frames = acc(300)
    path = tmp_path / "x.log"
    write_stream(frames, path)
    text = path.read_bytes()
    lines = text.splitlines(keepends=True)
    long = b"(1.0) can0 " + b"A" * (3 * MAX_LINE_BYTES) + b"\n"
    path.write_bytes(b"".join(lines[:100]) + long + b"\n" * 200_000 + b"".join(lines[100:]))
    rec = open_stream(path)
    assert rec.frames == frames
    bad = [i for i in rec.report.issues if i.kind == "garbage"]
    assert [(i.where, i.frames_lost) for i in bad] == [("line 101", 1)]
    assert str(3 * MAX_LINE_BYTES + 11) in bad[0].detail


def test_junk_lines_are_counted_past_the_listed_ones(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(can_text, "MAX_GARBAGE_ISSUES", 5)
    frames = acc(50)
    path = tmp_path / "x.log"
    write_stream(frames, path)
    path.write_bytes(path.read_bytes() + b"(1.0) can0 zz#GG\n" * 12)
    rec = open_stream(path)
    assert rec.frames == frames
    bad = [i for i in rec.report.issues if i.kind == "garbage"]
    assert len(bad) == 6 and "7 more lines" in bad[-1].detail
    assert sum(i.frames_lost for i in bad) == 12


def test_scan_lists_a_bounded_number_of_issues_per_kind(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(stream, "MAX_ISSUES_PER_KIND", 3)
    path = tmp_path / "x.log"
    frames = acc(20)
    write_stream(frames + frames, path)  # the second copy: 20 out-of-order / duplicate frames
    full = open_stream(path).report
    scan = scan_stream(path).report
    for kind, n in full.counts().items():
        listed = [i for i in scan.issues if i.kind == kind]
        assert len(listed) == min(n, 4)
        assert sum(i.frames_lost for i in listed) == sum(
            i.frames_lost for i in full.issues if i.kind == kind)
    assert scan.frames_by_kind == full.frames_by_kind


def test_a_blf_object_claiming_gigabytes_is_skipped_unread(tmp_path) -> None:
    frames = acc(40)
    path = tmp_path / "x.blf"
    write_blf(can_messages(frames, default_codec()), path)
    base = pcblf.OBJ_HEADER_BASE_STRUCT
    container = pcblf.LOG_CONTAINER_STRUCT
    huge = (base.pack(b"LOBJ", base.size, 1, 0xFFFFFFF0, pcblf.LOG_CONTAINER)
            + container.pack(pcblf.ZLIB_DEFLATE, 1000) + os.urandom(4096))
    path.write_bytes(path.read_bytes() + huge)
    rec = open_stream(path, max_chunk_mb=CAP_MB)
    assert rec.frames == frames
    assert rec.report.counts()["oversized"] == 1
