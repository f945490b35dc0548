"""The decode started ahead of the analysis imports (``ground/decode_ahead``): a real forked
worker gives the recording the replay's own decode gives, its errors reach the caller as they
would, and inputs over the cap are left to the replay. A finished MCAP decoded in two halves
gives the sequential decode's recording, clean or damaged (damage makes it decode whole)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from sdanc_ground.ground.decode_ahead import decode_ahead
from sdanc_ground.ground.estimator_settings import WorkerSettings

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "fixtures" / "golden"


def _run_fresh(body: str) -> None:
    """``body`` in a fresh single-threaded interpreter (forking is refused in a process with
    threads, as the suite's may have); it must exit 0."""
    prelude = """
        import numpy as np
        from pathlib import Path
        from sdanc_ground.errors import InputUnreadableError
        from sdanc_ground.ground.decode_ahead import decode_ahead
        from sdanc_ground.ground import decode_ahead as da
        from sdanc_ground.telemetry.stream import open_stream

        def decode_joined(path):  # decode_ahead's recording, and what join_halves returned
            joined, real = [], da.join_halves
            da.join_halves = lambda *a: joined.append(real(*a)) or joined[-1]
            try:
                return decode_ahead(path, None)(), joined
            finally:
                da.join_halves = real

        def same(got, want):
            assert got.report == want.report and got.metadata == want.metadata
            assert np.array_equal(got.columns.kinds, want.columns.kinds)
            for kind, fields in want.columns.fields.items():
                for field, values in fields.items():
                    assert np.array_equal(got.columns.fields[kind][field], values), (kind, field)
            assert np.array_equal(got.columns.log_times_ns, want.columns.log_times_ns)
            if want.placement is None:
                assert got.placement is None
            else:
                for name in want.placement.__dataclass_fields__:
                    assert np.array_equal(getattr(got.placement, name),
                                          getattr(want.placement, name)), name
    """
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(prelude) + textwrap.dedent(body)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("name", ["run.mcap", "run.blf"])
def test_the_worker_decodes_what_open_stream_decodes(name):
    _run_fresh(f"""
        path = Path({str(GOLDEN / name)!r})
        wait = decode_ahead(path, None)
        assert wait is not None
        same(wait(), open_stream(path))
    """)


def test_an_unreadable_input_raises_its_own_error_in_the_caller(tmp_path):
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(b"not an mcap at all" * 100)
    _run_fresh(f"""
        wait = decode_ahead(Path({str(bad)!r}), None)
        assert wait is not None
        try:
            wait()
        except InputUnreadableError as exc:
            assert "no frame could be decoded" in str(exc)
        else:
            raise AssertionError("the decode error did not reach the caller")
    """)


def test_inputs_over_the_cap_and_non_files_are_left_to_the_replay(tmp_path):
    capped = WorkerSettings(decode_ahead_max_mb=0.0)
    assert decode_ahead(GOLDEN / "run.mcap", None, capped) is None
    assert decode_ahead(tmp_path / "missing.mcap", None) is None
    assert decode_ahead(tmp_path, None) is None  # a directory


def _chunks(path: Path) -> list[int]:
    """Offsets of the chunks of a finished MCAP, from its summary (read by the mcap library)."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return sorted(c.chunk_start_offset for c in make_reader(f).get_summary().chunk_indexes)


def _halves_used(path: Path) -> bool:
    from sdanc_ground.telemetry.mcap_halves import middle_chunk

    return middle_chunk(path) is not None


HOW = {"ours": "joined", "plain": "joined", "foreign": "joined", "stats@late": "joined",
       "footer@late": "joined", "dataend@late": "whole here", "stats": "whole ahead",
       "footer": "whole ahead", "dataend": "whole ahead", "schema": "whole ahead",
       "nochan": "whole ahead", "schema@late": "whole ahead"}
"""How each variant is decoded: its halves joined; decoded whole by the first half's worker
(the first half is not ordinary: with the library's ``repeat_schemas=False`` no schema is in the
summary, so even ``schema@late``'s first half defines some); or decoded whole here (only the
join can tell: two DataEnds in the second half)."""
JOIN_CALLS = {"joined": "[rec]", "whole here": "[None]", "whole ahead": "[]"}


def _library_copy(path: Path, variant: str = "plain") -> Path:
    """The golden pass's messages rewritten by the mcap library in 16 KiB chunks, with one odd
    but legal thing in the first half: ``stats`` a Statistics record in the data section (and
    none in the summary), ``footer`` a Footer record there, ``dataend`` a second DataEnd,
    ``schema`` a schema the summary lacks (a non-JSON one, for a channel used after the cut),
    ``nochan`` channels defined only inside the chunks; ``foreign`` (nothing odd) a topic of
    another tool's throughout, which the contract does not define. ``<kind>@late``: the odd
    record in the second half instead (the schema registered there)."""
    variant, _, where = variant.partition("@")
    from mcap.data_stream import RecordBuilder
    from mcap.reader import make_reader
    from mcap.records import DataEnd, Footer, Statistics
    from mcap.writer import Writer

    def raw(record) -> bytes:
        builder = RecordBuilder()
        record.write(builder)
        return builder.end()

    with open(GOLDEN / "run.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        msgs = [(c.topic, m.data, m.log_time) for _, c, m in reader.iter_messages(
            log_time_order=False)]
        f.seek(0)
        meta = list(make_reader(f).iter_metadata())
    with open(path, "wb") as out:
        w = Writer(out, chunk_size=16 * 1024, use_statistics=variant != "stats",
                   repeat_schemas=variant != "schema", repeat_channels=variant != "nochan")
        w.start(profile="", library="tests")
        sids = {sid: w.register_schema(s.name, s.encoding, s.data)
                for sid, s in summary.schemas.items()}
        cids = {c.topic: w.register_channel(c.topic, c.message_encoding, sids[c.schema_id],
                                            c.metadata) for c in summary.channels.values()}
        topic0 = next(iter(cids))
        foreign = w.register_channel("/vendor/status", "json", next(iter(sids.values())), {})
        odd_at = 3 * len(msgs) // 4 if where == "late" else 20
        if variant == "schema" and where != "late":
            cids["late"] = w.register_channel(topic0, "json",
                                              w.register_schema("bad", "protobuf", b"x"), {})
        injected = {"stats": Statistics(message_count=len(msgs) + 5, schema_count=0,
                                        channel_count=0, attachment_count=0, metadata_count=0,
                                        chunk_count=0, message_start_time=0,
                                        message_end_time=0, channel_message_counts={}),
                    "footer": Footer(summary_start=0, summary_offset_start=0, summary_crc=0),
                    "dataend": DataEnd(data_section_crc=12345)}.get(variant)
        for i, (topic, data, t) in enumerate(msgs):
            if i == odd_at and injected is not None:
                w.flush()  # the chunk so far out, then the record between two chunks
                out.write(raw(injected))
            if i == odd_at and variant == "schema" and where == "late":
                cids["late"] = w.register_channel(topic0, "json",
                                                  w.register_schema("bad", "protobuf", b"x"), {})
            late = variant == "schema" and topic == topic0 and i > max(odd_at, len(msgs) // 2 + 200)
            w.add_message(cids["late" if late else topic], log_time=t, publish_time=t,
                          data=data, sequence=i)
            if variant == "foreign" and i % 50 == 0:
                w.add_message(foreign, log_time=t, publish_time=t, data=b'{"ok":1}', sequence=i)
        for md in meta:
            w.add_metadata(md.name, md.metadata)
        w.finish()
    return path


@pytest.mark.parametrize("variant", sorted(HOW))
def test_an_mcap_in_two_halves_is_the_sequential_decode(variant, tmp_path):
    """Our golden file and the mcap library's copies of it: cut at the middle chunk, each gives
    the sequential decode's recording; the clean ones by joining the halves, the odd ones
    (each legal, each read differently by a walk that starts at the cut) by the whole decode,
    ahead in the first half's worker where that half shows it (``HOW``)."""
    path = GOLDEN / "run.mcap" if variant == "ours" else \
        _library_copy(tmp_path / f"{variant.replace('@', '-')}.mcap", variant)
    assert len(_chunks(path)) >= 2 and _halves_used(path)
    _run_fresh(f"""
        path = Path({str(path)!r})
        got, joined = decode_joined(path)
        calls = str(["rec" if r is not None else None for r in joined]).replace("'", "")
        assert calls == {JOIN_CALLS[HOW[variant]]!r}, calls
        want = open_stream(path)
        same(got, want)
        assert {variant != "foreign"} or "unknown_id" in {{i.kind for i in want.report.issues}}
    """)


def test_damage_in_either_half_is_reported_as_the_sequential_walk_reports_it(tmp_path):
    """Raw byte edits: a chunk's compressed bytes in the second half (its CRC fails), and the
    DataEnd's stored CRC (only the whole data section's CRC can tell): the report, frames and
    counts are the sequential decode's."""
    data = bytearray((GOLDEN / "run.mcap").read_bytes())
    chunks = _chunks(GOLDEN / "run.mcap")
    late = chunks[-1]
    broken = bytearray(data)
    broken[late + 200] ^= 0xFF  # inside the compressed records
    (tmp_path / "chunk.mcap").write_bytes(bytes(broken))
    from mcap.reader import make_reader

    with open(GOLDEN / "run.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    data_end = max(c.chunk_start_offset + c.chunk_length + c.message_index_length
                   for c in summary.chunk_indexes)
    crc = bytearray(data)
    while crc[data_end] != 0x0F:  # DataEnd: after the last chunk's indexes, attachments...
        data_end += 9 + int.from_bytes(crc[data_end + 1:data_end + 9], "little")
    crc[data_end + 9] ^= 0x01  # its stored data section CRC
    (tmp_path / "crc.mcap").write_bytes(bytes(crc))
    for name, kind in (("chunk.mcap", "bad_crc"), ("crc.mcap", "bad_crc")):
        _run_fresh(f"""
            path = Path({str(tmp_path / name)!r})
            got, want = decode_ahead(path, None)(), open_stream(path)
            same(got, want)
            assert {kind!r} in {{i.kind for i in want.report.issues}}
        """)


def _top_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, length) of the data section's records, walked by their lengths."""
    import struct

    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    out, p = [], 8
    while p < summary_start:
        opcode, length = struct.unpack_from("<BQ", data, p)
        out.append((p, opcode, length))
        p += 9 + length
    return out


