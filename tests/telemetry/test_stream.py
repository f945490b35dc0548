"""open_stream / write_stream: exact round trips in every format, detection from content,
the BLF walker against python-can, sequence checks, unreadable inputs."""

from __future__ import annotations

import io
import shutil
import tempfile
from pathlib import Path

import can
import pytest
from hypothesis import HealthCheck, given, settings

from sdanc_ground.errors import InputUnreadableError, UsageError
from sdanc_ground.telemetry.can_formats import RECEIVE_LATENCY_NS
from sdanc_ground.telemetry.columns import columns_from_frames
from sdanc_ground.telemetry.contract import on_grid, receive_times_ns
from sdanc_ground.telemetry.frames import AccSample, ClockCorrelation, Housekeeping, SunPulse
from sdanc_ground.telemetry.report import DecodeReport
from sdanc_ground.telemetry.sequence import check_sequence
from sdanc_ground.telemetry.stream import FORMATS, detect_format, open_stream, write_stream

from .test_can_strategies import frame_lists

CAN = ("blf", "asc", "log", "csv", "trc")
SEQUENCE_KINDS = {"sequence_gap", "sequence_jump", "corrupt_field", "duplicate", "out_of_order",
                  "clock_jump"}


def run(n: int = 60, sclk0: int = 1_000_000) -> list:
    frames = [ClockCorrelation(sclk0, 624_736_800_000_000_000)]
    for k in range(n):
        s = sclk0 + 50 * k
        frames.append(AccSample(k % 256, s, (7 * k) % 1024, (3 * k) % 1024, True, k % 9 != 0))
        if k % 10 == 4:
            frames.append(SunPulse(s * 1000 - 1234, 3300))
        frames.append(on_grid(Housekeeping(s, 6.2 + k * 1e-5, -1e-4, 0.1, -0.2, 0.002, 17.5, 2,
                                           k, k // 10)))
    return frames


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frame_lists)
def test_every_format_round_trips_exactly(frames) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in FORMATS:
            path = Path(tmp) / f"r.{fmt}"
            write_stream(frames, path, fmt, {"k": "v"})
            rec = open_stream(path)
            assert rec.frames == frames, fmt
            assert rec.format == fmt
            decoder_issues = [i for i in rec.report.issues if i.kind not in SEQUENCE_KINDS]
            assert not decoder_issues, fmt


def test_all_formats_decode_to_identical_frames(tmp_path) -> None:
    frames = run(600)  # several BLF containers, counter wraps
    decoded = {}
    for fmt in FORMATS:
        path = tmp_path / f"x.{fmt}"
        write_stream(frames, path, fmt, {"scenario_name": "t"})
        rec = open_stream(path)
        decoded[fmt] = rec
        assert rec.report.schema_version == "1.1.0"
        assert rec.report.frames_by_kind == {"acc_sample": 600, "housekeeping": 600,
                                             "sun_pulse": 60, "clock_correlation": 1}
        assert rec.report.counts() == {}
        assert len(rec.log_times_ns) == len(rec.frames)
    assert all(r.frames == frames for r in decoded.values())
    assert decoded["mcap"].metadata.get("scenario_name") == "t"


@pytest.mark.parametrize("fmt", [*CAN, "mcap"])
def test_format_is_found_from_content(tmp_path, fmt) -> None:
    path = tmp_path / f"x.{fmt}"
    write_stream(run(5), path, fmt)
    disguised = tmp_path / "recording.dat"
    shutil.copy(path, disguised)
    assert detect_format(disguised) == fmt
    assert open_stream(disguised).frames == run(5)


def test_misleading_suffix_is_overruled(tmp_path) -> None:
    path = tmp_path / "x.asc"
    write_stream(run(5), path, "asc")
    wrong = tmp_path / "x.log"
    shutil.copy(path, wrong)
    assert open_stream(wrong).format == "asc"


def test_receive_times_follow_the_clock_correlation(tmp_path) -> None:
    frames = run(20)
    times = receive_times_ns(frames, latency_ns=RECEIVE_LATENCY_NS, edge_ms=True)
    assert times[1] == 624_736_800_000_000_000 + 2_000_000
    path = tmp_path / "x.log"
    write_stream(frames, path, "log")
    rec = open_stream(path)
    assert rec.log_times_ns[0] == pytest.approx(624_736_800_002_000_000, abs=1000)
    assert all(b > a for a, b in zip(rec.log_times_ns, rec.log_times_ns[1:], strict=False))


def test_blf_walker_reads_what_python_can_reads(tmp_path) -> None:
    path = tmp_path / "x.blf"
    write_stream(run(1500), path, "blf")
    ref = [(m.arbitration_id, bytes(m.data)) for m in can.BLFReader(path)]
    from sdanc_ground.telemetry.blf_reader import iter_blf
    from sdanc_ground.telemetry.can_assembler import CanFrameAssembler
    from sdanc_ground.telemetry.can_codec import default_codec
    from sdanc_ground.telemetry.inputs import InputLimits

    seen = []

    class Spy(CanFrameAssembler):
        def feed(self, frame_id, data, where, t):
            seen.append((frame_id, bytes(data)))
            super().feed(frame_id, data, where, t)

    # message by message (batch=False): the batch decode equals it (tests/telemetry/
    # test_can_batch.py) and feeds the assembler only what falls off the batch
    report = DecodeReport(str(path), "blf")
    asm = Spy(default_codec(), report)
    for _ in iter_blf(io.BytesIO(path.read_bytes()), asm, report, InputLimits().max_chunk_bytes,
                      batch=False):
        pass
    assert seen == ref and not report.issues


def test_truncated_blf_is_reported_although_python_can_is_silent(tmp_path) -> None:
    path = tmp_path / "x.blf"
    write_stream(run(3000), path, "blf")
    data = path.read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[: len(data) // 2])
    list(can.BLFReader(cut))  # python-can: no error
    rec = open_stream(cut)
    assert 0 < len(rec.frames) < len(run(3000))
    assert rec.report.counts().get("truncated")
    assert rec.frames == run(3000)[: len(rec.frames)]
    total = sum(1 for _ in can.BLFReader(path))
    assert rec.report.frames_lost >= total - sum(1 for _ in can.BLFReader(cut)) - 3


@pytest.mark.parametrize("content", [b"", b"\x00" * 100, b"hello world\n", b"LOGG" + b"\x00" * 50])
def test_nothing_decodable_raises_one_line(tmp_path, content) -> None:
    path = tmp_path / "x.blf"
    path.write_bytes(content)
    with pytest.raises(InputUnreadableError) as err:
        open_stream(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    assert err.value.exit_code == 3


def test_missing_file(tmp_path) -> None:
    with pytest.raises(InputUnreadableError, match="cannot read"):
        open_stream(tmp_path / "none.mcap")


def test_unknown_output_format(tmp_path) -> None:
    with pytest.raises(UsageError):
        write_stream(run(2), tmp_path / "x.xyz")


# -- sequence checks (format independent) ---------------------------------------------------


def _acc(seq: int, sclk: int) -> AccSample:
    return AccSample(seq % 256, sclk, 0, 0, True, True)


def _check(frames) -> DecodeReport:
    report = DecodeReport("mem", "test")
    check_sequence(columns_from_frames(frames), report, cycle_ms=50)
    return report


def test_clean_stream_has_no_issue_across_counter_wraps() -> None:
    assert _check([_acc(k, 1000 + 50 * k) for k in range(600)]).counts() == {}


def test_gap_counts_the_missing_samples() -> None:
    frames = [_acc(k, 1000 + 50 * k) for k in range(10) if k not in (4, 5, 6)]
    report = _check(frames)
    assert report.counts() == {"sequence_gap": 1} and report.frames_lost == 3
    assert report.issues[0].where == "frame 4" and report.issues[0].sclk_ms == 1350


def test_gap_longer_than_a_counter_period() -> None:
    report = _check([_acc(0, 1000), _acc(300, 1000 + 50 * 300)])
    assert report.counts()["sequence_gap"] == 1 and report.frames_lost == 299


def test_duplicate_and_out_of_order() -> None:
    f = [_acc(k, 1000 + 50 * k) for k in range(6)]
    report = _check([f[0], f[1], f[1], f[2], f[4], f[3], f[5]])
    # the late sample fills its slot: nothing is missing
    assert report.counts() == {"duplicate": 1, "out_of_order": 1} and report.frames_lost == 0


def test_clock_jump_and_recovery() -> None:
    frames = [_acc(k, 1000 + 50 * k) for k in range(8)]
    frames[4] = _acc(4, 9_999_999)  # a lone bogus clock value: repaired from its neighbours
    report = _check(frames)
    assert report.counts() == {"corrupt_field": 1} and report.frames_lost == 0
    report = _check([_acc(0, 1000), _acc(1, 1080), _acc(2, 1130)])
    assert report.counts() == {"clock_jump": 1}


def test_other_kinds_checked_on_their_clocks() -> None:
    p = [SunPulse(1_000_000 * k, 10) for k in range(1, 4)]
    report = _check([p[0], p[2], p[1], p[1]])
    assert report.counts() == {"out_of_order": 1, "duplicate": 1}


def test_clock_step_back_is_one_issue() -> None:
    """A -2 s SCLK step while the counter continues: one clock_jump, and the housekeeping and
    sun pulses after it are on the new segment's clock (none out of order)."""
    frames = []
    for k in range(400):
        step = -2000 if k >= 200 else 0
        frames.append(_acc(k, 1000 + 50 * k + step))
        if k % 10 == 0:
            frames.append(SunPulse((1000 + 50 * k + step) * 1000 + 7, 10))
    report = _check(frames)
    assert report.counts() == {"clock_jump": 1} and report.frames_lost == 0


def test_counter_jump_and_sclk_wrap_lose_nothing() -> None:
    start = (1 << 32) - 50 * 100
    frames = [_acc(k + (17 if k >= 50 else 0), (start + 50 * k) % (1 << 32)) for k in range(300)]
    frames += [SunPulse(((start + 50 * k) % (1 << 32)) * 1000, 10) for k in range(0, 300, 7)]
    report = _check(frames)
    assert report.counts() == {"sequence_jump": 1} and report.frames_lost == 0
