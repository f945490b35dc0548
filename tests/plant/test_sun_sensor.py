"""The acquisition sun sensor: pulse period and width, eclipse, nutation, edge timing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sdanc_ground.params import DEG, RPM, PlantParams, SunSensorGeometry
from sdanc_ground.plant import Plant
from sdanc_ground.plant.initial import attitude_with_momentum_on_z, initial_omega, sun_direction

from .reference import Reference, initial_y, rot

PARAMS = PlantParams()


def _collect(plant, duration, cycle=0.05):
    pulses = []
    for _ in range(int(round(duration / cycle))):
        plant.advance(cycle)
        pulses.extend(plant.pop_sun_pulses())
    return pulses


@pytest.mark.parametrize("rpm", [60.0, 10.0, 1.0])
def test_pure_spin_sun_in_plane_period_and_width(rpm):
    wz = rpm * RPM
    plant = Plant(PARAMS, (0.0, 0.0, wz), sun_direction=sun_direction(0.0, 0.7))
    duration = 6 * 2 * math.pi / wz
    pulses = _collect(plant, duration)
    assert len(pulses) >= 5
    leads = np.array([p[0] for p in pulses])
    widths = np.array([p[1] for p in pulses])
    period = 2 * math.pi / wz
    assert np.abs(np.diff(leads) / period - 1.0).max() < 1e-4
    assert np.abs(widths / (10.0 * DEG / wz) - 1.0).max() < 1e-4
    # and much better than that: the Hermite edge is good to far under a microsecond
    assert np.abs(np.diff(leads) - period).max() < 1e-7
    # the body turns +z, so the sun's body azimuth falls: it enters at mount + width
    # leading edge when the azimuth 0.7 - wz t (mod 2 pi) reaches 10 deg
    t_first = ((0.7 - 10.0 * DEG) % (2 * math.pi)) / wz
    assert leads[0] == pytest.approx(t_first, abs=1e-7)


def test_no_pulse_before_eclipse_exit():
    wz = 60 * RPM
    plant = Plant(PARAMS, (0.0, 0.0, wz), sun_direction=sun_direction(0.0, 0.0),
                  eclipse_exit_s=3.3)
    pulses = _collect(plant, 8.0)
    assert pulses and min(p[0] for p in pulses) >= 3.3
    # exactly the pulses of an un-eclipsed sensor with lead >= 3.3
    free = _collect(Plant(PARAMS, (0.0, 0.0, wz), sun_direction=sun_direction(0.0, 0.0)), 8.0)
    assert pulses == [p for p in free if p[0] >= 3.3]
    # the sun is in the fan at t = 0 (azimuth 0 is the fan's edge): that first pulse is dropped
    assert all(p[0] > 0.0 for p in free)


def test_pop_returns_each_pulse_once_oldest_first():
    plant = Plant(PARAMS, (0.0, 0.0, 60 * RPM), sun_direction=sun_direction(0.0, 1.0))
    plant.advance(0.05)
    got = []
    for _ in range(100):
        plant.advance(0.05)
        new = plant.pop_sun_pulses()
        for lead, width in new:
            assert lead + width <= plant.t and lead + width > plant.t - 0.05 - 1e-12
        got.extend(new)
    assert [p[0] for p in got] == sorted(p[0] for p in got)
    assert plant.pop_sun_pulses() == []


def test_narrow_fan_pulse_shorter_than_a_step_is_seen():
    params = PlantParams(sun_sensor=SunSensorGeometry(clock_width_deg=0.1, mount_azimuth_deg=33.0))
    wz = 70 * RPM
    plant = Plant(params, (0.0, 0.0, wz), sun_direction=sun_direction(0.0, 0.0))
    pulses = _collect(plant, 5.0)
    assert len(pulses) == 5
    assert max(abs(w / (0.1 * DEG / wz) - 1.0) for _, w in pulses) < 1e-6


def _nutating(nutation_deg, el_deg, az_deg=25.0, rpm=60.0):
    ine = PARAMS.inertia
    w0 = initial_omega(ine, rpm * RPM, nutation_deg * DEG, 0.5)
    q0 = attitude_with_momentum_on_z(ine, w0)
    s = sun_direction(el_deg * DEG, az_deg * DEG)
    return Plant(PARAMS, w0, q0, sun_direction=s), w0, q0, np.array(s)


def test_nutation_and_sun_elevation_make_the_period_vary():
    plant, *_ = _nutating(5.0, 40.0)
    pulses = _collect(plant, 30.0)
    periods = np.diff([p[0] for p in pulses])
    nominal = 2 * math.pi / (60 * RPM)
    assert periods.std() / nominal > 1e-3
    assert abs(periods.mean() / nominal - 1.0) < 0.05
    flat, *_ = _nutating(0.0, 40.0)
    still = np.diff([p[0] for p in _collect(flat, 30.0)])
    assert still.std() / nominal < 1e-7


def test_edges_match_a_dop853_reference_with_nutation():
    plant, w0, q0, s = _nutating(4.0, 30.0)
    pulses = _collect(plant, 20.0)
    ine = PARAMS.inertia
    ref = Reference((ine.ix, ine.iy, ine.iz)).run(initial_y(w0, q0), 0.0, 20.0, dense=True)

    def az_minus(t, b):
        sb = rot(ref.sol(t)[3:7]).T @ s
        return (math.atan2(sb[1], sb[0]) - b + math.pi) % (2 * math.pi) - math.pi

    width = 10.0 * DEG
    errs = []
    for lead, dur in pulses:
        t_lead = brentq(az_minus, lead - 0.01, lead + 0.01, args=(width,), xtol=1e-13)
        t_trail = brentq(az_minus, lead + dur - 0.01, lead + dur + 0.01, args=(0.0,), xtol=1e-13)
        errs += [abs(t_lead - lead), abs(t_trail - (lead + dur))]
    assert len(pulses) >= 15
    assert max(errs) < 1e-5  # s: well under 1 ms
