"""Thrusters: torques about the true centre of mass, exact pulse edges, exact momentum change."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sdanc_ground.params import DEG, RPM, AxialThrusters, PlantParams, SpinThrusters
from sdanc_ground.plant import Plant
from sdanc_ground.plant.actuators import ActuatorSet
from sdanc_ground.plant.initial import attitude_with_momentum_on_z, initial_omega

from .reference import Reference, initial_y

PARAMS = PlantParams()


def test_nominal_torques():
    act = ActuatorSet.from_params(PARAMS)
    st_, at = PARAMS.spin_thrusters, PARAMS.axial_thrusters
    torque, a0 = act.wrench(0, True)
    assert torque == pytest.approx((0.0, 0.0, -2.0 * st_.thrust_n * st_.lever_arm_m), abs=1e-15)
    assert a0 == (0.0, 0.0, 0.0)
    torque, a0 = act.wrench(1, False)
    assert torque == pytest.approx((0.0, at.thrust_n * at.lever_arm_m, 0.0), abs=1e-15)
    assert a0 == pytest.approx((0.0, 0.0, -at.thrust_n / PARAMS.mass_kg))
    torque, _ = act.wrench(-1, False)
    assert torque == pytest.approx((0.0, -at.thrust_n * at.lever_arm_m, 0.0), abs=1e-15)
    assert act.wrench(0, False) == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        act.wrench(2, False)


def test_cm_offset_and_thrust_errors():
    cm = (0.011, -0.013, 0.007)
    params = PlantParams(
        cm_offset_m=cm,
        spin_thrusters=SpinThrusters(9.0, 1.5, (0.08, -0.05)),
        axial_thrusters=AxialThrusters(10.0, 2.0, 0.3, (-0.1, 0.06)),
    )
    act = ActuatorSet.from_params(params)
    d = np.array(cm)
    # spin pair: thruster 1 at +x pushing -y, thruster 2 at -x pushing +y
    f1, f2 = 9.0 * 1.08, 9.0 * 0.95
    expect = np.cross(np.array([1.5, 0, 0]) - d, [0, -f1, 0]) + np.cross(
        np.array([-1.5, 0, 0]) - d, [0, f2, 0])
    torque, a0 = act.wrench(0, True)
    np.testing.assert_allclose(torque, expect, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a0, [0, (f2 - f1) / params.mass_kg, 0], rtol=1e-14)
    # the offset makes an x torque and changes z: the disturbance the paper allows for
    assert abs(torque[0]) > 0 or abs(torque[1]) > 0
    # axial +1 at (+2, 0, 0.3), thrust -z with error -10%
    fp = 10.0 * 0.9
    torque, a0 = act.wrench(1, False)
    np.testing.assert_allclose(torque, np.cross(np.array([2.0, 0, 0.3]) - d, [0, 0, -fp]),
                               atol=1e-13)
    np.testing.assert_allclose(torque, (-cm[1] * -fp, (2.0 - cm[0]) * fp, 0.0), atol=1e-13)
    np.testing.assert_allclose(a0, [0, 0, -fp / params.mass_kg])
    fm = 10.0 * 1.06
    torque, _ = act.wrench(-1, True)
    spin_t, _ = act.wrench(0, True)
    np.testing.assert_allclose(
        np.array(torque) - spin_t, np.cross(np.array([-2.0, 0, 0.3]) - d, [0, 0, -fm]), atol=1e-13
    )


def _pure_spin(rpm=60.0, params=PARAMS, **kw):
    w0 = (0.0, 0.0, rpm * RPM)
    return Plant(params, w0, (1.0, 0.0, 0.0, 0.0), **kw)


@settings(max_examples=30, deadline=None)
@given(offset=st.floats(0.0, 0.2), duration=st.floats(0.025, 1.5))
def test_spin_down_changes_momentum_by_torque_times_duration(offset, duration):
    plant = _pure_spin()
    if offset > 0.0:
        plant.advance(offset)
    h0 = np.array(plant.inertial_momentum())
    plant.advance(duration, spin_on=True)
    dh = np.array(plant.inertial_momentum()) - h0
    tau = 2.0 * PARAMS.spin_thrusters.thrust_n * PARAMS.spin_thrusters.lever_arm_m
    np.testing.assert_allclose(dh, [0.0, 0.0, -tau * duration], rtol=0, atol=1e-10 * tau)
    steps = plant.last_step_times()
    assert steps[0] == offset and steps[-1] == offset + duration


def _check_pulse(offset, length, thruster, nutation, rel_tol, resolves_s):
    """Pulse from a spinner at ``nutation`` deg; returns nothing, asserts the momentum change.

    rel_tol: tolerance relative to |H| (the attitude error of the RK4 times |H|); resolves_s: a
    pulse longer by this much must fall outside 10 tolerances.
    """
    inertia = PARAMS.inertia
    w0 = initial_omega(inertia, 60 * RPM, nutation * DEG, 0.4)
    plant = Plant(PARAMS, w0, attitude_with_momentum_on_z(inertia, w0))
    if offset > 0.0:
        plant.advance(offset)
    start = plant.truth()
    t_on = plant.t
    h0 = np.array(plant.inertial_momentum())
    plant.advance(0.05, axial_thruster=thruster, axial_on_s=length)
    # the integrator's step boundaries include the commanded on and off instants exactly
    steps = plant.last_step_times()
    assert steps[0] == t_on
    assert (t_on + length) in steps
    assert steps[-1] == t_on + 0.05
    assert all(b > a for a, b in zip(steps, steps[1:], strict=False))
    dh = np.array(plant.inertial_momentum()) - h0
    # reference: the integral of R(q) M over the pulse (torque-free afterwards: H conserved)
    torque, a0 = plant.actuators.wrench(thruster, False)
    ref = Reference((inertia.ix, inertia.iy, inertia.iz))
    y = initial_y(start.omega, start.q)
    impulse = ref.run(y, t_on, t_on + length, torque, a0).y[9:12, -1]
    tol = rel_tol * np.linalg.norm(h0)
    np.testing.assert_allclose(dh, impulse, rtol=0, atol=tol)
    longer = ref.run(y, t_on, t_on + length + resolves_s, torque, a0).y[9:12, -1]
    assert np.linalg.norm(longer - impulse) > 10 * tol


@settings(max_examples=25, deadline=None)
@given(
    offset=st.floats(0.0, 0.05),
    length=st.floats(0.025, 0.05),
    thruster=st.sampled_from([1, -1]),
)
def test_axial_pulse_on_a_pure_spin_changes_h_by_its_rotated_torque(offset, length, thruster):
    # pure spin: the RK4 error is ~3e-12 |H| per pulse, so 1 us of pulse length shows
    _check_pulse(offset, length, thruster, 0.0, rel_tol=1e-11, resolves_s=1e-6)


@pytest.mark.parametrize("nutation", [1.0, 3.0, 5.0])
def test_axial_pulse_on_a_nutating_spinner_changes_h_by_its_rotated_torque(nutation):
    # with nutation the RK4 attitude error is ~4e-10 |H| per 50 ms cycle at 5 deg
    _check_pulse(0.013, 0.037, 1, nutation, rel_tol=2e-9, resolves_s=1e-3)
    _check_pulse(0.0, 0.025, -1, nutation, rel_tol=2e-9, resolves_s=1e-3)


def test_pulse_as_long_as_the_cycle_and_zero_pulse():
    plant = _pure_spin()
    h0 = np.array(plant.inertial_momentum())
    plant.advance(0.05, axial_thruster=1, axial_on_s=0.05)
    assert plant.last_step_times()[-1] == 0.05
    full = np.linalg.norm(np.array(plant.inertial_momentum()) - h0)
    # a body-fixed torque on a spinner: |int R M dt| = tau 2 sin(w T / 2) / w (to the tiny
    # nutation the pulse itself makes)
    w = 60 * RPM
    tau = PARAMS.axial_thrusters.thrust_n * PARAMS.axial_thrusters.lever_arm_m
    assert full == pytest.approx(tau * 2.0 * math.sin(w * 0.025) / w, rel=1e-6)
    plant2 = _pure_spin()
    plant2.advance(0.05, axial_thruster=1, axial_on_s=0.0)
    assert plant2.truth().omega == (0.0, 0.0, 60 * RPM)
    with pytest.raises(ValueError):
        plant2.advance(0.05, axial_thruster=1, axial_on_s=0.06)
    with pytest.raises(ValueError):
        plant2.advance(0.05, axial_thruster=3, axial_on_s=0.01)


def test_thrusters_disabled_ignore_every_command():
    plant = _pure_spin(thrusters_enabled=False)
    w0 = plant.truth().omega
    for _ in range(20):
        plant.advance(0.05, axial_thruster=1, axial_on_s=0.04, spin_on=True)
    assert plant.truth().omega == pytest.approx(w0, abs=0.0)
    # only the misalignment term of a pure spin: c . (w x (w x r)) = -m wz^2 r_y
    drift = PARAMS.accelerometers.misalignment_rad * w0[2] ** 2 * PARAMS.accelerometers.radius_m
    assert plant.accelerometer_velocities() == pytest.approx((-drift, drift), rel=1e-12)


def test_step_policy_splits_cycles_into_equal_steps():
    plant = _pure_spin(60.0)
    plant.advance(0.05)
    steps = np.diff(plant.last_step_times())
    assert len(steps) == 5 and np.ptp(steps) < 1e-15  # 0.063 rad at 2 pi rad/s: 10 ms
    slow = _pure_spin(1.0)
    slow.advance(0.2)
    assert len(slow.last_step_times()) - 1 == 4  # h_max = 50 ms
    assert max(np.diff(plant.last_step_times())) * 60 * RPM <= 0.063 + 1e-12
    assert math.isclose(plant.t, 0.05)
