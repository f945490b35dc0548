"""Wilson bands, crossings, the row store and the truth outcome, without Dask."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from sdanc_ground.campaign.outcome import OutcomeConfig, truth_outcome
from sdanc_ground.campaign.progress import Progress
from sdanc_ground.campaign.stats import crossing, wilson
from sdanc_ground.campaign.store import RowStore
from sdanc_ground.scenario import load_scenario


def test_wilson_matches_the_textbook_values() -> None:
    p, lo, hi = wilson(5, 10)
    assert p == 0.5 and lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634,
                                                                                        abs=1e-4)
    p, lo, hi = wilson(0, 10)
    assert p == 0.0 and lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    assert wilson(20, 20)[1] == pytest.approx(0.8389, abs=1e-4)


def test_crossing_interpolates_the_first_fall() -> None:
    x = [1.5, 2.0, 2.5, 3.0]
    assert crossing(x, [1.0, 1.0, 0.6, 0.0], 0.5) == pytest.approx(2.5 + 0.1 / 0.6 * 0.5)
    assert crossing(x, [1.0, 1.0, 0.6, 0.0], 0.99) == pytest.approx(2.0 + 0.01 / 0.4 * 0.5)
    assert crossing(x, [1.0, 1.0, 1.0, 1.0], 0.5) is None


COLUMNS = {"index": "int64", "value": "float64", "status": "string", "n": "Int64"}


def test_store_rows_any_order_give_one_sorted_table(tmp_path) -> None:
    store = RowStore(tmp_path, COLUMNS)
    for i in (3, 0, 2):
        store.write({"index": i, "value": i / 2, "status": "ok", "n": i})
    store.write({"index": 1, "value": math.nan, "status": "failed"})
    store.write({"index": 2, "value": 1.0, "status": "ok", "n": 2})  # a retried run
    assert store.done() == {0, 1, 2, 3}
    df = store.compact()
    assert df["index"].tolist() == [0, 1, 2, 3]
    assert df["n"].isna().tolist() == [False, True, False, False]
    assert dict(df.dtypes.astype(str)) == COLUMNS
    assert not store.log.exists()
    store.write({"index": 4, "value": 2.0, "status": "ok", "n": 4})
    again = store.read()
    assert again["index"].tolist() == [0, 1, 2, 3, 4]
    pd.testing.assert_frame_equal(again.iloc[:4], pd.read_parquet(store.path))


def test_store_keeps_floats_exactly_and_skips_a_torn_line(tmp_path) -> None:
    store = RowStore(tmp_path, COLUMNS)
    value = np.float64(0.1) + np.float64(0.2)  # 0.30000000000000004: repr, not str(round)
    store.write({"index": np.int64(0), "value": value, "status": "ok", "n": np.int64(7)})
    with open(store.log, "ab") as f:
        f.write(b'{"index": 1, "val')  # the client killed in the middle of a write
    assert store.done() == {0}
    store.write({"index": 2, "value": math.inf, "status": "ok", "n": pd.NA})
    df = store.read()
    assert df["index"].tolist() == [0, 2]
    assert df.loc[0, "value"] == value and df.loc[1, "value"] == math.inf
    assert df.loc[0, "n"] == 7 and df["n"].isna().tolist() == [False, True]
    assert store.log.read_bytes().count(b"\n") == 2


def _sim(t, wx, spin_rpm=60.0, axial_on_ms=0):
    sc = load_scenario("paper-fig8-9")
    n = len(t)
    truth = pd.DataFrame({"t": t, "omega_x": wx, "omega_y": np.zeros(n),
                          "nutation_deg": np.degrees(np.abs(wx)), "spin_rpm": np.full(n, spin_rpm)})
    onboard = pd.DataFrame({"axial_on_ms": np.full(n, axial_on_ms),
                            "spin_thrusters_on": np.zeros(n, bool)})
    return SimpleNamespace(truth=truth, onboard=onboard, scenario=sc)


def test_truth_outcome_settle_time_and_stability() -> None:
    t = np.arange(0.0, 30.0, 0.05)
    falling = np.where(t < 12.0, 0.01 * (1.0 - t / 12.0) + 1e-3, 1e-3)
    out = truth_outcome(_sim(t, falling, axial_on_ms=10))
    assert out["stable"] is True
    first_settled = t[np.flatnonzero(falling >= 2e-3)[-1] + 1]
    assert out["settle_time_s"] == first_settled
    assert out["axial_on_s"] == pytest.approx(len(t) * 0.01)
    assert out["final_spin_error_rpm"] == 0.0  # no spin-down: the target is the initial spin
    growing = 0.01 * (1.0 + t / 10.0)
    out = truth_outcome(_sim(t, growing), OutcomeConfig())
    assert out["stable"] is False and math.isnan(out["settle_time_s"])


def test_progress_line_counts_and_rate() -> None:
    import io

    stream = io.StringIO()
    p = Progress(total=10, already=2, stream=stream, bar=True)
    p.update({"status": "ok"})
    p.update({"status": "failed"})
    line = p.line()
    assert "4/10 runs" in line and "1 failed" in line and "runs/min" in line and "ETA" in line
    assert stream.getvalue().count("\r") == 2
    assert "4/10 runs (2 now, 1 failed)" in p.finish("campaign x")


def test_a_failing_run_is_a_row_and_a_coding_error_is_not_hidden(monkeypatch, tmp_path):
    """run_task records what a run may legitimately raise (here the plant's domain error) as a
    failed row with its error line; a coding error (a TypeError) leaves the task instead."""
    from sdanc_ground.campaign import run
    from sdanc_ground.errors import SdancError
    from tests.campaign.conftest import tiny_spec

    spec = tiny_spec(1)

    def domain(*args):
        raise SdancError("energy-sink model left its domain")

    monkeypatch.setattr(run, "run_one", domain)
    row = run.run_task(spec, 0, str(tmp_path))
    assert row["status"] == "failed"
    assert row["error"] == "SdancError: energy-sink model left its domain"

    def bug(*args):
        raise TypeError("unsupported operand")

    monkeypatch.setattr(run, "run_one", bug)
    with pytest.raises(TypeError, match="unsupported operand"):
        run.run_task(spec, 0, str(tmp_path))
