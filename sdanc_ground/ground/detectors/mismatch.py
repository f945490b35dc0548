"""onboard_ground_mismatch: the rerun's commands or estimates differ from the telemetered ones."""

from __future__ import annotations

import numpy as np

from ..events import Anomaly, events_from_state
from .registry import severity
from .view import DetectionView

MISMATCH_COLUMNS = (
    ("omega_x_hat", "omega_x", 1.0), ("omega_y_hat", "omega_y", 1.0),
    ("spin_rate_hat", "spin_rate", 1.0), ("alpha_z_hat", "alpha_z", 1.0),
    ("deadband_mrad", "deadband_rad", 1000.0),
)
"""Housekeeping field, rerun column, and the factor from the rerun's unit to the field's."""


def detect(view: DetectionView) -> list[Anomaly]:
    """Cycles where the rerun, put on the housekeeping grid (``view.grid``), differs from the
    telemetered estimates, or where the commands differ.

    An exact rerun compares equal. From the first telemetry gap on the rerun may have lost sync:
    differences there are info.
    """
    cyc, rr, t, cfg = view.cycles, view.rerun, view.t, view.configs.mismatch
    ob = cyc.onboard
    have = np.isfinite(ob.spin_rate_hat) & ~cyc.filled
    diff = np.zeros(len(t), dtype=bool)
    worst: dict[str, float] = {}
    for ob_col, rr_col, scale in MISMATCH_COLUMNS:
        mine = view.grid(ob_col, getattr(rr, rr_col) * scale)
        theirs = getattr(ob, ob_col)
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
    after_gap = np.zeros(len(t), dtype=bool)
    if cyc.filled.any():
        after_gap[int(np.flatnonzero(cyc.filled)[0]):] = True
    out = []
    for level, mask in ((severity("onboard_ground_mismatch"), diff & ~after_gap),
                        ("info", diff & after_gap)):
        out += events_from_state(
            t, mask, kind="onboard_ground_mismatch", severity=level, persistence_s=0.0,
            summary=lambda i, j, m=mask: f"rerun differs from the onboard SDANC on "
            f"{int(m[i:j].sum())} cycles ({int(cmd[i:j].sum())} with different commands)"
            + (" after a telemetry gap" if after_gap[i] else ""),
            evidence=lambda i, j, m=mask: {"cycles": int(m[i:j].sum()),
                                           "command_cycles": int(cmd[i:j].sum()),
                                           "first_sclk_ms": int(cyc.sclk_ms[i]),
                                           "max_abs_difference": worst},
            merge_gap_s=cfg.merge_gap_s,
        )
    return out
