"""ZCD and SRE on synthetic inputs."""

import math

import numpy as np
import pytest

from sdanc_ground.params import RPM, ControllerParams
from sdanc_ground.sdanc.sre import Sre
from sdanc_ground.sdanc.zcd import Zcd

P = ControllerParams()
RATIO = P.inertia.nutation_ratio()
P_ZCD = 0.5 / RATIO
ALPHA_NOM = P.spin_torque_nm / P.inertia.iz
DT = 0.05


def run_zcd(wx, wy, omega, t):
    z = Zcd(RATIO, P.zcd_threshold)
    out = []
    for i in range(len(t)):
        c = z.step(float(t[i]), float(wx[i]), float(wy[i]), omega)
        if c is not None:
            out.append(c)
    return z, out


def test_zcd_counts_every_crossing_with_interpolated_times():
    om = 50 * RPM
    lam = om * RATIO
    t = np.arange(0.0, 30.0, DT)
    wt = 0.1
    wx, wy = wt * np.sin(lam * t + 0.3), wt * np.cos(lam * t + 0.3)
    z, cr = run_zcd(wx, wy, om, t)
    true = [(k * math.pi - 0.3) / lam for k in range(1, 40) if (k * math.pi - 0.3) / lam < 29.9]
    assert len(cr) == len(true) - 0 or len(cr) == len(true) - 1  # the last may be unconfirmed
    for c, tt in zip(cr, true, strict=False):
        assert c == pytest.approx(tt, abs=2e-3)
    assert z.count == len(cr)
    # successive crossings are half a nutation period apart: 2 pi p of spin
    d = np.diff(cr)
    assert np.allclose(d * om, 2 * math.pi * P_ZCD, rtol=1e-3)


def test_zcd_nothing_below_threshold():
    om = 50 * RPM
    lam = om * RATIO
    t = np.arange(0.0, 30.0, DT)
    wt = 0.5 * P.zcd_threshold
    _, cr = run_zcd(wt * np.sin(lam * t), wt * np.cos(lam * t), om, t)
    assert cr == []


def test_zcd_ignores_noise_chatter():
    rng = np.random.default_rng(1)
    om = 10 * RPM
    lam = om * RATIO
    t = np.arange(0.0, 60.0, DT)
    wt = 0.03
    noise = 0.08 * wt * rng.standard_normal(t.size)
    wx = wt * np.sin(lam * t) + noise
    wy = wt * np.cos(lam * t)
    # without hysteresis the noise makes many sign changes near each zero
    raw_changes = int(np.sum(np.sign(wx[1:]) != np.sign(wx[:-1])))
    _, cr = run_zcd(wx, wy, om, t)
    expected = int(60.0 * lam / math.pi)
    assert raw_changes > expected + 5
    assert expected - 1 <= len(cr) <= expected
    true = [k * math.pi / lam for k in range(1, expected + 1)]
    for c in cr:
        assert min(abs(c - tt) for tt in true) < 0.5  # 0.2 rad of nutation phase


def test_zcd_minimum_spacing_rejects_early_crossing():
    z = Zcd(RATIO, 0.01)
    om = 50 * RPM
    half = math.pi / (om * RATIO)
    seq = [(0.0, 0.1), (0.05, -0.1), (0.10, -0.1), (0.15, 0.1), (0.2, 0.1)]
    got = [z.step(t, x, 0.1, om) for t, x in seq]
    assert sum(g is not None for g in got) == 1  # second one is far closer than half / 2
    assert half > 0.3


def sre_feed(sre, times, p):
    for tk in times:
        sre.update(tk, p)


def crossing_times(w0, alpha, n, p, t0=0.3, w_min=5 * RPM):
    """Exact times at which the spin angle reaches t0-offset multiples of 2 pi p (spin > w_min)."""
    out = []
    for k in range(n):
        if out and w0 + alpha * (out[-1] - t0) < w_min:
            break
        theta = 2 * math.pi * p * k
        if alpha == 0.0:
            out.append(t0 + theta / w0)
        else:
            disc = w0 * w0 + 2 * alpha * theta
            if disc <= 0:
                break
            out.append(t0 + (-w0 + math.sqrt(disc)) / alpha)
    return out


