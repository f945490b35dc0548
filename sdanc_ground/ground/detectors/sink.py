"""Dissipated power from the growth of the transverse momentum, window by window (eq. 44)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...params import Inertia
from ..best_estimate import sink_residual
from .config import DissipationConfig


@dataclass(frozen=True)
class DissipationWindows:
    """Per coasting window (m windows): span t_start / t_end (s), dissipated power ``power_w``
    and its one-sigma ``sigma_w`` (W), the window's nutation ``nutation_deg``, and the power
    scaled to the reference nutation ``power_at_reference_w`` / ``sigma_at_reference_w`` (W)."""

    t_start: np.ndarray
    t_end: np.ndarray
    power_w: np.ndarray
    sigma_w: np.ndarray
    nutation_deg: np.ndarray
    power_at_reference_w: np.ndarray
    sigma_at_reference_w: np.ndarray


def dissipation_windows(t: np.ndarray, filled: np.ndarray, wx: np.ndarray, wy: np.ndarray,
                        ht2: np.ndarray, hz: np.ndarray, impulse: np.ndarray, inertia: Inertia,
                        cfg: DissipationConfig) -> DissipationWindows:
    """Dissipated power per window of ``cfg.coast_window_s``, from the best omega_x / omega_y
    (rad/s), H_t^2 ((N m s)^2), H_z (N m s) and the delivered axial impulse (N m s) per cycle.

    The energy sink keeps |H| and moves momentum from the spin axis to the transverse plane: for
    a near-symmetric body d(H_t^2)/dt = 2 P It Iz / (It - Iz), whatever the spin-down torque about
    z does. Between firings that is the whole change; a firing of impulse J about y adds
    2 H_y J + J^2, which is known from the delivered impulse and the smoothed omega_y, and taken
    out. A straight-line fit of what remains over each window gives P and its uncertainty; P at
    the reference nutation scales with theta^2 (eq. 44). Windows with filled cycles are skipped.
    """
    it, iz = inertia.transverse, inertia.iz
    gain = (it - iz) / (2.0 * it * iz)
    residual = sink_residual(wx, wy, impulse, inertia)
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    rows = []
    ref = math.radians(cfg.reference_deg)
    n_win = max(int(round(cfg.coast_window_s / dt)), cfg.min_window_cycles)
    for a in range(0, len(t) - n_win + 1, n_win):
        b = a + n_win
        if filled[a:b].any():
            continue
        tt = t[a:b] - t[a:b].mean()
        slope, icpt = np.polyfit(tt, residual[a:b], 1)
        resid = residual[a:b] - (slope * tt + icpt)
        # residuals are correlated (nutation ripple, the estimate's own noise): inflate to count
        # roughly one independent sample per correlation time
        s_slope = math.sqrt(float(resid @ resid) / max(len(tt) - 2, 1) / float(tt @ tt)) \
            * math.sqrt(max(1.0, cfg.correlation_s / dt))
        theta = math.atan2(math.sqrt(max(float(np.mean(ht2[a:b])), 0.0)),
                           float(np.mean(np.abs(hz[a:b]))))
        power = gain * slope
        scale = (ref / theta) ** 2 if theta > cfg.min_scaling_nutation_rad else float("nan")
        rows.append((t[a], t[b - 1], power, gain * s_slope, math.degrees(theta),
                     power * scale, gain * s_slope * scale))
    cols = np.array(rows, dtype=float).reshape(-1, 7).T
    return DissipationWindows(*cols)
