"""nutation_not_converging: the nutation above the deadband and not coming down."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..events import Anomaly, events_from_state, runs
from .registry import severity
from .view import DetectionView


def detect(view: DetectionView) -> list[Anomaly]:
    """Per sample: above the limit and not falling, or above it for too long.

    The limit is the deadband (or the angle the controller's rate floor allows, if larger) times
    ``deadband_margin`` plus ``margin_deg``. Not falling: the least-squares slope over the last
    ``trend_s`` is >= 0; too long: above the limit for more than ``grace_s`` whatever the trend.
    Events need ``trend_s`` of persistence.
    """
    t, cfg, p = view.t, view.configs.nutation, view.params
    nut = view.best.nutation_rad
    db = view.rerun.deadband_rad
    rate_floor_angle = np.arctan2(p.rate_floor * p.inertia.transverse,
                                  p.inertia.iz * np.abs(view.best.spin_rate))
    limit = np.maximum(db, rate_floor_angle) * cfg.deadband_margin + math.radians(cfg.margin_deg)
    above = nut > limit
    h = float(t[1] - t[0]) if len(t) > 1 else 1.0
    n = max(2, int(round(cfg.trend_s / h)))
    ts, ns = pd.Series(t), pd.Series(nut)
    slope = (ns.rolling(n).cov(ts) / ts.rolling(n).var()).to_numpy()
    not_falling = np.nan_to_num(slope, nan=-1.0) >= 0.0
    since = np.zeros(len(t))
    for i, j in runs(above):
        since[i:j] = t[i:j] - t[i]
    state = above & (not_falling | (since > cfg.grace_s))
    return events_from_state(
        t, state, kind="nutation_not_converging", severity=severity("nutation_not_converging"),
        persistence_s=cfg.trend_s,
        summary=lambda i, j: f"nutation above the deadband and not coming down for "
        f"{t[j - 1] - t[i]:.0f} s (from {math.degrees(nut[i]):.2f} to "
        f"{math.degrees(nut[j - 1]):.2f} deg)",
        evidence=lambda i, j: {"duration_s": round(float(t[j - 1] - t[i]), 2),
                               "nutation_start_deg": round(math.degrees(nut[i]), 4),
                               "nutation_end_deg": round(math.degrees(nut[j - 1]), 4),
                               "nutation_max_deg": round(math.degrees(nut[i:j].max()), 4),
                               "trend_deg_per_min": round(math.degrees(float(np.nanmean(
                                   slope[i:j]))) * 60.0, 4)},
        merge_gap_s=cfg.merge_gap_s,
    )
