"""Causal building blocks of the accelerometer checks: a trailing drift fit, frozen counters."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FitSpan:
    """How long a trailing fit is: ``length_s`` (s) or ``periods`` nutation periods, whichever
    is longer, at most ``max_s`` (s); no fit from a stretch shorter than ``min_s`` (s)."""

    length_s: float
    periods: float
    max_s: float
    min_s: float


def trailing_slope(t: np.ndarray, x: np.ndarray, phase: np.ndarray, lam: np.ndarray, s0: int,
                   e: int, fit: FitSpan) -> tuple[float, float, int, bool] | None:
    """Slope of ``x`` (m/s, so m/s^2) over the trailing fit ending at cycle ``e``, not before
    cycle ``s0``, with the nutation ripple fitted out when the fit spans a whole period.

    ``phase`` is the integrated nutation phase (rad) and ``lam`` the nutation rate (rad/s) per
    cycle. Returns (slope, its one-sigma, first cycle used, ripple fitted), or None when the
    stretch is shorter than ``fit.min_s``.
    """
    period = 2.0 * math.pi / lam[e] if lam[e] > 0.0 else math.inf
    length = min(max(fit.length_s, fit.periods * period), fit.max_s)
    s = max(s0, int(np.searchsorted(t, t[e] - length)))
    span = float(t[e] - t[s])
    if span < fit.min_s or e - s < 8:
        return None
    tt = t[s: e + 1] - t[s] - 0.5 * span
    ripple = span >= period
    cols = [np.ones_like(tt), tt]
    if ripple:
        c, sn = np.cos(phase[s: e + 1]), np.sin(phase[s: e + 1])
        cols += [c, sn, tt * c, tt * sn]
    design = np.column_stack(cols)
    y = x[s: e + 1]
    # one SVD gives both the least-squares solution and its covariance (lstsq and a pinv of
    # the normal matrix took two, most of the detection stage's time); singular directions are
    # cut as lstsq's rcond would (relative to the largest singular value)
    u, sv, vt = np.linalg.svd(design, full_matrices=False)
    inv = np.where(sv > sv[0] * max(design.shape) * np.finfo(float).eps, 1.0 / sv, 0.0)
    coef = vt.T @ (inv * (u.T @ y))
    resid = y - design @ coef
    dof = max(len(y) - design.shape[1], 1)
    var_slope = float((vt[:, 1] * inv) @ (vt[:, 1] * inv)) * float(resid @ resid) / dof
    return float(coef[1]), math.sqrt(max(var_slope, 0.0)), s, ripple


def frozen_state(d: np.ndarray, thrust_counts: np.ndarray, gap: np.ndarray, need: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Per cycle and accelerometer: frozen, and since which cycle (-1 where not frozen).

    ``d`` (n, 2) are the counter increments, ``thrust_counts`` (n,) the nominal thrust's velocity
    change in counts (the other counter is compared less it), ``gap`` (n,) the cycles a telemetry
    gap spoils (they restart the watch). An accelerometer is frozen while its counter has not
    changed since a cycle after which the other one (less the thrust) spanned ``need`` counts:
    a healthy pair cannot do that (the difference moves both, the common mode is the thrust).
    """
    n = len(d)
    other = np.cumsum(d, axis=0) + thrust_counts[:, None]
    frozen = np.zeros((n, 2), dtype=bool)
    since = np.full((n, 2), -1, dtype=int)
    for i in (0, 1):
        o = other[:, 1 - i]
        last, lo, hi = 0, o[0], o[0]
        di = d[:, i]
        for k in range(n):
            if di[k] != 0 or gap[k]:
                last, lo, hi = k, o[k], o[k]
                continue
            lo, hi = min(lo, o[k]), max(hi, o[k])
            if hi - lo >= need:
                frozen[k, i] = True
                since[k, i] = last
    return frozen, since


@dataclass(frozen=True)
class PairSignals:
    """The accelerometer pair as the causal checks read it (n cycles, SI).

    v: (n, 2) each accumulator less the nominal thrust's velocity change, m/s; on_s: (n,) axial
    on-time in each cycle, s; thrust_dv: (n,) the nominal thrust's velocity change, m/s; spin,
    wt, lam: (n,) the rerun's spin and transverse rate and the nutation rate, rad/s; phase: (n,)
    the integrated nutation phase, rad; seg_start: (n,) the first cycle of each cycle's stretch
    free of gaps; ends: the last cycle of each window of ``w`` cycles.
    """

    v: np.ndarray
    on_s: np.ndarray
    thrust_dv: np.ndarray
    spin: np.ndarray
    wt: np.ndarray
    lam: np.ndarray
    phase: np.ndarray
    seg_start: np.ndarray
    ends: np.ndarray
    w: int


def pair_signals(t: np.ndarray, dt: float, steps: np.ndarray, on_s: np.ndarray, q: float,
                 a_thrust: float, spin: np.ndarray, wt: np.ndarray, ratio: float,
                 gap: np.ndarray, w: int) -> PairSignals:
    """The pair's signals from the cycle ``dt`` (s), the counter ``steps`` (n, 2), the axial
    on-time per cycle (s), the quantum ``q`` (m/s), the nominal axial acceleration (m/s^2), the
    rerun's rates, the nutation ratio, the gap mask and the window length ``w`` (cycles)."""
    thrust_dv = np.cumsum(on_s) * a_thrust  # along -z: the counts read minus this
    v = np.cumsum(steps, axis=0) * q + thrust_dv[:, None]
    lam = spin * ratio
    phase = np.concatenate(([0.0], np.cumsum(lam[:-1]) * dt))
    idx = np.arange(len(gap))
    seg = np.minimum(np.maximum.accumulate(np.where(gap, idx + 1, 0)), len(gap) - 1)
    ends = np.arange(len(t) // w) * w + w - 1
    return PairSignals(v, on_s, thrust_dv, spin, wt, lam, phase, seg, ends, w)
