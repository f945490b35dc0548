"""configure: the onboard parameter load a replay reruns with, v1 recordings, --params, --set."""

from __future__ import annotations

import json
import os
import tomllib
from dataclasses import replace

import pytest

from fixtures.regenerate import REPLAY, ROOT
from sdanc_ground.errors import UsageError
from sdanc_ground.ground.configure import configure, onboard_part
from sdanc_ground.ground.replay import replay
from sdanc_ground.params import ControllerParams
from sdanc_ground.scenario import ONBOARD_LOAD_KEY, load_scenario
from sdanc_ground.telemetry.recording import Recording
from sdanc_ground.telemetry.report import DecodeReport
from sdanc_ground.telemetry.stream import open_stream

from .helpers import assert_same_reconstruction

LEGACY = ROOT / "legacy" / "run.v1.mcap"
GOLDEN = ROOT / "golden" / "run.mcap"


@pytest.fixture(scope="module")
def golden():
    return open_stream(GOLDEN)


@pytest.fixture(scope="module")
def legacy():
    return open_stream(LEGACY)


def _bare(metadata: dict[str, str], frames=()) -> Recording:
    return Recording(list(frames), DecodeReport(source="x", format="mcap"), metadata)


def test_recording_carries_the_fixture_onboard_load(golden):
    cfg = configure(golden, None, ())
    assert cfg.controller == load_scenario("fixture").controller_params()
    assert cfg.notes == ()
    assert cfg.detectors == {} and cfg.sdanc == {}
    assert cfg.estimators == {"smoother": {}, "spin_fit": {}, "worker": {}}


def test_v1_recording_gives_the_same_parameters_and_hides_its_truth(golden, legacy):
    assert "scenario" in legacy.metadata and "scenario" not in golden.metadata
    cfg = configure(legacy, None, ())
    assert cfg.controller == configure(golden, None, ()).controller
    assert "scenario" not in cfg.metadata
    assert tomllib.loads(cfg.metadata[ONBOARD_LOAD_KEY])["controller"]["acc_counter_bits"] == 10
    assert any("v1" in note for note in cfg.notes)


def test_v1_keys_feed_the_onboard_load():
    """v1 fed the controller from [sensors], [actuators], [spacecraft] and [initial]."""
    doc = {"controller": {"ix_kgm2": 4000.0}, "sensors": {"acc_counter_bits": 8,
           "acc_resolution_mps": 0.001}, "actuators": {"axial_thrust_n": 10.0,
           "axial_lever_m": 2.5, "spin_thrust_n": 4.0, "spin_lever_m": 1.0,
           "thrusters_enabled": False}, "spacecraft": {"mass_kg": 3000.0},
           "initial": {"spin_rpm": 33.0}}
    load = onboard_part(doc, "doc")
    assert load == {"ix_kgm2": 4000.0, "acc_counter_bits": 8, "acc_resolution_mps": 0.001,
                    "axial_torque_nm": 25.0, "axial_lever_m": 2.5, "spin_torque_nm": 8.0,
                    "mass_kg": 3000.0, "initial_spin_rpm": 33.0, "spin_down": False}
    with pytest.raises(UsageError, match="doc: .*sensors.acc_counter_bits"):
        onboard_part({"sensors": {"acc_counter_bits": "ten"}}, "doc")


def test_legacy_recording_replays_as_the_fixture(tmp_path):
    replay(LEGACY, tmp_path)
    assert_same_reconstruction(tmp_path / "reconstruction.csv",
                               REPLAY / "run.mcap.reconstruction.csv")
    doc = json.loads((tmp_path / "anomalies.json").read_text())
    expected = json.loads((REPLAY / "run.mcap.anomalies.json").read_text())
    assert doc["anomalies"] == expected["anomalies"]


