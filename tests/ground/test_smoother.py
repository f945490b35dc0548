"""The ground smoother recovers a known nutation from quantized accelerometer data."""

import math

import numpy as np
import pytest

from sdanc_ground.ground.smoother import GainTable, SmootherModel, smooth, transition
from sdanc_ground.params import RPM, Inertia
from tests.ground.synthetic import nutating_pass

INERTIA = Inertia(5000.0, 5000.0, 3000.0)


def test_transition_matches_matrix_exponential():
    from scipy.linalg import expm

    a, b, om, h = INERTIA.a, INERTIA.b, 5.0, 0.05
    f = np.zeros((4, 4))
    f[0, 1], f[1, 0], f[2, 3] = a * om, b * om, om * om
    p = expm(f * h)
    p11, p12, p21, p22, p34 = transition(a, b, om, h)
    assert np.allclose([p[0, 0], p[0, 1], p[1, 0], p[1, 1], p[2, 3]], [p11, p12, p21, p22, p34],
                       rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("spin_rpm, wt", [(60.0, 0.1), (10.0, 0.02)])
def test_smoother_tracks_the_true_rates(spin_rpm, wt):
    h, n = 0.05, 6000
    t, spin, wx, wy, y = nutating_pass(INERTIA, spin_rpm * RPM, 0.0, wt, n, h)
    km = INERTIA.km(1.0)
    model = SmootherModel(rate_psd=2e-8, bias_psd=1e-12, misalign_psd=1e-16, quantum=0.002 / km)
    x0 = (wx[0], wy[0], -wx[0], -0.012 / km)
    table = GainTable.build(INERTIA, model, h, spin.min(), spin.max())
    sm = smooth(y, np.zeros(n), spin, INERTIA, h, table, x0)
    err = np.hypot(sm.x[:, 0] - wx, sm.x[:, 1] - wy)
    # quantization is 0.58 mrad/s in y: the smoother must do far better than one quantum
    assert np.sqrt(np.mean(err**2)) < 0.1 * model.quantum * 3
    misalignment = -sm.x[:, 3] * km
    assert misalignment[n // 2] == pytest.approx(0.012, rel=0.02)
    assert np.all(sm.sigma > 0)


def test_smoother_input_moves_omega_y():
    h, n = 0.05, 400
    spin = np.full(n, 30 * RPM)
    model = SmootherModel(rate_psd=1e-9, bias_psd=1e-12, misalign_psd=1e-16, quantum=1e-9)
    u = np.zeros(n)
    u[100] = 1e-3
    # a perfect measurement of the response to the impulse
    x = np.zeros(2)
    ys = []
    for i in range(n):
        ys.append(x[0])
        p11, p12, p21, p22, _ = transition(INERTIA.a, INERTIA.b, spin[i], h)
        x = np.array([p11 * x[0] + p12 * x[1], p21 * x[0] + p22 * x[1] + u[i]])
    table = GainTable.build(INERTIA, model, h, spin.min(), spin.max())
    sm = smooth(np.array(ys), u, spin, INERTIA, h, table, (0.0, 0.0, 0.0, 0.0))
    assert np.abs(sm.x[:95]).max() < 1e-5  # nothing before the firing
    amplitude = np.hypot(sm.x[200:, 0], sm.x[200:, 1] * math.sqrt(INERTIA.a / -INERTIA.b))
    assert amplitude.max() == pytest.approx(1e-3, rel=0.05)


def test_compiled_passes_equal_the_python_source():
    h, n = 0.05, 3000
    t, spin, wx, wy, y = nutating_pass(INERTIA, 40 * RPM, 0.0, 0.05, n, h)
    spin = spin * np.linspace(1.0, 0.7, n)  # several gain-table rows
    km = INERTIA.km(1.0)
    model = SmootherModel(rate_psd=2e-8, bias_psd=1e-12, misalign_psd=1e-16, quantum=0.002 / km)
    u = np.random.default_rng(3).normal(size=n) * 1e-4
    table = GainTable.build(INERTIA, model, h, spin.min(), spin.max())
    x0 = (wx[0], wy[0], -wx[0], -0.012 / km)
    python = smooth(y, u, spin, INERTIA, h, table, x0, compile_from_cycles=n + 1)
    compiled = smooth(y, u, spin, INERTIA, h, table, x0, compile_from_cycles=n)
    assert len(np.unique(table.nearest(spin))) > 3
    np.testing.assert_allclose(compiled.x, python.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(compiled.innovation, python.innovation, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(compiled.sigma, python.sigma)
    assert np.abs(python.x).max() > 1e-3  # a real signal went through both


@pytest.mark.parametrize("spin_rpm", [10.0, 60.0])
def test_noise_sigma_is_the_smoothers_response_to_white_measurement_noise(spin_rpm):
    # no signal and no process noise: what the smoothed states scatter by is the measurement
    # noise through the fixed gains, which GainTable.p_noise_diag states (the noise model's own
    # covariance, sigma, is 5-20x larger: it assumes process noise)
    h, n = 0.05, 40000
    spin = np.full(n, spin_rpm * RPM)
    km = INERTIA.km(1.0)
    model = SmootherModel(rate_psd=2e-8, bias_psd=1e-7, misalign_psd=1e-16, quantum=0.002 / km)
    table = GainTable.build(INERTIA, model, h, spin.min(), spin.max())
    y = np.random.default_rng(1).normal(size=n) * model.quantum / math.sqrt(24.0)
    sm = smooth(y, np.zeros(n), spin, INERTIA, h, table, (0.0, 0.0, 0.0, 0.0))
    scatter = sm.x[5000:-5000, :3].std(axis=0)
    np.testing.assert_allclose(scatter, sm.sigma_noise[n // 2, :3], rtol=0.06)
    assert np.all(sm.sigma[n // 2, :3] > 4.0 * sm.sigma_noise[n // 2, :3])


def test_filter_time_constant_follows_the_spin():
    km = INERTIA.km(1.0)
    model = SmootherModel(rate_psd=2e-8, bias_psd=1e-7, misalign_psd=1e-16, quantum=0.002 / km)
    table = GainTable.build(INERTIA, model, 0.05, 5 * RPM, 60 * RPM, points=8)
    tau = table.tau_s[table.nearest(np.array([5 * RPM, 60 * RPM]))]
    assert 0.1 < tau[1] < tau[0] < 100.0  # seconds: slower at low spin, never the hours-long
    # misalignment mode
