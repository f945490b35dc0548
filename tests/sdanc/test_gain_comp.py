"""GAIN COMP: Riccati gains, the onboard functions, Q(Omega), and eqs. 28-30."""

import math

import numpy as np
import pytest

from sdanc_ground.params import RPM, ControllerParams, Inertia
from sdanc_ground.sdanc import gain_comp as gc

P = ControllerParams()


def _closed_loop_eigs(omega, k, inertia=P.inertia):
    a, b = inertia.a, inertia.b
    f = np.array([[0, a * omega, 0, 0], [b * omega, 0, 0, 0], [0, 0, 0, omega**2], [0, 0, 0, 0]])
    h = np.array([[1.0, 0, 1, 0]])
    return np.linalg.eigvals(f - np.outer(k, h))


def test_reference_inertia_gives_a_minus_b_040():
    assert P.inertia.a == pytest.approx(0.40, rel=0.02)
    assert P.inertia.b == pytest.approx(-0.40, rel=0.02)


@pytest.mark.parametrize("form", ["riccati", "onboard"])
def test_gains_at_50_rpm_match_the_paper(form):
    k1, k2, k3, k4 = gc.gains_at(P, 50 * RPM, form=form)
    assert k1 == pytest.approx(4.69, rel=0.02)
    assert k2 == pytest.approx(3.40, rel=0.02)
    assert k3 > 0 and k4 > 0


def test_direct_riccati_at_50_rpm_is_exact_and_a_minus_b_040_too():
    k = gc.riccati_gains(P, 50 * RPM)
    assert k[0] == pytest.approx(4.69, abs=0.005)
    assert k[1] == pytest.approx(3.40, abs=0.005)
    # with exactly A = -B = 0.40 (Iz/It = 0.6, symmetric) the same weights stay within 2%
    sym = Inertia(5000.0, 5000.0, 3000.0)
    w = gc.process_weights(P, 50 * RPM)
    ks = gc.riccati_gains_w(sym, 50 * RPM, w)
    assert ks[0] == pytest.approx(4.69, rel=0.02) and ks[1] == pytest.approx(3.40, rel=0.02)


def test_notes_weights_reproduce_the_gains():
    k = gc.riccati_gains_w(P.inertia, 50 * RPM, [21.4, 12.2, 1.95, 1e-6])
    assert k[0] == pytest.approx(4.69, rel=0.01) and k[1] == pytest.approx(3.40, rel=0.01)


def test_calibration_constants_are_what_the_solver_finds():
    c12, c3 = gc.calibrate(P)
    assert c12 == pytest.approx(gc.C_TRANSVERSE, rel=1e-5)
    assert c3 == pytest.approx(gc.C_BIAS, rel=1e-5)


def test_weights_follow_the_reasoning():
    w50 = gc.process_weights(P, 50 * RPM)
    w10 = gc.process_weights(P, 10 * RPM)
    assert w50[3] == 1e-6
    # mu1 ~ mu2 (same sources); all grow with spin (transverse rate at the operating point)
    assert w50[0] == pytest.approx(w50[1], rel=0.1)
    assert all(a > b for a, b in zip(w50[:3], w10[:3], strict=True))
    # single accelerometer: only w3 grows (axial acceleration residual)
    ws = gc.process_weights(P, 1 * RPM, single=True)
    wd = gc.process_weights(P, 1 * RPM)
    assert ws[0] == wd[0] and ws[1] == wd[1] and ws[2] > 3 * wd[2]


@pytest.mark.parametrize("form", ["riccati", "onboard"])
@pytest.mark.parametrize("single", [False, True])
@pytest.mark.parametrize("t", [0.0, 1e9])
def test_scheduled_gains_are_stable_everywhere(form, single, t):
    g = gc.GainSchedule(P, form)
    for rpm in np.linspace(0.5, 90.0, 60):
        om = rpm * RPM
        k = g.gains(om, t, single)
        eig = _closed_loop_eigs(om, k)
        assert max(eig.real) < 0.0, (rpm, k, eig)


def test_onboard_fit_follows_riccati():
    g_on = gc.GainSchedule(P, "onboard")
    for rpm in (1, 2, 5, 10, 20, 30, 40, 50, 60, 70):
        om = rpm * RPM
        kr = gc.riccati_gains(P, om)
        ko = g_on.gains(om, 1e9)
        for i in range(3):
            assert ko[i] == pytest.approx(kr[i], rel=0.06), (rpm, i)


def test_riccati_table_interpolates_direct_solution():
    g = gc.GainSchedule(P, "riccati")
    for rpm in (1.25, 33.3, 50.0, 69.9):
        kr = gc.riccati_gains(P, rpm * RPM)
        kt = g.gains(rpm * RPM, 0.0)
        for i in range(4):
            assert kt[i] == pytest.approx(kr[i], rel=0.02)


def test_k4_exponential_term_decays_to_the_steady_value():
    g = gc.GainSchedule(P, "onboard")
    om = 50 * RPM
    k4_0 = g.gains(om, 0.0)[3]
    k4_30 = g.gains(om, P.k4_tau_s)[3]
    k4_inf = g.gains(om, 1e9)[3]
    assert k4_inf == pytest.approx(1e-3, rel=1e-6)
    assert k4_0 > 4 * k4_inf
    assert (k4_30 - k4_inf) == pytest.approx((k4_0 - k4_inf) / math.e, rel=1e-9)
    # riccati form: pure steady state
    assert gc.GainSchedule(P, "riccati").gains(om, 0.0)[3] == pytest.approx(1e-3, rel=1e-3)


def test_k4_boost_speeds_up_misalignment_mode():
    g = gc.GainSchedule(P, "onboard")
    om = 50 * RPM
    slow_0 = max(_closed_loop_eigs(om, g.gains(om, 0.0)).real)
    slow_inf = max(_closed_loop_eigs(om, g.gains(om, 1e9)).real)
    assert slow_0 < 4 * slow_inf < 0


def test_gains_are_plain_floats_and_clamped():
    g = gc.GainSchedule(P)
    k = g.gains(200.0, 0.0)
    assert all(type(v) is float for v in k)
    assert g.gains(200.0, 5.0) == g.gains(gc.GRID_MAX_RPM * RPM, 5.0)
    assert g.gains(0.0, 5.0) == g.gains(gc.GRID_MIN_RPM * RPM, 5.0)


def test_bad_form_is_refused():
    with pytest.raises(ValueError):
        gc.GainSchedule(P, "kalman")


def test_eq30_ratio():
    mag, ph = gc.two_state_ratio(4.69, 3.40, 50 * RPM, 60 * RPM, 0.40, -0.40)
    assert mag == pytest.approx(1.069, abs=0.001)
    assert -7.55 < ph < -7.35


def test_eq30_is_one_when_spin_is_known():
    h = gc.two_state_response(4.69, 3.40, 50 * RPM, 50 * RPM, 0.40, -0.40)
    assert abs(h - 1.0) < 1e-12


def test_eq28_amplitude_matches_transfer_function():
    # eq. 28's steady-state term: omega_xe / omega_x = AB(Om^2 - wz^2) / (den) at -theta_f
    a, b, k1, k2 = 0.40, -0.40, 4.69, 3.40
    om, wz = 50 * RPM, 60 * RPM
    h = gc.two_state_response(k1, k2, om, wz, a, b)
    err = h - 1.0
    den = math.sqrt((a * b * (wz**2 - om**2) + a * om * k2) ** 2 - k1**2 * a * b * wz**2)
    assert abs(err) == pytest.approx(abs(a * b * (om**2 - wz**2)) / den, rel=1e-9)
