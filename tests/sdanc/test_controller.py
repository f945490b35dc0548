"""The composed Sdanc: determinism, modes, closed loop on the test plant of synth.py."""

import contextlib
import copy
import math
import pickle
from dataclasses import replace

import pytest

from sdanc_ground.params import RPM, ControllerParams
from sdanc_ground.sdanc import CycleInput, Sdanc
from sdanc_ground.sdanc import controller as ctl
from sdanc_ground.sdanc import event_chain as ec

from .synth import COMPILED, Plant, Recorder, run


def record(params, plant, seconds):
    recorder = Recorder(Sdanc(params))
    dbg = []
    outs = run(recorder, plant, seconds, debug=dbg)
    return recorder.inputs, outs, dbg


def test_two_instances_same_inputs_identical_outputs():
    params = ControllerParams(initial_spin_rpm=50.0)
    inputs, outs, dbg = record(params, Plant(spin_rpm=40, nutation_deg=30), 40.0)
    c2 = Sdanc(params)
    outs2 = []
    dbg2 = []
    for inp in inputs:
        out, dbg_ = c2.step(inp)
        outs2.append(out)
        dbg2.append(dbg_)
    assert outs2 == outs  # exact, field by field
    assert dbg2 == dbg
    assert any(o.axial_thruster != 0 for o in outs)


def test_riccati_form_runs_and_is_deterministic_too():
    params = ControllerParams(initial_spin_rpm=60.0, gain_form="riccati")
    inputs, outs, _ = record(params, Plant(spin_rpm=60, nutation_deg=3), 20.0)
    c2 = Sdanc(params)
    assert [c2.step(i)[0] for i in inputs] == outs


def test_outputs_are_plain_python_types():
    params = ControllerParams(initial_spin_rpm=60.0)
    _, outs, _ = record(params, Plant(spin_rpm=60, nutation_deg=3), 3.0)
    o = outs[-1]
    for name in ("omega_x_hat", "omega_y_hat", "spin_rate_hat", "alpha_z_hat",
                 "misalignment_hat", "deadband_rad"):
        assert type(getattr(o, name)) is float
    for name in ("axial_thruster", "axial_on_ms", "mode", "zcd_count", "sun_count"):
        assert type(getattr(o, name)) is int
    assert 0 <= o.mode <= 15


def test_paper_fig4_5_large_nutation_and_spin_error():
    """Actual 40 rpm, onboard 50 rpm, 30 deg: estimators converge, spin better than 1%."""
    params = ControllerParams(initial_spin_rpm=50.0)
    plant = Plant(spin_rpm=40, nutation_deg=30)
    errs = []

    def cb(i, pl, out):
        errs.append((i * 0.05, out.spin_rate_hat, pl.w[2], out, math.hypot(*pl.w[:2]),
                     out.omega_x_hat - pl.w[0]))

    c = Sdanc(params)
    run(c, plant, 60.0, cb)
    t, w_hat, w, out, wt, ex = errs[-1]
    assert w_hat == pytest.approx(w, rel=0.01)
    # spin estimate flat before the TRE settles (thruster off, only on/off signal)
    assert all(e[1] == 50 * RPM for e in errs if e[0] < params.tre_settle_s)
    # the ZCD feeds the SRE from 10 s: better than 1% from 20 s on (paper's Fig. 5)
    assert all(abs(e[1] / e[2] - 1) < 0.01 for e in errs if e[0] > 20.0)
    late = [e for e in errs if e[0] > 35.0]
    assert out.mode & ctl.MODE_SPIN_ON
    assert wt < math.hypot(*Plant(spin_rpm=40, nutation_deg=30).w[:2])  # nutation reduced
    assert max(abs(e[5]) for e in late) < 0.02 * wt


def test_no_spin_down_without_nutation_or_sun():
    params = ControllerParams(initial_spin_rpm=60.0, zcd_threshold=0.5)
    _, outs, _ = record(params, Plant(spin_rpm=60, nutation_deg=3), 30.0)
    assert not any(o.spin_thrusters_on for o in outs)
    assert outs[-1].zcd_count == 0


def test_sun_sensor_takes_over_from_zcd():
    params = ControllerParams(initial_spin_rpm=30.0)
    _, outs, dbg = record(params, Plant(spin_rpm=30, nutation_deg=3, sun_from_s=30.0), 80.0)
    before = [o for o, d in zip(outs, dbg, strict=True) if d.t_s < 29.0]
    assert all(not o.mode & ctl.MODE_SUN for o in before)
    assert outs[-1].mode & ctl.MODE_SUN
    assert outs[-1].sun_count > 5
    assert dbg[-1].sre_source == ec.SRE_SUN
    zc_at_switch = next(o.zcd_count for o in outs if o.mode & ctl.MODE_SUN)
    assert outs[-1].zcd_count >= zc_at_switch  # ZCD still counts but no longer feeds the SRE
    assert outs[-1].deadband_rad < params.deadband_before_sun_rad


