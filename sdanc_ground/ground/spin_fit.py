"""The ground's spin history: omega_z(t) fitted to every sun pulse and every zero crossing.

The spin rate is a continuous piecewise-linear function of time (knots at every spin-thruster
switch and at most ``knot_spacing_s`` apart), so a constant spin-down acceleration is represented
exactly between switches. Each observation says how far the body turned between two events:

* two consecutive sun-pulse leading edges: the sun's body azimuth turned by 2 pi (p = 1 of
  eq. 36; an interval of several revolutions is a dropout and is left out). With nutation the
  azimuth of a sun outside the nutation cone turns at psi' + phi' (precession plus relative spin),
  faster than omega_z by (|H| - H_z) / I_t: the paper's warning that nutation changes the pulse
  period. The caller passes that rate offset, and it is taken out of each interval;
* two consecutive zero crossings of omega_x: the transverse rate turns by pi, so the integral of
  omega_z is pi / sqrt(-A B) (p = 0.5 / sqrt(-A B) of eq. 36).

The fit is weighted linear least squares on the knot values with a light curvature penalty;
outliers (spurious or missing events) are rejected iteratively. The covariance of the knot values
gives the one-sigma uncertainty of the spin at every sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SUN_TIMING_SIGMA_S = 20e-6
"""One-sigma timing error of a sun-pulse leading edge (us quantization and edge jitter), s."""


@dataclass(frozen=True)
class SpinFit:
    """The fitted spin history on the cycle grid. spin, alpha, sigma in rad/s, rad/s^2, rad/s."""

    spin: np.ndarray
    alpha: np.ndarray
    sigma: np.ndarray
    n_sun: int
    n_crossings: int
    rejected: int


def _antiderivative_basis(t: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Matrix B with B[i, j] = integral from knots[0] to t[i] of the j-th hat function."""
    t = np.clip(t, knots[0], knots[-1])
    n = len(knots)
    out = np.zeros((len(t), n))
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, n - 2)
    h = np.diff(knots)
    # full segments before the one holding t: each contributes h/2 to both of its end hats
    cum = np.zeros((n - 1, n))
    for s in range(n - 1):
        if s:
            cum[s] = cum[s - 1]
            cum[s, s - 1] += h[s - 1] / 2.0
            cum[s, s] += h[s - 1] / 2.0
    out[:] = cum[seg]
    u = t - knots[seg]
    hs = h[seg]
    rows = np.arange(len(t))
    # partial segment: left hat falls from 1 to 1 - u/h, right hat rises from 0 to u/h
    out[rows, seg] += u - u * u / (2.0 * hs)
    out[rows, seg + 1] += u * u / (2.0 * hs)
    return out


def _basis(t: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Matrix of the hat functions' values at t (linear interpolation weights)."""
    n = len(knots)
    t = np.clip(t, knots[0], knots[-1])
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, n - 2)
    w = (t - knots[seg]) / (knots[seg + 1] - knots[seg])
    out = np.zeros((len(t), n))
    rows = np.arange(len(t))
    out[rows, seg] = 1.0 - w
    out[rows, seg + 1] = w
    return out


def make_knots(t0: float, t1: float, switches: np.ndarray, spacing_s: float) -> np.ndarray:
    """Knots at the pass ends and every spin-thruster switch, no two more than spacing_s apart."""
    fixed = np.unique(np.concatenate(([t0, t1], switches[(switches > t0) & (switches < t1)])))
    knots = [fixed[0]]
    for a, b in zip(fixed[:-1], fixed[1:], strict=True):
        pieces = max(1, int(math.ceil((b - a) / spacing_s)))
        knots.extend(np.linspace(a, b, pieces + 1)[1:])
    return np.asarray(knots)


