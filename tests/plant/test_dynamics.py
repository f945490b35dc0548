"""Rotational dynamics: invariants, agreement with DOP853, nutation frequency, the energy sink."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sdanc_ground.params import DEG, RPM, Inertia, PlantParams
from sdanc_ground.plant import Plant
from sdanc_ground.plant import dynamics as dyn
from sdanc_ground.plant.initial import (
    attitude_with_momentum_on_z,
    dissipation_lambda,
    initial_omega,
)

from .reference import Reference, initial_y

PARAMS = PlantParams()
INE = PARAMS.inertia


def _spinner(nutation_deg=3.0, spin_rpm=60.0, lam=0.0, params=PARAMS, phase=0.3):
    w0 = initial_omega(params.inertia, spin_rpm * RPM, nutation_deg * DEG, phase)
    return Plant(params, w0, attitude_with_momentum_on_z(params.inertia, w0),
                 dissipation_lambda=lam)


def _run(plant, duration, dt):
    out = [plant.truth()]
    for _ in range(int(round(duration / dt))):
        plant.advance(dt)
        out.append(plant.truth())
    return out


@pytest.fixture(scope="module")
def torque_free():
    plant = _spinner()
    return plant, _run(plant, 120.0, 0.05)


def test_torque_free_invariants(torque_free):
    _, samples = torque_free
    h = np.array([s.momentum_nms for s in samples])
    t = np.array([s.energy_j for s in samples])
    assert np.abs(h / h[0] - 1.0).max() <= 1e-9
    assert np.abs(t / t[0] - 1.0).max() <= 1e-9
    assert all(abs(s.dissipation_w) == 0.0 for s in samples)


def test_torque_free_omega_matches_dop853(torque_free):
    plant, samples = torque_free
    ts = np.array([s.t for s in samples])
    y0 = initial_y(samples[0].omega, samples[0].q)
    ref = Reference((INE.ix, INE.iy, INE.iz)).run(y0, 0.0, ts[-1], t_eval=ts)
    omega = np.array([s.omega for s in samples])
    assert np.abs(omega - ref.y[:3].T).max() <= 2e-6
    # the attitude too: angle between the quaternions (sign-insensitive)
    q = np.array([s.q for s in samples])
    qr = ref.y[3:7].T / np.linalg.norm(ref.y[3:7].T, axis=1)[:, None]
    dots = np.abs((q * qr).sum(axis=1))
    assert 2.0 * np.sqrt(np.maximum(0.0, 1.0 - dots**2)).max() <= 1e-4  # rad


def test_nutation_frequency_matches_linear_theory():
    plant = _spinner(phase=0.0)
    samples = _run(plant, 120.0, 0.01)
    ts = np.array([s.t for s in samples])
    wx = np.array([s.omega[0] for s in samples])
    i = np.where((wx[:-1] < 0.0) & (wx[1:] >= 0.0))[0]
    tc = ts[i] - wx[i] * (ts[i + 1] - ts[i]) / (wx[i + 1] - wx[i])
    measured = 2.0 * math.pi * (len(tc) - 1) / (tc[-1] - tc[0])
    assert len(tc) > 40
    lam0 = samples[0].omega[2] * INE.nutation_ratio()
    assert abs(measured / lam0 - 1.0) <= 1e-4
    # with the mean spin rate the linear theory is better still (finite-amplitude effect gone)
    lam_mean = np.mean([s.omega[2] for s in samples]) * INE.nutation_ratio()
    assert abs(measured / lam_mean - 1.0) <= 1e-6


LAM = dissipation_lambda(1.0, 3.0 * DEG)
"""1 W at 3 deg: uncontrolled, the nutation grows from 3 to about 8 deg in 120 s."""
LAM_VIOLENT = dissipation_lambda(2.5, 3.0 * DEG)


@pytest.fixture(scope="module")
def dissipating():
    plant = _spinner(lam=LAM)
    return _run(plant, 120.0, 0.01)


def test_sink_keeps_momentum(dissipating):
    h = np.array([s.momentum_nms for s in dissipating])
    theta = np.array([s.nutation_rad for s in dissipating])
    assert theta[-1] > 6.0 * DEG
    assert np.abs(h / h[0] - 1.0).max() <= 1e-9


def test_violent_sink_keeps_momentum_nearly():
    """2.5 W uncontrolled drives 3 deg to about 33 deg in 120 s, far outside the small-nutation
    regime the model is for; RK4's drift of the quadratic invariant grows like tan^2(theta)
    (1.6e-9 at the chosen step). Within 1e-9 while the nutation stays below 11 deg."""
    samples = _run(_spinner(lam=LAM_VIOLENT), 120.0, 0.05)
    h = np.array([s.momentum_nms for s in samples])
    theta = np.array([s.nutation_rad for s in samples])
    drift = np.abs(h / h[0] - 1.0)
    small = theta < 11.0 * DEG
    assert drift[small].max() <= 1e-9
    assert theta[-1] > 30.0 * DEG
    assert drift.max() <= 3e-9


def test_sink_dissipates_its_integral(dissipating):
    t = np.array([s.t for s in dissipating])
    energy = np.array([s.energy_j for s in dissipating])
    power = np.array([s.dissipation_w for s in dissipating])
    assert power[0] == pytest.approx(1.0, rel=1e-12)
    # composite Simpson over the 10 ms samples (an even number of intervals)
    n = len(t) - 1
    assert n % 2 == 0
    dt = t[1] - t[0]
    integral = dt / 3.0 * (power[0] + power[-1] + 4 * power[1:-1:2].sum() + 2 * power[2:-1:2].sum())
    lost = energy[0] - energy[-1]
    assert lost > 0.0
    assert abs(lost / integral - 1.0) <= 1e-6


def test_prolate_spinner_nutation_grows(dissipating):
    theta = np.array([s.nutation_rad for s in dissipating])
    assert theta[-1] > 1.2 * theta[0]
    assert np.all(np.diff(theta[::100]) > 0.0)  # monotone over 1 s samples


def test_sink_matches_reference_model():
    """The plant's limit-safe sink equals eqs. 41-43 as written, away from zero nutation."""
    plant = _spinner(lam=LAM)
    t0 = plant.truth()
    samples = _run(plant, 20.0, 0.05)
    ts = np.array([s.t for s in samples])
    ref = Reference((INE.ix, INE.iy, INE.iz), LAM).run(
        initial_y(t0.omega, t0.q), 0.0, ts[-1], t_eval=ts
    )
    omega = np.array([s.omega for s in samples])
    assert np.abs(omega - ref.y[:3].T).max() <= 2e-7


