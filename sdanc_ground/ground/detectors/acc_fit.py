"""Causal building blocks of the accelerometer checks: a trailing drift fit, frozen counters."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class FitSpan:
    """How long a trailing fit is: ``length_s`` (s) or ``periods`` nutation periods, whichever
    is longer, at most ``max_s`` (s); no fit from a stretch shorter than ``min_s`` (s)."""

    length_s: float
    periods: float
    max_s: float
    min_s: float


@dataclass(frozen=True)
class Slopes:
    """Trailing fits at many window ends (``trailing_slopes``), one element per end.

    slope: the slope of x, m/s^2; sigma: its one-sigma, m/s^2; start: the first cycle used;
    ripple: the nutation ripple was fitted out; valid: the stretch was long enough (where not,
    slope and sigma are NaN)."""

    slope: np.ndarray
    sigma: np.ndarray
    start: np.ndarray
    ripple: np.ndarray
    valid: np.ndarray


BATCH_ROWS = 1 << 16
"""Padded rows of the windows solved at once: a batch holds about 25 arrays of 8 bytes a row
(the design and its SVD factors, 6 columns each; the indices, masks and columns), 13 MB. Four
times that (50 MB) raised the detection stage's peak at 6 h by 31 MB and ran no faster: the
solve is the same per row."""
WATCH_ROWS = 1 << 16
"""Cycles of the frozen-counter watch computed at a time (``running_span``): about 12 arrays of
8 bytes a cycle, 6 MB."""
MIN_ROWS = 8
"""No fit from fewer than this many cycles past the first."""
PAD_ROWS = 64
"""A window is padded to a multiple of this many rows: windows of about the same length share
one stacked SVD (at most max_s / dt / PAD_ROWS of them a pass)."""


def trailing_slopes(t: np.ndarray, x: np.ndarray, phase: np.ndarray, lam: np.ndarray,
                    first: np.ndarray, ends: np.ndarray, fit: FitSpan) -> Slopes:
    """Slope of ``x`` (m/s, so m/s^2) over the trailing fit ending at each cycle of ``ends``,
    not before the cycle ``first`` gives for that end (its stretch's start), with the nutation
    ripple (cos and sin of the integrated nutation ``phase``, rad, and their drift) fitted out
    when the fit spans a whole period of the nutation rate ``lam`` (rad/s).

    The windows are solved in batches, each padded with zero rows (which change neither the
    least-squares solution nor its covariance) to a multiple of ``PAD_ROWS``, by one stacked
    SVD: the solution and its covariance from the same factors, singular directions cut as
    lstsq's rcond would. A loop of small fits cost most of the detection stage; this is the
    same arithmetic, equal to a plain lstsq fit per window to ~1e-12 (tested)."""
    ends = np.asarray(ends, dtype=np.int64)
    n = len(ends)
    out = Slopes(np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, dtype=np.int64),
                 np.zeros(n, dtype=bool), np.zeros(n, dtype=bool))
    if n == 0:
        return out
    rate = lam[ends]
    period = np.divide(2.0 * math.pi, rate, out=np.full(n, np.inf), where=rate > 0.0)
    length = np.minimum(np.maximum(fit.length_s, fit.periods * period), fit.max_s)
    start = np.maximum(np.asarray(first, dtype=np.int64), np.searchsorted(t, t[ends] - length))
    span = t[ends] - t[start]
    valid = (span >= fit.min_s) & (ends - start >= MIN_ROWS)
    ripple = span >= period
    out.start[:] = start
    out.ripple[:] = ripple
    out.valid[:] = valid
    # each window padded to its own row count rounded up: its result depends on its own data
    # only, never on which windows share its batch (a verdict must not move with later data)
    width = -(-(ends - start + 1) // PAD_ROWS) * PAD_ROWS
    for with_ripple in (False, True):
        for rows in np.unique(width[valid & (ripple == with_ripple)]).tolist():
            todo = np.flatnonzero(valid & (ripple == with_ripple) & (width == rows))
            step = max(1, BATCH_ROWS // rows)
            for lo in range(0, len(todo), step):
                _solve(t, x, phase, start, ends, span, todo[lo:lo + step], rows, with_ripple,
                       out)
    return out


def _solve(t, x, phase, start, ends, span, which, width, with_ripple, out: Slopes) -> None:
    """The fits of windows ``which``, each padded to ``width`` rows (see ``trailing_slopes``),
    written into ``out``."""
    s, e = start[which], ends[which]
    idx = s[:, None] + np.arange(width)[None, :]
    inside = idx <= e[:, None]
    idx = np.minimum(idx, e[:, None])
    tt = np.where(inside, t[idx] - t[s][:, None] - 0.5 * span[which][:, None], 0.0)
    cols = [inside.astype(float), tt]
    if with_ripple:
        c = np.where(inside, np.cos(phase[idx]), 0.0)
        sn = np.where(inside, np.sin(phase[idx]), 0.0)
        cols += [c, sn, tt * c, tt * sn]
    design = np.stack(cols, axis=-1)  # (windows, rows, columns)
    y = np.where(inside, x[idx], 0.0)
    u, sv, vt = np.linalg.svd(design, full_matrices=False)
    rows = np.maximum(e - s + 1, design.shape[2])[:, None]
    cut = sv > sv[:, :1] * rows * np.finfo(float).eps
    inv = np.where(cut, 1.0 / np.where(cut, sv, 1.0), 0.0)
    coef = np.einsum("wji,wj->wi", vt, inv * np.einsum("wrj,wr->wj", u, y))
    resid = y - np.einsum("wrj,wj->wr", design, coef)
    dof = np.maximum(inside.sum(axis=1) - design.shape[2], 1)
    var_slope = np.einsum("wj,wj->w", vt[:, :, 1] * inv, vt[:, :, 1] * inv) \
        * np.einsum("wr,wr->w", resid, resid) / dof
    out.slope[which] = coef[:, 1]
    out.sigma[which] = np.sqrt(np.maximum(var_slope, 0.0))


def trailing_slope(t: np.ndarray, x: np.ndarray, phase: np.ndarray, lam: np.ndarray, s0: int,
                   e: int, fit: FitSpan) -> tuple[float, float, int, bool] | None:
    """``trailing_slopes`` at one window end ``e`` whose stretch starts at cycle ``s0``:
    (slope, its one-sigma, first cycle used, ripple fitted), or None when the stretch is too
    short."""
    one = trailing_slopes(t, x, phase, lam, np.array([s0]), np.array([e]), fit)
    if not one.valid[0]:
        return None
    return float(one.slope[0]), float(one.sigma[0]), int(one.start[0]), bool(one.ripple[0])


def frozen_state(d: np.ndarray, thrust_counts: np.ndarray, gap: np.ndarray, need: int,
                 rows: int = WATCH_ROWS) -> tuple[np.ndarray, np.ndarray]:
    """Per cycle and accelerometer: frozen, and since which cycle (-1 where not frozen).

    ``d`` (n, 2) are the counter increments, ``thrust_counts`` (n,) the nominal thrust's velocity
    change in counts (the other counter is compared less it), ``gap`` (n,) the cycles a telemetry
    gap spoils (they restart the watch). An accelerometer is frozen while its counter has not
    changed since a cycle after which the other one (less the thrust) spanned ``need`` counts:
    a healthy pair cannot do that (the difference moves both, the common mode is the thrust).
    ``rows``: cycles watched at a time (``running_span``).
    """
    n = len(d)
    frozen = np.zeros((n, 2), dtype=bool)
    since = np.full((n, 2), -1, dtype=int)
    for i in (0, 1):
        # the watch restarts at every cycle the counter moved (or a gap spoils); over each
        # stretch the other counter's running range grows
        reset = (d[:, i] != 0) | gap
        spanned = running_span(np.cumsum(d[:, 1 - i]) + thrust_counts, reset, rows)
        hit = ~reset & (spanned >= need)
        frozen[:, i] = hit
        since[hit, i] = np.maximum.accumulate(np.where(reset, np.arange(n), 0))[hit]
    return frozen, since


def running_span(x: np.ndarray, reset: np.ndarray, rows: int) -> np.ndarray:
    """Per sample: max - min of ``x`` since the last ``reset`` sample (inclusive; from the first
    sample before any), NaN skipped as pandas' cumulative max and min skip it (NaN where x is).
    Computed ``rows`` samples at a time, a stretch that runs on from one block into the next
    carrying its running max and min: the whole pass at once held a dozen pass-long temporaries
    (pandas' groupby), 42 MB at 6 h."""
    out = np.empty(len(x))
    hi = lo = None  # the open stretch's running max and min so far (NaN: no number yet)
    for a in range(0, len(x), rows):
        xs = x[a: a + rows]
        group = np.cumsum(reset[a: a + rows])  # 0: the stretch open at the block's start
        by = pd.Series(xs).groupby(group)
        top, bottom = by.cummax().to_numpy(), by.cummin().to_numpy()
        if hi is not None:
            head = (group == 0) & ~np.isnan(xs)
            top = np.where(head, np.fmax(top, hi), top)
            bottom = np.where(head, np.fmin(bottom, lo), bottom)
        tail = xs[group == group[-1]]  # the stretch still open at the block's end
        tail_hi, tail_lo = np.fmax.reduce(tail), np.fmin.reduce(tail)
        if hi is not None and group[-1] == 0:  # it is the one carried in
            tail_hi, tail_lo = np.fmax(hi, tail_hi), np.fmin(lo, tail_lo)
        hi, lo = tail_hi, tail_lo
        out[a: a + rows] = top - bottom
    return out


@dataclass(frozen=True)
class PairSignals:
    """The accelerometer pair as the causal checks read it (n cycles, SI).

    steps: (n, 2) the counters' increments, counts (float); v: (n, 2) each accumulator less the
    nominal thrust's velocity change, m/s; on_s: (n,) axial
    on-time in each cycle, s; thrust_dv: (n,) the nominal thrust's velocity change, m/s; spin,
    wt, lam: (n,) the rerun's spin and transverse rate and the nutation rate, rad/s; phase: (n,)
    the integrated nutation phase, rad; seg_start: (n,) the first cycle of each cycle's stretch
    free of gaps; ends: the last cycle of each window of ``w`` cycles.
    """

    steps: np.ndarray
    v: np.ndarray
    on_s: np.ndarray
    thrust_dv: np.ndarray
    spin: np.ndarray
    wt: np.ndarray
    lam: np.ndarray
    phase: np.ndarray
    seg_start: np.ndarray
    ends: np.ndarray
    w: int


def pair_signals(t: np.ndarray, dt: float, steps: np.ndarray, on_s: np.ndarray, q: float,
                 a_thrust: float, spin: np.ndarray, wt: np.ndarray, ratio: float,
                 gap: np.ndarray, w: int) -> PairSignals:
    """The pair's signals from the cycle ``dt`` (s), the counter ``steps`` (n, 2), the axial
    on-time per cycle (s), the quantum ``q`` (m/s), the nominal axial acceleration (m/s^2), the
    rerun's rates, the nutation ratio, the gap mask and the window length ``w`` (cycles)."""
    thrust_dv = np.cumsum(on_s) * a_thrust  # along -z: the counts read minus this
    v = np.cumsum(steps, axis=0) * q + thrust_dv[:, None]
    lam = spin * ratio
    phase = np.concatenate(([0.0], np.cumsum(lam[:-1]) * dt))
    idx = np.arange(len(gap))
    seg = np.minimum(np.maximum.accumulate(np.where(gap, idx + 1, 0)), len(gap) - 1)
    ends = np.arange(len(t) // w) * w + w - 1
    return PairSignals(steps, v, on_s, thrust_dv, spin, wt, lam, phase, seg, ends, w)
