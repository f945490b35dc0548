"""Honest sigmas over a small dispersed set of the ground-accuracy campaign (in-process): the
normalized errors (estimate - truth) / sigma of the spin rate, nutation angle, transverse rates
and dissipated power have a pooled RMS in 0.7..1.4 and a mean within +-0.5. The runs are the
campaign's own (150 s: the sun pulses of a late eclipse exit are part of the set); the full 50-run
calibration is benchmarks/bench_calibration.py.

The low-spin end (ground-accuracy-low: 5-35 rpm spin-downs to the 1 rpm coast, a sun pulse a
minute there, no dissipation) holds the same bounds for the nutation angle, the transverse rates
and the power at 0 W (the start transient of the runs that begin with a nutation control arc,
the rates' error model and the power's absolute term: docs/accuracy-history.md, "Low spin"),
and the spin rate too (the sun pulses' observed scatter believed down to 0.01 of their a-priori
sigma, the sink's share of the spin acceleration trusted less at the pass's ends: the same
file)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from sdanc_ground.campaign.outcome import (
    CALIBRATED,
    calibration_table,
)
from sdanc_ground.campaign.run import run_one
from sdanc_ground.campaign.spec import load_spec, plan

RUNS = 8
LOW_RUNS = 8


def _table(name: str, runs: int, tmp_path) -> pd.DataFrame:
    spec = load_spec(name, runs=runs)
    rows = pd.DataFrame([run_one(spec, i, tmp_path / f"{name}-{i}") for i in range(runs)])
    table = calibration_table(rows)
    print("\n" + name + "\n" + table.to_string(index=False))
    assert list(table["quantity"]) == list(CALIBRATED.values())
    return table


def test_normalized_errors_are_calibrated(tmp_path):
    table = _table("ground-accuracy", RUNS, tmp_path)
    assert (table["runs"] == RUNS).all()
    assert table["within"].all(), table.to_string(index=False)


def test_low_spin_sigmas_are_calibrated(tmp_path):
    table = _table("ground-accuracy-low", LOW_RUNS, tmp_path).set_index("quantity")
    assert (table["runs"] == LOW_RUNS).all()
    assert table["within"].all(), table.to_string()


def test_the_spin_at_the_pass_end_is_not_bent_by_the_end_transient(passes):
    """ground-accuracy run 0 (57 rpm, 0.29 W, the sun from 43 s to the end): over the last 5 s the
    smoothed H_t^2 carries the smoother's end transient, whose slope would read as a sink and
    bend the best spin off the last sun pulses. Trusted only to its own size there (the default),
    the spin's z stays near 1; trusted as in the middle of the pass, it does not."""
    p = plan(load_spec("ground-accuracy", runs=1), 0)
    passes.sim("acc-run0", "nominal", p.overrides)
    truth = passes.truth("acc-run0")

    def last_z(overrides: tuple[str, ...], key: str) -> float:
        rec = passes.replay("acc-run0", overrides=overrides, key=key).reconstruction
        t = rec.t.to_numpy()
        z = (rec.best_spin_rpm - np.interp(t, truth.t, truth.spin_rpm)) / rec.sigma_spin_rpm
        return float(np.sqrt(np.mean(z[t > t[-1] - 5.0] ** 2)))

    assert last_z((), "acc-run0") < 1.5
    assert last_z(("smoother.sink_end_rel=0",), "acc-run0-trusted") > 3.0
