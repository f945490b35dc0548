"""The columnar pass timeline and sequence checks equal the frame-by-frame reference
(``reference_timeline.py``, the first implementation) on random damaged streams: gaps, clock
steps both ways, counter jumps, flipped SCLK bits, corrupt counters, duplicates, swaps, the SCLK
wrap, and the other frame kinds interleaved (late, repeated, before the first sample)."""

from __future__ import annotations

import random
from dataclasses import astuple

import numpy as np
import pytest

from sdanc_ground.telemetry import sequence, timeline
from sdanc_ground.telemetry.columns import columns_from_frames
from sdanc_ground.telemetry.frames import (
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Housekeeping,
    SpinThrusterState,
    SunPulse,
)
from sdanc_ground.telemetry.report import DecodeReport

from . import reference_timeline as ref

CYCLE, SEQ_MOD, SCLK_MOD = 50, 256, 1 << 32


def _samples(rng: random.Random, n: int) -> list[AccSample]:
    seq, sclk = rng.randrange(SEQ_MOD), rng.randrange(SCLK_MOD)
    out: list[AccSample] = []
    for _ in range(n):
        r = rng.random()
        if r < 0.02:  # clock step (sometimes off the cycle grid)
            sclk += rng.choice([-1, 1]) * rng.randrange(1, 400) * CYCLE + rng.choice([0, 0, 7])
        elif r < 0.04:  # counter jump
            seq += rng.randrange(2, 50)
        elif r < 0.06:  # gap
            k = rng.randrange(2, 30)
            seq, sclk = seq + k - 1, sclk + (k - 1) * CYCLE
        s = AccSample(seq % SEQ_MOD, sclk % SCLK_MOD, rng.randrange(16), rng.randrange(16),
                      True, rng.random() < 0.9)
        if r > 0.99 and out:
            out.append(out[-1])
        elif 0.98 < r <= 0.99 and out:
            prev = out.pop()
            out += [s, prev]
        elif 0.97 < r <= 0.98:
            out.append(AccSample(s.seq, s.sclk_ms ^ (1 << rng.randrange(32)), s.acc1, s.acc2,
                                 True, True))
        elif 0.96 < r <= 0.97:
            out.append(AccSample((s.seq + rng.randrange(1, SEQ_MOD - 1)) % SEQ_MOD, s.sclk_ms,
                                 s.acc1, s.acc2, True, True))
        else:
            out.append(s)
        seq, sclk = seq + 1, sclk + CYCLE
    return out


def _stream(rng: random.Random, n: int) -> list:
    acc = _samples(rng, n)
    out: list = []
    if acc and rng.random() < 0.3:
        out.append(Housekeeping(acc[0].sclk_ms - CYCLE, 1.0, 0.0, 0, 0, 0, 1, 2, 3, 4))
    for a in acc:
        out.append(a)
        r = rng.random()
        if r < 0.5:
            out.append(Housekeeping(a.sclk_ms, 1.0, 0.0, 0, 0, 0, 1, 2, 3, 4))
        if r < 0.05:
            out.append(Housekeeping(a.sclk_ms, 1.0, 0.0, 0, 0, 0, 1, 2, 3, 5 if r < 0.02 else 4))
        if r > 0.9:
            out.append(SunPulse(a.sclk_ms * 1000 + rng.randrange(50_000), 100))
        if r > 0.97:
            out.append(SunPulse((a.sclk_ms - 3000) * 1000 % (SCLK_MOD * 1000), 100))
        if 0.6 < r < 0.62:
            out.append(AxialCommand(a.sclk_ms, 1, 20))
        if 0.7 < r < 0.71:
            out.append(SpinThrusterState(a.sclk_ms - rng.randrange(2) * 1000, True))
        if 0.8 < r < 0.801:
            out.append(ClockCorrelation(a.sclk_ms, 123))
    return out


@pytest.mark.parametrize("block", range(4))
def test_placement_equals_reference(block: int) -> None:
    for trial in range(block * 300, (block + 1) * 300):
        rng = random.Random(trial)
        samples = _samples(rng, rng.randrange(2, 400))
        cols = columns_from_frames(samples).fields["acc_sample"]
        want = ref.place_samples(samples, CYCLE, SEQ_MOD, SCLK_MOD)
        got = timeline.place_samples(cols, CYCLE, SEQ_MOD, SCLK_MOD)
        for name in ("index", "arrival", "sclk_ms", "ref_after", "offset_after"):
            assert np.array_equal(getattr(got, name), getattr(want, name)), (trial, name)
        assert (got.n_cycles, got.clock0_ms) == (want.n_cycles, want.clock0_ms), trial
        assert [astuple(e) for e in got.events] == [astuple(e) for e in want.events], trial
        assert (timeline.infer_cycle_ms(cols["seq"], cols["sclk_ms"], SEQ_MOD, 20)
                == ref.infer_cycle_ms(samples, SEQ_MOD, 20)), trial


@pytest.mark.parametrize("block", range(3))
def test_sequence_checks_equal_reference(block: int) -> None:
    for trial in range(block * 300, (block + 1) * 300):
        rng = random.Random(10_000 + trial)
        frames = _stream(rng, rng.randrange(1, 300))
        want, got = DecodeReport("x", "mcap"), DecodeReport("x", "mcap")
        ref.check_sequence(frames, want)
        sequence.check_sequence(columns_from_frames(frames), got)
        assert got.issues == want.issues, trial


def test_the_damage_is_there() -> None:
    """The random streams exercise every rule (else equality would prove little)."""
    kinds: set[str] = set()
    for trial in range(300):
        rng = random.Random(10_000 + trial)
        report = DecodeReport("x", "mcap")
        sequence.check_sequence(columns_from_frames(_stream(rng, rng.randrange(1, 300))), report)
        kinds |= {i.kind for i in report.issues}
    assert kinds >= {"sequence_gap", "clock_jump", "sequence_jump", "corrupt_field",
                     "duplicate", "out_of_order"}, kinds
