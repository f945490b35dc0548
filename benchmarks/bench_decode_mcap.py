"""MCAP codec throughput: write then decode a one-hour 20 Hz recording (~170k frames).

Prints frames/s for ``write_mcap``, for ``read_mcap`` (file -> Recording.frames) and for
``read_mcap`` + ``frames_table`` (file -> the pandas frame table),
the library baseline (mcap ``iter_messages`` + one ``json.loads`` per message) for comparison,
and the reader's memory: peak traced allocation during the read minus what the decoded table
itself keeps, for a short and the full recording (the difference is the chunk-at-a-time working
set and must not grow with the recording length), and the process peak RSS.

    .venv/bin/python benchmarks/bench_decode_mcap.py [--minutes 60]
"""

from __future__ import annotations

import argparse
import gc
import json
import resource
import tempfile
import time
import tracemalloc
from pathlib import Path

from mcap.reader import make_reader

from sdanc_ground.telemetry.contract import on_grid
from sdanc_ground.telemetry.frames import (
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Housekeeping,
    SpinThrusterState,
    SunPulse,
)
from sdanc_ground.telemetry.mcap_reader import read_mcap
from sdanc_ground.telemetry.mcap_writer import write_mcap
from sdanc_ground.telemetry.table import frames_table
from telemetry_schemas import dbc_text

CYCLE_MS = 50
UTC0 = 1_765_000_000_000_000_000


def one_run(minutes: float) -> list:
    """Frames like a real run: acc_sample + housekeeping every 50 ms, a sun pulse every 0.4 s
    (150 rpm), an axial command every 0.2 s while controlling, spin thruster changes, a clock
    correlation every minute. Values on the DBC grids."""
    cycles = int(minutes * 60_000 / CYCLE_MS)
    frames: list = []
    spin = 15.70796
    for i in range(cycles):
        t = 10_000 + CYCLE_MS * i
        if i % 1200 == 0:
            frames.append(ClockCorrelation(t, UTC0 + i * CYCLE_MS * 1_000_000))
        frames.append(AccSample(i % 256, t, (53 * i) % 1024, (71 * i) % 1024, True, True))
        spin = spin - 1e-5 if spin > 1 else spin
        frames.append(
            on_grid(
                Housekeeping(
                    t,
                    spin,
                    -0.0002125 + 5e-7 * (i % 11),
                    0.01 * ((i % 40) - 20) / 20,
                    -0.002 + 1e-5 * (i % 13),
                    0.000512,
                    5.0,
                    2,
                    (2 * i) % 65536,
                    (i // 8) % 65536,
                )
            )
        )
        if i % 8 == 3:
            frames.append(SunPulse(t * 1000 + 17 + (i % 997), 420 + i % 64))
        if i % 4 == 1:
            frames.append(AxialCommand(t + 5, 1 if i % 8 == 1 else -1, 40 + i % 30))
        if i % 6000 == 100:
            frames.append(SpinThrusterState(t, (i // 6000) % 2 == 0))
    return frames


def library_baseline(path: Path) -> float:
    t0 = time.perf_counter()
    n = 0
    with open(path, "rb") as f:
        for _, _, message in make_reader(f).iter_messages(log_time_order=False):
            json.loads(message.data)
            n += 1
    return n / (time.perf_counter() - t0)


def read_memory(path: Path) -> tuple[float, float]:
    """(peak traced MB during read_mcap, MB still held by the decoded Recording)."""
    read_mcap(path)
    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    rec = read_mcap(path)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del rec
    return (peak - base) / 1e6, (current - base) / 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        frames = one_run(args.minutes)
        n = len(frames)
        t0 = time.perf_counter()
        write_mcap(path, frames, metadata={"scenario_name": "bench"}, dbc_text=dbc_text())
        t_write = time.perf_counter() - t0
        size = path.stat().st_size
        del frames
        gc.collect()

        read_mcap(path)  # warm caches (schema files)
        t_read, t_table = [], []
        for _ in range(3):
            t0 = time.perf_counter()
            rec = read_mcap(path)
            t_read.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            table = frames_table(rec.frames)
            t_table.append(time.perf_counter() - t0)
            assert len(rec.frames) == n == len(table) and not rec.report.issues
            del rec, table
            gc.collect()
        baseline = library_baseline(path)

        short = Path(tmp) / "short.mcap"
        write_mcap(
            short,
            one_run(args.minutes / 8),
            metadata={"scenario_name": "bench"},
            dbc_text=dbc_text(),
        )
        mem_short = read_memory(short)
        mem_full = read_memory(path)

    print(f"recording: {args.minutes:g} min, {n} frames, {size / 1e6:.1f} MB on disk")
    print(f"write_mcap:               {n / t_write:10.0f} frames/s  ({t_write:.2f} s)")
    best = min(t_read)
    print(f"read_mcap -> frames:      {n / best:10.0f} frames/s  ({best:.2f} s, best of 3)")
    both = min(r + t for r, t in zip(t_read, t_table, strict=True))
    print(
        f"read_mcap -> frame table: {n / both:10.0f} frames/s  ({both:.2f} s, of which "
        f"frames_table {min(t_table):.2f} s)"
    )
    print(f"library iter_messages + json.loads per message: {baseline:10.0f} messages/s")
    for label, (peak, held) in (("1/8 length", mem_short), ("full length", mem_full)):
        print(
            f"read memory, {label:11s}: peak {peak:7.1f} MB traced, table {held:7.1f} MB, "
            f"working set beyond the table {peak - held:6.1f} MB"
        )
    print(f"process peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3:.0f} MB")


if __name__ == "__main__":
    main()
