"""sun_sensor_dropout and spurious_sun_pulse: sun pulses against the local pulse period."""

from __future__ import annotations

import math

import numpy as np

from ..events import Anomaly, events_from_state, point_events
from .registry import severity
from .view import DetectionView


def _local_median(values: np.ndarray, half: int) -> np.ndarray:
    """The median of ``values`` over ``half`` neighbours each side of every element."""
    return np.array([np.median(values[max(0, k - half): k + half + 1])
                     for k in range(len(values))])


def _spurious(ratio: np.ndarray, short: float, whole: float) -> np.ndarray:
    """Per pulse: it splits one period into two short intervals (interval ratios in periods)."""
    spurious = np.zeros(len(ratio) + 1, dtype=bool)
    k = 0
    while k < len(ratio) - 1:
        both = ratio[k] + ratio[k + 1]
        if ratio[k] < short and ratio[k + 1] < short or ratio[k] < short and \
                abs(both - round(both)) < whole:
            spurious[k + 1] = True
            k += 2
            continue
        k += 1
    return spurious


def detect(view: DetectionView) -> list[Anomaly]:
    """Spurious pulses, runs of missing ones, and no pulse at the end of the pass.

    The expected period is the median of the neighbouring intervals (robust to a dropout or an
    extra pulse among them), checked against the best spin estimate. An interval of about n
    periods has n - 1 pulses missing; a pulse that splits one period into two short intervals is
    spurious. Pulses stop at eclipse entry and at the end of the pass: a last gap longer than
    ``final_gap_periods`` (of the period at the end of the pass) is reported as a dropout too,
    counted from the end of the last telemetry gap after the last pulse. Pulses missing where
    telemetry is missing too are info (they may have been lost with it).
    """
    cyc, t, cfg = view.cycles, view.t, view.configs.sun
    edges = (cyc.sun_edges_us - cyc.sclk_ms[0] * 1000) / 1e6
    edges = np.sort(edges[(edges >= t[0]) & (edges <= t[-1])])
    if len(edges) < 4:
        return []
    best_spin = np.abs(view.best.spin_rate)
    intervals = np.diff(edges)
    # revolutions between consecutive pulses from the best spin (exact while it changes), or,
    # where the spin estimate disagrees with the pulses' own local period (a poor fit across a
    # telemetry gap), from the median of the neighbouring intervals
    phase = np.concatenate(([0.0], np.cumsum(0.5 * (best_spin[1:] + best_spin[:-1]) * np.diff(t))))
    revs = np.diff(np.interp(edges, t, phase)) / (2.0 * math.pi)
    local = _local_median(intervals, cfg.neighbours)
    # the spin estimate is trusted where it puts the neighbouring pulses a whole number of
    # revolutions apart
    trusted = _local_median(np.abs(revs - np.rint(revs)), cfg.neighbours) \
        < cfg.trusted_offset_rev
    ratio = np.where(trusted, revs, intervals / local)
    period = intervals / np.maximum(ratio, 1e-9)
    spurious = _spurious(ratio, cfg.short_ratio, cfg.whole_tolerance)
    where = np.flatnonzero(spurious)
    out = point_events(
        edges[where], kind="spurious_sun_pulse", severity=severity("spurious_sun_pulse"),
        summary=lambda k: f"sun pulse {intervals[where[k] - 1]:.3f} s after the previous one "
        f"where the period is {period[where[k] - 1]:.3f} s",
        evidence=lambda k: {"edge_s": round(float(edges[where[k]]), 6),
                            "interval_before_s": round(float(intervals[where[k] - 1]), 6),
                            "expected_period_s": round(float(period[where[k] - 1]), 6)},
    )
    good = edges[~spurious]
    g_int = np.diff(good)
    g_per = np.interp(good[:-1], edges[:-1], period)
    g_revs = np.diff(np.interp(good, t, phase)) / (2.0 * math.pi)
    g_trusted = np.interp(good[:-1], edges[:-1], trusted.astype(float)) > 0.5
    missing = np.rint(np.where(g_trusted, g_revs, g_int / g_per)).astype(int) - 1

    def lost(i: int, j: int) -> bool:
        """The pulses may have been lost with the telemetry."""
        a, b = np.searchsorted(t, [good[i], good[j]])
        return bool(cyc.filled[a:b + 1].any())

    kind = "sun_sensor_dropout"
    out += events_from_state(
        good[:-1], missing >= 1, kind=kind, persistence_s=0.0,
        severity=lambda i, j: "info" if lost(i, j) else severity(kind),
        summary=lambda i, j: f"{int(missing[i:j].sum())} sun pulse(s) missing over "
        f"{good[j] - good[i]:.2f} s" + (" (during a telemetry gap)" if lost(i, j) else ""),
        evidence=lambda i, j: {"pulses_missing": int(missing[i:j].sum()),
                               "expected_period_s": round(float(g_per[i]), 6),
                               "gap_s": round(float(good[j] - good[i]), 6)},
        span=lambda i, j: (float(good[i]), float(good[j])),
    )
    # the pulses after a telemetry gap that follows the last one may have been lost with it: the
    # final stretch starts at the end of the last such gap; the period at the pass's end is the
    # one the spin there gives, when longer than the last measured one (the spin-down goes on)
    since = good[-1]
    filled_after = np.flatnonzero(cyc.filled & (t >= good[-1]))
    if len(filled_after):
        since = float(t[filled_after[-1]])
    end_period = max(float(g_per[-1]), 2.0 * math.pi / max(float(best_spin[-1]), 1e-9))
    last = t[-1] - since
    final = np.array([since, t[-1]])
    out += events_from_state(
        final, np.full(2, last > cfg.final_gap_periods * end_period), kind=kind,
        severity=severity(kind), persistence_s=0.0,
        summary=lambda i, j: f"no sun pulse in the last {last:.1f} s of the pass",
        evidence=lambda i, j: {"pulses_missing": int(last // end_period),
                               "expected_period_s": round(end_period, 6)},
    )
    return out
