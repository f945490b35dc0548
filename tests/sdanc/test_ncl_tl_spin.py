"""NCL deadband and firing, TL on-times, spin-down gating."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sdanc_ground.params import RPM, ControllerParams
from sdanc_ground.sdanc.ncl import Ncl
from sdanc_ground.sdanc.spin_down import SpinDown
from sdanc_ground.sdanc.tl import thruster_logic

P = ControllerParams()
IT = P.inertia
ALPHA_Y = P.axial_torque_nm / IT.iy


def make_ncl():
    return Ncl(P.deadband_before_sun_rad, P.deadband_final_rad, P.deadband_narrow_rate,
               P.rate_floor, IT.ix, IT.iy, IT.iz, ALPHA_Y, P.cycle_s)


def test_pre_sun_threshold_is_30_mrad_of_nutation():
    n = make_ncl()
    om = 50 * RPM
    th = n.threshold(om)
    assert th == pytest.approx(math.tan(0.030) * IT.iz * om / IT.iy, rel=1e-12)
    assert n.step(0.05, 0.0, 0.99 * th, om, False) == (0, 0.0)
    assert n.step(0.05, 0.0, 1.01 * th, om, False)[0] == -1
    assert n.step(0.05, 0.0, -1.01 * th, om, False)[0] == 1


def test_rate_floor_of_2_mrad_per_s():
    n = make_ncl()
    om = 1 * RPM  # 30 mrad of nutation at 1 rpm is below 2 mrad/s
    assert n.threshold(om) == P.rate_floor
    assert n.step(0.05, 0.0, 0.0019, om, False) == (0, 0.0)
    assert n.step(0.05, 0.0, 0.0021, om, False)[0] == -1


def test_on_time_never_overcorrects():
    n = make_ncl()
    om = 1 * RPM
    thr, on = n.step(0.05, 0.0, 0.0021, om, False)
    assert on * ALPHA_Y <= 0.0021 + 1e-15
    thr, on = n.step(0.05, 0.0, -0.5, 50 * RPM, False)
    assert thr == 1 and on == P.cycle_s


def test_deadband_narrows_after_sun_only_as_nutation_is_reduced():
    n = make_ncl()
    om = 20 * RPM
    wt_big = math.tan(0.040) * IT.iz * om / IT.transverse  # 40 mrad: outside the deadband
    for _ in range(100):
        n.step(0.05, wt_big, 0.0, om, True, allowed=False)
    assert n.db == P.deadband_before_sun_rad  # held: nutation not reduced
    for _ in range(40):
        n.step(0.05, 0.0, 0.0, om, True, allowed=False)
    assert n.db == pytest.approx(P.deadband_before_sun_rad - 40 * 0.05 * P.deadband_narrow_rate)
    for _ in range(4000):
        n.step(0.05, 0.0, 0.0, om, True, allowed=False)
    assert n.db == P.deadband_final_rad
    assert n.threshold(om) == pytest.approx(
        max(P.rate_floor, math.tan(0.002) * IT.iz * om / IT.iy))
    n.step(0.05, 0.0, 0.0, om, False)  # sun lost: back to the pre-sun level
    assert n.db == P.deadband_before_sun_rad


def test_not_allowed_means_no_firing():
    n = make_ncl()
    assert n.step(0.05, 0.0, 1.0, 50 * RPM, False, allowed=False) == (0, 0.0)


def test_tl_minimum_on_time_and_integer_ms():
    assert thruster_logic(1, 0.0249, 50, 25) == (0, 0)
    assert thruster_logic(-1, 0.025, 50, 25) == (-1, 25)
    assert thruster_logic(1, 0.0379, 50, 25) == (1, 37)
    assert thruster_logic(1, 1.0, 50, 25) == (1, 50)
    assert thruster_logic(0, 1.0, 50, 25) == (0, 0)


@given(st.sampled_from([-1, 0, 1]), st.floats(min_value=-1.0, max_value=10.0))
def test_tl_properties(thr, on_s):
    t, ms = thruster_logic(thr, on_s, 50, 25)
    assert isinstance(ms, int)
    assert (t == 0 and ms == 0) or (t == thr and 25 <= ms <= 50 and ms <= on_s * 1000 + 1e-6)


def test_spin_down_waits_for_a_valid_estimate_and_stops_at_1_rpm():
    s = SpinDown(1.0 * RPM, True)
    assert s.step(False, 50 * RPM) is False
    assert s.step(True, 50 * RPM) is True
    assert s.step(False, 40 * RPM) is False  # estimate lost: paused
    assert s.step(True, 1.01 * RPM) is True
    assert s.step(True, 0.999 * RPM) is False
    assert s.finished
    assert s.step(True, 5 * RPM) is False  # off for good


def test_spin_down_disabled():
    s = SpinDown(1.0 * RPM, False)
    assert s.step(True, 50 * RPM) is False