def test_can_log_takes_the_params_file_then_set(tmp_path):
    blf = open_stream(ROOT / "golden" / "run.blf")
    bare = configure(blf, None, ())
    assert bare.controller.initial_spin_rpm == pytest.approx(60.0, abs=0.01)  # 1st housekeeping
    cfg = configure(blf, REPLAY / "scenario.toml", ())
    assert cfg.controller == load_scenario("fixture").controller_params()
    only = tmp_path / "onboard.toml"
    only.write_text("[controller]\ndeadband_final_mrad = 3.0\n[detectors.dissipation]\n"
                    "limit_w = 2.0\n[smoother]\nq = 1.5\n")
    cfg = configure(blf, only, ["controller.deadband_final_mrad=4", "detectors.dissipation.x=5",
                                "spin_fit.knot_s=12", "sdanc.gate=0.5"])
    assert cfg.controller.deadband_final_rad == pytest.approx(0.004)
    assert cfg.detectors == {"dissipation": {"limit_w": 2.0, "x": 5}}
    assert cfg.estimators == {"smoother": {"q": 1.5}, "spin_fit": {"knot_s": 12}, "worker": {}}
    assert cfg.sdanc == {"gate": 0.5}


def test_what_if_changes_only_what_it_says(golden):
    cfg = configure(golden, None, ["controller.ix_kgm2=5100", "controller.cycle_ms=50"])
    base = configure(golden, None, ()).controller
    assert cfg.controller == replace(base, inertia=replace(base.inertia, ix=5100.0))


@pytest.mark.parametrize("sets,match", [
    (["controller.ix_kgm2=abc"], "controller.ix_kgm2"),
    # z the intermediate axis: the smoother's nutation ratio sqrt(-A B) would be imaginary
    (["controller.ix_kgm2=1800"], "controller.iz_kgm2' = 3000.0 must be below"),
    (["controller.iz_kgm2=5020"], "prolate"),
    (["controller.acc_counter_bits=1e400"], "controller.acc_counter_bits"),
    (["controller.deadband_final_mrad=nan"], "finite"),
    (["controller.spin_down=3"], "controller.spin_down"),
    (["controller.bogus=1"], "controller.bogus"),
    (["dissipation.power_w=2"], "not an onboard parameter"),
    (["initial.spin_rpm=50"], "set controller.initial_spin_rpm instead"),
    (["sensors.acc_counter_bits=8"], "set controller.acc_counter_bits instead"),
    (["faults=[]"], "truth"),
    (["detectors=1"], "expected a table"),
    (["controller=1"], "expected a table"),
    (["detectors.x=1", "detectors.x.y=2"], "set to a value"),
])
def test_bad_set_is_a_one_line_usage_error(golden, sets, match):
    with pytest.raises(UsageError, match=match) as err:
        configure(golden, None, sets)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("text,match", [
    ("[controller]\nix_kgm2 = " + "[" * 3000 + "]" * 3000, "nested too deeply"),
    ("[controler]\nix_kgm2 = 1", "unknown key 'controler'"),
    ("controller = 3", "expected a table"),
    ("[controller]\nix_kgm2 = 1" + "0" * 5000, "not a valid TOML"),
    ("[controller]\nix_kgm2 = 1e400", "finite"),
])
def test_bad_params_file_is_a_one_line_usage_error(golden, tmp_path, text, match):
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(UsageError, match=match) as err:
        configure(golden, path, ())
    assert "\n" not in str(err.value)


def test_params_file_that_is_not_a_regular_file_is_refused(golden, tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # opening it would wait for a writer forever
    with pytest.raises(UsageError, match="not a regular file"):
        configure(golden, fifo, ())


@pytest.mark.parametrize("text", ["x = [" * 3000, "[controller]\nix_kgm2 = 'heavy'", "= ="])
def test_unusable_load_in_the_recording_is_noted_not_fatal(text):
    cfg = configure(_bare({ONBOARD_LOAD_KEY: text}), None, ())
    assert cfg.controller == replace(ControllerParams(), initial_spin_rpm=60.0)
    assert len(cfg.notes) == 1 and "unusable" in cfg.notes[0] and "\n" not in cfg.notes[0]
    assert ONBOARD_LOAD_KEY not in cfg.metadata
