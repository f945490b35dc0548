"""Accelerometers: full eq. 1 kinematics, true floor quantization, wrapping counts."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sdanc_ground.params import DEG, RPM, AccelerometerGeometry, AxialThrusters, PlantParams
from sdanc_ground.plant import Plant
from sdanc_ground.plant.initial import attitude_with_momentum_on_z, initial_omega

from .reference import Reference, initial_y

EPS_COUNTS = 1e-4
"""Counts may differ only where the reference V / resolution is this close to an integer (the
plant's V agrees with the reference to ~1e-8 m/s = 5e-6 counts)."""


@settings(max_examples=20, deadline=None)
@given(
    spin=st.floats(5.0, 70.0),
    # from 0.5 deg: near zero nutation the reference's literal eqs. 41-43 are 0/0 and its DOP853
    # crawls (the plant's limit there is tested in test_dynamics)
    nutation=st.floats(0.5, 15.0),
    phase=st.floats(0.0, 2 * math.pi),
    cm=st.tuples(*[st.floats(-0.0115, 0.0115)] * 3),
    misalignment=st.floats(-0.02, 0.02),
    power=st.sampled_from([0.0, 2.5]),
    commands=st.lists(
        st.tuples(st.sampled_from([-1, 0, 1]), st.floats(0.025, 0.05), st.booleans()),
        min_size=40, max_size=40,
    ),
)
def test_counts_are_floor_of_integrated_specific_force(
    spin, nutation, phase, cm, misalignment, power, commands
):
    params = PlantParams(
        cm_offset_m=cm,
        accelerometers=AccelerometerGeometry(misalignment_rad=misalignment),
        axial_thrusters=AxialThrusters(z_m=0.4, thrust_error=(0.07, -0.04)),
    )
    inertia = params.inertia
    w0 = initial_omega(inertia, spin * RPM, nutation * DEG, phase)
    q0 = attitude_with_momentum_on_z(inertia, w0)
    # lambda scaled with spin^2 keeps the sink's growth rate that of 2.5 W at 60 rpm (0.02 /s);
    # a fixed lambda at 5 rpm grows the nutation at 2.8 /s, past 90 deg within these 2 s
    lam = power / (3.0 * DEG) ** 2 * (spin / 60.0) ** 2
    plant = Plant(params, w0, q0, dissipation_lambda=lam)
    # the reference knows the geometry from params directly, not from the plant's helpers
    d = np.array(cm)
    ry = params.accelerometers.radius_m
    r = [np.array([0.0, ry, 0.0]) - d, np.array([0.0, -ry, 0.0]) - d]
    c = (0.0, misalignment, math.sqrt(1.0 - misalignment**2))
    ref = Reference((inertia.ix, inertia.iy, inertia.iz), lam, r, c)
    y = initial_y(w0, q0)
    t = 0.0
    res, modulus = params.accelerometers.resolution_mps, 2**params.accelerometers.counter_bits
    for axial, on, spin_on in commands:
        on = on if axial else 0.0
        plant.advance(0.05, axial, on, spin_on)
        cuts = [(t, t + on, axial), (t + on, t + 0.05, 0)] if axial else [(t, t + 0.05, 0)]
        for a, b, ax in cuts:
            if b > a:
                torque, a0 = plant.actuators.wrench(ax, spin_on)
                y = ref.run(y, a, b, torque, a0).y[:, -1]
        t += 0.05
        v_ref = y[7:9]
        np.testing.assert_allclose(plant.accelerometer_velocities(), v_ref, rtol=0, atol=1e-7)
        raw, healthy = plant.accelerometer_counts()
        assert healthy == (True, True)
        for i in (0, 1):
            x = v_ref[i] / res
            if abs(x - round(x)) < EPS_COUNTS:
                continue  # the reference sits on a count boundary: either side is right
            assert raw[i] == math.floor(x) % modulus


def test_floor_not_round_and_wrapping():
    """A pure spin: V1 = -m wz^2 r t exactly, negative; counts floor it and wrap at 2**bits."""
    params = PlantParams()
    wz = 60 * RPM
    plant = Plant(params, (0.0, 0.0, wz))
    g = params.accelerometers
    rate = g.misalignment_rad * wz**2 * g.radius_m
    seen_wrap = False
    for k in range(1, 201):
        plant.advance(0.05)
        v1, v2 = plant.accelerometer_velocities()
        assert math.isclose(v1, -rate * 0.05 * k, rel_tol=1e-12)
        assert math.isclose(v2, rate * 0.05 * k, rel_tol=1e-12)
        raw, _ = plant.accelerometer_counts()
        assert raw == (
            math.floor(v1 / g.resolution_mps) % 2**g.counter_bits,
            math.floor(v2 / g.resolution_mps) % 2**g.counter_bits,
        )
        assert 0 <= raw[0] < 2**g.counter_bits
        seen_wrap |= abs(v2) / g.resolution_mps > 2**g.counter_bits
    assert seen_wrap
    # the first negative sample is -1 - ..., never 0: floor, not truncation toward zero
    fresh = Plant(params, (0.0, 0.0, wz))
    fresh.advance(0.001)
    assert fresh.accelerometer_velocities()[0] < 0.0
    assert fresh.accelerometer_counts()[0][0] == 2**g.counter_bits - 1


def test_axial_thrust_accelerates_both_accelerometers():
    params = PlantParams(accelerometers=AccelerometerGeometry(misalignment_rad=0.0))
    plant = Plant(params, (0.0, 0.0, 0.0))
    plant.advance(0.05, axial_thruster=1, axial_on_s=0.04)
    v1, v2 = plant.accelerometer_velocities()
    at = params.axial_thrusters
    # from rest: a0 along -z, plus omega' x r along z of -+ alpha_y ... r_y has no z part: 0
    dv = -at.thrust_n / params.mass_kg * 0.04
    # omega' x r for r = (0, +-1, 0) and omega' = (0, alpha, 0) is zero; the centripetal term is
    # second order in the tiny rate
    assert math.isclose(v1, dv, rel_tol=1e-6) and math.isclose(v2, dv, rel_tol=1e-6)
