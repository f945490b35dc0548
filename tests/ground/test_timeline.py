"""Real-world telemetry (issue 9): recordings edited with the mcap / python-can / cantools
libraries; each discontinuity is named once, at the right time, and the rerun is back in step."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from sdanc_ground.ground.replay import replay
from sdanc_ground.telemetry.columns import columns_from_frames
from sdanc_ground.telemetry.frames import AccSample, frame_sclk_ms
from sdanc_ground.telemetry.sequence import ISSUE_OF
from sdanc_ground.telemetry.stream import open_stream
from sdanc_ground.telemetry.timeline import place_samples

from . import recording_edits as E
from .helpers import blf_beside

T0 = 1_000_000  # the fixture scenario's first SCLK, ms
EDITS = {
    "gap60": (E.drop_span(T0 + 40_000, T0 + 100_000), "telemetry_gap", 100.0),
    "gap1": (E.drop_span(T0 + 40_000, T0 + 41_000), "telemetry_gap", 41.0),
    "step+2": (E.shift_clock_from(T0 + 60_000, 2_000), "clock_jump", 60.0),
    "step-2": (E.shift_clock_from(T0 + 60_000, -2_000), "clock_jump", 60.0),
    "step+0.1": (E.shift_clock_from(T0 + 60_000, 100), "clock_jump", 60.0),
    "step-10": (E.shift_clock_from(T0 + 60_000, -10_000), "clock_jump", 60.0),
    "seq": (E.jump_seq_from(T0 + 60_000, 17), "sequence_jump", 60.0),
    "wrap": (E.shift_all((1 << 32) - T0 - 30_000), None, None),
    "sclk_bit": (E.set_field_at(T0 + 60_000, "sclk_ms", lambda v: v ^ (1 << 31)), None, None),
    "seq_bad": (E.set_field_at(T0 + 60_000, "seq", lambda v: (v + 100) % 256), None, None),
    "dup_swap": (E.duplicate_and_swap(T0 + 60_000), None, None),
}


@pytest.fixture(scope="module")
def source(passes):
    return passes.sim("tl150", "fixture", ("duration_s=150",))


def _replay(source, tmp_path, name, fmt="mcap"):
    edit = EDITS[name][0]
    # the CAN log as the spacecraft's CAN logger would have written it
    src = source / "telemetry.mcap" if fmt == "mcap" else blf_beside(source)
    rewrite = E.rewrite_mcap if fmt == "mcap" else E.rewrite_blf
    path = rewrite(src, tmp_path / f"{name}.{fmt}", edit)
    return replay(path, tmp_path / f"{name}-out")


def _loud(result):
    return [a for a in result.anomalies if a.severity != "info"]


@pytest.mark.parametrize("name", sorted(EDITS))
def test_one_kind_at_the_step(source, tmp_path, name):
    result = _replay(source, tmp_path, name)
    _, kind, at = EDITS[name]
    loud = _loud(result)
    if kind is None:
        assert loud == [], [(a.kind, a.t_start, a.summary) for a in loud]
        return
    assert [a.kind for a in loud] == [kind], [(a.kind, a.t_start, a.summary) for a in loud]
    assert loud[0].t_end == pytest.approx(at, abs=0.06)
    if kind == "clock_jump":
        assert loud[0].evidence["clock_step_ms"] == EDITS[name][0].__closure__[0].cell_contents


def test_gap_rerun_back_in_step(source, tmp_path):
    """Within 30 s of the end of a 60 s gap: spin within 0.5 % of the onboard, axial commands
    identical again."""
    rec = _replay(source, tmp_path, "gap60").reconstruction
    t = rec.t.to_numpy()
    after = (t >= 130.0) & ~rec.filled.to_numpy()
    ob, mine = rec.onboard_spin_rpm.to_numpy()[after], rec.spin_rpm.to_numpy()[after]
    assert np.max(np.abs(mine - ob) / np.abs(ob)) < 0.005
    assert np.array_equal(rec.axial_on_ms.to_numpy()[after],
                          rec.onboard_axial_on_ms.to_numpy()[after])
    assert int(rec.filled.sum()) == 1200


def test_blf_gap(source, tmp_path):
    result = _replay(source, tmp_path, "gap60", "blf")
    assert [a.kind for a in _loud(result)] == ["telemetry_gap"]


def _samples(n, cycle=50, start=1000):
    return [AccSample(i % 256, start + i * cycle, 0, 0, True, True) for i in range(n)]


def test_flipped_high_bit_allocates_nothing():
    s = _samples(40)
    s[20] = AccSample(s[20].seq, s[20].sclk_ms ^ (1 << 31), 0, 0, True, True)
    s[30] = AccSample(s[30].seq, s[30].sclk_ms ^ (1 << 30), 0, 0, True, True)
    pl = place_samples(columns_from_frames(s).fields["acc_sample"], 50, 256, 1 << 32)
    assert pl.n_cycles <= 40
    assert [e.kind for e in pl.events] == ["corrupt_field", "corrupt_field"]


def test_wrap_and_long_gap_bounded():
    s = _samples(10, start=(1 << 32) - 200) + [
        AccSample((10 + 72_000 * 3) % 256, ((1 << 32) - 200 + (10 + 72_000 * 3) * 50) % (1 << 32),
                  0, 0, True, True)]
    s.append(AccSample((s[-1].seq + 1) % 256, (s[-1].sclk_ms + 50) % (1 << 32), 0, 0, True, True))
    pl = place_samples(columns_from_frames(s).fields["acc_sample"], 50, 256, 1 << 32)
    assert pl.n_cycles < 100  # longer than max_gap_s: a break of the grid, not an allocation
    assert [e.kind for e in pl.events] == ["telemetry_gap"]
    assert pl.events[0].cycles_missing == 72_000 * 3


GAPS = {"gap60": (T0 + 40_000, T0 + 100_000), "gap1": (T0 + 40_000, T0 + 41_000)}


@pytest.mark.parametrize("name", sorted(EDITS))
def test_loss_per_kind(source, tmp_path, name):
    """kept + lost = sent for every kind where inferable; a gap loses what was in it, kind by
    kind; a discontinuity that loses nothing counts nothing."""
    loss = _replay(source, tmp_path, name).recording.report.to_dict()["loss_by_kind"]
    for kind, v in loss.items():
        if v["sent"] != "unknown":
            assert v["kept"] + v["lost"] == v["sent"], kind
    frames = list(open_stream(source / "telemetry.mcap").frames)
    lo, hi = GAPS.get(name, (0, 0))
    inside = Counter(f.KIND for f in frames if lo <= frame_sclk_ms(f) < hi)
    assert loss["acc_sample"]["lost"] == inside["acc_sample"]
    assert loss["housekeeping"]["lost"] == inside["housekeeping"]
    assert loss["sun_pulse"]["lost"] == inside["sun_pulse"]
    total = Counter(f.KIND for f in frames)
    assert loss["acc_sample"]["sent"] == total["acc_sample"]
    assert loss["sun_pulse"]["sent"] == total["sun_pulse"]
    if name not in GAPS:
        assert all(v["lost"] == 0 for v in loss.values()), loss
    else:
        assert loss["axial_command"]["lost"] == "unknown"


LONG_GAPS = {
    "early_5min": (T0 + 20_000, T0 + 320_000),  # 70 -> 45 rpm: high spin, five minutes
    "late_low_spin": (T0 + 780_000, T0 + 800_000),  # 4 -> 2 rpm, the end of the spin-down
}


@pytest.mark.parametrize("name", sorted(LONG_GAPS))
def test_long_gap_on_the_spin_down(passes, tmp_path, name):
    """A gap of minutes at high spin, or near the end of the spin-down at a few rpm: one
    telemetry_gap, nothing else above info (no divergence, missed crossing or mismatch from the
    gap); the rerun back within 0.5 % of the onboard spin 30 s after it; losses per kind."""
    src = passes.sim("nominal", "nominal") / "telemetry.mcap"
    lo, hi = LONG_GAPS[name]
    result = replay(E.rewrite_mcap(src, tmp_path / f"{name}.mcap", E.drop_span(lo, hi)),
                    tmp_path / f"{name}-out")
    loud = _loud(result)
    assert [a.kind for a in loud] == ["telemetry_gap"], [(a.kind, a.t_start) for a in loud]
    assert loud[0].t_end == pytest.approx((hi - T0) / 1000, abs=0.06)
    rec = result.reconstruction
    after = (rec.t.to_numpy() >= (hi - T0) / 1000 + 30) & ~rec.filled.to_numpy()
    ob, mine = rec.onboard_spin_rpm.to_numpy()[after], rec.spin_rpm.to_numpy()[after]
    assert np.max(np.abs(mine - ob) / np.abs(ob)) < 0.005
    loss = result.recording.report.loss_by_kind
    frames = list(open_stream(src).frames)
    inside = Counter(f.KIND for f in frames if lo <= frame_sclk_ms(f) < hi)
    for kind in ("acc_sample", "housekeeping", "sun_pulse"):
        assert loss[kind]["kept"] + loss[kind]["lost"] == loss[kind]["sent"]
    assert loss["acc_sample"]["lost"] == inside["acc_sample"]
    assert loss["housekeeping"]["lost"] == inside["housekeeping"]
    # sun_count counts the pulses the onboard chain accepted: not the first ones after the
    # eclipse exit at 240 s (inside the early gap)
    assert 0 <= inside["sun_pulse"] - loss["sun_pulse"]["lost"] <= 3


def test_blf_unedited_is_exact(source, tmp_path):
    """The CAN log carries no parameter load: the rerun starts from the first telemetered spin
    estimate, recovered exactly from its wire grid, and equals the onboard SDANC (nothing
    raised, not even a one-grid-step estimate difference)."""
    path = E.rewrite_blf(blf_beside(source), tmp_path / "base.blf", E.shift_all(0))
    result = replay(path, tmp_path / "replay")
    assert result.anomalies == [], [(a.kind, a.t_start, a.summary) for a in result.anomalies]




@pytest.mark.parametrize("name", ["step+2", "step-2", "seq"])
def test_blf_clock_steps(source, tmp_path, name):
    """The CAN log edited with python-can and cantools: the same one kind at the step, nothing
    else, and nothing lost."""
    result = _replay(source, tmp_path, name, "blf")
    _, kind, at = EDITS[name]
    loud = _loud(result)
    assert [a.kind for a in loud] == [kind], [(a.kind, a.t_start, a.summary) for a in loud]
    assert loud[0].t_end == pytest.approx(at, abs=0.06)
    loss = result.recording.report.loss_by_kind
    assert all(v["lost"] == 0 for v in loss.values()), loss
    issues = result.recording.report.counts()
    assert issues.get(ISSUE_OF[loud[0].evidence["timeline_kind"]]) == 1, issues
