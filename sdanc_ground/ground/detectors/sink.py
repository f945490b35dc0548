"""Dissipated power from the growth of the transverse momentum, window by window (eqs. 41-44).

The energy sink of eqs. 41-43 scales omega_x and omega_y by the same rate k and takes from
omega_z what keeps |H|: d(H_t^2)/dt = 2 k H_t^2 and dT/dt = k D with D = Dx wx^2 + Dy wy^2
(Dx = Ix - Ix^2/Iz, Dy likewise). So exactly, at any nutation angle, P = -dT/dt =
-D / (2 H_t^2) d(H_t^2)/dt, and with eq. 44 (P = lambda theta^2):
d(H_t^2)/dt = lambda theta^2 (-2 H_t^2 / D). Integrated, H_t^2 less the firings' share is a
straight line in R(t) = integral of theta^2 (-2 H_t^2 / D) dt whose slope is lambda; the power is
lambda theta^2 over the window and lambda theta_ref^2 at the reference -- no small-angle step.

The firings' share: a firing of impulse g J about y adds 2 H_y g J + g^2 J^2 to H_t^2, where J
is the commanded (and effect-ratio corrected) impulse and g the axial thrust level, one number
per pass, fitted over the pass from the same relation: away from the smoother's start and end
transients and below ``max_fit_nutation_deg``, where the estimate's amplitude holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...params import Inertia
from .config import DissipationConfig


@dataclass(frozen=True)
class DissipationWindows:
    """Per coasting window (m windows): span t_start / t_end (s), dissipated power ``power_w``
    and its one-sigma ``sigma_w`` (W), the window's nutation ``nutation_deg``, and the power at
    the reference nutation ``power_at_reference_w`` / ``sigma_at_reference_w`` (W).
    ``thrust_level`` / ``thrust_level_sigma``: the fitted axial thrust over the commanded one
    (1 nominal) that the firings' share used, and its one-sigma (one per pass)."""

    t_start: np.ndarray
    t_end: np.ndarray
    power_w: np.ndarray
    sigma_w: np.ndarray
    nutation_deg: np.ndarray
    power_at_reference_w: np.ndarray
    sigma_at_reference_w: np.ndarray
    thrust_level: float
    thrust_level_sigma: float


def _energy_factor(wx: np.ndarray, wy: np.ndarray, inertia: Inertia) -> np.ndarray:
    """D = Dx wx^2 + Dy wy^2 per cycle, J: dT/dt = k D when the sink grows H_t^2 at 2 k."""
    ix, iy, iz = inertia.ix, inertia.iy, inertia.iz
    return (ix - ix * ix / iz) * wx * wx + (iy - iy * iy / iz) * wy * wy


