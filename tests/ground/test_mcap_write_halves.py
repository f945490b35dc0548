"""reconstruction.mcap written in two halves (the second by a forked worker, copied in) is the
file written in one, byte for byte, whatever the input's layout: inputs rewritten with the mcap
library (small chunks, no message indexes) or edited record by record (chunks out of time
order; messages outside chunks among chunked ones, with attachments about the cut)."""

from __future__ import annotations

import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.records import Attachment
from mcap.writer import CompressionType, IndexType

from sdanc_ground.ground.events import Anomaly
from tests.hostile import mcap_build as mb

from .recording_edits import rewrite_mcap

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]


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


def _attachment(name: str, log_time: int) -> tuple[int, bytes]:
    """An Attachment record (opcode, body), laid out by the mcap library."""
    builder = RecordBuilder()
    Attachment(log_time=log_time, create_time=0, name=name, media_type="text/plain",
               data=name.encode()).write(builder)
    record = builder.end()
    return record[0], record[9:]


def _unchunk_some(src: Path, dst: Path) -> Path:
    """Every third chunk of an uncompressed-chunk file replaced by its messages, written
    outside chunks, and attachments just before and after the middle chunk (no summary: the
    file is rebuilt record by record)."""
    recs, k = [], 0
    middle = sum(op == mb.OP_CHUNK for op, _ in mb.data_section(src)) // 2
    for op, body in mb.data_section(src):
        if op == mb.OP_MESSAGE_INDEX:
            continue
        if op == mb.OP_CHUNK:
            k += 1
            if k == middle:
                recs.append(_attachment("before the middle chunk", 1))
            if k == middle + 2:
                recs.append(_attachment("after the middle chunk", 2))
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


_WRITE = """
    import os, pickle, sys
    from pathlib import Path
    import pandas as pd
    import sdanc_ground.ground.products.reconstruction_mcap as rm
    from sdanc_ground.telemetry.stream import open_stream

    tmp = Path(sys.argv[1])
    rec = pd.read_parquet(tmp / "rec.parquet")
    anomalies = pickle.loads((tmp / "anomalies.pkl").read_bytes())
    jobs, beside = [], rm.beside

    def recorded(*args, **kwargs):
        jobs.append(beside(*args, **kwargs))
        return jobs[-1]

    rm.beside = recorded

    def write(src, out, split):
        out.mkdir()
        recording = open_stream(src)
        return rm.write_reconstruction_mcap(
            out, rec=rec, anomalies=anomalies, recording=recording,
            metadata=dict(recording.metadata), input_path=src, split_min_chunks=split
        ).read_bytes()
"""


def _run_fresh(tmp: Path, rec, anomalies, body: str) -> None:
    """``body`` after ``_WRITE`` in a fresh single-threaded interpreter (forking is refused in
    a process with threads, as the suite's has after the Dask tests); it must exit 0."""
    rec.to_parquet(tmp / "rec.parquet")
    (tmp / "anomalies.pkl").write_bytes(pickle.dumps(anomalies))
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(_WRITE) + textwrap.dedent(body),
                           str(tmp)], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stderr


def test_the_halves_make_the_file_written_in_one(nominal, tmp_path):
    src, rec, anomalies = nominal
    layouts = _layouts(src, tmp_path)
    (tmp_path / "layouts.pkl").write_bytes(pickle.dumps(layouts))
    _run_fresh(tmp_path, rec, anomalies, """
        from mcap.reader import make_reader
        for name, path in pickle.loads((tmp / "layouts.pkl").read_bytes()).items():
            whole = write(path, tmp / f"{name} whole", None)
            halves = write(path, tmp / f"{name} halves", 2)
            assert halves == whole, name
            assert jobs[-1] is not None and jobs[-1].ran_in_worker, name
            with open(tmp / f"{name} halves" / rm.FILE_NAME, "rb") as f:
                assert len(make_reader(f).get_summary().chunk_indexes) >= 2, name
        assert len(jobs) == 5
        src = pickle.loads((tmp / "layouts.pkl").read_bytes())["small chunks"]
        rec, anomalies = rec.iloc[:0], []  # no cycle, no event: no ground message at all
        assert write(src, tmp / "empty halves", 2) == write(src, tmp / "empty whole", None)
    """)


def test_no_worker_below_the_chunk_count(nominal, tmp_path):
    src, rec, anomalies = nominal
    with open(src, "rb") as f:
        chunks = len(make_reader(f).get_summary().chunk_indexes)
    _run_fresh(tmp_path, rec, anomalies, f"""
        src = Path({str(src)!r})
        assert write(src, tmp / "above", {chunks + 1}) == write(src, tmp / "whole", None)
        assert jobs == []
    """)


def test_a_failed_worker_s_half_is_written_here(nominal, tmp_path):
    src, rec, anomalies = nominal
    path = _layouts(src, tmp_path)["small chunks"]
    _run_fresh(tmp_path, rec, anomalies, f"""
        path = Path({str(path)!r})
        whole = write(path, tmp / "whole", None)
        here, second_half = os.getpid(), rm._second_half

        def failing_in_the_worker(*args):
            if os.getpid() != here:
                raise OSError("the worker's disk is full")
            return second_half(*args)

        rm._second_half = failing_in_the_worker
        assert write(path, tmp / "halves", 2) == whole
        assert jobs[-1] is not None and not jobs[-1].ran_in_worker
    """)
