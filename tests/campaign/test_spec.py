"""Spec loading, per-run plans and seeds, and the refusal of bad specs before anything runs."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from sdanc_ground.campaign.spec import check_size, load_spec, plan
from sdanc_ground.cli.main import cli
from sdanc_ground.errors import UsageError

from .conftest import tiny_spec


def test_plan_is_a_pure_function_of_spec_and_index() -> None:
    spec = tiny_spec(runs=3)
    assert spec.total_runs == 6
    assert plan(spec, 4) == plan(tiny_spec(runs=3), 4)
    seeds = {plan(spec, i).seed for i in range(spec.total_runs)}
    assert len(seeds) == spec.total_runs
    # sweep point i % points; the dispersions of run i from SeedSequence child i
    assert [plan(spec, i).values["dissipation.power_w"] for i in range(4)] == [2.0, 3.0, 2.0, 3.0]
    child = np.random.SeedSequence(spec.seed).spawn(5)[4]
    draws, _ = child.spawn(2)
    first = np.random.default_rng(draws).uniform(-0.1, 0.1, 2)
    assert plan(spec, 4).values["actuators.axial_thrust_error[0]"] == first[0]
    # more runs extend the campaign without changing the existing ones
    assert plan(tiny_spec(runs=10), 4) == plan(spec, 4)


def test_normal_dispersion_is_clipped_and_choice_picks_listed_values() -> None:
    spec = tiny_spec(
        50, 'dispersions.sensors.acc_misalignment_mrad={dist="normal", mean=12.0, sd=50.0, '
            'lo=10.0, hi=14.0}', 'dispersions.sun.azimuth_deg={dist="choice", values=[5.0, 7.0]}')
    values = [plan(spec, i).values for i in range(spec.total_runs)]
    mis = [v["sensors.acc_misalignment_mrad"] for v in values]
    assert min(mis) == 10.0 and max(mis) == 14.0
    assert {v["sun.azimuth_deg"] for v in values} == {5.0, 7.0}


def test_the_run_scenario_carries_the_drawn_values() -> None:
    spec = tiny_spec()
    p = plan(spec, 1)
    sc = p.scenario(spec)
    assert sc.section("dissipation")["power_w"] == 3.0
    assert sc.section("actuators")["axial_thrust_error"][1] == p.values[
        "actuators.axial_thrust_error[1]"]
    assert sc.seed == p.seed and sc.duration_s == 6.0


def test_spec_file_with_a_relative_base(tmp_path) -> None:
    (tmp_path / "base.toml").write_text('duration_s = 4.0\n[initial]\nspin_rpm = 50.0\n')
    (tmp_path / "c.toml").write_text(
        'base = "base.toml"\nruns = 3\nseed = 5\n[dispersions]\n'
        '"initial.nutation_deg" = { dist = "uniform", lo = 1.0, hi = 2.0 }\n')
    spec = load_spec(str(tmp_path / "c.toml"))
    assert spec.name == "c" and spec.total_runs == 3
    sc = plan(spec, 2).scenario(spec)
    assert sc.section("initial")["spin_rpm"] == 50.0
    assert 1.0 <= sc.section("initial")["nutation_deg"] <= 2.0


@pytest.mark.parametrize(("sets", "key"), [
    (["bogus=1"], "'bogus'"),
    (["sweep.initial.nonsense=[1.0]"], "sweep.initial.nonsense"),
    (["sweep.dissipation.power_w=[]"], "sweep.dissipation.power_w"),
    (['dispersions.initial.spin_rpm={dist="gauss", lo=1, hi=2}'], "dispersions.initial.spin_rpm"),
    (['dispersions.initial.spin_rpm={dist="uniform", lo=3, hi=2}'], "dispersions.initial.spin_rpm"),
    (['dispersions.initial.spin_rpm={dist="normal", mean=60, sd=0, lo=50, hi=70}'],
     "dispersions.initial.spin_rpm.sd"),
    (['dispersions.initial.spin_rpm={dist="uniform", lo=1}'], "dispersions.initial.spin_rpm.hi"),
    (["keep=everything"], "'keep'"),
    (["runs=0"], "'runs'"),
    (["initial.spin_rpm=500"], "initial.spin_rpm"),
])
def test_bad_spec_names_the_key(sets, key) -> None:
    with pytest.raises(UsageError, match=key.replace("[", r"\[").replace(".", r"\.")):
        load_spec("stability-margin", sets)


def test_too_many_runs_need_yes() -> None:
    spec = load_spec("stability-margin", runs=1000)
    with pytest.raises(UsageError, match="'runs'.*--yes"):
        check_size(spec, yes=False)
    check_size(spec, yes=True)


def test_cli_bad_spec_is_one_line_exit_2_and_runs_nothing(tmp_path) -> None:
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["campaign", "stability-margin", "--out", str(out),
                                      "--set", 'dispersions.sun.azimuth_deg={dist="choice"}'])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "dispersions.sun.azimuth_deg.values" in lines[0]
    assert not out.exists()
    result = CliRunner().invoke(cli, ["campaign", "stability-margin", "--out", str(out),
                                      "--runs", "1000"])
    assert result.exit_code == 2 and "--yes" in result.output and not out.exists()


def test_campaigns_lists_the_builtins() -> None:
    result = CliRunner().invoke(cli, ["campaigns"])
    assert result.exit_code == 0
    names = [line.split()[0] for line in result.output.splitlines()]
    assert names == ["stability-margin", "spin-down-dispersed", "ground-accuracy",
                     "ground-accuracy-low"]
