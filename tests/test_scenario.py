"""Scenario loading: defaults, validation that names the key, overrides, dispersions, round trip."""

import tomllib

import pytest

from sdanc_ground.errors import ScenarioError, UsageError
from sdanc_ground.params import RPM, ControllerParams, PlantParams
from sdanc_ground.scenario import (
    SCHEMA,
    Scenario,
    builtin_names,
    load_scenario,
    onboard_params,
    parse_set,
)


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
    with pytest.raises(ScenarioError, match="spacecraft.iz_kgm2"):
        load_scenario("nominal", ["spacecraft.iz_kgm2=6000"])
    with pytest.raises(ScenarioError, match="controller.iz_kgm2' = 3000.0 must be below"):
        load_scenario("nominal", ["controller.ix_kgm2=1800"])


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


# --- one source of defaults ---------------------------------------------------------------------


def _param_keys():
    for section, keys in SCHEMA.items():
        if isinstance(keys, dict):
            for name, key in keys.items():
                if key.owner is not None:
                    yield f"{section}.{name}", key


@pytest.mark.parametrize("path,key", list(_param_keys()), ids=lambda v: v if isinstance(v, str)
                         else "")
def test_schema_defaults_are_the_params_defaults(path, key):
    """Every key backed by a parameter takes its default from params.py, in the key's unit."""
    instance = key.owner()
    for part in key.target.split("."):
        instance = getattr(instance, part)
    if key.default is None:  # initial_spin_rpm: the nominal initial spin unless given
        return
    got = key.to_si(key.default)
    assert got == (pytest.approx(instance, rel=1e-12) if isinstance(instance, float) else instance)


def test_reference_scenario_gives_the_reference_parameters():
    sc = Scenario.from_dict({"controller": {"initial_spin_rpm": 70.0}})
    assert sc.plant_params() == PlantParams()
    assert sc.controller_params() == ControllerParams()


def test_controller_has_its_own_copies():
    """The onboard belief differs from the truth only where the scenario says so."""
    sc = load_scenario("nominal", ["spacecraft.mass_kg=4000", "actuators.axial_thrust_n=25",
                                   "sensors.acc_resolution_mps=0.001", "controller.mass_kg=3900",
                                   "controller.spin_torque_nm=30"])
    cp = sc.controller_params()
    assert sc.plant_params().mass_kg == 4000.0 and cp.mass_kg == 3900.0
    assert sc.plant_params().axial_thrusters.thrust_n == 25.0
    assert cp.axial_torque_nm == ControllerParams().axial_torque_nm
    assert cp.acc_resolution_mps == ControllerParams().acc_resolution_mps
    assert cp.spin_torque_nm == 30.0


def test_onboard_load_holds_the_spin_down_off_without_thrusters():
    sc = load_scenario("torque-free")
    assert sc.data["controller"]["spin_down"] is True
    assert sc.onboard_load()["spin_down"] is False
    assert sc.controller_params().spin_down_enabled is False
    assert onboard_params(sc.onboard_load(), 1.0) == sc.controller_params()


def test_dispersion_leaves_the_onboard_spin_estimate_nominal():
    sc = load_scenario("nominal", ["dispersion.spin_rate_frac=0.2"], seed=3)
    assert sc.data["initial"]["spin_rpm"] != 70.0
    assert sc.controller_params().initial_spin_rpm == 70.0


# --- the wire contract ----------------------------------------------------------------------------


def test_counter_wider_than_the_wire_is_refused():
    with pytest.raises(ScenarioError, match="sensors.acc_counter_bits") as err:
        load_scenario("nominal", ["sensors.acc_counter_bits=12"])
    assert "\n" not in str(err.value)
    assert load_scenario("nominal", ["sensors.acc_counter_bits=8"]).plant_params() \
        .accelerometers.counter_bits == 8


# --- hostile values: one-line ScenarioError (a UsageError), never a traceback -------------------


@pytest.mark.parametrize("sets,match", [
    (["a=1", "a.b=2"], "'a' is set to a value"),
    (["a.b=2", "a=1"], "is a table"),
    (["dispersion.spin_rate_frac=abc"], "dispersion.spin_rate_frac"),
    (["seed=-1", "dispersion.spin_rate_frac=0.1"], "'seed'"),
    (["initial.spin_rpm=nan"], "finite"),
    (["initial.spin_rpm=inf"], "finite"),
    (["initial.spin_rpm=1e400"], "finite"),
    (["initial.spin_rpm=true"], "must be a number"),
    (["initial.spin_rpm=" + "9" * 400], "too large"),
    (["seed=" + "9" * 40], "'seed'"),
    (["duration_s=" + "1" * 5000], "cannot be read"),
    (["initial.spin_rpm=" + "[" * 5000 + "]" * 5000], "too deep"),
    (["a.b.c.d.e=1"], "deeper than"),
    (["a..b=1"], "empty key part"),
    (["=1"], "empty key part"),
    (["controller.gain_form=kalman"], "one of onboard, riccati"),
    (["controller.cycle_ms=50.5"], "must be int"),
    (["faults=[{kind=3}]"], r"faults\[0\]\.kind"),
])
def test_bad_set_is_one_line(sets, match):
    with pytest.raises(ScenarioError, match=match) as err:
        load_scenario("nominal", sets)
    assert isinstance(err.value, UsageError)
    assert "\n" not in str(err.value) and len(str(err.value)) < 300


def test_negative_seed_option_is_refused():
    with pytest.raises(ScenarioError, match="'seed'"):
        load_scenario("nominal", ["dispersion.spin_rate_frac=0.1"], seed=-1)


@pytest.mark.parametrize("text,match", [
    ("duration_s = " + "[" * 3000 + "]" * 3000, "nested too deeply"),
    ("[a]\n" + "b = {" * 3000 + "}" * 3000, "nested too deeply"),
    ("duration_s = 1" + "0" * 5000, "not a valid TOML"),
    ("duration_s = = 3", "not a valid TOML"),
    ("[initial]\nspin_rpm = 18446744073709551617", "initial.spin_rpm"),
])
def test_bad_scenario_file_is_one_line(tmp_path, text, match):
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=match) as err:
        load_scenario(path)
    assert "\n" not in str(err.value)
    if "spin_rpm" not in match:
        assert str(err.value).startswith(str(path))


def test_scenario_that_is_not_a_regular_file_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match="not a regular file"):
        load_scenario(tmp_path)
    (tmp_path / "big.toml").write_bytes(b"#" * (2 << 20))
    with pytest.raises(ScenarioError, match="larger than"):
        load_scenario(tmp_path / "big.toml")