def _terms(lam=LAM, torque=(0.0, 0.0, 0.0), inertia=INE):
    return dyn.RhsTerms(inertia, lam, torque, ((0, 1, 0), (0, -1, 0)), (0, 0, 1), (0.0, 0.0))


def _sink_part(w):
    """The sink's contribution to omega' (sink RHS minus the torque-free RHS)."""
    with_sink = dyn.make_rhs(_terms())(*w, 1.0, 0.0, 0.0, 0.0)
    without = dyn.make_rhs(_terms(lam=0.0))(*w, 1.0, 0.0, 0.0, 0.0)
    return np.array(with_sink[:3]) - np.array(without[:3])


@pytest.mark.parametrize("scale", [0.0, 5e-324, 1e-300, 1e-200, 1e-160, 1e-140, 1e-20, 1e-9])
def test_sink_terms_finite_and_vanishing_at_zero_nutation(scale):
    wz = 60 * RPM
    w = (0.6 * scale, -0.8 * scale, wz)
    part = _sink_part(w)
    assert np.all(np.isfinite(part))
    if scale == 0.0:
        assert np.all(part == 0.0)
    # |added terms| <= |k| |w_t| with k bounded by its limit: they vanish with the rate
    dx, dy = dyn.sink_coefficients(INE)
    k_lim = -LAM / (INE.iz * wz) ** 2 * max(INE.ix**2 / abs(dx), INE.iy**2 / abs(dy))
    assert np.all(np.abs(part[:2]) <= abs(k_lim) * scale * 1.000001 + 1e-320)


