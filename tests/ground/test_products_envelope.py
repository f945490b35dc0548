"""Min/max envelopes for drawing: exact per-bin extremes, size bounded by the bins."""

import numpy as np

from sdanc_ground.ground.products.envelope import envelope


def test_per_bin_extremes_equal_brute_force():
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0.0, 900.0, 5000))
    y = np.sin(2 * np.pi * t) * np.exp(-t / 300) + rng.normal(0, 0.01, t.size)
    y[100:140] = np.nan
    e = envelope(t, y, 97)
    edges = np.linspace(t[0], t[-1], 98)
    for k in range(97):
        inside = (t >= edges[k]) & ((t < edges[k + 1]) if k < 96 else (t <= edges[k + 1]))
        values = y[inside][np.isfinite(y[inside])]
        if values.size:
            assert e.lo[k] == values.min() and e.hi[k] == values.max()
        else:
            assert np.isnan(e.lo[k]) and np.isnan(e.hi[k])
    assert not e.exact


def test_output_size_does_not_grow_with_the_samples():
    for n in (10_000, 1_000_000):
        t = np.linspace(0.0, 900.0, n)
        e = envelope(t, np.sin(7 * t), 900)
        assert len(e.t) == len(e.lo) == len(e.hi) == 900
        assert e.hi.max() <= 1.0 and e.lo.min() >= -1.0
        assert e.hi.min() > 0.95 and e.lo.max() < -0.95  # 1.1 periods per bin: peaks caught


def test_short_traces_are_returned_as_they_are():
    t = np.arange(5.0)
    e = envelope(t, t**2, 900)
    assert e.exact and (e.lo == t**2).all() and (e.hi == t**2).all()


def test_spread_widens_to_the_neighbours_only():
    t = np.arange(10.0)
    y = np.array([0, 5, 1, 1, 1, 1, 1, 1, 1, -3.0])
    e = envelope(t, y, 5, spread=1)
    assert e.lo.tolist() == [0, 0, 1, -3, -3]
    assert e.hi.tolist() == [5, 5, 1, 1, 1]
    assert envelope(t, y, 5).hi.tolist() == [5, 1, 1, 1, 1]