@pytest.mark.parametrize("p", [P_ZCD, 1.0])
@pytest.mark.parametrize("true_rpm,est_rpm", [(40.0, 50.0), (50.0, 40.0)])
def test_sre_converges_from_10_rpm_error_constant_spin(p, true_rpm, est_rpm):
    w = true_rpm * RPM
    sre = Sre(est_rpm * RPM, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    times = crossing_times(w, 0.0, 40, p)
    sre_feed(sre, times, p)
    assert sre.rate(times[-1]) == pytest.approx(w, rel=0.002)
    assert sre.alpha == 0.0  # not learnt while the spin thrusters are off


@pytest.mark.parametrize("p", [P_ZCD, 1.0])
def test_sre_converges_during_spin_down_from_10_rpm_error(p):
    """Thrusting from t = 0 with a 10 rpm error: eq. 39's k6 lets alpha absorb part of the
    initial error, which then decays on the time scale w/|alpha| (a property of eqs. 37-39)."""
    w0 = 40 * RPM
    alpha = -ALPHA_NOM
    sre = Sre(50 * RPM, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    sre.set_thrusting(0.0, True)
    assert sre.alpha == pytest.approx(-ALPHA_NOM)
    times = crossing_times(w0, alpha, 4000, p, t0=0.0)
    sre_feed(sre, times[1:], p)
    t_mid = times[len(times) // 3]
    t_end = times[-1]  # 5 rpm
    sre2 = Sre(50 * RPM, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    sre2.set_thrusting(0.0, True)
    sre_feed(sre2, [tk for tk in times[1:] if tk <= t_mid], p)
    assert sre2.rate(t_mid) == pytest.approx(w0 + alpha * t_mid, rel=0.01)  # ~30 rpm
    assert sre.rate(t_end) == pytest.approx(w0 + alpha * t_end, rel=0.04)  # lag at 5 rpm
    assert sre.alpha == pytest.approx(alpha, rel=0.03)


@pytest.mark.parametrize("p", [P_ZCD, 1.0])
def test_sre_learns_alpha_once_the_rate_is_known(p):
    w0 = 40 * RPM
    alpha = -1.08 * ALPHA_NOM  # thrust 8% above nominal
    sre = Sre(w0, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    sre.set_thrusting(0.0, True)
    times = crossing_times(w0, alpha, 4000, p, t0=0.0)
    sre_feed(sre, times[1:], p)
    t_end = times[-1]
    assert sre.rate(t_end) == pytest.approx(w0 + alpha * t_end, rel=0.02)
    assert sre.alpha == pytest.approx(alpha, rel=0.015)  # from 8% off
    assert abs(sre.alpha) <= P.alpha_bound


def test_sre_alpha_floor_lets_alpha_be_learnt_from_zero():
    w0 = 30 * RPM
    sre = Sre(w0, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    sre.set_thrusting(0.0, True)
    sre.alpha = 0.0  # as if it had collapsed
    times = crossing_times(w0, -ALPHA_NOM, 100, 1.0, t0=0.0)
    sre_feed(sre, times[1:], 1.0)
    assert sre.alpha < -0.5 * ALPHA_NOM


def test_sre_alpha_is_bounded():
    sre = Sre(50 * RPM, 0.0, P.k_s, 0.002, ALPHA_NOM)
    sre.set_thrusting(0.0, True)
    assert abs(sre.alpha) <= 0.002
    # absurd events: spin seems to fall off a cliff
    times = crossing_times(50 * RPM, -0.5, 30, 1.0, t0=0.0)
    sre_feed(sre, times, 1.0)
    assert abs(sre.alpha) <= 0.002 + 1e-15


def test_sre_missed_event_reanchors_without_correction():
    w = 30 * RPM
    sre = Sre(w, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    times = crossing_times(w, 0.0, 10, 1.0)
    sre_feed(sre, times[:5], 1.0)
    n = sre.n_updates
    sre.update(times[7], 1.0)  # two pulses missed
    assert sre.n_updates == n
    assert sre.t_ev == times[7]
    sre.update(times[8], 1.0)
    assert sre.n_updates == n + 1
    assert sre.rate(times[8]) == pytest.approx(w, rel=1e-9)


def test_sre_thruster_switch_between_events_keeps_eq38_whole():
    """A switch between two events: predicted rotation sums the segments (no spurious error)."""
    w0 = 20 * RPM
    sre = Sre(w0, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    sre.update(0.0, 1.0)
    t_sw = 1.0
    sre.set_thrusting(t_sw, True)
    a = -ALPHA_NOM
    # exact next event: w0 t_sw + w0 (t - t_sw) + a/2 (t - t_sw)^2 = 2 pi
    rem = 2 * math.pi - w0 * t_sw
    tau = (-w0 + math.sqrt(w0 * w0 + 2 * a * rem)) / a
    sre.update(t_sw + tau, 1.0)
    assert abs(sre.last_e) < 1e-9
    assert sre.rate(t_sw + tau) == pytest.approx(w0 + a * tau, rel=1e-9)


def test_sre_pause_keeps_learnt_alpha_and_a_priori_alpha_is_used():
    sre = Sre(30 * RPM, -0.004, P.k_s, P.alpha_bound, ALPHA_NOM)
    assert sre.alpha == 0.0  # thrusters off at the start
    sre.set_thrusting(1.0, True)
    assert sre.alpha == -0.004
    sre.alpha = -0.0085  # as if learnt
    sre.set_thrusting(2.0, False)
    assert sre.alpha == 0.0
    assert sre.rate(5.0) == pytest.approx(30 * RPM - 0.0085 * 1.0)  # coasting from t = 2
    sre.set_thrusting(6.0, True)
    assert sre.alpha == -0.0085


# --- ZCD continuity, SRE events in the past, acquisition gain -------------------------------


def test_zcd_reports_contiguity_and_a_disarm_breaks_it():
    om = 40 * RPM
    lam = om * RATIO
    t = np.arange(0.0, 30.0, DT)
    amp = np.where((t > 12.0) & (t < 14.0), 0.2 * P.zcd_threshold, 0.1)  # disarmed 12-14 s
    wx, wy = amp * np.sin(lam * t), amp * np.cos(lam * t)
    z = Zcd(RATIO, P.zcd_threshold)
    flags = []
    for i in range(len(t)):
        c = z.step(float(t[i]), float(wx[i]), float(wy[i]), om)
        if c is not None:
            flags.append((c, z.contiguous))
    assert flags[0][1] is False  # nothing before the first one
    after = [f for c, f in flags if c > 14.0]
    before = [f for c, f in flags if 0 < c < 12.0]
    assert all(before[1:]) and after[0] is False and all(after[1:])


def test_sre_event_before_a_thruster_switch_is_corrected_in_its_own_segment():
    """A ZCD event (a midpoint) can be older than the last spin-thruster switch."""
    w0 = 40 * RPM
    a = -ALPHA_NOM
    sre = Sre(w0, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    sre.anchor(0.0)
    t1 = 2 * math.pi * P_ZCD / w0  # exact next event, coasting
    sre.set_thrusting(t1 + 0.5, True)  # the switch is seen before the (delayed) event
    assert sre.update(t1, P_ZCD)
    assert abs(sre.last_e) < 1e-9
    assert sre.rate(t1 + 0.5) == pytest.approx(w0, rel=1e-12)
    assert sre.rate(t1 + 1.5) == pytest.approx(w0 + a, rel=1e-12)
    # the next exact event (0.5 s coasting after t1, then thrusting) has no error either
    rem = 2 * math.pi * P_ZCD - w0 * 0.5
    tau = (-w0 + math.sqrt(w0 * w0 + 2 * a * rem)) / a
    assert sre.update(t1 + 0.5 + tau, P_ZCD)
    assert abs(sre.last_e) < 1e-9


def test_sre_acquisition_gain_only_on_confirmed_events():
    w = 40 * RPM
    times = crossing_times(w, 0.0, 6, P_ZCD)
    plain = Sre(50 * RPM, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    acq = Sre(50 * RPM, 0.0, P.k_s, P.alpha_bound, ALPHA_NOM)
    for tk in times:
        plain.update(tk, P_ZCD, confirmed=False)
        acq.update(tk, P_ZCD, confirmed=True)
    # k_s = 0.3 leaves 0.7^5 of the 10 rpm error; the acquisition gain (1, 1/2, 1/3, then k_s)
    # takes the first exact measurement at face value
    assert plain.rate(times[-1]) / w - 1 == pytest.approx(0.25 * 0.7**5, rel=1e-6)
    assert acq.rate(times[-1]) == pytest.approx(w, rel=1e-9)
    assert acq.n_acq == 3
    acq.restart_acquisition()
    assert acq.rate_gain(True) == 1.0 and acq.rate_gain(False) == P.k_s
