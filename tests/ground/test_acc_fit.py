"""The batched trailing fits of the accelerometer checks against a plain least-squares fit of
each window (numpy's lstsq and the pseudo-inverse of the normal matrix: the first form)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from sdanc_ground.ground.detectors.acc_fit import (
    FitSpan,
    frozen_state,
    trailing_slope,
    trailing_slopes,
)


def _reference(t, x, phase, lam, s0, e, fit):
    period = 2.0 * math.pi / lam[e] if lam[e] > 0.0 else math.inf
    length = min(max(fit.length_s, fit.periods * period), fit.max_s)
    s = max(s0, int(np.searchsorted(t, t[e] - length)))
    span = float(t[e] - t[s])
    if span < fit.min_s or e - s < 8:
        return None
    tt = t[s: e + 1] - t[s] - 0.5 * span
    ripple = span >= period
    cols = [np.ones_like(tt), tt]
    if ripple:
        c, sn = np.cos(phase[s: e + 1]), np.sin(phase[s: e + 1])
        cols += [c, sn, tt * c, tt * sn]
    design = np.column_stack(cols)
    y = x[s: e + 1]
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    resid = y - design @ coef
    dof = max(len(y) - design.shape[1], 1)
    cov = np.linalg.pinv(design.T @ design) * float(resid @ resid) / dof
    return float(coef[1]), float(math.sqrt(max(cov[1, 1], 0.0))), s, ripple


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_batched_fits_equal_one_fit_per_window(seed):
    rng = np.random.default_rng(seed)
    n, dt = 6000, 0.05
    t = np.arange(n) * dt
    # the nutation rate falls from 8 to 0.05 rad/s (periods from 0.8 s to 2 min), and stops
    lam = np.r_[np.geomspace(8.0, 0.05, n - 500), np.zeros(500)]
    phase = np.concatenate(([0.0], np.cumsum(lam[:-1]) * dt))
    x = (1e-3 * t + 2e-3 * np.cos(phase) * (1 + 0.01 * t) + 1e-4 * rng.standard_normal(n))
    gaps = np.sort(rng.choice(n, 4, replace=False))
    seg = np.maximum.accumulate(np.where(np.isin(np.arange(n), gaps), np.arange(n), 0))
    ends = np.sort(rng.choice(n, 300, replace=False))
    fit = FitSpan(length_s=20.0, periods=3.0, max_s=60.0, min_s=5.0)
    got = trailing_slopes(t, x, phase, lam, seg[ends], ends, fit)
    kinds = set()
    for k, e in enumerate(ends.tolist()):
        want = _reference(t, x, phase, lam, int(seg[e]), e, fit)
        assert got.valid[k] == (want is not None)
        if want is None:
            kinds.add("short")
            continue
        kinds.add("ripple" if want[3] else "line")
        assert (int(got.start[k]), bool(got.ripple[k])) == (want[2], want[3])
        assert got.slope[k] == pytest.approx(want[0], rel=1e-9, abs=1e-15)
        assert got.sigma[k] == pytest.approx(want[1], rel=1e-7, abs=1e-15)
        one = trailing_slope(t, x, phase, lam, int(seg[e]), e, fit)
        assert one == (got.slope[k], got.sigma[k], want[2], want[3])
    assert kinds == {"short", "ripple", "line"}  # every branch was compared


def test_a_fit_does_not_depend_on_the_other_windows():
    """Bit for bit the same whether a window is fitted alone, with the pass's first half or with
    all of it: a verdict at time t cannot move with data after t."""
    rng = np.random.default_rng(5)
    n, dt = 4000, 0.05
    t = np.arange(n) * dt
    lam = np.full(n, 2.0)
    phase = np.concatenate(([0.0], np.cumsum(lam[:-1]) * dt))
    x = 1e-3 * t + 1e-3 * np.sin(phase) + 1e-4 * rng.standard_normal(n)
    seg = np.zeros(n, dtype=np.int64)
    fit = FitSpan(length_s=20.0, periods=3.0, max_s=60.0, min_s=5.0)
    ends = np.arange(200, n, 37)
    early = ends[ends < n // 2]
    alone = [trailing_slopes(t, x, phase, lam, seg[[e]], np.array([e]), fit) for e in early]
    half = trailing_slopes(t, x, phase, lam, seg[early], early, fit)
    whole = trailing_slopes(t, x, phase, lam, seg[ends], ends, fit)
    for k in range(len(early)):
        assert alone[k].slope[0] == half.slope[k] == whole.slope[k]
        assert alone[k].sigma[0] == half.sigma[k] == whole.sigma[k]


def _frozen_loop(d, thrust_counts, gap, need):
    """The watch written as the cycle-by-cycle loop it describes."""
    n = len(d)
    other = np.cumsum(d, axis=0) + thrust_counts[:, None]
    frozen = np.zeros((n, 2), dtype=bool)
    since = np.full((n, 2), -1, dtype=int)
    for i in (0, 1):
        o = other[:, 1 - i]
        last, lo, hi = 0, o[0], o[0]
        for k in range(n):
            if d[k, i] != 0 or gap[k]:
                last, lo, hi = k, o[k], o[k]
                continue
            lo, hi = min(lo, o[k]), max(hi, o[k])
            if hi - lo >= need:
                frozen[k, i], since[k, i] = True, last
    return frozen, since


@pytest.mark.parametrize("seed,rows", [(0, 1 << 16), (1, 1 << 16), (2, 97), (3, 1)])
def test_frozen_state_equals_the_cycle_by_cycle_watch(seed, rows):
    rng = np.random.default_rng(seed)
    n = 3000
    d = rng.integers(-3, 4, size=(n, 2)).astype(float)
    for i in (0, 1):  # stretches where one counter sticks while the other moves
        for a in rng.choice(n - 200, 5, replace=False):
            d[a: a + rng.integers(5, 200), i] = 0.0
    thrust = np.cumsum(rng.random(n) < 0.02) * 0.5
    gap = rng.random(n) < 0.002
    got = frozen_state(d, thrust, gap, 16, rows)  # in blocks of rows cycles
    want = _frozen_loop(d, thrust, gap, 16)
    assert want[0].any()  # the case happens
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


@pytest.mark.parametrize("rows", [1, 2, 7, 64, 1 << 16])
def test_running_span_in_blocks_equals_the_groupby_over_the_pass(rows):
    """``running_span`` block by block against pandas' groupby of the whole pass (the code it
    replaced), NaN included: alone at a block's end, in runs, at the start, all of a stretch."""
    from sdanc_ground.ground.detectors.acc_fit import running_span

    rng = np.random.default_rng(rows)
    n = 2000
    x = np.cumsum(rng.normal(size=n))
    x[rng.random(n) < 0.05] = np.nan
    x[:3] = np.nan
    x[500:540] = np.nan
    for k in range(rows - 1, n, rows):  # alone at the end of some blocks
        if rng.random() < 0.3:
            x[k] = np.nan
    reset = rng.random(n) < 0.02
    reset[520] = True  # a stretch that starts inside a run of NaN
    by = pd.Series(x).groupby(np.cumsum(reset))
    want = (by.cummax() - by.cummin()).to_numpy()
    np.testing.assert_array_equal(running_span(x, reset, rows), want)
