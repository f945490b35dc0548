"""A real telemetry gap of any length at any spin rate raises exactly one telemetry_gap and
nothing else above info (issue 9): gaps of 1 s to 5 min cut with the mcap library (and one with
python-can and cantools in a BLF) early at high spin, mid-pass, and over the end of the
spin-down where the spin thrusters stop inside the gap at 1-5 rpm."""

from __future__ import annotations

import numpy as np
import pytest

from sdanc_ground.ground.replay import replay
from sdanc_ground.telemetry.stream import open_stream, write_stream

from . import recording_edits as E

T0 = 1_000_000  # the first SCLK of every built-in scenario, ms
SCENARIOS = {
    # 70 rpm in the sun for 380 s (the spin-down goes on to about 38 rpm)
    "high": ("nominal", ("duration_s=380", "sun.eclipse_exit_s=0")),
    # 16 rpm in the sun: the spin thrusters stop at 182.45 s at 1 rpm, the pass ends at 340 s
    "end": ("nominal", ("initial.spin_rpm=16", "sun.eclipse_exit_s=0", "duration_s=340")),
    # the nominal pass's start: 70 rpm in eclipse (the SRE on zero crossings)
    "eclipse": ("nominal", ("duration_s=200",)),
}
STOP_S = 182.45  # the spin-down's end in "end", s
CASES = [
    # (scenario, gap start s, gap length s)
    ("high", 20.0, 1.0),  # a short gap at high spin: the exact restart from a snapshot
    ("high", 20.0, 20.0),
    ("high", 20.0, 60.0),
    pytest.param("high", 20.0, 120.0, marks=pytest.mark.slow),
    pytest.param("high", 20.0, 300.0, marks=pytest.mark.slow),
    ("high", 160.0, 60.0),
    ("end", 100.0, 20.0),
    ("end", STOP_S - 0.5, 1.0),
    ("end", STOP_S - 10.0, 20.0),
    ("end", STOP_S - 30.0, 60.0),
    ("end", STOP_S - 60.0, 120.0),
    pytest.param("end", 30.0, 300.0, marks=pytest.mark.slow),
    ("eclipse", 20.0, 20.0),
    ("eclipse", 100.0, 60.0),
]


def _source(passes, name, fmt):
    scenario, overrides = SCENARIOS[name]
    mcap = passes.sim(f"sweep-{name}", scenario, overrides) / "telemetry.mcap"
    if fmt == "mcap":
        return mcap
    blf = mcap.with_suffix(".blf")
    if not blf.exists():  # the CAN log as the spacecraft's CAN logger would have written it
        rec = open_stream(mcap)
        write_stream(list(rec.frames), blf, "blf", rec.metadata)
    return blf


def _only_the_gap(passes, tmp_path, name, start_s, length_s, fmt="mcap"):
    lo, hi = T0 + int(start_s * 1000), T0 + int((start_s + length_s) * 1000)
    rewrite = E.rewrite_mcap if fmt == "mcap" else E.rewrite_blf
    path = rewrite(_source(passes, name, fmt), tmp_path / f"gap.{fmt}", E.drop_span(lo, hi))
    result = replay(path, tmp_path / "out")
    loud = [a for a in result.anomalies if a.severity != "info"]
    assert [a.kind for a in loud] == ["telemetry_gap"], \
        [(a.kind, a.severity, round(a.t_start, 2), a.summary) for a in loud]
    assert loud[0].t_end == pytest.approx(start_s + length_s, abs=0.06)
    assert loud[0].evidence["cycles_missing"] == int(length_s * 20)  # 50 ms cycles
    return result


@pytest.mark.parametrize(("name", "start_s", "length_s"), CASES)
def test_one_telemetry_gap_only(passes, tmp_path, name, start_s, length_s):
    _only_the_gap(passes, tmp_path, name, start_s, length_s)


def test_blf_gap_over_the_end_of_the_spin_down(passes, tmp_path):
    """The same in the CAN log, cut with python-can and cantools: the stop inside the gap is
    judged from the telemetered state after it (1 rpm: on target), not flagged."""
    result = _only_the_gap(passes, tmp_path, "end", STOP_S - 60.0, 120.0, "blf")
    assert "spin_down_termination" not in {a.kind for a in result.anomalies}


@pytest.mark.parametrize("length_s", [60.0, 120.0])
def test_best_spin_across_a_gap_over_the_stop(passes, tmp_path, length_s):
    """The spin-down thrusters stop unseen inside the gap: after it the best spin follows the
    telemetered state (within 0.5 % of the truth; the deceleration before the gap, carried on,
    put it 3-4 times too high), and inside it the sigma covers the path it cannot see."""
    result = _only_the_gap(passes, tmp_path, "end", STOP_S - length_s / 2, length_s)
    rec = result.reconstruction
    truth = passes.truth("sweep-end")
    t = rec.t.to_numpy()
    true_rpm = np.interp(t, truth.t.to_numpy(), truth.spin_rpm.to_numpy())
    best, sigma = rec.best_spin_rpm.to_numpy(), rec.sigma_spin_rpm.to_numpy()
    after = t > STOP_S + length_s / 2 + 1.0
    assert np.max(np.abs(best[after] / true_rpm[after] - 1.0)) < 5e-3
    inside = rec.filled.to_numpy()
    assert np.max(np.abs(best[inside] - true_rpm[inside]) / sigma[inside]) < 3.0


@pytest.mark.parametrize(("name", "start_s", "length_s"), [("high", 20.0, 20.0),
                                                            ("eclipse", 100.0, 60.0)])
def test_the_rates_sigma_holds_in_and_around_a_gap(passes, tmp_path, name, start_s, length_s):
    """Inside a gap the smoother reads the accumulators joined across it as data: the stated
    sigmas of omega_x, omega_y and the nutation cover what that leaves, in the gap and while
    the filter recovers after it (z RMS in the thousands before ``gap_rates_sigma``)."""
    result = _only_the_gap(passes, tmp_path, name, start_s, length_s)
    rec = result.reconstruction
    truth = passes.truth(f"sweep-{name}")
    t = rec.t.to_numpy()
    near = (t > start_s - 10.0) & (t < start_s + length_s + 10.0)
    for best, sigma, true in (("best_omega_x", "sigma_omega_x", "omega_x"),
                              ("best_omega_y", "sigma_omega_y", "omega_y"),
                              ("best_nutation_deg", "sigma_nutation_deg", "nutation_deg")):
        z = (rec[best].to_numpy() - np.interp(t, truth.t.to_numpy(), truth[true].to_numpy())) \
            / rec[sigma].to_numpy()
        assert np.sqrt(np.mean(z[near] ** 2)) < 2.0, (best, np.sqrt(np.mean(z[near] ** 2)))
    # and no more than an error could be: the rates err by at most twice their amplitude
    amplitude = np.hypot(np.interp(t, truth.t, truth.omega_x), np.interp(t, truth.t, truth.omega_y))
    assert np.max(rec.sigma_omega_x.to_numpy()[near]) < 2.0 * np.max(amplitude[near])