def _sink_regressor(wx: np.ndarray, wy: np.ndarray, ht2: np.ndarray, hz: np.ndarray,
                    inertia: Inertia, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """theta^2 per cycle (rad^2) and R(t) = cumsum(theta^2 (-2 H_t^2 / D)) dt, (N m s)^2 / W."""
    d = _energy_factor(wx, wy, inertia)
    theta2 = np.arctan2(np.sqrt(np.maximum(ht2, 0.0)), np.abs(hz)) ** 2
    # where the transverse rate vanishes, H_t^2 / D tends to its symmetric-body limit
    sym = 2.0 * inertia.transverse * inertia.iz / (inertia.transverse - inertia.iz)
    ratio = np.where(np.abs(d) > 1e-300, -2.0 * ht2 / np.where(d == 0, 1.0, d), sym)
    rate = theta2 * ratio
    return theta2, np.concatenate(([0.0], np.cumsum(rate[:-1]))) * dt


def _firing_shares(wy: np.ndarray, impulse: np.ndarray, inertia: Inertia
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative 2 H_y J and J^2, (N m s)^2: a firing in cycle i shows from sample i + 1."""
    lin = np.concatenate(([0.0], np.cumsum(2.0 * inertia.iy * wy * impulse)[:-1]))
    sq = np.concatenate(([0.0], np.cumsum(impulse * impulse)[:-1]))
    return lin, sq


def _thrust_level(ht2: np.ndarray, r: np.ndarray, lin: np.ndarray, sq: np.ndarray,
                  ok: np.ndarray, dt: float, cfg: DissipationConfig) -> tuple[float, float]:
    """The axial thrust level g (commanded = 1) and its one-sigma, fitted over the ``ok`` cycles.

    H_t^2 = c + lambda R + g (2 H_y J) + g^2 J^2 (eq. 44's constant lambda over the fit),
    linearised in the J^2 term about the last g. The sigma counts one independent residual per
    ``cfg.correlation_s`` and is floored at ``cfg.thrust_sigma_floor``. Where the firings cannot
    be told from the sink (too few cycles, no firing, a sigma beyond the design tolerance or a
    level further than ``cfg.max_thrust_error`` from 1): g = 1 with the tolerance as its sigma.
    """
    fallback = 1.0, cfg.thrust_tolerance
    if ok.sum() < 3 * cfg.min_window_cycles or np.ptp(lin[ok]) == 0.0:
        return fallback
    g, sg = 1.0, cfg.thrust_tolerance
    for _ in range(cfg.thrust_iterations):
        design = np.column_stack([np.ones(int(ok.sum())), r[ok], lin[ok] + 2.0 * g * sq[ok]])
        target = ht2[ok] + g * g * sq[ok]
        coef, *_ = np.linalg.lstsq(design, target, rcond=None)
        res = target - design @ coef
        cov = np.linalg.pinv(design.T @ design) * float(res @ res) / max(len(res) - 3, 1)
        sg = math.sqrt(max(cov[2, 2], 0.0) * max(1.0, cfg.correlation_s / dt))
        g = float(coef[2])
    if not (sg < cfg.thrust_tolerance and abs(g - 1.0) < cfg.max_thrust_error):
        return fallback
    return g, max(sg, cfg.thrust_sigma_floor)


def dissipation_windows(t: np.ndarray, filled: np.ndarray, wx: np.ndarray, wy: np.ndarray,
                        ht2: np.ndarray, hz: np.ndarray, impulse: np.ndarray, inertia: Inertia,
                        cfg: DissipationConfig) -> DissipationWindows:
    """Dissipated power per window of ``cfg.coast_window_s``, from the best omega_x / omega_y
    (rad/s), H_t^2 ((N m s)^2), H_z (N m s) and the delivered axial impulse (N m s) per cycle.

    Per window a straight-line fit of H_t^2, less the firings' share at the fitted thrust level,
    against R(t) gives lambda and its uncertainty; the sigma adds the thrust level's share and
    the relative model error ``cfg.model_floor`` (which covers the unstable pass's large angles:
    +1.3 % at 38 deg), and an absolute term that holds at 0 W: the smoothed rates'
    amplitude error drifting within the window, read as a growth of H_t^2 at the relative rate
    ``cfg.amplitude_drift_rad_s2`` / Omega (1/s), i.e. a power |D| times that. Windows with
    filled cycles, or within ``cfg.edge_s`` of the pass's ends, are skipped.
    """
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    theta2, r = _sink_regressor(wx, wy, ht2, hz, inertia, dt)
    # the apparent growth of a drifting amplitude error, as a power (W) per cycle
    drift_w = np.abs(_energy_factor(wx, wy, inertia)) * cfg.amplitude_drift_rad_s2 / np.maximum(
        np.abs(hz) / inertia.iz, 1e-3)
    lin, sq = _firing_shares(wy, impulse, inertia)
    n_edge = int(round(cfg.edge_s / dt))
    interior = np.zeros(len(t), dtype=bool)
    interior[n_edge: len(t) - n_edge] = True
    fit = interior & ~filled & (theta2 < math.radians(cfg.max_fit_nutation_deg) ** 2)
    g, sg = _thrust_level(ht2, r, lin, sq, fit, dt, cfg)
    residual = ht2 - g * lin - g * g * sq
    rows = []
    ref2 = math.radians(cfg.reference_deg) ** 2
    n_win = max(int(round(cfg.coast_window_s / dt)), cfg.min_window_cycles)
    inflate = math.sqrt(max(1.0, cfg.correlation_s / dt))
    for a in range(0, len(t) - n_win + 1, n_win):
        b = a + n_win
        if filled[a:b].any() or not interior[a:b].all():
            continue
        rr = r[a:b] - r[a:b].mean()
        den = float(rr @ rr)
        if den <= 0.0:
            continue
        lam = float(rr @ residual[a:b]) / den
        resid = residual[a:b] - residual[a:b].mean() - lam * rr
        s_stat = math.sqrt(float(resid @ resid) / max(n_win - 2, 1) / den) * inflate
        # how lambda moves with g: the slope of the firings' share against R in this window
        share = float(rr @ (lin[a:b] + 2.0 * g * sq[a:b])) / den
        th2 = float(np.mean(theta2[a:b]))
        s_drift = float(np.mean(drift_w[a:b])) / max(th2, 1e-12)  # as a lambda, W / rad^2
        s_lam = math.sqrt(s_stat**2 + (share * sg) ** 2 + (cfg.model_floor * lam) ** 2
                          + s_drift**2)
        rows.append((t[a], t[b - 1], lam * th2, s_lam * th2, math.degrees(math.sqrt(th2)),
                     lam * ref2, s_lam * ref2))
    cols = np.array(rows, dtype=float).reshape(-1, 7).T
    return DissipationWindows(*cols, thrust_level=g, thrust_level_sigma=sg)
