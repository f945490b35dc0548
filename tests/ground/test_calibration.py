"""Honest sigmas over a small dispersed set of the ground-accuracy campaign (in-process): the
normalized errors (estimate - truth) / sigma of the spin rate, nutation angle, transverse rates
and dissipated power have a pooled RMS in 0.7..1.4 and a mean within +-0.5. The runs are the
campaign's own (150 s: the sun pulses of a late eclipse exit are part of the set); the full 50-run
calibration is benchmarks/bench_calibration.py."""

from __future__ import annotations

import pandas as pd

from sdanc_ground.campaign.outcome import CALIBRATED, calibration_table
from sdanc_ground.campaign.run import run_one
from sdanc_ground.campaign.spec import load_spec

RUNS = 8


def test_normalized_errors_are_calibrated(tmp_path):
    spec = load_spec("ground-accuracy", runs=RUNS)
    runs = pd.DataFrame([run_one(spec, i, tmp_path / f"run-{i}") for i in range(RUNS)])
    table = calibration_table(runs)
    print("\n" + table.to_string(index=False))
    assert list(table["quantity"]) == list(CALIBRATED.values())
    assert (table["runs"] == RUNS).all()
    assert table["within"].all(), table.to_string(index=False)
