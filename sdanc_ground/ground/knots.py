"""The spin fit's knots: where its piecewise-linear spin may change slope.

Knots sit at the pass's ends and every spin-thruster switch (the thrust's share of the spin
acceleration is constant between them), at most a spacing apart where events are dense and
stretched to hold a number of events where they are sparse; where the spin bends (large
nutation: the energy sink halves it within seconds) they follow the events more closely.
"""

from __future__ import annotations

import numpy as np

from .events import merged_runs


def make_knots(t0: float, t1: float, switches: np.ndarray, spacing_s: float,
               events: np.ndarray | None = None, per_knot: int = 6,
               max_spacing_s: float = 120.0,
               bent: tuple[np.ndarray, np.ndarray, float, int] | None = None) -> np.ndarray:
    """Knots at the pass ends and every spin-thruster switch, at most spacing_s apart where
    events are dense; where they are sparse (low spin rates: a sun pulse a minute at 1 rpm) a
    knot interval is stretched to hold ``per_knot`` events, up to ``max_spacing_s``.

    Between switches the spin-down acceleration is constant, so long intervals lose nothing.
    Where the spin bends (``bent``: the spans' starts and ends, s, and the spacing and events a
    knot used there), knots follow the events more closely, from a knot at each span's start.
    """
    bent_a, bent_b, bent_sp, bent_pk = bent if bent is not None else (np.zeros(0), np.zeros(0),
                                                                       spacing_s, per_knot)
    base = np.unique(np.concatenate(([t0, t1], switches[(switches > t0) & (switches < t1)])))
    # a span's start becomes a knot unless one is already that close (no empty knot interval)
    near = np.abs(base[np.clip(np.searchsorted(base, bent_a), 1, len(base) - 1) - 1] - bent_a)
    near = np.minimum(near, np.abs(base[np.clip(np.searchsorted(base, bent_a), 0,
                                                len(base) - 1)] - bent_a))
    fixed = np.unique(np.concatenate((base, bent_a[(near >= 0.5 * bent_sp) & (bent_a > t0)
                                                   & (bent_a < t1)])))
    ev = np.sort(events) if events is not None else np.zeros(0)
    knots = [fixed[0]]
    for a, b in zip(fixed[:-1], fixed[1:], strict=True):
        start = a
        while True:
            i = int(np.searchsorted(bent_a, start + 0.5 * bent_sp, side="right")) - 1
            sp, pk = (bent_sp, bent_pk) if i >= 0 and start < bent_b[i] else (spacing_s, per_knot)
            if b - start <= sp:
                break
            lo = int(np.searchsorted(ev, start, side="right"))
            need = ev[lo + pk - 1] if lo + pk - 1 < len(ev) else np.inf
            step = min(max(sp, need - start), max_spacing_s)
            if b - start - step < 0.5 * sp:
                break
            start += step
            knots.append(start)
        knots.append(b)
    return np.asarray(knots)


def joined_spans(t: np.ndarray, state: np.ndarray, gap_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Starts and ends (s) of the runs of True in ``state`` on the grid t, runs at most gap_s
    apart joined (a nutation near a limit flickers across it)."""
    joined = merged_runs(t, state, gap_s)
    return t[[i for i, _ in joined]], t[[j - 1 for _, j in joined]]