def test_sink_gain_continuous_through_the_series_switch_and_the_limit():
    wz = 60 * RPM
    hz = INE.iz * wz
    direction = (math.cos(0.7), math.sin(0.7))
    ht_dir = math.hypot(INE.ix * direction[0], INE.iy * direction[1])
    # H_t / H_z from 1e-300 to 0.1, crossing the 1e-4 series switch and the underflow branch
    ratios = np.logspace(-300, -1, 600)
    ks = []
    for u in ratios:
        wt = u * hz / ht_dir
        ks.append(dyn.sink_gain(INE, LAM, wt * direction[0], wt * direction[1], wz))
    ks = np.array(ks)
    assert np.all(np.isfinite(ks))
    k0 = ks[0]
    # theta/H_t = atan(u)/(u H_z): k(u) / k(0) = (atan(u)/u)^2 exactly
    expected = (np.arctan(ratios) / ratios) ** 2
    assert np.abs(ks / k0 / expected - 1.0).max() <= 1e-14
    # and the limit value itself: -lambda / H_z^2 * H_t^2 / D for this direction
    d = dyn.sink_coefficients(INE)
    ratio = ht_dir**2 / (d[0] * direction[0] ** 2 + d[1] * direction[1] ** 2)
    assert k0 == pytest.approx(-LAM / hz**2 * ratio, rel=1e-14)


@settings(max_examples=200, deadline=None)
@given(
    wx=st.floats(-1.0, 1.0), wy=st.floats(-1.0, 1.0), wz=st.floats(0.1, 8.0),
    lam=st.floats(1.0, 5000.0),
)
def test_sink_changes_t_at_dtdt_and_keeps_h(wx, wy, wz, lam):
    if wx == 0.0 and wy == 0.0:
        return
    rhs = dyn.make_rhs(_terms(lam=lam))
    wd = rhs(wx, wy, wz, 1.0, 0.0, 0.0, 0.0)[:3]
    w = (wx, wy, wz)
    inertia = (INE.ix, INE.iy, INE.iz)
    tdot = sum(i * a * b for i, a, b in zip(inertia, w, wd, strict=True))
    h2dot = sum(i * i * a * b for i, a, b in zip(inertia, w, wd, strict=True))
    theta = dyn.nutation_angle(INE, w)
    expect = -lam * theta**2
    scale = sum(abs(i * a * b) for i, a, b in zip(inertia, w, wd, strict=True))
    assert abs(tdot - expect) <= 1e-12 * max(scale, abs(expect)) + 1e-290  # subnormals
    h2scale = sum(abs(i * i * a * b) for i, a, b in zip(inertia, w, wd, strict=True))
    assert abs(h2dot) <= 1e-12 * h2scale + 1e-290


def test_sink_refuses_an_intermediate_axis_spinner():
    body = PlantParams(inertia=Inertia(2000.0, 5000.0, 3000.0))
    with pytest.raises(ValueError, match="energy sink"):
        Plant(body, (0.0, 0.0, 1.0), dissipation_lambda=1.0)


def test_sink_refuses_a_nutation_past_90_degrees():
    from sdanc_ground.errors import SdancError

    plant = Plant(PARAMS, (0.5, 0.0, -0.1), dissipation_lambda=LAM)
    with pytest.raises(SdancError, match="H_z > 0"):
        plant.advance(0.05)
    # without the sink the same state is plain rigid-body motion
    free = Plant(PARAMS, (0.5, 0.0, -0.1))
    free.advance(0.05)
    assert free.truth().momentum_nms == pytest.approx(PARAMS.inertia.ix * math.hypot(
        0.5, 0.1 * PARAMS.inertia.iz / PARAMS.inertia.ix), rel=1e-12)
