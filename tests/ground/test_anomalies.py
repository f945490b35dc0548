"""Every anomaly kind is raised by a scenario or a damaged recording made to show it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sdanc_ground.telemetry.frames import AccSample, AxialCommand, Housekeeping, SunPulse
from tests.ground.conftest import kinds


@pytest.fixture(scope="module")
def nominal(passes):
    passes.sim("nominal", "nominal")
    return passes.replay("nominal")


def _first(result, kind):
    return next(a for a in result.anomalies if a.kind == kind)


def _sclk0(frames):
    return next(f.sclk_ms for f in frames if isinstance(f, AccSample))


def test_dissipation_over_limit_with_power_evidence(passes):
    passes.sim("diss3", "dissipation-3w")
    result = passes.replay("diss3")
    assert "dissipation_over_limit" in kinds(result, "critical")
    ev = _first(result, "dissipation_over_limit").evidence
    assert ev["power_at_reference_w"] > 2.5
    assert ev["power_sigma_w"] > 0


@pytest.mark.parametrize("power_w", [1.0, 2.0, 3.0, 4.0])
def test_dissipation_power_within_15_percent(passes, power_w):
    name = f"diss{power_w:g}"
    passes.sim(name, "dissipation-3w", (f"dissipation.power_w={power_w}", "duration_s=100"))
    result = passes.replay(name)
    truth = passes.truth(name)
    win = result.view.analysis.dissipation
    assert len(win.t_start) >= 2
    mid = 0.5 * (win.t_start + win.t_end)
    true_power = np.interp(mid, truth.t, truth.dissipation_w)
    rel = np.abs(win.power_w - true_power) / true_power
    assert np.median(rel) < 0.15


def test_acc_failure(passes):
    passes.sim("accfail", "acc-failure", ("duration_s=420",))
    result = passes.replay("accfail")
    assert "acc_failure" in kinds(result, "critical")
    a = _first(result, "acc_failure")
    assert a.evidence["accelerometer"] == 2
    assert 295.0 <= a.t_start <= 320.0


def test_nutation_not_converging_at_2p8_w(passes):
    passes.sim("fig10", "paper-fig10")
    assert "nutation_not_converging" in kinds(passes.replay("fig10"), "critical")


def test_spin_down_termination(passes):
    passes.sim("stop11", "nominal", ("controller.final_spin_rpm=1.1",))
    result = passes.replay("stop11")
    assert "spin_down_termination" in kinds(result, "warning")
    assert _first(result, "spin_down_termination").evidence["final_spin_rpm"] == pytest.approx(
        1.1, rel=0.02)


def test_onboard_ground_mismatch_on_a_what_if(passes, nominal):
    result = passes.replay("nominal", overrides=("controller.deadband_before_sun_mrad=20",),
                           key="nominal-whatif")
    assert "onboard_ground_mismatch" in kinds(result, "warning")
    assert "onboard_ground_mismatch" not in kinds(nominal)


def _with_fault(scenario, overrides, fault):
    from sdanc_ground.scenario import Scenario, load_scenario

    data = dict(load_scenario(scenario, overrides).data)
    data["faults"] = [fault]
    return Scenario.from_dict(data)


def test_acc_bias_and_stuck_bits(passes):
    from sdanc_ground.simulate import save_run, simulate

    base = ("dissipation.power_w=0", "duration_s=120")
    bias = _with_fault("paper-fig8-9", base, {"kind": "acc_bias", "accelerometer": 2,
                                              "t_s": 60.0, "bias_mps2": 0.3})
    stuck = _with_fault("paper-fig8-9", base, {"kind": "acc_stuck_bits", "accelerometer": 1,
                                               "t_s": 60.0, "mask": 64, "value": 64})
    for key, sc, acc in (("bias", bias, 2), ("stuck", stuck, 1)):
        save_run(simulate(sc), passes.root / key)
        passes.sims[key] = passes.root / key
        result = passes.replay(key)
        failures = [a for a in result.anomalies if a.kind == "acc_failure"]
        assert failures and all(a.evidence["accelerometer"] == acc for a in failures)
        assert 59.0 <= failures[0].t_start <= 90.0
    # stuck bits make the counts jump: the TRE innovations show it
    assert "estimator_divergence" in kinds(passes.replay("stuck"), "warning")


# --- damaged recordings --------------------------------------------------------------------------


def test_telemetry_gap_and_sequence_jump(passes, nominal):
    def drop(frames):
        s0 = _sclk0(frames)
        return [f for f in frames if not (isinstance(f, AccSample)
                                          and s0 + 300_000 <= f.sclk_ms < s0 + 302_000)]

    result = passes.replay("nominal", path=passes.doctored("nominal", "gap", drop), key="gap")
    found = kinds(result, "warning")
    assert "telemetry_gap" in found and "sequence_jump" not in found  # one kind per gap
    gap = _first(result, "telemetry_gap")
    assert gap.evidence["cycles_missing"] == 40
    assert 299.0 <= gap.t_start <= 300.0


def test_clock_jump(passes, nominal):
    def jump(frames):
        s0 = _sclk0(frames)
        return [dataclasses.replace(f, sclk_ms=f.sclk_ms + 7)
                if isinstance(f, AccSample) and f.sclk_ms == s0 + 500_000 else f
                for f in frames]

    result = passes.replay("nominal", path=passes.doctored("nominal", "clock", jump), key="clock")
    # one sample off while its neighbours agree: a corrupt SCLK, repaired (info), not a step
    a = _first(result, "clock_jump")
    assert a.severity == "info" and a.evidence["timeline_kind"] == "corrupt_field"


def test_sun_sensor_dropout(passes, nominal):
    def dropout(frames):
        s0 = _sclk0(frames) * 1000
        return [f for f in frames if not (isinstance(f, SunPulse)
                                          and s0 + 400e6 <= f.edge_us < s0 + 430e6)]

    result = passes.replay("nominal", path=passes.doctored("nominal", "dropout", dropout),
                           key="dropout")
    assert "sun_sensor_dropout" in kinds(result, "warning")
    a = _first(result, "sun_sensor_dropout")
    assert 395.0 <= a.t_start <= 401.0 and a.evidence["pulses_missing"] >= 10


def test_spurious_sun_pulse(passes, nominal):
    def extra(frames):
        pulses = [f for f in frames if isinstance(f, SunPulse)]
        a, b = pulses[100], pulses[101]
        fake = SunPulse((a.edge_us + b.edge_us) // 2, a.width_us)
        i = frames.index(b)
        return frames[:i] + [fake] + frames[i:]

    result = passes.replay("nominal", path=passes.doctored("nominal", "spurious", extra),
                           key="spurious")
    assert "spurious_sun_pulse" in kinds(result, "warning")


def test_thruster_min_on_time(passes, nominal):
    def short(frames):
        cmds = [f for f in frames if isinstance(f, AxialCommand)]
        target = cmds[200]
        return [dataclasses.replace(f, on_ms=12) if f is target else f for f in frames]

    result = passes.replay("nominal", path=passes.doctored("nominal", "short", short), key="short")
    assert "thruster_min_on_time" in kinds(result, "warning")
    assert _first(result, "thruster_min_on_time").evidence["shortest_ms"] == 12


def test_missed_zero_crossing_when_the_onboard_counter_stalls(passes, nominal):
    def stall(frames):
        s0 = _sclk0(frames)
        frozen = None
        out = []
        for f in frames:
            if isinstance(f, Housekeeping) and s0 + 100_000 <= f.sclk_ms < s0 + 110_000:
                frozen = frozen if frozen is not None else f.zcd_count
                f = dataclasses.replace(f, zcd_count=frozen)
            out.append(f)
        return out

    result = passes.replay("nominal", path=passes.doctored("nominal", "stall", stall), key="stall")
    assert "missed_zero_crossing" in kinds(result, "warning")


def test_thruster_anomaly_when_the_thrusters_are_swapped(passes):
    passes.sim("swapped", "thruster-failure")
    result = passes.replay("swapped")
    assert "thruster_anomaly" in kinds(result, "critical")
    a = _first(result, "thruster_anomaly")
    assert a.evidence["effect_ratio"] < -0.5
    assert 19.0 <= a.t_start <= 31.0
    # the wrong-sign firings pump the nutation, but that is not taken for dissipation
    assert "dissipation_over_limit" not in kinds(result)


def test_thrusters_that_work_raise_no_thruster_anomaly(passes, nominal):
    eff = nominal.view.analysis.firing
    measured = eff.gain[eff.sigma < 0.1]
    assert len(measured) > 5
    assert np.all(np.abs(measured - 1.0) < 0.35)
    assert "thruster_anomaly" not in kinds(nominal)


def test_sun_dropout_scenario(passes):
    passes.sim("sundrop", "sun-dropout")
    result = passes.replay("sundrop")
    drops = [a for a in result.anomalies if a.kind == "sun_sensor_dropout"]
    assert len(drops) == 1 and drops[0].severity == "warning"
    assert 398.0 <= drops[0].t_start <= 400.5 and 430.0 <= drops[0].t_end <= 432.0
