"""SdancTunables: declared with reasons, reachable by --set, and actually used by the parts."""

import dataclasses

import pytest

from sdanc_ground.errors import UsageError
from sdanc_ground.params import RPM, ControllerParams
from sdanc_ground.sdanc import CycleInput, Sdanc, SdancTunables
from sdanc_ground.sdanc.acc_read import SOURCE_ACC1, AccRead
from sdanc_ground.settings import describe, override

from .synth import Plant, run


def test_every_tunable_has_a_reason_and_a_range():
    infos = describe(SdancTunables)
    assert len(infos) >= 20
    for info in infos:
        assert info.reason, info.name
        assert info.lo is not None, info.name
        assert info.default is not None and info.lo <= info.default, info.name


def test_override_from_the_command_line_is_checked():
    tun = override(SdancTunables(), {"zcd_hysteresis": "0.3", "acc_disagree_persist": "4"},
                   "sdanc")
    assert tun.zcd_hysteresis == 0.3 and tun.acc_disagree_persist == 4
    with pytest.raises(UsageError, match="sdanc.zcd_hysterisis"):
        override(SdancTunables(), {"zcd_hysterisis": "0.3"}, "sdanc")
    with pytest.raises(UsageError, match="sdanc.x4_rescale_max"):
        override(SdancTunables(), {"x4_rescale_max": "0.5"}, "sdanc")


def test_the_controller_hands_its_tunables_to_the_parts():
    tun = dataclasses.replace(SdancTunables(), zcd_hysteresis=0.3, sre_event_gate=0.25,
                              acc_frozen_counts=5, sun_consistency=0.01, k4_boost=0.0)
    c = Sdanc(ControllerParams(), tunables=tun)
    assert c.zcd.hysteresis == 0.3
    assert (c.sre.gate_lo, c.sre.gate_hi) == (0.75, 1.25)
    assert c.acc.frozen_counts == 5
    assert c.events.sun.consistency == 0.01
    # k4 without the boost is its steady value at every time
    assert c.schedule.gains(50 * RPM, 0.0)[3] == c.schedule.gains(50 * RPM, 1e9)[3]
    assert Sdanc(ControllerParams()).schedule.gains(50 * RPM, 0.0)[3] > \
        c.schedule.gains(50 * RPM, 0.0)[3]


def test_default_tunables_are_the_flight_values():
    params = ControllerParams(initial_spin_rpm=60.0)
    a = run(Sdanc(params), Plant(spin_rpm=60, nutation_deg=3), 15.0)
    b = run(Sdanc(params, tunables=SdancTunables()), Plant(spin_rpm=60, nutation_deg=3), 15.0)
    assert a == b


def test_a_tunable_changes_the_behaviour():
    """A frozen accelerometer is dropped after acc_frozen_counts of the other's motion."""
    def cycles_to_drop(counts: int) -> int:
        acc = AccRead(10, 0.002, 0.0, 3.47, 0.0,
                      dataclasses.replace(SdancTunables(), acc_frozen_counts=counts))
        for i in range(100):
            acc.step(((3 * i) & 1023, 500), (True, True), 0, 0.0, 0.0)
            if acc.source == SOURCE_ACC1:
                return i
        return -1

    assert cycles_to_drop(16) == 6  # 3 counts a cycle: 18 >= 16 after six moves
    assert cycles_to_drop(30) == 10


def test_what_if_sun_takes_over_later_with_more_pulses_required():
    params = ControllerParams(initial_spin_rpm=30.0)

    def first_sun_cycle(pulses: int) -> int:
        tun = dataclasses.replace(SdancTunables(), sun_pulses_to_enable=pulses)
        outs = run(Sdanc(params, tun), Plant(spin_rpm=30, nutation_deg=3, sun_from_s=5.0), 40.0)
        return next(i for i, o in enumerate(outs) if o.mode & 1)

    # at 30 rpm a pulse every 2 s: two more pulses are about 80 cycles later
    assert first_sun_cycle(5) - first_sun_cycle(3) == pytest.approx(80, abs=2)


def test_step_returns_the_debug_record_with_the_output():
    c = Sdanc(ControllerParams())
    out, debug = c.step(CycleInput(1000, (12, 900), (True, True)))
    assert out.mode == debug.mode_ext & 0xF
    assert debug.t_s == 0.0 and debug.residual == 0.0
    assert not hasattr(c, "last_debug")
