"""The spin's ripple at twice the nutation frequency, from the smoothed transverse rates.

The spin fit follows the events, each a turn of the body over a whole interval: its spin is the
rate averaged over a nutation period. With Ix != Iy the body's own spin ripples about that
average (eq. 31's omega_x omega_y term): |H| is kept while H_t^2 = (Ix wx)^2 + (Iy wy)^2 swings
at twice the nutation rate, so H_z = sqrt(|H|^2 - H_t^2) swings against it. At 30 deg nutation
that is 0.03 rpm RMS at 40 rpm, 15x the fitted spin's sigma; it grows as the nutation squared.
"""

from __future__ import annotations

import numpy as np

from ..params import Inertia


def spin_ripple(wx: np.ndarray, wy: np.ndarray, spin: np.ndarray, inertia: Inertia) -> np.ndarray:
    """The spin's magnitude |omega_z| less its nutation-period mean, rad/s, from the rates wx,
    wy and the fitted (period-mean) spin, rad/s (the ground's spin is a magnitude throughout).

    Over a nutation (eqs. 12-13: wx' = A Omega wy, wy' = B Omega wx) the rates trace an ellipse
    wx = a cos(phi), wy = b sin(phi) with b^2 = -B/A a^2, and a^2 = wx^2 - (A/B) wy^2 at every
    instant. So the mean of H_t^2 over the period, a^2 (Ix^2 - Iy^2 B/A) / 2, is known
    sample by sample, with no window to reach past a firing (which changes a) or the pass's
    ends; to first order in the ripple, d omega_z = -(H_t^2 - its mean) / (2 Iz^2 Omega).
    """
    a, b = inertia.a, inertia.b
    ht2 = (inertia.ix * wx) ** 2 + (inertia.iy * wy) ** 2
    mean_ht2 = (wx * wx - (a / b) * wy * wy) * (inertia.ix**2 - inertia.iy**2 * b / a) / 2.0
    return -(ht2 - mean_ht2) / (2.0 * inertia.iz**2 * np.maximum(np.abs(spin), 1e-3))
