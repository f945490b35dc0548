"""Accelerometer faults: dead freezes, bias adds, stuck bits force bits, flagged clears health."""

from __future__ import annotations

import math

import pytest

from sdanc_ground.params import DEG, RPM, PlantParams
from sdanc_ground.plant import AccFault, Plant
from sdanc_ground.plant.initial import attitude_with_momentum_on_z, initial_omega

PARAMS = PlantParams()
RES = PARAMS.accelerometers.resolution_mps
MOD = 2**PARAMS.accelerometers.counter_bits


def _pair(faults):
    """A faulty plant and its healthy twin, same initial state."""
    w0 = initial_omega(PARAMS.inertia, 60 * RPM, 3 * DEG, 0.2)
    q0 = attitude_with_momentum_on_z(PARAMS.inertia, w0)
    return Plant(PARAMS, w0, q0, faults=faults), Plant(PARAMS, w0, q0)


def _step(plants, n=1):
    for _ in range(n):
        for p in plants:
            p.advance(0.05)


def test_dead_freezes_the_count_at_onset():
    t_s = 1.234  # inside a cycle: the plant splits its step there to take the count
    faulty, twin = _pair([AccFault("acc_dead", 2, t_s)])
    _step((faulty, twin), 24)  # to 1.2 s
    before = faulty.accelerometer_counts()[0]
    assert before == twin.accelerometer_counts()[0]
    twin.advance(t_s - twin.t)
    frozen = twin.accelerometer_counts()[0][1]
    twin.advance(1.25 - twin.t)
    faulty.advance(0.05)
    assert t_s in faulty.last_step_times()
    seen = set()
    for _ in range(100):
        raw, healthy = faulty.accelerometer_counts()
        assert raw[1] == frozen
        assert raw[0] == twin.accelerometer_counts()[0][0]
        assert healthy == (True, True)  # unflagged: silent
        seen.add(twin.accelerometer_counts()[0][1])
        _step((faulty, twin))
    assert len(seen) > 50  # the healthy sensor kept counting


def test_dead_at_start_reads_zero_forever():
    faulty, _ = _pair([{"kind": "acc_dead", "accelerometer": 1, "t_s": 0.0, "flagged": True}])
    for _ in range(20):
        faulty.advance(0.05)
        raw, healthy = faulty.accelerometer_counts()
        assert raw[0] == 0 and healthy == (False, True)


def test_bias_adds_its_integral_from_onset():
    bias = 0.05
    faulty, twin = _pair([AccFault("acc_bias", 1, 0.5, bias_mps2=bias)])
    for _ in range(60):
        _step((faulty, twin))
        t = twin.t
        v1 = twin.accelerometer_velocities()[0] + bias * max(0.0, t - 0.5)
        raw = faulty.accelerometer_counts()[0]
        assert raw[0] == math.floor(v1 / RES) % MOD
        assert raw[1] == twin.accelerometer_counts()[0][1]
    # the bias is there: 0.05 m/s^2 for 2.5 s is 62 counts
    assert (faulty.accelerometer_counts()[0][0] - twin.accelerometer_counts()[0][0]) % MOD in (
        62, 63
    )


@pytest.mark.parametrize("mask,value", [(0b1, 0b1), (0b1, 0b0), (0b1010000000, 0b1000000000)])
def test_stuck_bits_force_their_bits(mask, value):
    faulty, twin = _pair([AccFault("acc_stuck_bits", 2, 0.3, mask=mask, value=value)])
    for _ in range(40):
        _step((faulty, twin))
        raw = faulty.accelerometer_counts()[0][1]
        true = twin.accelerometer_counts()[0][1]
        if faulty.t >= 0.3:
            assert raw & mask == value & mask
            assert raw & ~mask == true & ~mask
        else:
            assert raw == true


def test_flagged_fault_clears_the_health_bit_from_onset():
    faulty, _ = _pair([AccFault("acc_bias", 2, 0.52, bias_mps2=0.0, flagged=True)])
    for _ in range(20):
        faulty.advance(0.05)
        _, healthy = faulty.accelerometer_counts()
        assert healthy == (True, faulty.t < 0.52)


def test_faults_from_scenario_tables():
    from sdanc_ground.plant import plant_from_scenario
    from sdanc_ground.scenario import load_scenario

    sc = load_scenario("acc-failure", ["duration_s=2.0", "faults=[]"])
    assert plant_from_scenario(sc).accelerometers.faults == ()
    sc = load_scenario("acc-failure")
    (fault,) = plant_from_scenario(sc).accelerometers.faults
    assert fault == AccFault("acc_dead", 2, 300.0)
    with pytest.raises(ValueError):
        AccFault("acc_gone", 1, 0.0)


def test_axial_thruster_faults_dead_and_swapped():
    from sdanc_ground.plant.faults import thruster_faults

    dead, swapped = thruster_faults([
        {"kind": "axial_thruster", "thruster": 1, "t_s": 5.0, "mode": "dead"},
        {"kind": "axial_thruster", "thruster": 0, "t_s": 9.0, "mode": "swapped"},
        {"kind": "acc_dead", "accelerometer": 2, "t_s": 1.0},
    ])
    assert [dead.command(c, 4.0) for c in (1, -1, 0)] == [1, -1, 0]
    assert [dead.command(c, 5.0) for c in (1, -1, 0)] == [0, -1, 0]
    assert [swapped.command(c, 9.5) for c in (1, -1, 0)] == [-1, 1, 0]


def test_a_swapped_thruster_torques_the_other_way():
    from sdanc_ground.plant import plant_from_scenario
    from sdanc_ground.scenario import Scenario, load_scenario

    def momentum_change(faults):
        data = dict(load_scenario("torque-free", ["initial.nutation_deg=0",
                                                  "actuators.thrusters_enabled=true"]).data)
        data["faults"] = faults
        plant = plant_from_scenario(Scenario.from_dict(data))
        h0 = plant.inertial_momentum()
        plant.advance(0.05, axial_thruster=1, axial_on_s=0.04)
        return [b - a for a, b in zip(h0, plant.inertial_momentum(), strict=True)]

    nominal = momentum_change([])
    swapped = momentum_change([{"kind": "axial_thruster", "thruster": 0, "t_s": 0.0,
                                "mode": "swapped"}])
    dead = momentum_change([{"kind": "axial_thruster", "thruster": 1, "t_s": 0.0,
                             "mode": "dead"}])
    assert max(abs(v) for v in nominal) > 1.0  # 40 N m for 40 ms
    # the transverse impulse flips; along z only a second-order rotation term remains
    assert swapped[:2] == pytest.approx([-v for v in nominal[:2]], rel=1e-6)
    assert abs(swapped[2]) < 1e-5 and abs(nominal[2]) < 1e-5
    assert max(abs(v) for v in dead) < 1e-9


def test_sun_dropout_suppresses_pulses_in_its_window():
    from sdanc_ground.plant import plant_from_scenario
    from sdanc_ground.scenario import Scenario, load_scenario

    data = dict(load_scenario("torque-free", ["duration_s=30"]).data)
    data["faults"] = [{"kind": "sun_dropout", "t_s": 10.0, "t_end_s": 20.0}]
    plant = plant_from_scenario(Scenario.from_dict(data))
    edges = []
    while plant.t < 30.0:
        plant.advance(0.05)
        edges += [e for e, _ in plant.pop_sun_pulses()]
    edges = sorted(edges)
    assert not [e for e in edges if 10.0 <= e < 20.0]
    assert len([e for e in edges if e < 10.0]) >= 9 and len([e for e in edges if e >= 20.0]) >= 9
