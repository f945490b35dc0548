"""acc_failure boundaries: a 0.05 m/s^2 bias within 30 s from 60 to 5 rpm, a dead accelerometer
down to 1 rpm, a misalignment +-5 mrad off never blamed (reported as info), causal verdicts."""

from __future__ import annotations

import pytest

from sdanc_ground.scenario import Scenario, load_scenario
from sdanc_ground.simulate import save_run, simulate

ONSET_S = 15.0


def _sim(passes, name: str, overrides: tuple[str, ...], faults: list[dict] = ()):
    """Simulate the nominal spin-down with ``overrides`` and ``faults`` once; replay it."""
    if name not in passes.sims:
        data = dict(load_scenario("nominal", overrides).data)
        data["faults"] = list(faults)
        save_run(simulate(Scenario.from_dict(data)), passes.root / name)
        passes.sims[name] = passes.root / name
    return passes.replay(name)


def _events(result, kind):
    return [a for a in result.anomalies if a.kind == kind]


@pytest.mark.parametrize("rpm, acc, bias", [(60, 1, 0.05), (60, 2, -0.05), (5, 1, -0.05),
                                            (5, 2, 0.05)])
def test_a_005_bias_is_found_within_30_s_and_blamed_right(passes, rpm, acc, bias):
    fault = {"kind": "acc_bias", "accelerometer": acc, "t_s": ONSET_S, "bias_mps2": bias}
    result = _sim(passes, f"accbias-{rpm}-{acc}", (f"initial.spin_rpm={rpm}", "duration_s=50"),
                  [fault])
    found = _events(result, "acc_failure")
    assert found, f"no acc_failure for a {bias} m/s^2 bias at {rpm} rpm"
    assert ONSET_S - 1.0 <= found[0].t_start <= ONSET_S + 30.0 - 3.0  # plus the persistence
    assert all(a.evidence["accelerometer"] == acc for a in found)
    assert "biased" in found[0].summary
    # the bias spoils the pair's difference: no misalignment verdict from it
    assert not _events(result, "acc_misalignment")


@pytest.mark.parametrize("rpm, acc", [(60, 2), (1.2, 1)])
def test_a_dead_accelerometer_is_found_when_the_other_proves_it(passes, rpm, acc):
    fault = {"kind": "acc_dead", "accelerometer": acc, "t_s": ONSET_S}
    result = _sim(passes, f"accdead-{rpm}-{acc}", (f"initial.spin_rpm={rpm}", "duration_s=60"),
                  [fault])
    found = _events(result, "acc_failure")
    assert found and found[0].evidence["accelerometer"] == acc
    ev = found[0].evidence
    assert "frozen" in found[0].summary and "why" in ev
    took = ev["detected_after_s"]
    assert ev["other_moved_counts"] >= 2
    # found in the window where the other's counts first proved it
    assert ev["last_change_s"] <= ONSET_S + 0.1
    assert found[0].t_start <= ev["last_change_s"] + took + 1.0
    if rpm < 2:
        assert took > 1.0  # at 1 rpm the counts move only every few seconds
    else:
        assert took < 1.0


@pytest.mark.parametrize("rpm, mrad", [(60, 17.0), (60, 7.0), (5, 17.0), (5, 7.0)])
def test_a_5_mrad_misalignment_is_reported_not_blamed(passes, rpm, mrad):
    result = _sim(passes, f"accmis-{rpm}-{mrad}",
                  (f"initial.spin_rpm={rpm}", "duration_s=80",
                   f"sensors.acc_misalignment_mrad={mrad}"))
    assert not _events(result, "acc_failure")
    info = _events(result, "acc_misalignment")
    assert len(info) == 1 and info[0].severity == "info"
    ev = info[0].evidence
    assert ev["onboard_mrad"] == 12.0
    assert abs(ev["estimate_mrad"] - mrad) < 3.0 * ev["sigma_mrad"] + 0.05
    assert ev["sigma_mrad"] < 0.5


@pytest.mark.parametrize("rpm", [60, 5])
def test_a_healthy_pair_within_the_onboard_misalignment_raises_nothing(passes, rpm):
    result = _sim(passes, f"acchealthy-{rpm}", (f"initial.spin_rpm={rpm}", "duration_s=80",
                                                "sensors.acc_misalignment_mrad=12.5"))
    assert not _events(result, "acc_failure")
    assert not _events(result, "acc_misalignment")  # 0.5 mrad off: below the reported offset


def test_verdicts_do_not_change_with_later_data(passes):
    """The first 300 s replayed alone give the acc verdicts of the 900 s pass in that span."""
    fault = {"kind": "acc_bias", "accelerometer": 2, "t_s": 200.0, "bias_mps2": 0.05}
    full = _sim(passes, "acccausal", ("sensors.acc_misalignment_mrad=16",), [fault])

    def first_300_s(frames):
        s0 = min(f.sclk_ms for f in frames if hasattr(f, "sclk_ms"))
        return [f for f in frames if not hasattr(f, "sclk_ms") or f.sclk_ms < s0 + 300_000]

    cut = passes.replay("acccausal", path=passes.doctored("acccausal", "acccausal300",
                                                          first_300_s), key="acccausal300")

    def verdicts(result):
        return [(a.kind, a.severity, a.t_start, a.summary,
                 a.evidence.get("accelerometer"), a.evidence.get("estimate_mrad"))
                for a in result.anomalies
                if a.kind in ("acc_failure", "acc_misalignment") and a.t_start < 280.0]

    got = verdicts(full)
    assert {"acc_failure", "acc_misalignment"} <= {v[0] for v in got}
    assert verdicts(cut) == got
