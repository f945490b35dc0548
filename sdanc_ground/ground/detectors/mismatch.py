"""onboard_ground_mismatch: the rerun's commands or estimates differ from the telemetered ones."""

from __future__ import annotations

import numpy as np

from ...telemetry.timeline import Discontinuity
from ..events import Anomaly, events_from_state
from ..resync import ResyncWindow
from .registry import severity
from .view import DetectionView

MISMATCH_COLUMNS = (
    ("omega_x_hat", "omega_x", 1.0), ("omega_y_hat", "omega_y", 1.0),
    ("spin_rate_hat", "spin_rate", 1.0), ("alpha_z_hat", "alpha_z", 1.0),
    ("deadband_mrad", "deadband_rad", 1000.0),
)
"""Housekeeping field, rerun column, and the factor from the rerun's unit to the field's."""


def _resync_notes(view: DetectionView) -> list[Anomaly]:
    """Per discontinuity after which the rerun lost the onboard state: an info event over the
    windows where comparisons are suspended while it resettles (every restart from the
    telemetered state it took), or a warning when it could not restart at all."""
    t, cyc = view.t, view.cycles
    last = len(t) - 1
    out = []
    by_cause: dict[Discontinuity, list[ResyncWindow]] = {}
    for w in view.resyncs:
        by_cause.setdefault(w.cause, []).append(w)
    for cause, windows in by_cause.items():
        if any(w.resync is None for w in windows):
            k = min(cause.cycle, last)
            out.append(Anomaly(
                "onboard_ground_mismatch", severity("onboard_ground_mismatch"), float(t[k]),
                float(t[last]), f"the rerun could not be resynchronised after the "
                f"{cause.kind} (no housekeeping to restart from): it may stay diverged",
                {"cause": cause.kind, "sclk_ms": cause.sclk_ms},
            ))
            continue
        first, end = windows[0], max(w.end if w.end is not None else last for w in windows)
        restarts = [float(f"{t[w.resync]:.2f}") for w in windows if w.resync is not None]
        out.append(Anomaly(
            "onboard_ground_mismatch", "info", float(t[max(first.start, 0)]),
            float(t[min(end, last)]), "onboard/ground comparisons suspended while the rerun "
            f"resettles after the {cause.kind} (restarted from the telemetered state at "
            f"{restarts[0]:.2f} s)", {"cause": cause.kind, "restarts_s": restarts,
                                       "resync_sclk_ms": int(cyc.sclk_ms[first.resync])},
        ))
    return out


def _grid_step(values: np.ndarray) -> float:
    """The smallest step between the distinct finite telemetered values (0 if constant)."""
    levels = np.unique(values[np.isfinite(values)])
    return float(np.min(np.diff(levels))) if len(levels) > 1 else 0.0


def detect(view: DetectionView) -> list[Anomaly]:
    """Cycles where the rerun, put on the housekeeping grid (``view.grid``), differs from the
    telemetered estimates, or where the commands differ.

    An exact rerun compares equal. While the rerun resettles after a discontinuity
    (``analysis.suspended``) comparisons are suspended (one info event says so); after a resync
    from the quantized housekeeping its estimates agree to ``resync_grid_steps`` grid steps
    only, so closer differences there are not mismatches (its commands must be identical).
    A rerun that could not be resynchronised: a warning.
    """
    cyc, rr, t, cfg = view.cycles, view.rerun, view.t, view.configs.mismatch
    ob = cyc.onboard
    have = np.isfinite(ob.spin_rate_hat) & ~cyc.filled
    diff = np.zeros(len(t), dtype=bool)
    close = np.ones(len(t), dtype=bool)
    worst: dict[str, float] = {}
    for ob_col, rr_col, scale in MISMATCH_COLUMNS:
        mine = view.grid(ob_col, getattr(rr, rr_col) * scale)
        theirs = getattr(ob, ob_col)
        step = _grid_step(theirs)
        close &= ~have | (np.abs(mine - theirs) <= cfg.resync_grid_steps * step)
        d = have & (mine != theirs)
        if d.any():
            worst[ob_col] = float(f"{np.nanmax(np.abs(mine - theirs)[d]):.3g}")
        diff |= d
    cmd = (rr.axial_on_ms != cyc.axial_on_ms) | \
        ((rr.axial_thruster != cyc.axial_thruster) & (cyc.axial_on_ms > 0))
    cmd &= ~cyc.filled
    spin_cmd = rr.spin_thrusters_on != cyc.spin_on
    cmd |= spin_cmd & ~cyc.filled
    diff |= cmd
    resynced = [w.start for w in view.resyncs if w.resync is not None]
    if resynced:
        k = max(min(resynced), 0)
        diff[k:] &= ~close[k:] | cmd[k:]
    diff &= ~view.analysis.suspended
    return _resync_notes(view) + events_from_state(
        t, diff, kind="onboard_ground_mismatch", severity=severity("onboard_ground_mismatch"),
        persistence_s=0.0,
        summary=lambda i, j: f"rerun differs from the onboard SDANC on "
        f"{int(diff[i:j].sum())} cycles ({int(cmd[i:j].sum())} with different commands)",
        evidence=lambda i, j: {"cycles": int(diff[i:j].sum()),
                               "command_cycles": int(cmd[i:j].sum()),
                               "first_sclk_ms": int(cyc.sclk_ms[i]),
                               "max_abs_difference": worst},
        merge_gap_s=cfg.merge_gap_s,
    )