def test_frozen_accelerometer_in_closed_loop():
    params = ControllerParams(initial_spin_rpm=60.0)
    plant = Plant(spin_rpm=60, nutation_deg=3)

    def cb(i, pl, out):
        if i == 400:
            pl.acc_frozen[1] = math.floor(pl.v[1] / pl.res) & pl.mask

    dbg = []
    outs = run(Sdanc(params), plant, 60.0, cb, dbg)
    assert outs[-1].mode & ctl.MODE_ACC_DEGRADED
    assert dbg[-1].mode_ext & ctl.MODE_ACC1_ONLY
    assert dbg[-1].acc_source == 1
    wt = math.hypot(*plant.w[:2])
    assert abs(outs[-1].omega_x_hat - plant.w[0]) < 0.1 * wt
    assert outs[-1].spin_rate_hat == pytest.approx(plant.w[2], rel=0.01)


def test_health_flag_switches_to_single_accelerometer():
    params = ControllerParams(initial_spin_rpm=60.0)
    plant = Plant(spin_rpm=60, nutation_deg=3)

    def cb(i, pl, out):
        if i == 100:
            pl.healthy[0] = False

    dbg = []
    outs = run(Sdanc(params), plant, 30.0, cb, dbg)
    assert dbg[-1].acc_source == 2
    assert outs[-1].mode & ctl.MODE_ACC_DEGRADED


def test_gap_in_the_inputs_is_handled():
    params = ControllerParams(initial_spin_rpm=60.0)
    inputs, outs, _ = record(params, Plant(spin_rpm=60, nutation_deg=3), 30.0)
    c = Sdanc(params)
    for i, inp in enumerate(inputs):
        if 200 <= i < 210:
            continue  # 0.5 s of frames lost
        out, dbg = c.step(inp)
    assert dbg.dt_s == pytest.approx(0.05)
    assert all(math.isfinite(v) for v in dbg.x)
    assert out.spin_rate_hat == pytest.approx(outs[-1].spin_rate_hat, rel=0.01)


def test_debug_snapshot_contents():
    params = ControllerParams(initial_spin_rpm=60.0)
    _, _, dbg = record(params, Plant(spin_rpm=60, nutation_deg=3), 2.0)
    d = dbg[-1]
    assert d.t_s == pytest.approx(1.95)
    assert len(d.gains) == 4 and d.gains[0] > 0
    assert d.omega_used == pytest.approx(60 * RPM)
    assert d.y == d.v_mps / params.inertia.km(params.acc_radius_m)


def test_time_comes_from_sclk_only():
    params = ControllerParams(initial_spin_rpm=60.0)
    inputs, outs, _ = record(params, Plant(spin_rpm=60, nutation_deg=3, sclk0=5), 10.0)
    shifted = [replace(i, sclk_ms=i.sclk_ms + 123_456_789) for i in inputs]
    c = Sdanc(params)
    assert [c.step(i)[0] for i in shifted] == outs


def test_first_cycle_commands_nothing():
    c = Sdanc(ControllerParams())
    out, _ = c.step(CycleInput(1000, (12, 900), (True, True)))
    assert out.axial_thruster == 0 and out.axial_on_ms == 0 and not out.spin_thrusters_on


@pytest.mark.slow
def test_nominal_spin_down_70_to_1_rpm():
    params = ControllerParams(initial_spin_rpm=70.0)
    plant = Plant(spin_rpm=70, nutation_deg=3.5, phase_deg=30, sun_from_s=240.0)
    outs = run(Sdanc(params), plant, 900.0)
    assert outs[-1].mode & ctl.MODE_SPIN_DONE
    assert plant.w[2] == pytest.approx(1.0 * RPM, rel=0.02)
    assert math.hypot(*plant.w[:2]) < 0.0021
    assert outs[-1].spin_rate_hat == pytest.approx(plant.w[2], rel=0.01)


@pytest.mark.slow
def test_low_spin_10_to_1_rpm_with_sun():
    params = ControllerParams(initial_spin_rpm=10.0)
    plant = Plant(spin_rpm=10, nutation_deg=3, sun_from_s=0.0)
    outs = run(Sdanc(params), plant, 400.0)
    assert outs[-1].mode & ctl.MODE_SPIN_DONE
    assert plant.w[2] == pytest.approx(1.0 * RPM, rel=0.02)
    assert math.hypot(*plant.w[:2]) < 0.0023


# --- the ZCD-fed SRE: midpoints, chain restarts, x4 carried across corrections -------------


def _feed_crossings(c, times, contiguous=None):
    for i, tc in enumerate(times):
        c.events.crossing(tc, True if contiguous is None else contiguous[i], c.t_prev)


def test_zcd_midpoints_cancel_an_offset_in_omega_x_hat():
    """An offset in omega_x_hat makes crossing intervals alternate long/short (2.5 : 1 here);
    the midpoints (the extrema) are still half a nutation period apart."""
    w = 40 * RPM
    half = math.pi / (w * ctl.Sdanc(ControllerParams()).ratio)
    skew = 0.43 * half  # up-crossings late, down-crossings early
    times = [1.0 + k * half + (skew / 2 if k % 2 else -skew / 2) for k in range(40)]
    for est in (30.0, 50.0):
        c = Sdanc(ControllerParams(initial_spin_rpm=est))
        _feed_crossings(c, times)
        assert c.events.source == ec.SRE_ZCD
        assert c.sre.rate(times[-1]) == pytest.approx(w, rel=1e-3)
        assert c.events.zcd.consistent >= c.tunables.spin_valid_crossings
    # the raw crossing intervals would have been 2.5 : 1 apart: no two in a row agree
    d = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert max(d) / min(d) > 2.4


