"""telemetry_gap, sequence_jump and clock_jump: decode damage, from the cycles and the report."""

from __future__ import annotations

import numpy as np

from ..events import Anomaly, events_from_state, point_events
from .registry import severity
from .view import DetectionView

DECODE_KINDS = (("sequence_gap", "sequence_jump"), ("out_of_order", "sequence_jump"),
                ("duplicate", "sequence_jump"), ("clock_jump", "clock_jump"))
"""DecodeReport issue kind -> the anomaly kind it raises, in reporting order."""


def detect(view: DetectionView) -> list[Anomaly]:
    """One event per run of missing cycles (spanning the cycles either side), one per sequence
    or clock issue of the decode report; frames lost with neither, one event over the pass."""
    t, cyc = view.t, view.cycles
    last = len(t) - 1
    out = events_from_state(
        t, cyc.filled, kind="telemetry_gap", severity=severity("telemetry_gap"),
        persistence_s=0.0,
        summary=lambda i, j: f"{j - i} control cycles missing from the recording "
        f"({(j - i) * cyc.cycle_ms} ms)",
        evidence=lambda i, j: {"cycles_missing": j - i, "sclk_ms_start": int(cyc.sclk_ms[i]),
                               "sclk_ms_end": int(cyc.sclk_ms[j - 1])},
        span=lambda i, j: (float(t[max(i - 1, 0)]), float(t[min(j, last)])),
    )
    sclk0 = int(cyc.sclk_ms[0])
    for dkind, akind in DECODE_KINDS:
        issues = [issue for issue in view.decode.issues if issue.kind == dkind]
        at = [(s.sclk_ms - sclk0) / 1000.0 if s.sclk_ms is not None else 0.0 for s in issues]
        out += point_events(
            np.array(at), kind=akind, severity=severity(akind),
            summary=lambda k, s=issues, d=dkind: f"{d.replace('_', ' ')} at {s[k].where}: "
            f"{s[k].detail}",
            evidence=lambda k, s=issues, d=dkind: {"decode_kind": d, "where": s[k].where,
                                                   "frames_lost": s[k].frames_lost},
        )
    lost = view.decode.frames_lost
    if lost and not out:
        out += events_from_state(
            t, np.ones(len(t), dtype=bool), kind="telemetry_gap",
            severity=severity("telemetry_gap"), persistence_s=0.0,
            summary=lambda i, j: f"{lost} frames could not be decoded",
            evidence=lambda i, j: {"frames_lost": lost},
        )
    return out
