"""Dissipated power against the plant's exact value: 0.5 to 4 W, a 10 % thrust error, and the
large angles the unstable 4 W pass reaches."""

from __future__ import annotations

import numpy as np
import pytest


def _errors(passes, name, power_w, error=0.0):
    passes.sim(name, "dissipation-3w", (f"dissipation.power_w={power_w}", "duration_s=100",
                                        f"actuators.axial_thrust_error=[{error},{error}]"))
    win = passes.replay(name).view.analysis.dissipation
    truth = passes.truth(name)
    true_p = np.interp(0.5 * (win.t_start + win.t_end), truth.t, truth.dissipation_w)
    return win, win.power_w / true_p - 1.0, (win.power_w - true_p) / win.sigma_w


@pytest.mark.parametrize("power_w", [0.5, 4.0])
def test_power_within_2_percent_at_the_ends_of_the_range(passes, power_w):
    win, rel, z = _errors(passes, f"diss-acc{power_w:g}", power_w)
    print(f"\n{power_w} W: median rel {np.median(rel):+.4f}, max |rel| {np.max(np.abs(rel)):.4f}"
          f", rms z {np.sqrt(np.mean(z * z)):.2f}, nutation up to {win.nutation_deg.max():.1f}")
    assert len(rel) >= 5
    assert abs(np.median(rel)) < 0.02
    assert np.max(np.abs(z)) < 3.0


@pytest.mark.parametrize("error", [0.1, -0.1])
def test_thrust_error_is_fitted_not_read_as_dissipation(passes, error):
    win, rel, z = _errors(passes, f"diss2-thrust{error:g}", 2.0, error)
    # the nominal thrust level would bias the power by about 13 %
    assert win.thrust_level == pytest.approx(1.0 + error, abs=2.0 * win.thrust_level_sigma)
    assert abs(np.median(rel)) < 0.02
    assert np.max(np.abs(z)) < 3.0


def _large_angle_windows(passes, *overrides):
    """The 4 W pass run until the nutation passes 58 deg, in 5 s windows: the estimate, its
    relative error and z against the plant's power averaged over each window."""
    name = "diss-acc4-large"
    passes.sim(name, "dissipation-3w", ("dissipation.power_w=4.0", "duration_s=121"))
    view = passes.replay(name, key=f"{name}{'-'.join(overrides)}", overrides=(
        "detectors.dissipation.coast_window_s=5", *overrides)).view
    win = view.analysis.dissipation
    truth = passes.truth(name)
    t, p = truth.t.to_numpy(), truth.dissipation_w.to_numpy()
    true_p = np.array([p[(t >= a) & (t <= b)].mean()
                       for a, b in zip(win.t_start, win.t_end, strict=True)])
    return view.best, win, win.power_w / true_p - 1.0, (win.power_w - true_p) / win.sigma_w


def test_power_within_2_percent_at_the_large_angles_of_an_unstable_pass(passes):
    """Every 5 s window within 2 % of the window-mean truth up to 38 deg, where the spin falls
    by a third within 10 s: the spin fit's knots follow the crossings there, and the rounds run
    until the spin has converged."""
    best, win, rel, z = _large_angle_windows(passes)
    assert win.nutation_deg.max() > 35.0 and (win.nutation_deg > 20.0).sum() >= 3
    assert np.max(np.abs(rel)) < 0.02
    assert np.max(np.abs(z)) < 3.0
    # the rounds went on past the two of a small-angle pass, and stopped converged
    assert 2 < best.rounds < 8 and best.converged


@pytest.mark.slow
@pytest.mark.parametrize("overrides", [("spin_fit.large_angle_knot_spacing_s=10",
                                        "spin_fit.large_angle_events_per_knot=6"),
                                       ("smoother.large_angle_iterations=2",)])
def test_large_angles_need_the_dense_knots_and_the_converged_rounds(passes, overrides):
    """The same pass with 10 s knots at every angle, or with only two rounds, misses 2 % at
    31 deg or beyond (+9 % at 38 deg; +2.6 % at 31 deg)."""
    _, win, rel, _ = _large_angle_windows(passes, *overrides)
    assert np.max(np.abs(rel[win.nutation_deg > 30.0])) > 0.02