def test_zcd_lost_crossing_restarts_the_chain_without_a_correction():
    w = 40 * RPM
    c = Sdanc(ControllerParams(initial_spin_rpm=40.0))
    half = math.pi / (w * c.ratio)
    times = [11.0 + k * half for k in range(12)]
    _feed_crossings(c, times[:6])
    n = c.sre.n_updates
    # crossing 6 is lost (the detector disarmed): 7 arrives flagged as not contiguous
    _feed_crossings(c, times[7:9], [False, True])
    assert c.sre.n_updates == n and c.events.zcd.consistent == 0 and not c.events.zcd.referenced
    _feed_crossings(c, times[9:])  # 9: anchor on mid(7, 8), correct on mid(8, 9); 10, 11 correct
    assert c.sre.n_updates == n + 3
    assert c.sre.rate(times[-1]) == pytest.approx(w, rel=1e-9)


def test_large_correction_rescales_x4_and_restarts_the_chain():
    c = Sdanc(ControllerParams(initial_spin_rpm=50.0))
    w = 40 * RPM
    half = math.pi / (w * c.ratio)
    x4 = c.tre.x4
    times = [6.0 + k * half for k in range(4)]  # the first two midpoints before the settle time
    _feed_crossings(c, times)
    w1 = c.sre.rate(times[-1])
    assert w1 == pytest.approx(w, rel=1e-9)  # acquisition gain 1 on a confirmed interval
    assert c.tre.x4 == pytest.approx(x4 * (50 * RPM / w1) ** 2, rel=1e-12)
    assert c.events.zcd.prev_time is None and c.events.zcd.prev_mid is None
    # the next interval is checked against the last one
    assert c.events.zcd.last_interval == pytest.approx(half)


def test_events_before_the_settle_time_correct_nothing():
    c = Sdanc(ControllerParams(initial_spin_rpm=50.0))
    half = math.pi / (40 * RPM * c.ratio)
    times = [1.0 + k * half for k in range(5)]  # all midpoints before 10 s
    assert times[-1] < c.params.tre_settle_s
    _feed_crossings(c, times)
    assert c.sre.n_updates == 0 and c.events.source == ec.SRE_NONE
    assert c.sre.rate(times[-1]) == 50 * RPM


@pytest.mark.parametrize("est_rpm", [30.0, 50.0])
def test_small_nutation_with_a_10_rpm_spin_error_converges(est_rpm):
    """The grid's 2 deg / +-10 rpm corners: the ZCD-fed SRE converges within 60 s."""
    params = ControllerParams(initial_spin_rpm=est_rpm)
    plant = Plant(spin_rpm=40, nutation_deg=2)
    errs = []

    def cb(i, pl, out):
        errs.append((i * 0.05, out.spin_rate_hat / pl.w[2] - 1.0))

    run(Sdanc(params), plant, 60.0, cb)
    assert max(abs(e) for t, e in errs if t > 50.0) < 0.01


def test_records_and_controllers_pickle_and_copy():
    """The per-cycle records and a stepped controller survive pickle and deepcopy (compiled,
    their fields are native: ``reduce_record``, ``Sdanc.__reduce__``); the copy of a controller
    continues exactly as the original, and a record's fields are not for assignment."""
    from sdanc_ground.sdanc.interfaces import SunPulseEdge

    params = ControllerParams(initial_spin_rpm=50.0)
    recorder = Recorder(Sdanc(params))
    dbg = []
    outs = run(recorder, Plant(spin_rpm=40, nutation_deg=30, sun_from_s=5.0), 12.0, debug=dbg)
    records = [outs[-1], dbg[-1], recorder.inputs[-1],
               ec.MidpointInterval(1.0, 2.5, 0.5, 0.1, True),
               CycleInput(7, (1, 2), (True, False), (SunPulseEdge(3, 4),))]
    for record in records:
        assert pickle.loads(pickle.dumps(record)) == record
        assert copy.deepcopy(record) == record
        assert hash(copy.deepcopy(record)) == hash(record)  # hashable, as frozen ones were
    # compiled, the Final fields are read-only; as Python, mypy's Final is what guards them
    with pytest.raises(AttributeError) if COMPILED else contextlib.nullcontext():
        outs[-1].mode = 3
    half = len(recorder.inputs) // 2
    first = Sdanc(params)
    for inp in recorder.inputs[:half]:
        first.step(inp)
    for twin in (pickle.loads(pickle.dumps(first)), copy.deepcopy(first)):
        assert [twin.step(inp)[0] for inp in recorder.inputs[half:]] == outs[half:]
    assert pickle.loads(pickle.dumps(Sdanc(params))).step(recorder.inputs[0])[0] == outs[0]
