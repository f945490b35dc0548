"""Initial state from the scenario: spin, nutation, phase, H along inertial +Z, lambda, sun."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sdanc_ground.params import DEG, RPM, PlantParams
from sdanc_ground.plant import Plant, TruthSample, plant_from_scenario
from sdanc_ground.plant import dynamics as dyn
from sdanc_ground.plant.initial import (
    attitude_with_momentum_on_z,
    dissipation_lambda,
    initial_omega,
    sun_direction,
)
from sdanc_ground.scenario import load_scenario

INE = PlantParams().inertia


@given(
    spin=st.floats(0.1, 120.0), nutation=st.floats(0.0, 45.0), phase=st.floats(-360.0, 360.0)
)
def test_initial_omega_and_attitude(spin, nutation, phase):
    w = initial_omega(INE, spin * RPM, nutation * DEG, phase * DEG)
    assert w[2] == spin * RPM
    assert dyn.nutation_angle(INE, w) == pytest.approx(nutation * DEG, abs=1e-14)
    if nutation > 1e-6:  # (subnormal transverse rates carry no phase)
        assert math.atan2(w[1], w[0]) == pytest.approx(
            math.atan2(math.sin(phase * DEG), math.cos(phase * DEG)), abs=1e-9)
    q = attitude_with_momentum_on_z(INE, w)
    assert math.fsum(c * c for c in q) == pytest.approx(1.0, abs=1e-15)
    h = dyn.inertial_momentum(INE, w, q)
    hn = dyn.momentum_magnitude(INE, w)
    np.testing.assert_allclose(h, (0.0, 0.0, hn), rtol=0, atol=1e-12 * hn)


def test_lambda_and_sun_direction():
    assert dissipation_lambda(2.5, 3.0 * DEG) == pytest.approx(2.5 / (3.0 * DEG) ** 2)
    s = sun_direction(20 * DEG, 40 * DEG)
    assert s == pytest.approx((math.cos(20 * DEG) * math.cos(40 * DEG),
                               math.cos(20 * DEG) * math.sin(40 * DEG), math.sin(20 * DEG)))


def test_plant_from_scenario():
    sc = load_scenario("paper-fig8-9", ["initial.nutation_phase_deg=30"])
    plant = plant_from_scenario(sc)
    tr = plant.truth()
    assert isinstance(tr, TruthSample)
    assert plant.t == 0.0
    assert tr.omega[2] == pytest.approx(60 * RPM)
    assert tr.nutation_rad == pytest.approx(3.0 * DEG, abs=1e-14)
    assert tr.dissipation_w == pytest.approx(2.5, rel=1e-12)
    assert math.degrees(math.atan2(tr.omega[1], tr.omega[0])) == pytest.approx(30.0)
    h = plant.inertial_momentum()
    assert h[0] == pytest.approx(0.0, abs=1e-9) and h[1] == pytest.approx(0.0, abs=1e-9)
    assert plant.sun_sensor.eclipse_exit_s == 1e5
    raw, healthy = plant.accelerometer_counts()
    assert raw == (0, 0) and healthy == (True, True)


def test_scenario_thrusters_disabled():
    plant = plant_from_scenario(load_scenario("torque-free"))
    w0 = plant.truth().omega
    plant.advance(0.05, axial_thruster=-1, axial_on_s=0.05, spin_on=True)
    ref = Plant(PlantParams(), w0, plant_from_scenario(load_scenario("torque-free")).truth().q)
    ref.advance(0.05)
    assert plant.truth().omega == ref.truth().omega


def test_truth_sample_is_frozen():
    tr = plant_from_scenario(load_scenario("torque-free")).truth()
    with pytest.raises(AttributeError):
        tr.t = 1.0  # type: ignore[misc]
