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


def test_power_within_2_percent_at_the_large_angles_of_an_unstable_pass(passes):
    """4 W run until the nutation passes 58 deg: 5 s windows within 2 % of the window-mean truth
    up to 31 deg (the spin fit follows the sink's spin change there), within the stated sigma
    beyond (+10 % at 38 deg, where the spin halves within 10 s)."""
    name = "diss-acc4-large"
    passes.sim(name, "dissipation-3w", ("dissipation.power_w=4.0", "duration_s=121"))
    win = passes.replay(name, overrides=("detectors.dissipation.coast_window_s=5",)
                        ).view.analysis.dissipation
    truth = passes.truth(name)
    t, p = truth.t.to_numpy(), truth.dissipation_w.to_numpy()
    true_p = np.array([p[(t >= a) & (t <= b)].mean()
                       for a, b in zip(win.t_start, win.t_end, strict=True)])
    rel = win.power_w / true_p - 1.0
    z = (win.power_w - true_p) / win.sigma_w
    large = win.nutation_deg > 20.0
    assert win.nutation_deg.max() > 35.0 and large.sum() >= 3
    assert np.max(np.abs(rel[win.nutation_deg < 32.0])) < 0.02
    assert np.max(np.abs(z)) < 3.0