def fit_spin(
    t: np.ndarray,
    prior_spin: np.ndarray,
    sun_edges_s: np.ndarray,
    crossings_s: np.ndarray,
    crossing_sigma_s: float,
    nutation_ratio: float,
    switches_s: np.ndarray,
    sun_rate_offset: np.ndarray | None = None,
    knot_spacing_s: float = 10.0,
    curvature_weight: float = 1e-3,
) -> SpinFit:
    """Fit omega_z(t) on the grid ``t`` (s) to sun edges and omega_x zero crossings (s).

    prior_spin: a spin estimate on the grid (rad/s), used to count revolutions between pulses and
    as a weak prior where no event constrains the fit. nutation_ratio: sqrt(-A B).
    sun_rate_offset: on the grid, how much faster than omega_z the sun's body azimuth turns
    (rad/s); None for none.
    """
    knots = make_knots(float(t[0]), float(t[-1]), switches_s, knot_spacing_s)
    rows: list[np.ndarray] = []
    rhs: list[np.ndarray] = []
    sig: list[np.ndarray] = []
    kinds: list[np.ndarray] = []
    prior_at = np.interp(knots, t, prior_spin)

    def add(a: np.ndarray, b: np.ndarray, turn: np.ndarray, sigma: np.ndarray, kind: int) -> None:
        if len(a) == 0:
            return
        rows.append(_antiderivative_basis(b, knots) - _antiderivative_basis(a, knots))
        rhs.append(turn)
        sig.append(sigma)
        kinds.append(np.full(len(a), kind))

    edges = np.sort(sun_edges_s[(sun_edges_s >= t[0]) & (sun_edges_s <= t[-1])])
    if len(edges) > 1:
        a, b = edges[:-1], edges[1:]
        mean_prior = np.interp(0.5 * (a + b), t, prior_spin)
        revs = np.rint(np.abs(mean_prior) * (b - a) / (2.0 * math.pi))
        keep = revs == 1.0  # several revolutions: a dropout; none: a spurious pulse
        turn = np.full(len(a), 2.0 * math.pi)
        if sun_rate_offset is not None:
            dt = np.diff(t, prepend=t[0])
            area = np.cumsum(0.5 * (sun_rate_offset + np.roll(sun_rate_offset, 1)) * dt)
            turn -= np.interp(b, t, area) - np.interp(a, t, area)
        add(a[keep], b[keep], turn[keep],
            np.abs(mean_prior[keep]) * SUN_TIMING_SIGMA_S * math.sqrt(2.0), 0)
    cross = np.sort(crossings_s[(crossings_s >= t[0]) & (crossings_s <= t[-1])])
    if len(cross) > 1:
        a, b = cross[:-1], cross[1:]
        mean_prior = np.interp(0.5 * (a + b), t, prior_spin)
        half_turn = math.pi / nutation_ratio
        n_half = np.rint(np.abs(mean_prior) * (b - a) / half_turn)
        keep = n_half == 1.0
        add(a[keep], b[keep], np.full(int(keep.sum()), half_turn),
            np.abs(mean_prior[keep]) * crossing_sigma_s * math.sqrt(2.0), 1)

    n = len(knots)
    # weak prior (so unconstrained stretches follow the onboard estimate) and curvature penalty
    prior_sigma = np.maximum(np.abs(prior_at) * 0.05, 1e-3)
    d2 = np.zeros((max(n - 2, 0), n))
    for i in range(n - 2):
        d2[i, i:i + 3] = (1.0, -2.0, 1.0)
    if rows:
        a_obs = np.vstack(rows)
        y_obs = np.concatenate(rhs)
        s_obs = np.concatenate(sig)
        kind = np.concatenate(kinds)
    else:
        a_obs, y_obs, s_obs, kind = np.zeros((0, n)), np.zeros(0), np.zeros(0), np.zeros(0)
    keep = np.ones(len(y_obs), dtype=bool)
    coef = prior_at.copy()
    cov = np.diag(prior_sigma**2)
    for _ in range(4):
        w = 1.0 / s_obs[keep]
        scale = float(np.median(s_obs)) if len(s_obs) else 1.0
        a_all = np.vstack([a_obs[keep] * w[:, None], np.eye(n) / prior_sigma[:, None],
                           d2 * (curvature_weight / max(scale, 1e-12))])
        y_all = np.concatenate([y_obs[keep] * w, prior_at / prior_sigma, np.zeros(n - 2)])
        coef, *_ = np.linalg.lstsq(a_all, y_all, rcond=None)
        resid = (a_obs @ coef - y_obs) / s_obs
        chi = float(np.sqrt(np.mean(resid[keep] ** 2))) if keep.any() else 1.0
        new_keep = np.abs(resid) < max(5.0, 5.0 * chi)
        cov = np.linalg.pinv(a_all.T @ a_all) * max(chi, 1.0) ** 2
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    basis = _basis(t, knots)
    spin = basis @ coef
    sigma = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", basis, cov, basis), 0.0))
    alpha = np.gradient(spin, t) if len(t) > 1 else np.zeros_like(spin)
    return SpinFit(
        spin=spin,
        alpha=alpha,
        sigma=sigma,
        n_sun=int(((kind == 0) & keep).sum()),
        n_crossings=int(((kind == 1) & keep).sum()),
        rejected=int((~keep).sum()),
    )
