"""Scenario loading: defaults, validation that names the key, overrides, dispersions, round trip."""

import tomllib

import pytest

from sdanc_ground.errors import ScenarioError
from sdanc_ground.params import RPM
from sdanc_ground.scenario import Scenario, builtin_names, load_scenario, parse_set


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_round_trips_through_toml(name, tmp_path):
    sc = load_scenario(name)
    path = tmp_path / "s.toml"
    path.write_text(sc.to_toml())
    again = load_scenario(path)
    assert again.data == sc.data
    assert Scenario.from_dict(tomllib.loads(sc.to_toml())).data == sc.data


def test_unknown_key_is_named():
    with pytest.raises(ScenarioError, match="'initial.spinrpm'"):
        load_scenario("nominal", ["initial.spinrpm=3"])


def test_unknown_section_is_named():
    with pytest.raises(ScenarioError, match="'bogus'"):
        Scenario.from_dict({"bogus": {}})


def test_out_of_range_is_named():
    with pytest.raises(ScenarioError, match="'initial.spin_rpm'"):
        load_scenario("nominal", ["initial.spin_rpm=300"])


def test_wrong_type_is_named():
    with pytest.raises(ScenarioError, match="'dissipation.power_w'"):
        load_scenario("nominal", ['dissipation.power_w="lots"'])


def test_bad_fault_kind_is_named():
    with pytest.raises(ScenarioError, match=r"faults\[0\]\.kind"):
        Scenario.from_dict({"faults": [{"kind": "meteor"}]})


def test_oblate_body_refused():
    with pytest.raises(ScenarioError, match="iz_kgm2"):
        load_scenario("nominal", ["spacecraft.iz_kgm2=6000"])


def test_set_parses_toml_literals():
    got = parse_set(["a.b=1.5", "a.c=[0, 0, 0.01]", "d=true", "e=riccati"])
    assert got == {"a": {"b": 1.5, "c": [0, 0, 0.01]}, "d": True, "e": "riccati"}


def test_si_conversion():
    sc = load_scenario("paper-fig4-5")
    cp = sc.controller_params()
    assert cp.initial_spin_rpm == 50.0
    assert sc.initial_spin == pytest.approx(40.0 * RPM)
    assert sc.plant_params().accelerometers.misalignment_rad == pytest.approx(0.012)


def test_dispersion_is_seeded_and_bounded():
    args = ["dispersion.spin_rate_frac=0.2", "dispersion.misalignment_max_mrad=12",
            "dispersion.cm_offset_max_m=0.02", "dispersion.thrust_frac=0.1"]
    a = load_scenario("nominal", args, seed=7)
    b = load_scenario("nominal", args, seed=7)
    c = load_scenario("nominal", args, seed=8)
    assert a.data == b.data
    assert a.data != c.data
    assert 56.0 <= a.data["initial"]["spin_rpm"] <= 84.0
    assert abs(a.data["sensors"]["acc_misalignment_mrad"]) <= 12.0
    assert sum(x * x for x in a.data["spacecraft"]["cm_offset_m"]) ** 0.5 <= 0.02
    assert all(abs(e) <= 0.1 for e in a.data["actuators"]["spin_thrust_error"])
    # the resolved scenario carries the drawn values and no further dispersion
    assert all(v == 0.0 for v in a.data["dispersion"].values())
