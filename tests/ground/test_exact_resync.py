"""Exact rerun resynchronisation from the onboard state snapshots (wire contract 1.1.0).

The recordings are edited with the mcap library and with python-can + cantools (the DBC), not
with this project's codecs: a 60 s gap is cut; from the first complete snapshot after it the
rerun equals the onboard run bit for bit, and comparisons are suspended exactly until there.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from sdanc_ground.ground.replay import replay
from sdanc_ground.params import StateTelemetry

from . import recording_edits as E
from .helpers import assert_same_reconstruction, blf_beside

T0 = 1_000_000  # the fixture scenario's first SCLK, ms
GAP = (T0 + 40_000, T0 + 100_000)
SNAPSHOT_AFTER_S = 120.0  # the first snapshot past the gap (one every state_period_s from 0 s)
COLUMNS = ("spin_rpm", "omega_x", "omega_y", "alpha_z", "misalignment", "deadband_mrad",
           "axial_thruster", "axial_on_ms", "spin_thrusters_on", "mode")


@pytest.fixture(scope="module")
def source(passes):
    return passes.sim("exact150", "fixture", ("duration_s=150",))


@pytest.fixture(scope="module")
def unedited(source, tmp_path_factory):
    """The replay of the unedited recording: the rerun equals the onboard run everywhere."""
    return replay(source / "telemetry.mcap", tmp_path_factory.mktemp("unedited")).reconstruction


def _gap(source, tmp_path, fmt):
    src = source / "telemetry.mcap" if fmt == "mcap" else blf_beside(source)
    rewrite = E.rewrite_mcap if fmt == "mcap" else E.rewrite_blf
    return replay(rewrite(src, tmp_path / f"gap.{fmt}", E.drop_span(*GAP)), tmp_path / "out")


def test_snapshot_period_puts_one_after_the_gap():
    assert SNAPSHOT_AFTER_S % StateTelemetry().state_period_s == 0


@pytest.mark.parametrize("fmt", ["mcap", "blf"])
def test_rerun_exact_from_the_first_snapshot_after_a_gap(source, unedited, tmp_path, fmt):
    result = _gap(source, tmp_path, fmt)
    rec = result.reconstruction
    t = rec.t.to_numpy()
    assert np.array_equal(t, unedited.t.to_numpy())
    from_snap = t >= SNAPSHOT_AFTER_S - 1e-9
    for col in COLUMNS:
        assert col in rec.columns, col
        mine, ref = rec[col].to_numpy()[from_snap], unedited[col].to_numpy()[from_snap]
        assert np.array_equal(mine, ref), col  # bit for bit, not approximately
    # the onboard's own axial commands (telemetered) and the rerun's agree exactly too
    assert np.array_equal(rec.axial_on_ms.to_numpy()[from_snap],
                          rec.onboard_axial_on_ms.to_numpy()[from_snap])
    # inside the gap the rerun had lost the state: the restore is what made it exact
    inside = (t >= 40.0) & ~from_snap
    assert not np.array_equal(rec.omega_x.to_numpy()[inside], unedited.omega_x.to_numpy()[inside])


def test_comparisons_suspended_until_the_snapshot(source, tmp_path):
    result = _gap(source, tmp_path, "mcap")
    loud = [a for a in result.anomalies if a.severity != "info"]
    assert [a.kind for a in loud] == ["telemetry_gap"], [(a.kind, a.t_start) for a in loud]
    (window,) = result.view.resyncs
    t = result.reconstruction.t.to_numpy()
    assert window.exact and window.end == window.resync
    assert t[window.resync] == pytest.approx(SNAPSHOT_AFTER_S)
    assert t[window.start] == pytest.approx(40.0, abs=0.06)


def test_snapshot_loss_counted(source, tmp_path):
    loss = _gap(source, tmp_path, "mcap").recording.report.to_dict()["loss_by_kind"]
    state = loss["sdanc_state"]
    # one every 30 s from 0 s: 0, 30 and 120 s kept, 60 and 90 s lost in the gap; the one at
    # 150 s, the last cycle, was still being sent when the recording ended: not counted
    assert (state["kept"], state["lost"], state["sent"]) == (3, 2, 5)


def test_incomplete_snapshot_is_lost_not_used(source, unedited, tmp_path):
    def drop_one_word(msgs):
        hit = [m for m in msgs if m.kind == "sdanc_state"
               and m.clock_ms() == T0 + 120_000 and m.data["index"] == 7]
        assert len(hit) == 1
        return [m for m in msgs if m is not hit[0]]

    def edit(msgs):
        return drop_one_word(E.drop_span(*GAP)(msgs))

    result = replay(E.rewrite_mcap(source / "telemetry.mcap", tmp_path / "g.mcap", edit),
                    tmp_path / "out")
    loss = result.recording.report.to_dict()["loss_by_kind"]["sdanc_state"]
    assert (loss["kept"], loss["lost"]) == (2, 3)
    # no complete snapshot after the gap: the restart is from the housekeeping, not exact
    (window,) = result.view.resyncs
    assert not window.exact
    rec = result.reconstruction
    t = rec.t.to_numpy()
    assert not np.array_equal(rec.omega_x.to_numpy()[t >= SNAPSHOT_AFTER_S],
                              unedited.omega_x.to_numpy()[t >= SNAPSHOT_AFTER_S])


def test_schema_1_0_0_golden_replays_as_before(tmp_path):
    root = E.Path(__file__).resolve().parents[2] / "fixtures" / "legacy"
    result = replay(root / "run.v1_0_0.mcap", tmp_path / "out")
    assert result.recording.report.schema_version == "1.0.0"
    assert_same_reconstruction(tmp_path / "out" / "reconstruction.csv",
                               root / "run.v1_0_0.mcap.reconstruction.csv")
    doc = json.loads((tmp_path / "out" / "anomalies.json").read_text())
    expected = json.loads((root / "run.v1_0_0.mcap.anomalies.json").read_text())
    assert doc["anomalies"] == expected["anomalies"]
    state = result.recording.report.to_dict()["loss_by_kind"]["sdanc_state"]
    assert (state["kept"], state["lost"]) == (0, 0)
