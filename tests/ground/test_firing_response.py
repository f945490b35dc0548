"""The firing detector's impulse response: the cumulative-sum form equals stepping the
smoother's per-cycle transitions, on a real pass's spin and commanded impulses."""

from __future__ import annotations

import numpy as np

from sdanc_ground.ground.detectors.firing import impulse_response
from sdanc_ground.ground.smoother import transition
from sdanc_ground.params import ControllerParams


def _stepped(a, b, spin, du, h):
    resp, x1, x2 = np.zeros(len(spin)), 0.0, 0.0
    for i in range(1, len(spin)):
        p11, p12, p21, p22, _ = transition(a, b, float(spin[i - 1]), h)
        x1, x2 = p11 * x1 + p12 * x2, p21 * x1 + p22 * x2 + du[i - 1]
        resp[i] = x1
    return resp


def test_cumulative_sum_equals_the_stepped_transitions():
    inertia = ControllerParams().inertia
    rng = np.random.default_rng(7)
    n, h = 20_000, 0.05
    spin = 7.3 * (1.0 - 0.3 * np.arange(n) / n) + 1e-3 * rng.standard_normal(n)  # rad/s
    du = np.where(rng.random(n) < 0.02, rng.uniform(-2e-4, 2e-4, n), 0.0)
    expect = _stepped(inertia.a, inertia.b, spin, du, h)
    got = impulse_response(inertia.a, inertia.b, spin, du, h)
    assert np.max(np.abs(expect)) > 1e-4  # the impulses moved it
    assert np.max(np.abs(got - expect)) < 1e-10 * np.max(np.abs(expect))
    # a cycle with no spin is no turn: the same transitions, stepped
    spin[5000:5100] = 0.0
    assert np.array_equal(impulse_response(inertia.a, inertia.b, spin, du, h),
                          _stepped(inertia.a, inertia.b, spin, du, h))
