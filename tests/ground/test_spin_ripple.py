"""The spin's ripple with the nutation, against Euler's equations integrated by scipy."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sdanc_ground.ground.spin_ripple import spin_ripple
from sdanc_ground.params import RPM, Inertia

INERTIA = Inertia(4980.0, 5020.0, 3000.0)  # the plant's: Ix != Iy, so the spin ripples


def _torque_free(spin_rpm: float, nutation_deg: float, seconds: float = 30.0, h: float = 0.01):
    """Body rates of the torque-free asymmetric body (Euler's equations, DOP853 to 1e-12)."""
    ix, iy, iz = INERTIA.ix, INERTIA.iy, INERTIA.iz
    wz = spin_rpm * RPM
    w0 = [iz * wz * math.tan(math.radians(nutation_deg)) / ix, 0.0, wz]

    def euler(_, w):
        return [(iy - iz) / ix * w[1] * w[2], (iz - ix) / iy * w[2] * w[0],
                (ix - iy) / iz * w[0] * w[1]]

    t = np.arange(0.0, seconds, h)
    sol = solve_ivp(euler, (0.0, seconds), w0, method="DOP853", t_eval=t, rtol=1e-12,
                    atol=1e-14)
    return t, sol.y


@pytest.mark.parametrize("spin_rpm, nutation_deg", [(40.0, 30.0), (60.0, 5.0), (5.0, 10.0)])
def test_ripple_is_the_spin_less_its_nutation_period_mean(spin_rpm, nutation_deg):
    periods = 8.0 * math.pi / (spin_rpm * RPM * INERTIA.nutation_ratio())  # 8 ripple periods
    t, (wx, wy, wz) = _torque_free(spin_rpm, nutation_deg, seconds=periods)
    # the period mean of omega_z: a whole number of its ripple periods (pi / lambda) averaged
    lam = float(np.mean(wz)) * INERTIA.nutation_ratio()
    n = int(round(math.pi / lam / (t[1] - t[0])))
    mean = np.convolve(wz, np.ones(n) / n, mode="same")
    inner = slice(n, len(t) - n)
    swing = wz[inner] - mean[inner]
    got = spin_ripple(wx, wy, mean, INERTIA)[inner]
    assert np.std(swing) > 1e-7  # there is a ripple to find
    # what remains is the discrete window's own error (n samples for pi / lambda)
    assert np.std(got - swing) < 0.02 * np.std(swing)
    assert abs(np.mean(got)) < 0.02 * np.std(swing)


def test_no_ripple_for_a_symmetric_body():
    sym = Inertia(5000.0, 5000.0, 3000.0)
    wx, wy = np.cos(np.linspace(0, 20, 500)), np.sin(np.linspace(0, 20, 500))
    assert np.allclose(spin_ripple(0.1 * wx, 0.1 * wy, np.full(500, 6.0), sym), 0.0, atol=1e-15)
