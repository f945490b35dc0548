"""acc_failure: an accelerometer dead, stuck or biased, from the common mode of the pair."""

from __future__ import annotations

from functools import cache

import numpy as np

from ...sdanc.gain_comp import axial_acceleration
from ..events import Anomaly, events_from_state
from .registry import severity
from .view import DetectionView

MAD_TO_SIGMA = 1.4826
"""The median absolute deviation times this is the standard deviation of a normal sample."""


def _drift_slope(t: np.ndarray, v: np.ndarray, lam: float) -> float:
    """Slope of v (m/s per s) under the nutation oscillation at lam (a growing one too)."""
    tt = t - t.mean()
    c, s = np.cos(lam * t), np.sin(lam * t)
    design = np.column_stack([np.ones_like(tt), tt, c, s, tt * c, tt * s])
    coef, *_ = np.linalg.lstsq(design, v, rcond=None)
    return float(coef[1])


def detect(view: DetectionView) -> list[Anomaly]:
    """Per window, the common-mode rate against what a healthy pair allows.

    Healthy, the two accelerometers' common mode (V1 + V2)/2 carries only the centre-of-mass
    acceleration (the axial thrust, known from the commands) and the terms of a centre-of-mass
    offset d (at most m omega_z^2 d + 2 omega_z omega_t d). A frozen, stuck or biased
    accelerometer pushes half of the other's signal, or half its bias, into it. Per window the
    common-mode rate is tested against that bound, and against a robust fit over the pass
    (a constant plus a term in spin rate squared) for smaller faults; a frozen counter and a
    flagged health bit are their own evidence. Which accelerometer failed: the frozen or flagged
    one; otherwise the one whose own signal, read alone, shows a misalignment drift that departs
    from the pass's (a bias on accelerometer i tilts V_i, not the other).
    """
    t, cyc, p, cfg = view.t, view.cycles, view.params, view.configs.accelerometer
    dt = cyc.cycle_ms / 1000.0
    q = p.acc_resolution_mps
    d = view.analysis.acc_steps
    w = max(2, int(round(cfg.window_s / dt)))
    n = (len(t) // w) * w
    if n < cfg.min_windows * w:
        return []
    span = dt * (w - 1)
    moving = np.abs(d[:n]).reshape(-1, w, 2).sum(axis=1)  # counts moved per window
    flagged = (~cyc.healthy[:n]).reshape(-1, w, 2).any(axis=1)
    # the common mode less the known thrust acceleration (axial thrust along -z, nominal)
    thrust_dv = np.cumsum(cyc.axial_on_ms / 1000.0) * axial_acceleration(p)
    cm_v = (view.common_mode + np.concatenate(([0.0], thrust_dv[:-1])))[:n].reshape(-1, w)
    cm = (cm_v[:, -1] - cm_v[:, 0]) / span
    best_spin = view.best.spin_rate
    spin = np.abs(best_spin[:n]).reshape(-1, w).mean(axis=1)
    wt = np.hypot(view.best.omega_x, view.best.omega_y)[:n]
    wt = wt.reshape(-1, w).max(axis=1)
    quant = 2.0 * q / span  # the rate two quantization steps make over one window
    bound = cfg.quantization_sigmas * quant + cfg.cm_offset_max_m * (
        abs(p.misalignment_rad) * spin**2 + 2.0 * spin * wt)
    # interpolated counts across a telemetry gap (and the settle after it) prove nothing
    gapw = view.analysis.after_gap[:n].reshape(-1, w).any(axis=1)
    basis = np.column_stack([np.ones_like(spin), spin**2])
    keep = (np.abs(cm) <= bound) & ~gapw
    coef = np.zeros(2)
    spread = cfg.outlier_mads * MAD_TO_SIGMA
    for _ in range(cfg.fit_iterations):  # robust: iteratively drop outliers (the failed stretch)
        if keep.sum() < cfg.min_fit_windows:
            break
        coef, *_ = np.linalg.lstsq(basis[keep], cm[keep], rcond=None)
        resid = cm - basis @ coef
        mad = float(np.median(np.abs(resid[keep] - np.median(resid[keep])))) + 1e-12
        keep = np.abs(resid) < max(spread * mad, quant)
    resid = cm - basis @ coef
    noise = max(quant, spread * float(np.median(np.abs(resid[keep])))) if keep.any() else quant
    frozen = (moving == 0) & (moving[:, ::-1] >= cfg.frozen_other_counts)
    bad = (np.abs(cm) > bound) | (np.abs(resid) > noise)
    tw = t[:n].reshape(-1, w)[:, 0]
    state = (bad | frozen.any(axis=1) | flagged.any(axis=1)) & ~gapw
    counts = np.cumsum(d.astype(float), axis=0) * q
    lam_ratio = p.inertia.nutation_ratio()

    @cache
    def verdict(i: int, j: int) -> tuple[int, str, dict]:
        """Which accelerometer failed over windows [i, j), how, and the evidence."""
        fz = frozen[i:j].mean(axis=0)
        fl = flagged[i:j].any(axis=0)
        evidence: dict = {"common_mode_residual_mps2": round(float(np.median(cm[i:j])), 6),
                          "bound_mps2": round(float(np.median(bound[i:j])), 6)}
        if fl.any() or fz.max() > cfg.frozen_majority:
            acc = int(np.argmax(fl * 2.0 + fz))
            how = "flagged by its health bit" if fl[acc] else "frozen"
        else:
            a, b = i * w, j * w
            lam = float(np.median(spin[i:j])) * lam_ratio
            rates = [_drift_slope(t[a:b], counts[a:b, 0], lam),
                     _drift_slope(t[a:b], -counts[a:b, 1], lam)]
            spin2 = float(np.mean(spin[i:j] ** 2))
            before = view.best.misalignment[: max(a - w, 0)]
            m_ok = float(np.median(before)) if len(before) > cfg.history_windows * w \
                else p.misalignment_rad
            expected = -m_ok * spin2 * p.acc_radius_m
            dev = [abs(r - expected) for r in rates]
            acc = int(np.argmax(dev))
            how = "inconsistent with the other and the dynamics (bias or stuck bits)"
            evidence.update({"drift_departure_mps2": [round(x, 6) for x in dev]})
        evidence.update({"accelerometer": acc + 1, "frozen_fraction": round(float(fz[acc]), 3),
                         "health_bit_flagged": bool(fl[acc])})
        return acc, how, evidence

    return events_from_state(
        tw, state, kind="acc_failure", severity=severity("acc_failure"),
        persistence_s=cfg.persistence_s, merge_gap_s=cfg.merge_gap_s, sample_s=cfg.window_s,
        summary=lambda i, j: f"accelerometer {verdict(i, j)[0] + 1} {verdict(i, j)[1]}",
        evidence=lambda i, j: verdict(i, j)[2],
        span=lambda i, j: (float(tw[i]), float(tw[j - 1] + span)),
    )
