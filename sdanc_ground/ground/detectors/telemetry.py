"""telemetry_gap, sequence_jump and clock_jump: one event per discontinuity of the pass
timeline."""

from __future__ import annotations

import numpy as np

from ...telemetry.timeline import Discontinuity
from ..events import Anomaly, events_from_state
from .registry import severity
from .view import DetectionView

TIMELINE_ANOMALY = {
    "telemetry_gap": "telemetry_gap",
    "clock_jump": "clock_jump",
    "sequence_jump": "sequence_jump",
    "duplicate": "sequence_jump",
    "out_of_order": "sequence_jump",
}
"""Anomaly kind of each timeline discontinuity (a corrupt field: clock_jump for a repaired
SCLK, else sequence_jump)."""

RECOVERED = ("duplicate", "out_of_order", "corrupt_field")
"""Discontinuities whose frames were recovered (dropped or put back in their slot): info."""


def _kind(ev: Discontinuity) -> tuple[str, str]:
    """The anomaly kind and severity of one discontinuity."""
    if ev.kind == "corrupt_field":
        kind = "clock_jump" if ev.field == "sclk_ms" else "sequence_jump"
    else:
        kind = TIMELINE_ANOMALY[ev.kind]
    return kind, "info" if ev.kind in RECOVERED else severity(kind)


def detect(view: DetectionView) -> list[Anomaly]:
    """One anomaly per discontinuity of the timeline (a telemetry gap spans the cycles either
    side); frames lost with no discontinuity, one event over the pass."""
    t, cyc = view.t, view.cycles
    last = len(t) - 1
    out = []
    for ev in cyc.events:
        kind, sev = _kind(ev)
        k = min(ev.cycle, last)
        start = max(ev.cycle - ev.cycles_missing - 1, 0) if ev.cycles_missing else k
        out.append(Anomaly(
            kind, sev, float(t[start]), float(t[k]), ev.detail,
            {"timeline_kind": ev.kind, "cycles_missing": ev.cycles_missing,
             "clock_step_ms": ev.clock_step_ms, "seq_step": ev.seq_step, "sclk_ms": ev.sclk_ms},
        ))
    lost = view.decode.frames_lost
    if lost and not out:
        out += events_from_state(
            t, np.ones(len(t), dtype=bool), kind="telemetry_gap",
            severity=severity("telemetry_gap"), persistence_s=0.0,
            summary=lambda i, j: f"{lost} frames could not be decoded",
            evidence=lambda i, j: {"frames_lost": lost},
        )
    return out
