"""TRE: discretisation realises the continuous design; transient; misalignment convergence."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from sdanc_ground.params import RPM, ControllerParams
from sdanc_ground.sdanc.gain_comp import GainSchedule
from sdanc_ground.sdanc.tre import Tre

P = ControllerParams()
A, B = P.inertia.a, P.inertia.b
KM = P.inertia.km(P.acc_radius_m)
DT = 0.05


def free_motion(omega_z, wt, t, phase=0.0):
    """Analytic torque-free motion of the near-symmetric body at constant spin (eqs. 22-23)."""
    lam = omega_z * math.sqrt(-A * B)
    wx = wt * np.cos(lam * t + phase)
    wy = -wt * math.sqrt(-B / A) * np.sin(lam * t + phase)
    return wx, wy


def accel_v(omega_z, wt, t, m=0.012, quantize=True, phase=0.0):
    """Eq. 8 for the differenced accelerometers, with the 0.002 m/s quantization."""
    wx, _ = free_motion(omega_z, wt, t, phase)
    v = -m * omega_z**2 * P.acc_radius_m * t + KM * (wx - wx[0])
    if quantize:
        v = np.floor(v / P.acc_resolution_mps) * P.acc_resolution_mps
    return v


def test_two_state_transient_below_1_percent_within_2_s():
    """Eq. 22 design (k1 = 4.69, k2 = 3.40, k3 = k4 = 0, Omega known, bias states known).

    The discrete TRE follows the eq. 28 transient e^(-k1 t/2) {e0 cos wn t + (de0 + k1/2 e0)/wn
    sin wn t}, and after 2 s that transient is below 1% of its initial amplitude.
    """
    om = 50 * RPM
    k1, k2 = 4.69, 3.40
    wn = math.sqrt(A * om * (k2 - B * om) - k1**2 / 4)
    wt = math.tan(math.radians(2.5)) * 0.6 * om
    t = np.arange(0, 4.0 + 1e-9, DT)
    wx, wy = free_motion(om, wt, t)
    x4 = -P.misalignment_rad * P.acc_radius_m / KM
    x3 = -wx[0] + om**2 * x4 * t
    y = wx + x3
    for ex0, ey0 in ((wt, 0.0), (0.0, -wt), (0.3 * wt, 0.5 * wt)):
        tre = Tre(A, B, x4)
        tre.x1, tre.x2, tre.x3 = wx[0] + ex0, wy[0] + ey0, x3[0]
        dex0 = -k1 * ex0 + A * om * ey0
        c = (dex0 + 0.5 * k1 * ex0) / wn
        amp0 = math.hypot(ex0, c)
        for i in range(1, len(t)):
            tre.step(DT, om, (k1, k2, 0.0, 0.0), y[i - 1], y[i])
            exe = tre.x1 - wx[i]
            ti = t[i]
            eq28 = math.exp(-0.5 * k1 * ti) * (ex0 * math.cos(wn * ti) + c * math.sin(wn * ti))
            assert exe == pytest.approx(eq28, abs=2e-3 * wt)  # FOH of the sampled y
            if t[i] >= 2.0 - 1e-9:
                assert abs(exe) < 0.01 * amp0
    assert math.exp(-0.5 * k1 * 2.0) < 0.01


def test_discrete_step_matches_matrix_exponential():
    """Four-state filter, y linear over the step: RK4 == exp((F - kH) h) solution to 2e-3."""
    om = 70 * RPM
    k = GainSchedule(P).gains(om, 0.0)
    f = np.array([[0, A * om, 0, 0], [B * om, 0, 0, 0], [0, 0, 0, om**2], [0, 0, 0, 0]])
    h = np.array([[1.0, 0, 1, 0]])
    kk = np.array(k)
    m = f - np.outer(kk, h)
    # augmented state [x, y, ydot, u] with y' = ydot, u constant: exact response
    aug = np.zeros((7, 7))
    aug[:4, :4] = m
    aug[:4, 4] = kk
    aug[1, 6] = 1.0
    aug[4, 5] = 1.0
    x0 = np.array([0.1, -0.05, 0.02, -0.003])
    y0, y1, u = 0.03, 0.01, 0.004
    z0 = np.concatenate([x0, [y0, (y1 - y0) / DT, u]])
    exact = (expm(aug * DT) @ z0)[:4]
    tre = Tre(A, B, x0[3])
    tre.x1, tre.x2, tre.x3 = x0[:3]
    tre.step(DT, om, k, y0, y1, u, DT)
    got = np.array(tre.state())
    assert np.max(np.abs(got - exact)) < 2e-3 * np.max(np.abs(exact - x0))


def test_partial_firing_is_split_exactly():
    om = 30 * RPM
    k = (1.0, 0.7, 0.5, 0.001)
    t1 = Tre(A, B, 0.0)
    t1.step(DT, om, k, 0.0, 0.0, 0.004, 0.025)
    t2 = Tre(A, B, 0.0)
    t2.step(0.025, om, k, 0.0, 0.0, 0.004, 0.025)
    t2.step(0.025, om, k, 0.0, 0.0, 0.0, 0.0)
    assert t1.state() == pytest.approx(t2.state(), abs=1e-15)


def test_long_interval_is_substepped():
    om = 70 * RPM
    k = GainSchedule(P).gains(om, 0.0)
    a = Tre(A, B, 0.0, max_step_s=DT)
    a.x1 = 0.1
    a.step(1.0, om, k, 0.0, 0.0)
    assert all(math.isfinite(v) and abs(v) < 1.0 for v in a.state())


def test_four_state_tre_converges_and_estimates_misalignment():
    """Omega known at 50 rpm, quantized eq. 8 input, onboard gains: x4 -> true misalignment."""
    om = 50 * RPM
    wt = math.tan(math.radians(2.5)) * 0.6 * om
    m_true = 0.009  # a-priori 12 mrad, truth 9 mrad
    t = np.arange(0, 150.0 + 1e-9, DT)
    v = accel_v(om, wt, t, m=m_true)
    wx, wy = free_motion(om, wt, t)
    y = v / KM
    g = GainSchedule(P)
    tre = Tre(A, B, -P.misalignment_rad * P.acc_radius_m / KM)
    tre.reset(y[0])
    errs = []
    for i in range(1, len(t)):
        k = g.gains(om, t[i - 1] + DT / 2)
        tre.step(DT, om, k, y[i - 1], y[i])
        errs.append(math.hypot(tre.x1 - wx[i], tre.x2 - wy[i]))
    m_hat = -tre.x4 * KM / P.acc_radius_m
    assert m_hat == pytest.approx(m_true, abs=0.0001)
    # transverse estimate within 2% of omega_t once the cold-start transient (x3 learns
    # -omega_x(0)) is over
    assert max(errs[int(40 / DT):]) < 0.02 * wt


def test_input_u_moves_omega_y_estimate():
    tre = Tre(A, B, 0.0)
    tre.step(DT, 0.0, (0.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.004, DT)
    assert tre.x2 == pytest.approx(0.004 * DT, rel=1e-12)
