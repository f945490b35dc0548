"""spin_down_termination: the spin-down stopped off the target by more than the tolerance."""

from __future__ import annotations

import numpy as np

from ...params import RPM
from ..events import Anomaly, events_from_state
from .registry import severity
from .view import DetectionView


def detect(view: DetectionView) -> list[Anomaly]:
    """The final rate (averaged over the first ``final_average_s`` of telemetered cycles after
    the spin thrusters stop) against the target.

    The final rate is the best estimate's; where the thrusters stopped inside a telemetry gap
    (the switch is known only from the state telemetered after it), it is the telemetered onboard
    spin estimate after the gap, which the ground does not have to bridge the gap for. No
    verdict while the spin thrusters are still on at the end of the pass, or never came on, or
    when no telemetered cycle follows the stop.
    """
    cyc, t, cfg = view.cycles, view.t, view.configs.spin_down
    on = cyc.spin_on
    if not on.any() or on[-1]:
        return []
    stop = int(np.flatnonzero(on)[-1]) + 1
    n = max(1, int(cfg.final_average_s / (cyc.cycle_ms / 1000.0)))
    window = stop + np.flatnonzero(~cyc.filled[stop:])[:n]
    hidden = bool(cyc.filled[stop - 1])  # the switch fell inside a gap
    onboard = cyc.onboard.spin_rate_hat[window]
    if hidden and np.isfinite(onboard).any():
        final, source = float(np.nanmean(onboard)) / RPM, "telemetered onboard estimate"
    elif len(window):
        final, source = float(np.mean(view.best.spin_rate[window])) / RPM, "best estimate"
    else:
        return []
    target = cfg.target_spin_rpm
    err = (final - target) / target if target else 0.0
    state = np.zeros(len(t), dtype=bool)
    state[stop - 1] = abs(err) > cfg.tolerance
    end = float(t[min(int(window[-1]) + 1, len(t) - 1)])
    return events_from_state(
        t, state, kind="spin_down_termination", severity=severity("spin_down_termination"),
        persistence_s=0.0,
        summary=lambda i, j: f"spin-down ended at {final:.4f} rpm, {err * 100:+.1f}% off the "
        f"{target:g} rpm target" + (" (the stop fell in a telemetry gap)" if hidden else ""),
        evidence=lambda i, j: {"final_spin_rpm": round(final, 5), "target_rpm": target,
                               "relative_error": round(err, 5), "tolerance": cfg.tolerance,
                               "source": source},
        span=lambda i, j: (float(t[i]), end),
    )
