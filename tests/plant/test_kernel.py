"""The compiled kernel against its own Python source (``.py_func``): equal within 1e-12."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sdanc_ground.params import DEG, RPM, PlantParams
from sdanc_ground.plant import Plant, kernel, kernel_jit, plant_from_scenario
from sdanc_ground.plant import dynamics as dyn
from sdanc_ground.plant.initial import attitude_with_momentum_on_z, initial_omega, sun_direction

TOL = 1e-12
INE = PlantParams().inertia
ACC_R = ((0.01, 0.6, -0.02), (0.01, -0.6, -0.02))
AXIS = (0.0, 0.01, math.sqrt(1.0 - 1e-4))


def _coefficients(lam: float, torque=(0.3, -0.2, -1.0)) -> np.ndarray:
    return dyn.rhs_coefficients(dyn.RhsTerms(INE, lam, torque, ACC_R, AXIS, (0.002, 0.002)))


def test_the_kernel_is_compiled():
    # numba is a dependency: the long-run kernel must not silently run as Python
    assert hasattr(kernel_jit.rk4_scan, "py_func")


rate = st.floats(-8.0, 8.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(rate, rate, st.floats(0.05, 8.0), st.sampled_from([0.0, 0.0025, 2.5]),
       st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_rhs_and_sink_gain_equal_the_python_source(wx, wy, wz, lam, a, b, cq):
    c = _coefficients(lam)
    q = np.array([1.0, a, b, cq]) / math.sqrt(1.0 + a * a + b * b + cq * cq)
    fast = kernel_jit.rhs(c, wx, wy, wz, *q)
    slow = kernel.rhs(c, wx, wy, wz, *q)
    np.testing.assert_allclose(fast, slow, rtol=TOL, atol=TOL)
    assert kernel_jit.sink_gain(c, wx, wy, wz) == pytest.approx(
        kernel.sink_gain(c, wx, wy, wz), rel=TOL, abs=TOL)


def test_sink_gain_scaled_branch_equals_the_python_source():
    c = _coefficients(2.5)
    for wx, wy in ((1e-150, 3e-151), (-4e-160, 0.0), (0.0, 1e-300)):
        fast = kernel_jit.sink_gain(c, wx, wy, 6.0)
        assert fast != 0.0
        assert fast == pytest.approx(kernel.sink_gain(c, wx, wy, 6.0), rel=TOL)


@pytest.mark.parametrize("lam", [0.0, 2.0])
def test_rk4_scan_equals_the_python_source(lam):
    w0 = initial_omega(INE, 60 * RPM, 5 * DEG, 0.3)
    q0 = attitude_with_momentum_on_z(INE, w0)
    sun = (*sun_direction(20 * DEG, 40 * DEG), 0.2, 10 * DEG)
    c = _coefficients(lam)
    results = []
    for fn in (kernel_jit.rk4_scan, kernel.rk4_scan):
        y = (*w0, *q0, 0.0, 0.0)
        bx, by = kernel.body_sun_xy(sun, *q0)
        az = math.atan2(by, bx)
        fa, fb = kernel.wrap(az - 0.2), kernel.wrap(az - 0.2 - 10 * DEG)
        scan = (0.0, az, fa, fb, 0.0)
        edges = np.empty((2 * 400, 2))
        y, scan, found = fn(c, sun, y, 0.0, 4.0, 400, scan, edges)  # 10 ms steps, 4 s: 4 pulses
        results.append((y, scan, edges[:found].copy()))
    (y1, s1, e1), (y2, s2, e2) = results
    assert len(e1) == len(e2) == 8
    np.testing.assert_allclose(y1, y2, rtol=TOL, atol=TOL)
    np.testing.assert_allclose(s1, s2, rtol=TOL, atol=TOL)
    np.testing.assert_allclose(e1, e2, rtol=0.0, atol=TOL)
    assert list(e1[:, 1]) == [1.0, 0.0] * 4 or list(e1[:, 1]) == [0.0, 1.0] * 4


def plant_cycles(compiled: bool):
    """200 cycles with pulses, sink, axial and spin thrusters: the final truth and every output."""
    w0 = initial_omega(INE, 30 * RPM, 4 * DEG, 0.0)
    plant = Plant(PlantParams(), w0, attitude_with_momentum_on_z(INE, w0),
                  dissipation_lambda=0.5, sun_direction=sun_direction(10 * DEG, 1.0),
                  compiled=compiled)
    pulses, counts = [], []
    for k in range(200):
        plant.advance(0.05, axial_thruster=(-1, 0, 1)[k % 3], axial_on_s=0.02, spin_on=k < 90)
        pulses.extend(plant.pop_sun_pulses())
        counts.append(plant.accelerometer_counts())
    return plant.truth(), pulses, counts


def test_plant_cycles_equal_compiled_and_python():
    fast, slow = plant_cycles(True), plant_cycles(False)
    assert fast[2] == slow[2]
    assert len(fast[1]) == len(slow[1]) >= 2
    np.testing.assert_allclose(fast[1], slow[1], rtol=0.0, atol=TOL)
    np.testing.assert_allclose(fast[0].omega, slow[0].omega, rtol=TOL, atol=TOL)
    np.testing.assert_allclose(fast[0].q, slow[0].q, rtol=TOL, atol=TOL)
    assert fast[0].energy_j == pytest.approx(slow[0].energy_j, rel=TOL)


def test_long_scenarios_get_the_compiled_kernel():
    from sdanc_ground.plant.plant import COMPILE_FROM_S
    from sdanc_ground.scenario import load_scenario

    short = load_scenario("nominal")
    assert short.duration_s < COMPILE_FROM_S
    assert plant_from_scenario(short)._kernel is kernel
    long = load_scenario("nominal", (f"duration_s={COMPILE_FROM_S}",))
    assert plant_from_scenario(long)._kernel is kernel_jit
