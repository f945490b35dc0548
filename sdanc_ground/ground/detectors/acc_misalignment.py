"""acc_misalignment (info): the accelerometers' misalignment differs from the onboard value.

A misalignment m tilts both sensing axes alike, so it drifts the half difference of the pair,
D = (V1 - V2)/2, by -m r Omega^2 and leaves the common mode alone: it is no failure. Per window
end, the drift of D over a trailing fit (the nutation ripple fitted out) gives the estimate
m = -slope / (r <Omega^2>) and the fit's sigma its sigma (causal: nothing later is read).
Reported once the estimate is off the onboard value by more than a minimum offset and by several
sigmas; the evidence is as of that moment.
"""

from __future__ import annotations

import math

import numpy as np

from ..events import Anomaly, events_from_state
from .acc_fit import FitSpan, PairSignals, trailing_slopes
from .registry import severity
from .view import DetectionView


def detect_misalignment(view: DetectionView, pair: PairSignals, failed_from_s: float
                        ) -> list[Anomaly]:
    """One info event from the first window where the misalignment is clearly off; nothing
    from ``failed_from_s`` (s) on, where an accelerometer failure spoils the difference."""
    t, p, cfg = view.t, view.params, view.configs.accelerometer
    half = 0.5 * (pair.v[:, 0] - pair.v[:, 1])
    span = FitSpan(cfg.misalignment_window_s, cfg.fit_periods, cfg.misalignment_max_s,
                   cfg.misalignment_window_s)
    slow = cfg.min_spin_rpm * 2.0 * math.pi / 60.0
    nw = len(pair.ends)
    est = np.full(nw, np.nan)
    sig = np.full(nw, np.nan)
    wanted = (t[pair.ends] < failed_from_s) & (pair.spin[pair.ends] >= slow)
    ends = pair.ends[wanted]
    fits = trailing_slopes(t, half, pair.phase, pair.lam, pair.seg_start[ends], ends, span)
    for j, k in enumerate(np.flatnonzero(wanted).tolist()):
        if not (fits.valid[j] and fits.ripple[j]):
            continue
        e, s, slope, sigma = int(pair.ends[k]), int(fits.start[j]), float(fits.slope[j]), \
            float(fits.sigma[j])
        gain = p.acc_radius_m * float(np.mean(pair.spin[s: e + 1] ** 2))
        est[k] = -slope / gain
        sig[k] = math.hypot(sigma / gain, cfg.misalignment_sigma_floor_rad)
    off = np.abs(est - p.misalignment_rad)
    state = np.nan_to_num(off, nan=0.0) > np.maximum(
        cfg.misalignment_min_offset_rad, cfg.misalignment_sigmas * np.nan_to_num(sig, nan=np.inf))
    tw = t[pair.ends - pair.w + 1]

    def evidence(i: int, j: int) -> dict:
        return {"estimate_mrad": round(float(est[i]) * 1e3, 4),
                "sigma_mrad": round(float(sig[i]) * 1e3, 4),
                "onboard_mrad": round(p.misalignment_rad * 1e3, 4),
                "offset_mrad": round(float(est[i] - p.misalignment_rad) * 1e3, 4)}

    return events_from_state(
        tw, state, kind="acc_misalignment", severity=severity("acc_misalignment"),
        persistence_s=cfg.persistence_s, merge_gap_s=math.inf,  # one event per pass
        sample_s=cfg.window_s,
        summary=lambda i, j: (f"misalignment differs from the onboard value: {est[i] * 1e3:.2f} "
                              f"+- {sig[i] * 1e3:.2f} mrad (onboard "
                              f"{p.misalignment_rad * 1e3:.2f} mrad)"),
        evidence=evidence,
        span=lambda i, j: (float(tw[i]), float(tw[j - 1] + cfg.window_s)),
    )
