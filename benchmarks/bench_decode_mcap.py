"""MCAP codec throughput: write then decode a one-hour 20 Hz recording (~170k frames).

Prints frames/s as ranges over several runs, wall and CPU (the machine is shared: CPU time is
the steadier figure), for ``write_mcap``; ``read_mcap`` (file -> ``Recording.columns``);
``open_stream`` (columns + the sequence checks); + ``columns_table`` (the pandas frame table);
building the compatibility ``Recording.frames``; a whole process that imports and
``open_stream``s the file (wall, CPU, peak RSS); the library baseline (mcap ``iter_messages`` +
one ``json.loads`` per message); and the reader's memory: peak traced allocation during the read
minus what the decoded columns keep, for a short and the full recording (the difference is the
chunk-at-a-time working set and must not grow with the recording length).
Target (issue 11): >= 400k frames/s into the columnar table.

    .venv/bin/python benchmarks/bench_decode_mcap.py [--minutes 60] [--runs 3]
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

from decode_timing import in_process, rate, whole_process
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
from sdanc_ground.telemetry.stream import open_stream
from sdanc_ground.telemetry.table import columns_table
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
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    runs = args.runs
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        frames = one_run(args.minutes)
        n = len(frames)
        t0 = time.perf_counter()
        write_mcap(path, frames, metadata={"scenario_name": "bench"}, dbc_text=dbc_text())
        t_write = time.perf_counter() - t0
        size = path.stat().st_size
        rec = read_mcap(path)  # warm caches (schema files)
        assert rec.frames == frames and not rec.report.issues, "decode differs from the frames"
        del frames, rec
        gc.collect()

        t_read = in_process(lambda: read_mcap(path), runs)
        t_open = in_process(lambda: open_stream(path), runs)
        t_table = in_process(lambda: columns_table(read_mcap(path).columns), runs)
        t_frames = in_process(lambda: read_mcap(path).frames, runs)
        whole = whole_process(str(path), n, runs)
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

    print(f"recording: {args.minutes:g} min, {n} frames, {size / 1e6:.1f} MB on disk; "
          f"{runs} runs each")
    print(f"write_mcap:                        {n / t_write:9.0f} frames/s  ({t_write:.2f} s)")
    print(rate("read_mcap -> columns:", n, *t_read))
    print(rate("open_stream (+ sequence checks):", n, *t_open))
    print(rate("read_mcap -> frame table:", n, *t_table))
    print(rate("read_mcap -> Recording.frames:", n, *t_frames))
    print(rate("whole process open_stream:", n, whole[0], whole[1])
          + f", peak RSS {min(whole[2]):.0f}..{max(whole[2]):.0f} MB")
    print(f"library iter_messages + json.loads per message: {baseline:10.0f} messages/s")
    for label, (peak, held) in (("1/8 length", mem_short), ("full length", mem_full)):
        print(
            f"read memory, {label:11s}: peak {peak:7.1f} MB traced, columns {held:7.1f} MB, "
            f"working set beyond them {peak - held:6.1f} MB"
        )
    print(f"process peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3:.0f} MB")


if __name__ == "__main__":
    main()
