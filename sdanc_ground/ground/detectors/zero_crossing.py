"""missed_zero_crossing: no crossing of omega_x where one was due, or the onboard ZCD counter not
following the rerun's."""

from __future__ import annotations

import math

import numpy as np

from ..events import Anomaly, events_from_state
from .registry import severity
from .view import DetectionView


def _late(t: np.ndarray, crossed: np.ndarray, gated: np.ndarray, half_period: np.ndarray,
          late_factor: float) -> np.ndarray:
    """Per cycle: gated and no crossing for more than ``late_factor`` half-periods (s).

    The wait restarts at every crossing and every cycle not gated; before the first restart
    nothing is late. Vectorised: the last restart at or before each cycle is a running maximum
    of restart indices (a loop over Python lists of the whole pass held 23 MB more at 6 h)."""
    restart = crossed | ~gated
    last = np.maximum.accumulate(np.where(restart, np.arange(len(t)), -1))
    since = t - t[np.maximum(last, 0)]
    return ~restart & (last >= 0) & (since > late_factor * half_period)


def detect(view: DetectionView) -> list[Anomaly]:
    """Missed crossings, and onboard counter steps missing where the rerun crossed.

    Due: the spin estimate gives the half nutation period; a crossing is missed when none came
    within ``late_factor`` of them while the rerun's transverse rate was above the ZCD
    threshold. Inside a telemetry gap and while the rerun settles after it, the rerun has no
    data to see crossings in: such events are info, attributed to the gap. The onboard counter
    is compared with the rerun's only where the two estimators agree (in sync).
    """
    t, rr, p, cfg, an = view.t, view.rerun, view.params, view.configs.zero_crossing, view.analysis
    kind, sev = "missed_zero_crossing", severity("missed_zero_crossing")
    ratio = p.inertia.nutation_ratio()
    spin = np.abs(view.best.spin_rate)
    half_period = math.pi / np.maximum(spin * ratio, 1e-6)  # 1e-6 rad/s: no division by zero
    crossed = an.zcd_steps > 0
    rr_wx = rr.omega_x
    omega_t = np.hypot(rr_wx, rr.omega_y)
    gated = omega_t > p.zcd_threshold
    gap = an.after_gap
    # outside the gaps the wait for a crossing starts again where the rerun is back in step
    # (what it saw, or did not, while it had lost the state says nothing of the onboard ZCD)
    late = _late(t, crossed, gated & ~gap, half_period, cfg.late_factor)
    late_in_gap = (_late(t, crossed, gated, half_period, cfg.late_factor) & gap if gap.any()
                   else np.zeros_like(gap))
    out = []
    for level, mask in ((sev, late), ("info", late_in_gap)):
        out += events_from_state(
            t, mask, kind=kind, severity=level, persistence_s=0.0,
            summary=lambda i, j: "no zero crossing of omega_x for "
            f"{t[j - 1] - t[i] + cfg.late_factor * half_period[i]:.1f} s while the transverse "
            "rate was above the ZCD threshold" + (" (in or after a telemetry gap)" if gap[i]
                                                 else ""),
            evidence=lambda i, j: {"expected_half_period_s": round(float(half_period[i]), 3),
                                   "omega_t_mrad_s": round(float(omega_t[i:j].mean() * 1e3), 3)},
            merge_gap_s=cfg.merge_gap_s,
        )
    ob_wx = view.cycles.onboard.omega_x_hat
    in_sync = np.isfinite(ob_wx) & (np.abs(ob_wx - rr_wx) < cfg.sync_tolerance_rad_s) & ~gap
    if in_sync.sum() > 1:
        ob_step = an.onboard_zcd_steps > 0
        near = ob_step | np.roll(ob_step, 1) | np.roll(ob_step, -1)
        silent = crossed & ~near & in_sync
        out += events_from_state(
            t, silent, kind=kind, severity=sev, persistence_s=0.0,
            summary=lambda i, j: "the onboard ZCD counter did not advance where the rerun saw a "
            "zero crossing",
            evidence=lambda i, j: {"sclk_ms": int(view.cycles.sclk_ms[i]), "cycles": int(j - i)},
        )
    return out
