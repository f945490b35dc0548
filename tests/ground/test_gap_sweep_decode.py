"""``sdanc-ground decode`` shows the loss per frame kind as the replay counts it: a recording with
a telemetry gap cut with the mcap library (and a CAN log cut with python-can and cantools)."""

from __future__ import annotations

from collections import Counter

import pytest
from click.testing import CliRunner

from fixtures.regenerate import GOLDEN
from sdanc_ground.cli.main import cli
from sdanc_ground.ground.replay import replay
from sdanc_ground.telemetry.frames import frame_sclk_ms
from sdanc_ground.telemetry.stream import open_stream

from . import recording_edits as E

T0 = 1_000_000  # the golden run's first SCLK, ms
GAP = (T0 + 12_000, T0 + 15_000)  # 3 s, sun pulses and zero crossings inside


def _table(stderr: str) -> dict[str, list[str]]:
    """The loss lines of decode's stderr: frame kind -> [kept, lost, sent]."""
    rows = {}
    for line in stderr.splitlines():
        parts = line.split()
        if len(parts) >= 4 and parts[0] in LOSS_KINDS:
            rows[parts[0]] = parts[1:4]
    return rows


LOSS_KINDS = ("acc_sample", "housekeeping", "sun_pulse", "zero_crossing", "sdanc_state",
              "axial_command", "spin_thrusters", "clock_correlation")


@pytest.mark.parametrize("fmt", ["mcap", "blf"])
def test_decode_shows_loss_per_kind(tmp_path, fmt):
    rewrite = E.rewrite_mcap if fmt == "mcap" else E.rewrite_blf
    path = rewrite(GOLDEN / f"run.{fmt}", tmp_path / f"gap.{fmt}", E.drop_span(*GAP))
    result = CliRunner().invoke(cli, ["decode", str(path), "--out", str(tmp_path / "f.csv")],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    shown = _table(result.stderr)
    frames = list(open_stream(GOLDEN / f"run.{fmt}").frames)
    inside = Counter(f.KIND for f in frames if GAP[0] <= frame_sclk_ms(f) < GAP[1])
    sent = Counter(f.KIND for f in frames)
    assert shown["acc_sample"] == [str(sent["acc_sample"] - inside["acc_sample"]),
                                   str(inside["acc_sample"]), str(sent["acc_sample"])]
    assert shown["housekeeping"][1] == str(inside["housekeeping"]) != "0"
    kept, lost, sent_sun = (int(v) for v in shown["sun_pulse"])  # from the telemetered sun_count
    assert kept + lost == sent_sun and lost > 0
    assert shown["axial_command"][1:] == ["unknown", "unknown"]
    # the same counts as the replay's DecodeReport (anomalies.json and the report)
    loss = replay(path, tmp_path / "out",
                  params_file=None if fmt == "mcap" else GOLDEN.parent / "replay" / "scenario.toml"
                  ).recording.report.loss_by_kind
    assert shown == {k: [str(v["kept"]), str(v["lost"]), str(v["sent"])]
                     for k, v in loss.items()}


def test_decode_without_a_timeline_says_unknown(tmp_path):
    path = E.rewrite_mcap(GOLDEN / "run.mcap", tmp_path / "hk.mcap",
                          lambda msgs: [m for m in msgs if m.kind != "acc_sample"])
    result = CliRunner().invoke(cli, ["decode", str(path), "--out", str(tmp_path / "f.csv")],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "loss per kind unknown" in result.stderr
