"""The spin fit recovers a spin-down from sun pulses and zero crossings."""

import math

import numpy as np

from sdanc_ground.ground.knots import make_knots
from sdanc_ground.ground.spin_fit import _antiderivative_basis, _hats, fit_spin
from sdanc_ground.params import Inertia

INERTIA = Inertia(5000.0, 5000.0, 3000.0)


def test_antiderivative_basis_integrates_the_hats():
    knots = np.array([0.0, 1.0, 3.0, 4.0])
    coef = np.array([1.0, 2.0, -1.0, 0.5])
    t = np.linspace(0, 4, 41)
    fine = np.linspace(0, 4, 40001)
    seg, w0, w1 = _hats(fine, knots)
    vals = w0 * coef[seg] + w1 * coef[seg + 1]
    ref = np.concatenate(([0.0], np.cumsum(0.5 * (vals[1:] + vals[:-1]) * np.diff(fine))))
    got = _antiderivative_basis(t, knots) @ coef
    assert np.allclose(got, np.interp(t, fine, ref), atol=1e-6)


def test_knots_include_switches_and_follow_event_density():
    dense = make_knots(0.0, 100.0, np.array([33.3, 200.0]), 10.0, np.arange(0.0, 100.0, 0.5))
    assert 33.3 in dense and dense[0] == 0.0 and dense[-1] == 100.0
    assert np.max(np.diff(dense)) <= 15.0 + 1e-12  # 10 s, the last piece up to 1.5 x
    sparse = make_knots(0.0, 600.0, np.array([]), 10.0, np.arange(0.0, 600.0, 60.0))
    # six events per knot interval, capped at two minutes
    assert np.min(np.diff(sparse)[:-1]) >= 119.0


def test_knots_follow_the_events_where_the_spin_bends():
    events = np.arange(0.0, 100.0, 1.5)  # zero crossings 1.5 s apart
    plain = make_knots(0.0, 100.0, np.array([]), 10.0, events)
    bent = make_knots(0.0, 100.0, np.array([]), 10.0, events,
                      bent=(np.array([60.0]), np.array([100.0]), 2.0, 2))
    # before the bent span the same knots, and one at its start
    assert np.array_equal(bent[bent < 60.0], plain[plain < 60.0]) and 60.0 in bent
    inside = np.diff(bent[bent >= 60.0])
    # two events a knot (3 s), the last piece up to 1.5 x
    assert np.all(inside[:-1] == 3.0) and inside[-1] <= 4.5
    assert np.min(np.diff(plain)[:-1]) >= 10.0


def test_bent_spans_at_the_edges_give_increasing_knots_and_no_empty_interval():
    events = np.arange(0.0, 100.0, 1.5)
    for starts, ends in ((0.0, 100.0), (60.0, 75.0), (99.9, 100.0), (50.0, 50.0), (33.35, 40.0)):
        knots = make_knots(0.0, 100.0, np.array([33.3]), 10.0, events,
                           bent=(np.array([starts]), np.array([ends]), 2.0, 2))
        assert knots[0] == 0.0 and knots[-1] == 100.0 and 33.3 in knots
        assert np.all(np.diff(knots) >= 1.0), (starts, np.diff(knots).min())
    # a span starting just after a switch is dense from the switch on
    near = make_knots(0.0, 100.0, np.array([33.3]), 10.0, events,
                      bent=(np.array([33.35]), np.array([45.0]), 2.0, 2))
    assert 33.35 not in near and np.sum((near > 33.3) & (near < 45.0)) >= 3


def test_fit_from_sun_pulses_and_crossings():
    h = 0.05
    t = np.arange(0, 400, h)
    alpha = -0.009
    spin = 6.0 + alpha * np.minimum(t, 300.0)
    phase = np.cumsum(spin) * h
    k = np.floor(phase / (2 * math.pi))
    e = np.flatnonzero(np.diff(k) > 0)
    edges = t[e] + h * (k[e + 1] * 2 * math.pi - phase[e]) / (phase[e + 1] - phase[e])
    edges = edges[edges > 150.0]  # sun only after 150 s
    nphase = np.cumsum(spin * INERTIA.nutation_ratio()) * h
    m = np.floor(nphase / math.pi)
    c = np.flatnonzero(np.diff(m) > 0)
    cross = t[c] + h * (m[c + 1] * math.pi - nphase[c]) / (nphase[c + 1] - nphase[c])
    fit = fit_spin(t, spin * 1.03, edges, cross, 2e-3, INERTIA.nutation_ratio(),
                   np.array([300.0]), t < 300.0)
    rel = np.abs(fit.spin - spin) / spin
    assert rel[t > 5].max() < 1e-3
    assert rel[t > 160].max() < 2e-4
    assert np.abs(fit.alpha[(t > 20) & (t < 290)] - alpha).max() < 1e-4
    assert fit.n_sun > 100 and fit.n_crossings > 100


def test_missed_and_spurious_pulses_do_not_corrupt_the_fit():
    h = 0.05
    t = np.arange(0, 200, h)
    spin = np.full(len(t), 2.0)
    edges = np.arange(0.3, 200, 2 * math.pi / 2.0)
    edges = np.delete(edges, [10, 11, 30])  # dropouts
    edges = np.sort(np.append(edges, [55.5, 120.1]))  # spurious
    fit = fit_spin(t, spin * 0.99, edges, np.array([]), 1e-3, INERTIA.nutation_ratio(),
                   np.array([]), np.zeros(len(t), dtype=bool))
    assert np.abs(fit.spin - 2.0).max() / 2.0 < 2e-4
    assert fit.rejected >= 2
