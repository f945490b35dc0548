"""The inspect / decode / convert commands: output, files, exit codes, one-line errors."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from click.testing import CliRunner

from fixtures.regenerate import DAMAGED, GOLDEN
from sdanc_ground.cli.main import cli
from sdanc_ground.telemetry.stream import open_stream


def _run(*args: str):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def test_inspect_text() -> None:
    result = _run("inspect", str(GOLDEN / "run.blf"))
    assert result.exit_code == 0, result.output
    out = result.output
    assert "format          blf  (schema 1.1.0)" in out
    assert "1989-10-18T18:00:00.000Z" in out and "acc_sample" in out and "housekeeping" in out


def test_inspect_json_of_damaged_file() -> None:
    result = _run("inspect", str(DAMAGED / "truncated.blf"), "--json")
    assert result.exit_code == 0
    info = json.loads(result.output)
    assert info["format"] == "blf" and info["schema_version"] == "1.1.0"
    assert info["decode"]["issue_counts"]["truncated"] >= 1
    assert info["span"]["sclk_first_ms"] <= info["span"]["sclk_last_ms"]
    assert sum(info["frames_by_kind"].values()) == info["decode"]["frames_kept"]


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_decode_writes_one_row_per_frame(tmp_path, suffix) -> None:
    out = tmp_path / f"frames{suffix}"
    result = _run("decode", str(GOLDEN / "run.asc"), "--out", str(out))
    assert result.exit_code == 0
    table = pd.read_csv(out) if suffix == ".csv" else pd.read_parquet(out)
    frames = open_stream(GOLDEN / "run.asc").frames
    assert len(table) == len(frames)
    assert list(table.columns[:4]) == ["kind", "sclk_ms", "sclk_s", "utc"]
    assert {"omega_x_hat", "acc1", "edge_us", "utc_ns"} <= set(table.columns)
    assert table["kind"].iloc[0] == frames[0].KIND


def test_decode_csv_equals_the_golden_table(tmp_path) -> None:
    out = tmp_path / "frames.csv"
    _run("decode", str(GOLDEN / "run.trc"), "--out", str(out))
    assert out.read_text() == (GOLDEN / "frames.csv").read_text()


@pytest.mark.parametrize(("src", "dst"), [("blf", "mcap"), ("mcap", "blf"), ("log", "trc"),
                                          ("csv", "asc")])
def test_convert_loses_nothing(tmp_path, src, dst) -> None:
    out = tmp_path / f"out.{dst}"
    result = _run("convert", str(GOLDEN / f"run.{src}"), str(out))
    assert result.exit_code == 0
    assert open_stream(out).frames == open_stream(GOLDEN / f"run.{src}").frames


def test_convert_carries_mcap_metadata(tmp_path) -> None:
    mid = tmp_path / "a.mcap"
    _run("convert", str(GOLDEN / "run.mcap"), str(mid))
    assert open_stream(mid).metadata.get("scenario_name") == "fixture"


def test_unreadable_input_is_exit_3_one_line(tmp_path) -> None:
    bad = tmp_path / "junk.blf"
    bad.write_bytes(b"\x00" * 300)
    result = CliRunner().invoke(cli, ["inspect", str(bad)])
    assert result.exit_code == 3
    assert result.output.count("\n") == 1 and "junk.blf" in result.output
    assert "Traceback" not in result.output


def test_missing_input_is_exit_3(tmp_path) -> None:
    result = CliRunner().invoke(cli, ["decode", str(tmp_path / "none.log"), "--out",
                                      str(tmp_path / "x.csv")])
    assert result.exit_code == 3 and "none.log" in result.output


def test_usage_errors_are_exit_2(tmp_path) -> None:
    result = CliRunner().invoke(cli, ["decode", str(GOLDEN / "run.blf"), "--out",
                                      str(tmp_path / "x.xlsx")])
    assert result.exit_code == 2 and result.output.count("\n") == 1
    result = CliRunner().invoke(cli, ["convert", str(GOLDEN / "run.blf"),
                                      str(tmp_path / "x.unknown")])
    assert result.exit_code == 2
    result = CliRunner().invoke(cli, ["decode", str(GOLDEN / "run.blf")])
    assert result.exit_code == 2  # click: missing --out