def _edited_at_the_cut(source: Path, dest: Path, edit: str) -> Path:
    """Raw-byte edits around the cut of the halves (``middle_chunk``), each leaving the first
    half looking ordinary up to the cut: ``accounting`` the last MessageIndex before the cut
    counts no messages and the cut chunk's own one of that channel counts one, the cut chunk
    turned to garbage (opcode 0); ``unknown`` that MessageIndex turned into a record of an
    unknown opcode, the cut chunk turned to garbage; ``index`` the summary's chunk index
    pointing at that MessageIndex instead of the chunk (summary CRC recomputed: no damage)."""
    import struct
    import zlib

    from sdanc_ground.telemetry.mcap_halves import middle_chunk

    data = bytearray(source.read_bytes())
    cut, _ = middle_chunk(source)
    records = _top_records(bytes(data))
    k = next(i for i, r in enumerate(records) if r[0] == cut)
    last_index = records[k - 1]
    assert last_index[1] == 0x07  # a MessageIndex of the chunk before the cut
    channel = struct.unpack_from("<H", data, last_index[0] + 9)[0]
    if edit == "accounting":
        struct.pack_into("<I", data, last_index[0] + 11, 0)
        own = next(r for r in records[k + 1:] if r[1] == 0x07 and struct.unpack_from(
            "<H", data, r[0] + 9)[0] == channel)
        struct.pack_into("<I", data, own[0] + 11, 16)
        data[cut] = 0x00
    elif edit == "unknown":
        data[last_index[0]] = 0x42
        data[cut] = 0x00
    elif edit == "index":
        footer = len(data) - 8 - 29
        start, offsets, _ = struct.unpack_from("<QQI", data, footer + 9)
        p = start
        while p < footer:
            opcode, length = struct.unpack_from("<BQ", data, p)
            if opcode == 0x08 and struct.unpack_from("<Q", data, p + 9 + 16)[0] == cut:
                struct.pack_into("<Q", data, p + 9 + 16, last_index[0])
            p += 9 + length
        crc = zlib.crc32(struct.pack("<BQQQ", 0x02, 20, start, offsets),
                         zlib.crc32(bytes(data[start:footer])))
        struct.pack_into("<I", data, footer + 9 + 16, crc)
    dest.write_bytes(bytes(data))
    return dest


@pytest.mark.parametrize("edit", ["accounting", "unknown", "index"])
def test_a_walk_from_the_cut_that_would_read_differently_is_not_joined(edit, tmp_path):
    """The second half starts from a fresh state: where the sequential walk's state at the cut
    differs (a chunk's message accounting carried into garbage at the cut, an unknown record
    just before it judged by what follows the cut, a cut that is not a chunk), the file is
    decoded whole and reads as open_stream reads it."""
    plain = _library_copy(tmp_path / "plain.mcap")
    path = _edited_at_the_cut(plain, tmp_path / f"{edit}.mcap", edit)
    _run_fresh(f"""
        path = Path({str(path)!r})
        got, joined = decode_joined(path)
        assert joined in ([], [None]), "joined where the walks differ"  # [] decoded ahead
        same(got, open_stream(path))
    """)
