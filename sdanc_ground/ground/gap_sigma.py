"""What a telemetry gap leaves in the best estimate's sigmas: the spin's path inside it, the
rates the smoother read off the accumulators joined across it."""

from __future__ import annotations

import numpy as np

from .estimator_settings import SmootherSettings
from .events import runs
from .smoother import time_constants

_NEGLIGIBLE_TAUS = 20.0
"""Filter time constants past which a decaying gap term (e^-20) is left out."""


def gap_spin_sigma(spin: np.ndarray, sigma: np.ndarray, filled: np.ndarray) -> np.ndarray:
    """The spin sigma with what a telemetry gap hides (rad/s): inside a gap the fit can only join
    its two edges, while the spin may have taken any path between them (the thrusters may have
    stopped anywhere in it): half the change across the gap, at one sigma."""
    out = sigma.copy()
    for i, j in runs(filled):
        delta = abs(float(spin[min(j, len(spin) - 1)] - spin[max(i - 1, 0)]))
        out[i:j] = np.hypot(out[i:j], 0.5 * delta)
    return out


def gap_rates_sigma(wt: np.ndarray, filled: np.ndarray, tau_s: np.ndarray, h: float,
                    settings: SmootherSettings = SmootherSettings()) -> np.ndarray:
    """The one-sigma (rad/s) a telemetry gap leaves in omega_x, omega_y per cycle. Inside a gap
    the smoother reads the accumulators joined across it as data, so its rates there are not
    the body's: ``gap_rel`` of the larger rate amplitude (wt, rad/s) within ``gap_edge_taus``
    filter time constants of the gap's edges, decaying at the time constant (``tau_s``, s per
    cycle; h the cycle, s) on either side of it (the forward pass carries it after the gap, the
    backward pass before it); 0 away from gaps. Where two gaps' terms overlap the larger is
    taken (each already stands for the whole amplitude)."""
    out = np.zeros(len(wt))
    decay = time_constants(tau_s, h)
    for i, j in runs(filled):
        near = slice(int(np.searchsorted(decay, decay[i] - settings.gap_edge_taus)),
                     int(np.searchsorted(decay, decay[j - 1] + settings.gap_edge_taus,
                                         side="right")))
        amp = settings.gap_rel * float(np.max(wt[near]))
        # beyond _NEGLIGIBLE_TAUS time constants what is left of it is below 1e-8 of itself
        lo = int(np.searchsorted(decay, decay[i] - _NEGLIGIBLE_TAUS))
        hi = int(np.searchsorted(decay, decay[j - 1] + _NEGLIGIBLE_TAUS, side="right"))
        d = np.concatenate((decay[i] - decay[lo:i], np.zeros(j - i), decay[j:hi] - decay[j - 1]))
        out[lo:hi] = np.maximum(out[lo:hi], amp * np.exp(-d))
    return out
