"""Dissipated power against the plant's exact value, with a 10 % axial thrust error."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.mark.parametrize("error", [0.1, -0.1])
def test_thrust_error_is_fitted_not_read_as_dissipation(passes, error):
    name = f"diss2-thrust{error:g}"
    passes.sim(name, "dissipation-3w", ("dissipation.power_w=2", "duration_s=100",
                                        f"actuators.axial_thrust_error=[{error},{error}]"))
    win = passes.replay(name).view.analysis.dissipation
    assert win.thrust_level == pytest.approx(1.0 + error, abs=0.03)
    truth = passes.truth(name)
    true_p = np.interp(0.5 * (win.t_start + win.t_end), truth.t, truth.dissipation_w)
    z = (win.power_w - true_p) / win.sigma_w
    # the nominal thrust level would bias the power by about 13 %
    assert abs(np.median(win.power_w / true_p - 1.0)) < 0.06
    assert np.sqrt(np.mean(z * z)) < 1.5
