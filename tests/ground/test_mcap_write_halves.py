"""reconstruction.mcap written in two halves (the second by a forked worker, copied in) is the
file written in one, byte for byte, whatever the input's layout: inputs rewritten with the mcap
library (small chunks, chunks out of time order, attachments between chunks, no message
indexes) or edited record by record (messages outside chunks among chunked ones)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType

import sdanc_ground.ground.products.reconstruction_mcap as rm
from sdanc_ground.ground.events import Anomaly
from sdanc_ground.telemetry.stream import open_stream
from tests.hostile import mcap_build as mb

from .recording_edits import rewrite_mcap

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def nominal(passes):
    passes.sim("nominal", "nominal")
    result = passes.replay("nominal")
    t_end = float(result.reconstruction["t"].iloc[-1])
    # anomalies all along the pass (before it, inside, after it): the ground messages of the
    # anomaly channel fall on both sides of the cut
    anomalies = [Anomaly("telemetry_gap", "warning", float(t), float(t) + 2.0, f"event {i}")
                 for i, t in enumerate(np.linspace(-3.0, t_end + 3.0, 23))]
    return passes.sims["nominal"] / "telemetry.mcap", result.reconstruction, anomalies


def _chunks_swapped(src: Path, dst: Path) -> Path:
    """The second half of the chunks (each with its MessageIndex records) moved before the
    first (no summary: the file is rebuilt record by record): the chunk at the cut starts long
    before the chunks written ahead of it."""
    head, units, tail = [], [], []
    for op, body in mb.data_section(src):
        if op == mb.OP_CHUNK:
            units.append([(op, body)])
        elif op == mb.OP_MESSAGE_INDEX:
            units[-1].append((op, body))
        else:
            (tail if units else head).append((op, body))
    units = units[len(units) // 2:] + units[:len(units) // 2]
    dst.write_bytes(mb.assemble(head + [r for unit in units for r in unit] + tail))
    return dst


def _unchunk_some(src: Path, dst: Path) -> Path:
    """Every third chunk of an uncompressed-chunk file replaced by its messages, written
    outside chunks (no summary: the file is rebuilt record by record)."""
    recs, k = [], 0
    for op, body in mb.data_section(src):
        if op == mb.OP_MESSAGE_INDEX:
            continue
        if op == mb.OP_CHUNK:
            k += 1
            if k % 3 == 0:
                _, inner = mb.chunk_records(body)
                recs.extend(mb.records(inner))
                continue
        recs.append((op, body))
    dst.write_bytes(mb.assemble(recs))
    return dst


def _layouts(src: Path, tmp: Path) -> dict[str, Path]:
    source = mb.read_source(src)
    plain = tmp / "plain.mcap"
    mb.write_with_library(source, plain, chunk_size=4096, compression=CompressionType.NONE)
    unindexed = tmp / "unindexed.mcap"
    mb.write_with_library(source, unindexed, chunk_size=4096, index_types=IndexType.NONE)
    return {
        "as simulated": src,
        "small chunks": rewrite_mcap(src, tmp / "small.mcap", lambda m: m, chunk_size=4096),
        "chunks out of time order": _chunks_swapped(plain, tmp / "swapped.mcap"),
        "no message indexes": unindexed,
        "messages outside chunks": _unchunk_some(plain, tmp / "unchunked.mcap"),
    }


def _write(src: Path, out: Path, rec, anomalies, split: int | None) -> bytes:
    out.mkdir()
    recording = open_stream(src)
    path = rm.write_reconstruction_mcap(out, rec=rec, anomalies=anomalies, recording=recording,
                                        metadata=dict(recording.metadata), input_path=src,
                                        split_min_chunks=split)
    return path.read_bytes()


@pytest.fixture
def workers(monkeypatch):
    """The second halves' jobs, to tell whether a worker wrote them."""
    jobs = []

    def recorded(*args, **kwargs):
        job = beside(*args, **kwargs)
        jobs.append(job)
        return job

    beside = rm.beside
    monkeypatch.setattr(rm, "beside", recorded)
    return jobs


def test_the_halves_make_the_file_written_in_one(nominal, tmp_path, workers):
    src, rec, anomalies = nominal
    for name, path in _layouts(src, tmp_path).items():
        whole = _write(path, tmp_path / f"{name} whole", rec, anomalies, None)
        halves = _write(path, tmp_path / f"{name} halves", rec, anomalies, 2)
        assert halves == whole, name
        assert workers[-1] is not None and workers[-1].ran_in_worker, name
        with open(tmp_path / f"{name} halves" / rm.FILE_NAME, "rb") as f:
            summary = make_reader(f).get_summary()
        assert len(summary.chunk_indexes) >= 2, name
    assert len(workers) == 5


def test_no_worker_below_the_chunk_count(nominal, tmp_path, workers):
    src, rec, anomalies = nominal
    with open(src, "rb") as f:
        chunks = len(make_reader(f).get_summary().chunk_indexes)
    whole = _write(src, tmp_path / "whole", rec, anomalies, None)
    assert _write(src, tmp_path / "above", rec, anomalies, chunks + 1) == whole
    assert workers == []


def test_a_failed_worker_s_half_is_written_here(nominal, tmp_path, workers, monkeypatch):
    src, rec, anomalies = nominal
    path = _layouts(src, tmp_path)["small chunks"]
    whole = _write(path, tmp_path / "whole", rec, anomalies, None)
    here, second_half = os.getpid(), rm._second_half

    def failing_in_the_worker(*args):
        if os.getpid() != here:
            raise OSError("the worker's disk is full")
        return second_half(*args)

    monkeypatch.setattr(rm, "_second_half", failing_in_the_worker)
    assert _write(path, tmp_path / "halves", rec, anomalies, 2) == whole
    assert not workers[-1].ran_in_worker
