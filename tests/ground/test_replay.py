"""Replay of simulated passes: outputs, exact rerun, accuracy against the simulator's truth."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from tests.ground.conftest import kinds

REQUIRED = ["t", "spin_rpm", "omega_x", "omega_y", "nutation_deg", "alpha_z", "misalignment",
            "deadband_mrad", "axial_on_ms"]
BEST = ["spin_rpm", "omega_x", "omega_y", "nutation_deg", "alpha_z", "misalignment"]


@pytest.fixture(scope="module")
def nominal(passes):
    passes.sim("nominal", "nominal")
    return passes.replay("nominal")


def test_outputs_and_columns(nominal):
    out = nominal.out_dir
    rec = pd.read_csv(out / "reconstruction.csv")
    for col in REQUIRED:
        assert col in rec
    for col in BEST:
        assert f"best_{col}" in rec and f"sigma_{col}" in rec
    for col in ("onboard_spin_rpm", "onboard_omega_x", "onboard_omega_y", "onboard_axial_on_ms"):
        assert col in rec
    assert len(rec) == 18001
    pq = pd.read_parquet(out / "reconstruction.parquet")
    pd.testing.assert_frame_equal(pq, rec, check_dtype=False)
    doc = json.loads((out / "anomalies.json").read_text())
    assert set(doc) == {"input", "schema_version", "software_version", "anomalies", "decode"}
    assert doc["decode"]["frames_lost"] == 0
    for name in ("report.html", "spin_rate.png", "nutation.png", "thrusters.png"):
        assert (out / name).stat().st_size > 1000


def test_timings_cover_every_stage_and_product(nominal):
    assert set(nominal.timings) == {"decoding", "estimation", "smoothing", "detection", "report"}
    assert set(nominal.write_seconds) == {"tables", "anomalies_json", "report",
                                          "reconstruction_mcap"}
    # the tables and the report start in workers once the reconstruction is known, beside the
    # detectors: each lies within detection + the write stage; the JSON and the MCAP are
    # written here, one after the other, within the write stage
    write, stages = nominal.write_seconds, nominal.timings
    assert max(write["tables"], write["report"]) <= stages["detection"] + stages["report"]
    assert write["anomalies_json"] + write["reconstruction_mcap"] <= stages["report"]


def test_nominal_raises_nothing_of_warning_or_critical(nominal):
    assert kinds(nominal, "warning") == set()


def test_rerun_reproduces_the_onboard_commands_exactly(nominal):
    rec = nominal.reconstruction
    assert (rec.axial_on_ms == rec.onboard_axial_on_ms).all()
    fired = rec.axial_on_ms > 0
    assert (rec.axial_thruster[fired] == rec.onboard_axial_thruster[fired]).all()
    assert (rec.spin_thrusters_on == rec.onboard_spin_thrusters_on).all()
    assert fired.sum() > 100


def test_accuracy_against_truth(nominal, passes):
    truth = passes.truth("nominal")
    rec = nominal.reconstruction
    conv = rec.t > 30.0  # after the estimators converged
    spin = truth.spin_rpm[conv]
    rerun_err = np.abs(rec.spin_rpm[conv] - spin) / spin
    best_err = np.abs(rec.best_spin_rpm[conv] - spin) / spin
    assert rerun_err.max() < 0.005
    assert best_err.max() < 0.001
    assert np.sqrt(np.mean(best_err**2)) <= np.sqrt(np.mean(rerun_err**2))
    nut = truth.nutation_deg[conv]
    tol = np.maximum(0.1 * nut, 0.1)
    best_nut = np.abs(rec.best_nutation_deg[conv] - nut)
    rerun_nut = np.abs(rec.nutation_deg[conv] - nut)
    assert (best_nut <= tol).all()
    assert np.sqrt(np.mean(best_nut**2)) <= np.sqrt(np.mean(rerun_nut**2))
    # the quoted one-sigma is honest: errors beyond 4 sigma are rare
    z = (rec.best_spin_rpm[conv] - spin) / rec.sigma_spin_rpm[conv]
    assert np.mean(np.abs(z) > 4.0) < 0.05


def test_blf_with_its_scenario_replays_exactly_like_mcap(passes, nominal):
    from sdanc_ground.telemetry.stream import open_stream, write_stream

    sim = passes.sims["nominal"]
    path = sim / "telemetry.blf"
    write_stream(open_stream(sim / "telemetry.mcap").frames, path, "blf")
    # a CAN log carries no metadata: the onboard parameters come with --params
    blf = passes.replay("nominal", path=path, key="nominal-blf", params_file=sim / "scenario.toml")
    cols = ["spin_rpm", "omega_x", "omega_y", "axial_on_ms", "best_spin_rpm", "best_nutation_deg"]
    pd.testing.assert_frame_equal(blf.reconstruction[cols], nominal.reconstruction[cols])
    assert kinds(blf, "warning") == set()


PAPER = {"paper-fig4-5": 25.0, "paper-fig6-7": 30.0, "paper-fig8-9": 30.0, "paper-fig10": 30.0}


@pytest.mark.slow
@pytest.mark.parametrize("scenario", sorted(PAPER))
def test_accuracy_on_the_paper_scenarios(passes, scenario):
    passes.sim(scenario, scenario)
    result = passes.replay(scenario)
    truth = passes.truth(scenario)
    rec = result.reconstruction
    conv = rec.t > PAPER[scenario]
    spin = truth.spin_rpm[conv]
    rerun_err = np.abs(rec.spin_rpm[conv] - spin) / spin
    best_err = np.abs(rec.best_spin_rpm[conv] - spin) / spin
    assert rerun_err.max() < 0.005
    assert best_err.max() < 0.001
    # the sigma holds at 30 deg too: the fitted spin is a nutation-period mean, and the body's
    # own spin ripples about it by 0.03 rpm there (z RMS 25 on paper-fig4-5 before the ripple
    # was estimated)
    z = (rec.best_spin_rpm[conv] - spin) / rec.sigma_spin_rpm[conv]
    assert np.sqrt(np.mean(z**2)) < 2.0
    nut = truth.nutation_deg[conv]
    best_nut = np.abs(rec.best_nutation_deg[conv] - nut)
    rerun_nut = np.abs(rec.nutation_deg[conv] - nut)
    assert (best_nut <= np.maximum(0.1 * nut, 0.1)).all()
    assert np.sqrt(np.mean(best_nut**2)) <= np.sqrt(np.mean(rerun_nut**2))
    expected = {"dissipation_over_limit", "nutation_not_converging"} \
        if scenario == "paper-fig10" else set()
    assert kinds(result, "warning") == expected
