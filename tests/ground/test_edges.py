"""Awkward passes found in review: very short, thrusters that never fire, gaps, cut recordings,
and the same answer with or without a worker process."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sdanc_ground import parallel
from sdanc_ground.ground.replay import replay
from sdanc_ground.telemetry.frames import AccSample, SpinThrusterState
from tests.ground.conftest import kinds


def test_a_two_second_pass_replays(passes, tmp_path):
    path = passes.sim("short", "fixture", ("duration_s=2",))
    result = replay(path / "telemetry.mcap", tmp_path)
    assert len(result.reconstruction) == 41


def test_thrusters_that_never_fire_are_not_dissipation(passes):
    # the plant ignores every command: the firings do nothing, and nothing dissipates
    passes.sim("nothrust", "torque-free")
    result = passes.replay("nothrust")
    found = kinds(result)
    assert "thruster_anomaly" in found
    assert "dissipation_over_limit" not in found
    # nothing fired: the measured effect reads about none of the commanded (it read 0.16 when
    # judged against a spin the fit had bent to the commanded firings)
    ratios = [a.evidence["effect_ratio"] for a in result.anomalies if a.kind == "thruster_anomaly"]
    assert max(abs(r) for r in ratios) < 0.1


def test_a_gap_is_not_an_accelerometer_failure(passes):
    passes.sim("fix", "fixture")

    def gap(frames):
        s0 = next(f.sclk_ms for f in frames if isinstance(f, AccSample))
        return [f for f in frames if not (isinstance(f, AccSample)
                                          and s0 + 4000 <= f.sclk_ms < s0 + 12000)]

    result = passes.replay("fix", path=passes.doctored("fix", "fixgap", gap), key="fixgap")
    assert "telemetry_gap" in kinds(result)
    assert "acc_failure" not in kinds(result)


def test_spin_thruster_state_before_its_first_frame_comes_from_the_mode(passes):
    passes.sim("nominal", "nominal")

    def cut(frames):
        # a recording that starts after the thrusters came on, with the change frame lost
        s0 = next(f.sclk_ms for f in frames if isinstance(f, AccSample))
        return [f for f in frames if getattr(f, "sclk_ms", s0 + 60_000) >= s0 + 60_000
                and not (isinstance(f, SpinThrusterState) and f.on)]

    result = passes.replay("nominal", path=passes.doctored("nominal", "late", cut), key="late")
    assert result.reconstruction.onboard_spin_thrusters_on.iloc[0]


def test_results_do_not_depend_on_the_workers(passes, monkeypatch, tmp_path):
    """The command in a fresh process forks its workers (the decode ahead, the rerun cut in
    segments at the snapshots, the tables and the report); the same replay with no worker at
    all, here, gives the same files."""
    path = passes.sim("split200", "fixture", ("duration_s=200",)) / "telemetry.mcap"
    cut = ("--set", "worker.rerun_segment_min_s=60")  # 200 s: the rerun in 3 segments
    cli = Path(sys.executable).with_name("sdanc-ground")
    subprocess.run([str(cli), "replay", str(path), "--out", str(tmp_path / "pool"), "--quiet",
                    *cut], check=True, capture_output=True, timeout=600)
    monkeypatch.setattr(parallel, "_can_fork", lambda workers: False)  # every job done here
    alone = replay(path, tmp_path / "alone", overrides=(cut[1],)).reconstruction
    pooled = pd.read_parquet(tmp_path / "pool" / "reconstruction.parquet")
    pd.testing.assert_frame_equal(pooled, pd.read_parquet(tmp_path / "alone" /
                                                          "reconstruction.parquet"))
    assert len(pooled) == len(alone) and np.isfinite(alone.best_spin_rpm).all()
    for name in ("anomalies.json", "reconstruction.csv"):
        assert (tmp_path / "pool" / name).read_bytes().replace(b"pool", b"") == \
            (tmp_path / "alone" / name).read_bytes().replace(b"alone", b""), name


def test_an_error_during_detection_leaves_no_worker(passes, tmp_path):
    """The tables and the report are started in workers before the detectors run; when a
    detector raises, the replay raises it and every worker is killed and reaped (none left
    running or a zombie). In a fresh process, where the workers fork."""
    path = passes.sim("fix", "fixture") / "telemetry.mcap"
    body = f"""
        from pathlib import Path
        from sdanc_ground.ground import replay as r
        from tests.ground.helpers import children

        started = []
        def failing(view):
            started.append(len(children()))  # the tables' and the report's workers
            raise RuntimeError("detector failed")
        r.run_detectors = failing
        try:
            r.replay(Path({str(path)!r}), Path({str(tmp_path / "out")!r}))
        except RuntimeError as exc:
            assert str(exc) == "detector failed"
        else:
            raise AssertionError("the detector's error was lost")
        assert started == [2], started
        assert children() == [], children()
    """
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(body)], capture_output=True,
                          text=True, timeout=300, cwd=Path(__file__).resolve().parents[2])
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("fraction", [0.3, 0.6, 0.9])
def test_a_cut_recording_gives_a_result_or_a_one_line_error(passes, tmp_path, fraction):
    from click.testing import CliRunner

    from sdanc_ground.cli.main import cli

    src = passes.sim("fix", "fixture") / "telemetry.blf"
    from sdanc_ground.telemetry.stream import open_stream, write_stream

    write_stream(open_stream(passes.sims["fix"] / "telemetry.mcap").frames, src, "blf")
    data = src.read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[: int(len(data) * fraction)])
    out = CliRunner().invoke(cli, ["replay", str(cut), "--out", str(tmp_path / "r"), "--quiet"])
    assert out.exit_code in (0, 1, 3), out.output
    assert "Traceback" not in out.output
