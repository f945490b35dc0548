"""estimator_divergence: TRE innovations beyond their expected spread, and rising."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..events import Anomaly, events_from_state, runs
from .registry import severity
from .view import DetectionView


def detect(view: DetectionView) -> list[Anomaly]:
    """Windowed RMS of the innovations above ``innovation_factor`` x ``model_error_factor`` x
    the quantization spread, and rising: more than ``rise_factor`` times the level it had
    settled to over the previous ``lookback_s``. The TRE's own transient after the start, a
    gap or a resync decays (convergence) and is not tested, nor the rerun while it resettles."""
    t, rr, p, cfg = view.t, view.rerun, view.params, view.configs.divergence
    nu = rr.innovation
    km = p.inertia.km(p.acc_radius_m)
    # quantization of the half-difference of two floor-quantized counters, in y units:
    # 2 (q^2 / 12) / 4 = q^2 / 24
    expected = p.acc_resolution_mps / km / math.sqrt(24.0)
    h = view.cycles.cycle_ms / 1000.0
    w = max(2, int(cfg.window_s / h))
    if len(t) < cfg.min_windows * w:  # too short to tell a settled level from a rise
        return []
    rms = np.sqrt(np.convolve(nu * nu, np.ones(w) / w, mode="same"))
    settle = np.ones(len(t), dtype=bool)
    settle[: cfg.settle_windows * w] = False
    for i, j in runs(view.analysis.suspended):
        settle[i: j + cfg.settle_windows * w] = False
    back = max(1, int(cfg.lookback_s / h))
    past_min = pd.Series(rms).rolling(back, min_periods=1).min().shift(1).bfill().to_numpy()
    rising = rms > cfg.rise_factor * np.maximum(past_min, expected)
    state = settle & rising & (rms > cfg.innovation_factor * expected * cfg.model_error_factor)
    return events_from_state(
        t, state, kind="estimator_divergence", severity=severity("estimator_divergence"),
        persistence_s=cfg.persistence_s,
        summary=lambda i, j: f"TRE innovations {rms[i:j].max() / expected:.0f} times their "
        "expected spread",
        evidence=lambda i, j: {"innovation_rms_rad_s": float(rms[i:j].max()),
                               "expected_rad_s": expected, "window_s": cfg.window_s},
        merge_gap_s=cfg.merge_gap_s,
    )
