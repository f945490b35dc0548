"""The rerun cut at onboard snapshots and stepped in parallel (``ground/rerun_split``).

Its result must be ``rerun``'s bit for bit in every case: where the rerun reproduces the onboard
(the joins hold), where it does not (a what-if tunable: every join fails), and where a snapshot
was damaged on the way (a word edited with the mcap library: the segment started from it is
thrown away). The worker processes are real forks.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

from sdanc_ground.ground import rerun_split
from sdanc_ground.ground.estimator_settings import EstimatorSettings
from sdanc_ground.ground.replay import assemble, replay_parameters
from sdanc_ground.ground.rerun import RerunTrack, rerun, rerun_segment
from sdanc_ground.telemetry.stream import open_stream

from . import recording_edits as E

T0 = 1_000_000  # the fixture scenario's first SCLK, ms
TIMEOUT_S = 120.0


@pytest.fixture(scope="module")
def source(passes):
    return passes.sim("split240", "fixture", ("duration_s=240",))


def _cycles(path):
    recording = open_stream(path)
    params, _, estimators, _ = replay_parameters(recording, None, ())
    cycles = assemble(recording.columns, params.acc_counter_bits, str(path),
                      placement=recording.placement)
    return cycles, params, estimators.sdanc


def _same_track(a: RerunTrack, b: RerunTrack) -> bool:
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name), equal_nan=True)
               for f in fields(RerunTrack))


@pytest.mark.parametrize("parts", [2, 4])
def test_split_equals_the_sequential_rerun(source, parts):
    cycles, params, tunables = _cycles(source / "telemetry.mcap")
    plan = rerun_split.plan(cycles, (), (), parts)
    assert len(plan.cuts) == parts - 1
    snapshots = dict(cycles.snapshots)
    for k in plan.cuts:  # the premise: the rerun's own state at each cut is the onboard's
        _, state = rerun_segment(cycles, params, tunables, (), (), 0, k + 1)
        assert rerun_split.same_state(state, snapshots[k])
    got, _ = rerun_split.start(cycles, params, tunables, plan, TIMEOUT_S)()
    assert _same_track(got, rerun(cycles, params, tunables))


def test_what_if_tunables_fail_every_join_and_still_equal_the_sequential(source):
    cycles, params, tunables = _cycles(source / "telemetry.mcap")
    what_if = replace(tunables, k4_boost=tunables.k4_boost * 2.0 + 1.0)
    plan = rerun_split.plan(cycles, (), (), 3)
    _, state = rerun_segment(cycles, params, what_if, (), (), 0, plan.cuts[0] + 1)
    assert not rerun_split.same_state(state, dict(cycles.snapshots)[plan.cuts[0]])
    got, _ = rerun_split.start(cycles, params, what_if, plan, TIMEOUT_S)()
    want = rerun(cycles, params, what_if)
    assert _same_track(got, want)
    assert not _same_track(want, rerun(cycles, params, tunables))  # the what-if bites


INF_HIGH_WORD = 0x7FF00  # bits 44-63 of +inf (its low words are 0)


@pytest.mark.parametrize("double,word,change", [
    (0, 0, lambda w: w ^ 1),  # its length: no longer restores
    (20, 0, lambda w: w ^ 1),  # inside the estimator state: restores wrongly
    # the elapsed clock 2^16 times too long (exponent bit 56: 120 s -> 91 days): it disagrees
    # with t_prev; restored, the next step integrated over those days (the replay hung)
    (1, 2, lambda w: w ^ (1 << 12)),
    (6, 2, lambda w: INF_HIGH_WORD),  # the ZCD count infinite: once an OverflowError
])
def test_a_damaged_snapshot_at_a_cut_is_not_used(source, tmp_path, double, word, change):
    """One word of one double of the snapshot at the cut changed with the mcap library (words
    of 22 bits, three a double, the low bits first)."""
    cycles, params, tunables = _cycles(source / "telemetry.mcap")
    cut = rerun_split.plan(cycles, (), (), 2).cuts[0]
    at_ms = int(cycles.sclk_ms[cut])

    def edit(msgs):
        hit = [m for m in msgs if m.kind == "sdanc_state" and m.data["sclk_ms"] == at_ms
               and m.data["index"] == 3 * double + word]
        assert len(hit) == 1
        hit[0].data["word"] = change(hit[0].data["word"])
        return msgs

    damaged = E.rewrite_mcap(source / "telemetry.mcap", tmp_path / "d.mcap", edit)
    cycles, params, tunables = _cycles(damaged)
    plan = rerun_split.plan(cycles, (), (), 2)
    assert plan.cuts == (cut,)  # the damaged snapshot still decodes: the cut is made there
    got, _ = rerun_split.start(cycles, params, tunables, plan, TIMEOUT_S)()
    assert _same_track(got, rerun(cycles, params, tunables))


def test_short_passes_are_not_cut(source):
    cycles, _, _ = _cycles(source / "telemetry.mcap")
    minimum = EstimatorSettings().worker.rerun_segment_min_s
    assert rerun_split.parts_for(cycles, minimum) == 1  # 240 s < 300 s
    assert rerun_split.parts_for(cycles, 100.0) == min(2, rerun_split.usable_cores())


def test_segments_after_a_failed_join_are_not_left_running(source):
    """A what-if split in 4 fails its first join: the segments after it are not wanted, and
    every worker is reaped (none left running or a zombie). In a fresh process, where the
    workers fork."""
    body = f"""
        from dataclasses import replace
        from pathlib import Path
        from sdanc_ground.ground import rerun_split
        from tests.ground.test_rerun_split import _cycles
        from tests.ground.helpers import children

        cycles, params, tunables = _cycles(Path({str(source / "telemetry.mcap")!r}))
        what_if = replace(tunables, k4_boost=tunables.k4_boost * 2.0 + 1.0)
        wait = rerun_split.start(cycles, params, what_if, rerun_split.plan(cycles, (), (), 4),
                                 120.0)
        assert len(children()) == 4  # every segment forked
        wait()
        assert children() == [], children()
    """
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(body)], capture_output=True,
                          text=True, timeout=300, cwd=Path(__file__).resolve().parents[2])
    assert done.returncode == 0, done.stderr


def test_the_track_joins_its_parts_as_the_joined_table_converts():
    """``rerun.track`` fills each column part by part: equal (values and types) to converting the
    concatenated table, fractions, NaN, infinities and -0.0 included."""
    import warnings
    from types import SimpleNamespace

    from sdanc_ground.ground.rerun import _DTYPE, RERUN_COLUMNS, track

    rng = np.random.default_rng(3)
    table = rng.normal(size=(60, len(RERUN_COLUMNS))) * 1e3
    table[::7], table[3::11], table[5::13], table[6::13] = np.nan, np.inf, 0.0, -0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # NaN and inf cast to integers
        want = {name: table[:, j].astype(_DTYPE.get(name, np.float64))
                for j, name in enumerate(RERUN_COLUMNS)}
        got = track([table[:25], table[25:25], table[25:]],
                    SimpleNamespace(filled=np.zeros(60, dtype=bool)))
    for name in RERUN_COLUMNS:
        x, y = want[name], getattr(got, name)
        assert x.dtype == y.dtype, name
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), name
