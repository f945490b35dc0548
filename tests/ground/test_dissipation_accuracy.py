"""Dissipated power against the plant's exact value: 0.5 to 4 W, and a 10 % thrust error."""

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
