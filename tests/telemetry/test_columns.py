"""The columnar decode: columns and frame objects agree both ways, the view builds frames block
by block, and every reader's columns are the frames it reports (golden and damaged fixtures)."""

from __future__ import annotations

import random

import numpy as np
import pytest

from fixtures.regenerate import DAMAGED, GOLDEN
from sdanc_ground.telemetry import columns as columns_mod
from sdanc_ground.telemetry.columns import FrameView, columns_from_frames
from sdanc_ground.telemetry.frames import (
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Housekeeping,
    SpinThrusterState,
    SunPulse,
)
from sdanc_ground.telemetry.recording import Recording
from sdanc_ground.telemetry.report import DecodeReport
from sdanc_ground.telemetry.stream import FORMATS, open_stream
from sdanc_ground.telemetry.table import columns_table, frames_table


def mixed_frames(n: int, seed: int = 3) -> list:
    rng = random.Random(seed)
    makers = [
        lambda i: AccSample(i % 256, 50 * i, rng.randrange(1024), rng.randrange(1024),
                            rng.random() < 0.9, True),
        lambda i: SunPulse(50_000 * i + rng.randrange(1000), 400 + i % 64),
        lambda i: AxialCommand(50 * i, rng.choice((1, -1)), 40),
        lambda i: SpinThrusterState(50 * i, bool(i % 2)),
        lambda i: Housekeeping(50 * i, rng.random(), -1e-4, 0.1, -0.1, 0.002, 17.5, 2, i, i),
        lambda i: ClockCorrelation(50 * i, 1_765_000_000_000_000_000 + i),
    ]
    return [rng.choice(makers)(i) for i in range(n)]


def test_columns_round_trip_to_the_same_frames(monkeypatch) -> None:
    frames = mixed_frames(2000)
    monkeypatch.setattr(columns_mod, "VIEW_BLOCK", 77)  # many blocks, kinds split across them
    cols = columns_from_frames(frames, list(range(len(frames))))
    assert list(cols.view()) == frames
    assert list(cols.view()) == frames  # the view walks again
    assert [type(f) for f in cols.view()] == [type(f) for f in frames]
    assert all(type(f.sclk_ms) is int for f in cols.view() if hasattr(f, "sclk_ms"))
    assert cols.log_times_ns.tolist() == list(range(len(frames)))
    assert sum(cols.counts().values()) == len(frames)
    acc = [f for f in frames if type(f) is AccSample]
    assert cols.fields["acc_sample"]["acc1"].tolist() == [f.acc1 for f in acc]
    assert cols.fields["acc_sample"]["healthy1"].dtype == np.bool_


def test_recording_of_columns_builds_frames_only_when_asked() -> None:
    frames = mixed_frames(300)
    rec = Recording.of_columns(columns_from_frames(frames), DecodeReport("x", "mcap"))
    assert isinstance(rec.view(), FrameView)
    assert rec._frames is None
    assert rec.frames == frames
    assert rec.view() is rec.frames  # once built, kept
    assert rec.log_times_ns is None


def test_columns_table_is_the_frames_table() -> None:
    frames = mixed_frames(500)
    by_frames = frames_table(frames)
    assert columns_table(columns_from_frames(frames)).equals(by_frames)
    assert by_frames.loc[by_frames.kind == "sun_pulse", "sclk_ms"].tolist() == [
        f.edge_us // 1000 for f in frames if type(f) is SunPulse]


@pytest.mark.parametrize("fmt", FORMATS)
def test_readers_columns_are_their_frames(fmt) -> None:
    rec = open_stream(GOLDEN / f"run.{fmt}")
    frames = list(rec.view())
    again = columns_from_frames(frames, rec.log_times_ns)
    assert np.array_equal(rec.columns.kinds, again.kinds)
    for kind, cols in rec.columns.fields.items():
        for name, col in cols.items():
            assert col.dtype == again.fields[kind][name].dtype
            assert np.array_equal(col, again.fields[kind][name]), (fmt, kind, name)
    assert rec.report.frames_by_kind == rec.columns.counts()


@pytest.mark.parametrize("path", sorted(DAMAGED.glob("*.mcap")), ids=lambda p: p.name)
def test_damaged_mcap_columns_are_the_frames_kept(path) -> None:
    rec = open_stream(path)
    assert len(rec.columns) == len(rec.log_times_ns) == rec.report.frames_kept
    assert columns_table(rec.columns).equals(frames_table(rec.frames))


def test_mcap_from_columns_equals_mcap_from_frames(tmp_path) -> None:
    """``McapWriter.write_columns`` writes the file ``write`` writes of the same frames, byte for
    byte (the reconstruction of a CAN input is written from columns)."""
    from sdanc_ground.telemetry.mcap_writer import McapWriter
    from sdanc_ground.telemetry.stream import open_stream
    from telemetry_schemas import dbc_text

    rec = open_stream(GOLDEN / "run.blf")
    times = rec.columns.log_times_ns
    assert times is not None
    a, b = tmp_path / "frames.mcap", tmp_path / "columns.mcap"
    by_frames = McapWriter(a, metadata={}, dbc_text=dbc_text())
    by_frames.write(rec.frames, times.tolist())
    by_frames.close()
    by_columns = McapWriter(b, metadata={}, dbc_text=dbc_text())
    by_columns.write_columns(rec.columns)
    by_columns.close()
    assert a.read_bytes() == b.read_bytes()
