"""dissipation_over_limit: the dissipated power at the reference nutation above the stability
limit (the windows are ``PassAnalysis.dissipation``)."""

from __future__ import annotations

import math

import numpy as np

from ..events import Anomaly, events_from_state
from .registry import severity
from .view import DetectionView


def _weighted(values: np.ndarray, sigmas: np.ndarray) -> tuple[float, float]:
    """Inverse-variance mean of ``values`` and its one-sigma (sigmas floored at 1e-6)."""
    w = 1.0 / np.maximum(sigmas, 1e-6) ** 2
    return float(np.sum(w * values) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))


def detect(view: DetectionView) -> list[Anomaly]:
    """Runs of windows whose power at the reference, less one sigma, is over the limit."""
    cfg, win = view.configs.dissipation, view.analysis.dissipation
    over = win.power_at_reference_w - win.sigma_at_reference_w > cfg.limit_w
    over &= win.nutation_deg > cfg.min_nutation_deg

    def numbers(i: int, j: int) -> tuple[float, float, float, float]:
        pw, spw = _weighted(win.power_w[i:j], win.sigma_w[i:j])
        pr, spr = _weighted(win.power_at_reference_w[i:j], win.sigma_at_reference_w[i:j])
        return pw, spw, pr, spr

    def summary(i: int, j: int) -> str:
        _, _, pr, spr = numbers(i, j)
        return (f"energy dissipation {pr:.2f} +- {spr:.2f} W at {cfg.reference_deg:g} deg "
                f"nutation, above the {cfg.limit_w:g} W stability limit")

    def evidence(i: int, j: int) -> dict:
        pw, spw, pr, spr = numbers(i, j)
        return {"power_w": round(pw, 4), "power_sigma_w": round(spw, 4),
                "power_at_reference_w": round(pr, 4), "power_at_reference_sigma_w": round(spr, 4),
                "reference_nutation_deg": cfg.reference_deg, "limit_w": cfg.limit_w,
                "windows": int(j - i)}

    return events_from_state(
        win.t_start, over, kind="dissipation_over_limit",
        severity=severity("dissipation_over_limit"), persistence_s=0.0, summary=summary,
        evidence=evidence, span=lambda i, j: (float(win.t_start[i]), float(win.t_end[j - 1])),
    )
