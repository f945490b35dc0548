"""The one anomaly record shape, and events raised from per-sample state with explicit persistence.

Every detector computes a per-sample boolean state (the limit state of Yamcs / COSMOS) and turns
it into ``Anomaly`` events with ``events_from_state``: a run of True samples becomes an event only
once it has lasted ``persistence_s``; runs separated by at most ``merge_gap_s`` are one event.
Things that happen at one instant (a decode issue, a spurious pulse) become ``point_events``.
Reports and scoring read only ``Anomaly`` records (the ESA-ADB / TimeEval model).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

SEVERITIES = ("info", "warning", "critical")

KINDS = (
    "missed_zero_crossing",
    "dissipation_over_limit",
    "acc_failure",
    "acc_misalignment",
    "sun_sensor_dropout",
    "spurious_sun_pulse",
    "telemetry_gap",
    "sequence_jump",
    "clock_jump",
    "thruster_min_on_time",
    "thruster_anomaly",
    "spin_down_termination",
    "nutation_not_converging",
    "estimator_divergence",
    "onboard_ground_mismatch",
)


def severity_rank(severity: str) -> int:
    """0 for info, 1 for warning, 2 for critical."""
    return SEVERITIES.index(severity)


@dataclass(frozen=True)
class Anomaly:
    """One anomaly: kind, severity, time span (s from the start of the pass), summary, evidence."""

    kind: str
    severity: str
    t_start: float
    t_end: float
    summary: str
    evidence: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown anomaly kind {self.kind!r}")
        if self.severity not in SEVERITIES:
            raise ValueError(f"unknown severity {self.severity!r}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "severity": self.severity,
            "t_start": float(self.t_start),
            "t_end": float(self.t_end),
            "summary": self.summary,
            "evidence": self.evidence,
        }


def runs(state: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [start, stop) of the runs of True in a boolean array."""
    s = np.asarray(state, dtype=bool)
    if s.size == 0:
        return []
    edges = np.diff(np.concatenate(([0], s.view(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


def merged_runs(t: np.ndarray, state: np.ndarray, gap_s: float) -> list[tuple[int, int]]:
    """The runs of True in ``state`` (``runs``), those whose gap on the sample times ``t`` (s:
    from the last sample of one to the first of the next) is at most ``gap_s`` joined."""
    merged: list[list[int]] = []
    for i, j in runs(state):
        if merged and t[i] - t[merged[-1][1] - 1] <= gap_s:
            merged[-1][1] = j
        else:
            merged.append([i, j])
    return [(i, j) for i, j in merged]


def events_from_state(
    t: np.ndarray,
    state: np.ndarray,
    *,
    kind: str,
    severity: str | Callable[[int, int], str],
    persistence_s: float,
    summary: Callable[[int, int], str],
    evidence: Callable[[int, int], dict[str, Any]],
    merge_gap_s: float = 0.0,
    sample_s: float | None = None,
    span: Callable[[int, int], tuple[float, float]] | None = None,
) -> list[Anomaly]:
    """Events from a per-sample state: runs that last at least ``persistence_s``.

    ``t`` are the sample times (s: cycles, fit windows or pulses). Runs whose gap (from the last
    sample of one to the first of the next) is at most ``merge_gap_s`` are one event; an event
    lasts from its first sample to its last plus ``sample_s``, the duration one sample stands
    for (default: the first sample spacing). ``summary(i, j)`` and ``evidence(i, j)`` describe
    the run of samples [i, j); ``span(i, j)`` gives its (t_start, t_end), by default
    (t[i], t[j - 1]); ``severity`` may be ``severity(i, j)`` too (an event a telemetry gap
    explains is info).
    """
    merged = merged_runs(t, state, merge_gap_s)
    one = _dt(t) if sample_s is None else sample_s
    out = []
    for i, j in merged:
        if t[j - 1] - t[i] + one < persistence_s:
            continue
        t_start, t_end = (float(t[i]), float(t[j - 1])) if span is None else span(i, j)
        level = severity if isinstance(severity, str) else severity(i, j)
        out.append(Anomaly(kind, level, t_start, t_end, summary(i, j), evidence(i, j)))
    return out


def point_events(
    t: np.ndarray,
    *,
    kind: str,
    severity: str,
    summary: Callable[[int], str],
    evidence: Callable[[int], dict[str, Any]],
) -> list[Anomaly]:
    """One event at each instant of ``t`` (s): things that happen once, such as a decode issue
    or a spurious pulse, have no state to persist and are never merged."""
    return [Anomaly(kind, severity, float(at), float(at), summary(k), evidence(k))
            for k, at in enumerate(np.asarray(t, dtype=float).tolist())]


def _dt(t: np.ndarray) -> float:
    """One sample period (the duration a single sample stands for), s."""
    return float(t[1] - t[0]) if len(t) > 1 else 0.0
