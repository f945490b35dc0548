"""spin_down_termination: the spin-down stopped off the target by more than the tolerance."""

from __future__ import annotations

import numpy as np

from ...params import RPM
from ..events import Anomaly, events_from_state
from .registry import severity
from .view import DetectionView


def detect(view: DetectionView) -> list[Anomaly]:
    """The final rate (best estimate averaged after the spin thrusters stop) against the target.

    No verdict while the spin thrusters are still on at the end of the pass, or never came on.
    """
    cyc, t, cfg = view.cycles, view.t, view.configs.spin_down
    on = cyc.spin_on
    if not on.any() or on[-1]:
        return []
    stop = int(np.flatnonzero(on)[-1]) + 1
    n = max(1, int(cfg.final_average_s / (cyc.cycle_ms / 1000.0)))
    final = float(np.mean(view.best.spin_rate[stop:stop + n])) / RPM
    target = cfg.target_spin_rpm
    err = (final - target) / target if target else 0.0
    state = np.zeros(len(t), dtype=bool)
    state[stop - 1] = abs(err) > cfg.tolerance
    end = float(t[min(stop + n, len(t) - 1)])
    return events_from_state(
        t, state, kind="spin_down_termination", severity=severity("spin_down_termination"),
        persistence_s=0.0,
        summary=lambda i, j: f"spin-down ended at {final:.4f} rpm, {err * 100:+.1f}% off the "
        f"{target:g} rpm target",
        evidence=lambda i, j: {"final_spin_rpm": round(final, 5), "target_rpm": target,
                               "relative_error": round(err, 5), "tolerance": cfg.tolerance},
        span=lambda i, j: (float(t[i]), end),
    )
