"""The streamed run (``simulate_to``, block by block) equals the in-memory run written at once
(``save_run(simulate(...))``) byte for byte, in every format, and the block writers equal the
one-shot writers whatever the block boundaries."""

from __future__ import annotations

import hashlib

import pytest

from sdanc_ground.scenario import load_scenario
from sdanc_ground.simulate import run_blocks, save_run, simulate, simulate_to
from sdanc_ground.telemetry import contract
from sdanc_ground.telemetry.frames import AccSample, ClockCorrelation
from sdanc_ground.telemetry.stream import FORMATS, write_stream
from sdanc_ground.telemetry.stream_writer import open_frame_writer


def digests(out_dir) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(out_dir.iterdir())}


@pytest.fixture(scope="module")
def fixture_run():
    return simulate(load_scenario("fixture"))


def test_streamed_run_equals_the_run_written_at_once(tmp_path, fixture_run):
    sc = fixture_run.scenario
    whole = save_run(fixture_run, tmp_path / "whole", tuple(FORMATS))
    streamed = simulate_to(sc, tmp_path / "streamed", tuple(FORMATS), block_cycles=97)
    assert [p.name for p in streamed] == [p.name for p in whole]
    assert len(whole) == 3 + len(FORMATS)
    assert digests(tmp_path / "streamed") == digests(tmp_path / "whole")


def test_blocks_join_into_the_in_memory_run(fixture_run):
    blocks = list(run_blocks(fixture_run.scenario, block_cycles=150))
    assert [len(b.truth_rows) for b in blocks] == [150, 150, 101]
    assert [f for b in blocks for f in b.frames] == fixture_run.frames
    assert [r for b in blocks for r in b.onboard_rows] == fixture_run.onboard_rows


@pytest.mark.parametrize("fmt", FORMATS)
def test_frames_before_the_first_clock_correlation_wait_for_it(tmp_path, fixture_run, fmt):
    """Frames ahead of the stream's first correlation are timed by it, even blocks ahead."""
    frames = [f for f in fixture_run.frames if type(f) is not ClockCorrelation]
    corr = next(f for f in fixture_run.frames if type(f) is ClockCorrelation)
    frames.insert(len(frames) // 2, ClockCorrelation(corr.sclk_ms, corr.utc_ns + 5_000_000_000))
    (tmp_path / "whole").mkdir()
    (tmp_path / "blocks").mkdir()
    name = f"run.{fmt}"  # the TRC header names the file
    write_stream(frames, tmp_path / "whole" / name, fmt, {"k": "v"})
    writer = open_frame_writer(tmp_path / "blocks" / name, fmt, {"k": "v"})
    for i in range(0, len(frames), 211):
        writer.write(frames[i:i + 211])
    writer.close()
    whole = (tmp_path / "whole" / name).read_bytes()
    assert (tmp_path / "blocks" / name).read_bytes() == whole


def test_receive_clock_without_any_correlation_times_by_the_sclk():
    frames = [AccSample(i, 1000 + 10 * i, 0, 0, True, True) for i in range(5)]
    clock = contract.ReceiveClock(latency_ns=7, edge_ms=False)
    assert clock.push(frames[:3]) == ([], [])
    assert clock.push(frames[3:]) == ([], [])
    timed, times = clock.flush()
    assert timed == frames
    assert times == [(1000 + 10 * i) * 1_000_000 + 7 for i in range(5)]


def test_a_run_that_fails_midway_closes_its_files_and_restores_the_collector(tmp_path):
    import gc

    class Stop(Exception):
        pass

    def progress(fraction: float) -> None:
        if fraction > 0.5:
            raise Stop

    assert gc.isenabled()
    with pytest.raises(Stop):
        simulate_to(load_scenario("fixture"), tmp_path, ("blf", "asc"), progress,
                    block_cycles=50)
    assert gc.isenabled()
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "onboard.csv", "scenario.toml", "telemetry.asc", "telemetry.blf", "telemetry.mcap",
        "truth.csv"]
    lines = (tmp_path / "truth.csv").read_text().splitlines()
    assert 50 < len(lines) < 401  # the blocks written before the failure, no more
