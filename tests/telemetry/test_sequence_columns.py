"""The columnar sequence check reports exactly what the frame-by-frame walk reports."""

from __future__ import annotations

import random

import pytest

from fixtures.regenerate import DAMAGED, GOLDEN
from sdanc_ground.telemetry.columns import columns_from_frames
from sdanc_ground.telemetry.frames import (
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Housekeeping,
    SunPulse,
)
from sdanc_ground.telemetry.report import DecodeReport
from sdanc_ground.telemetry.sequence import check_sequence, infer_cycle_ms
from sdanc_ground.telemetry.sequence_columns import check_sequence_columns, infer_cycle_ms_columns
from sdanc_ground.telemetry.stream import open_stream


def irregular_stream(n: int, seed: int) -> list:
    """Cycles of 50 ms with gaps, wraps, repeats, clock jumps (and returns), out-of-order and
    duplicated housekeeping, sun pulses and clock correlations."""
    rng = random.Random(seed)
    frames: list = []
    seq, sclk = 0, 10_000
    for i in range(n):
        r = rng.random()
        if r < 0.03:
            step = rng.randrange(2, 300)  # a gap (sometimes longer than a counter period)
            seq, sclk = seq + step, sclk + 50 * step
        elif r < 0.05:
            sclk += rng.choice((-1, 1)) * rng.randrange(1, 5000)  # a clock jump
            seq += 1
        elif r < 0.07:
            pass  # the same sample again
        else:
            seq, sclk = seq + 1, sclk + 50
        acc = AccSample(seq % 256, sclk, i % 1024, (3 * i) % 1024, True, True)
        frames.append(acc)
        if rng.random() < 0.02:
            frames.append(AccSample(acc.seq, acc.sclk_ms, acc.acc1 + 1, acc.acc2, True, True))
        hk_sclk = sclk if rng.random() > 0.03 else sclk - rng.randrange(0, 200)
        frames.append(Housekeeping(hk_sclk, 1.0, 0.0, 0.1, -0.1, 0.0, 5.0, 2, i, i))
        if rng.random() < 0.1:
            frames.append(SunPulse(sclk * 1000 - rng.randrange(0, 80_000), 400))
        if rng.random() < 0.05:
            frames.append(AxialCommand(sclk, 1, 40))
        if rng.random() < 0.02:
            frames.append(ClockCorrelation(sclk - rng.randrange(0, 100), 10**18 + i))
    return frames


def reports(frames: list, cycle_ms: int | None = None) -> tuple[list, list]:
    by_frames, by_columns = DecodeReport("x", "mcap"), DecodeReport("x", "mcap")
    check_sequence(frames, by_frames, cycle_ms)
    check_sequence_columns(columns_from_frames(frames), by_columns, cycle_ms)
    return by_frames.issues, by_columns.issues


@pytest.mark.parametrize("seed", range(6))
def test_columns_check_equals_the_frame_walk(seed) -> None:
    frames = irregular_stream(3000, seed)
    by_frames, by_columns = reports(frames)
    assert len(by_frames) > 50  # the stream is irregular enough to exercise every rule
    assert {i.kind for i in by_frames} >= {"sequence_gap", "sequence_wrap", "clock_jump",
                                           "duplicate", "out_of_order"}
    assert by_columns == by_frames
    assert infer_cycle_ms_columns(columns_from_frames(frames)) == infer_cycle_ms(frames)


def test_cycle_inference_ties_and_given_cycle() -> None:
    frames = [AccSample(i % 256, 40 * i + 10 * (i // 2), 0, 0, True, True) for i in range(9)]
    cols = columns_from_frames(frames)
    assert infer_cycle_ms_columns(cols) == infer_cycle_ms(frames)
    assert infer_cycle_ms_columns(columns_from_frames([])) == infer_cycle_ms([])
    assert reports(irregular_stream(500, 9), cycle_ms=40)[0] == reports(
        irregular_stream(500, 9), cycle_ms=40)[1]


@pytest.mark.parametrize("path", [GOLDEN / "run.mcap", GOLDEN / "run.blf",
                                  *sorted(DAMAGED.glob("*.mcap"))], ids=lambda p: p.name)
def test_fixtures_report_the_same(path) -> None:
    frames = open_stream(path).frames
    by_frames, by_columns = reports(frames)
    assert by_columns == by_frames
