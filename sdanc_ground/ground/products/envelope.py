"""Min/max envelopes: long oscillating traces drawn so that they stay readable.

A 900 s pass at 20 Hz holds 18 000 samples of a signal that oscillates about once a second
(the transverse rates, the nutation ripple). Drawn as a line, that is a solid block of ink; what a
reader needs is its envelope: for each pixel column of the figure, the least and the greatest
value the trace takes there. ``envelope`` computes those per-bin extremes; drawing then costs
``bins`` points whatever the sample count. Decimation is for drawing only: the tables keep every
sample.

When one bin spans about one oscillation period, neighbouring bins catch the peaks in turn and
the band stripes; ``spread`` widens each bin's extremes to its neighbours' (a sliding min/max
over ``2 * spread + 1`` bins), so that the edges trace the amplitude of any oscillation faster
than that window and the oscillation itself when it is slower.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Envelope:
    """Per-bin extremes of a trace: ``t`` bin centres (s), ``lo`` / ``hi`` (the trace's unit).

    ``exact`` is True when every bin holds at most one sample (the trace is short enough to be
    drawn as it is, and lo == hi == the samples).
    """

    t: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    exact: bool


def envelope(t: np.ndarray, y: np.ndarray, bins: int, spread: int = 0) -> Envelope:
    """Min and max of ``y`` in each of ``bins`` equal slices of ``t`` (sorted, s), each widened
    to the ``spread`` bins on either side.

    Non-finite samples are ignored; a bin with no finite sample is NaN (a gap in the drawing).
    When there are no more samples than bins, the samples are returned as they are.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(t) <= bins or len(t) < 2 or t[-1] <= t[0]:
        return Envelope(t, y, y, True)
    edges = np.linspace(t[0], t[-1], bins + 1)
    index = np.minimum(np.searchsorted(edges, t, side="right") - 1, bins - 1)
    starts = np.searchsorted(index, np.arange(bins))  # t is sorted, so index is too
    counts = np.diff(np.append(starts, len(t)))
    filled = counts > 0
    lo = np.full(bins, np.nan)
    hi = np.full(bins, np.nan)
    lo_y = np.where(np.isfinite(y), y, np.inf)
    hi_y = np.where(np.isfinite(y), y, -np.inf)
    at = starts[filled]
    lo[filled] = np.minimum.reduceat(lo_y, at)
    hi[filled] = np.maximum.reduceat(hi_y, at)
    if spread > 0:
        lo, hi = _sliding(np.fmin, lo, spread), _sliding(np.fmax, hi, spread)
    lo[~np.isfinite(lo)] = np.nan
    hi[~np.isfinite(hi)] = np.nan
    return Envelope(0.5 * (edges[:-1] + edges[1:]), lo, hi, False)


def _sliding(reduce, values: np.ndarray, spread: int) -> np.ndarray:
    """``reduce`` (np.fmin / np.fmax: NaN-ignoring) over a window of +-spread, edges clipped."""
    out = values.copy()
    for k in range(1, spread + 1):
        out[k:] = reduce(out[k:], values[:-k])
        out[:-k] = reduce(out[:-k], values[k:])
    return out
