"""Decode a one-hour BLF (20 Hz control cycle, ~170k frames) into columns and the frame table.

Prints frames/s and CAN messages/s as ranges over several runs, wall and CPU (the machine is
shared: CPU time is the steadier figure), of ``open_stream`` (-> ``Recording.columns``), of it
plus the frame table (``columns_table``), of a whole process that imports and decodes the file
(wall, CPU, peak RSS), and the peak traced memory (tracemalloc) of the decode beside the size of
what it returns. Target (issue 11): >= 400k frames/s.
Run: ``python benchmarks/bench_decode_blf.py [--hours H] [--runs 3]``.
"""

from __future__ import annotations

import argparse
import random
import tempfile
import time
import tracemalloc
from pathlib import Path

from decode_timing import in_process, rate, whole_process

from sdanc_ground.telemetry.contract import on_grid
from sdanc_ground.telemetry.frames import (
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Housekeeping,
    SpinThrusterState,
    SunPulse,
)
from sdanc_ground.telemetry.stream import open_stream, write_stream
from sdanc_ground.telemetry.table import columns_table


def synthetic_frames(hours: float, seed: int = 7) -> list:
    """A plausible frame mix: per 50 ms cycle an accelerometer sample and housekeeping, a sun
    pulse per spin (60 rpm), axial commands now and then, clock correlation every minute."""
    rng = random.Random(seed)
    n = int(hours * 3600 * 20)
    sclk0, utc0 = 1_000_000, 624_736_800_000_000_000
    frames: list = []
    for k in range(n):
        s = sclk0 + 50 * k
        if k % 1200 == 0:
            frames.append(ClockCorrelation(s, utc0 + (s - sclk0) * 1_000_000))
        frames.append(AccSample(k % 256, s, (k * 37) % 1024, (k * 11) % 1024, True, True))
        if k % 20 == 3:
            frames.append(SunPulse(s * 1000 - 4321, 3210))
        if k % 4 == 1:
            frames.append(AxialCommand(s, 1 if k % 2 else -1, 40))
        if k % 6000 == 0:
            frames.append(SpinThrusterState(s, k % 12000 == 0))
        frames.append(on_grid(Housekeeping(
            s, 6.28 - k * 1e-6, -1e-4, 0.3 * rng.random(), -0.3 * rng.random(), 0.002,
            17.5, 2, k // 20, k // 20,
        )))
    return frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    runs = args.runs
    frames = synthetic_frames(args.hours)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "long.blf"
        t0 = time.perf_counter()
        write_stream(frames, path, "blf")
        t_write = time.perf_counter() - t0
        size = path.stat().st_size
        assert open_stream(path).frames == frames, "decode differs from the frames written"

        t_decode = in_process(lambda: open_stream(path), runs)
        t_table = in_process(lambda: columns_table(open_stream(path).columns), runs)
        whole = whole_process(str(path), len(frames), runs)

        tracemalloc.start()
        rec = open_stream(path)
        decoded_peak = tracemalloc.get_traced_memory()
        table = columns_table(rec.columns)
        table_mem = table.memory_usage(deep=True).sum()
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()

    n_frames = len(frames)
    n_msgs = n_frames + sum(1 for f in frames if isinstance(f, Housekeeping)) * 2 + sum(
        1 for f in frames if isinstance(f, ClockCorrelation)) + 1
    print(f"recording: {args.hours:g} h, {n_frames} frames, {n_msgs} CAN messages, "
          f"BLF {size / 1e6:.1f} MB (written in {t_write:.1f} s); {runs} runs each")
    print(rate("decode BLF -> columns:", n_frames, *t_decode)
          + f"  ({n_msgs / min(t_decode[1]):.0f} CAN messages/s CPU)")
    print(rate("decode BLF -> frame table:", n_frames, *t_table))
    print(rate("whole process open_stream:", n_frames, whole[0], whole[1])
          + f", peak RSS {min(whole[2]):.0f}..{max(whole[2]):.0f} MB")
    print(f"peak traced memory: decode {decoded_peak[1] / 1e6:.0f} MB (columns kept "
          f"{decoded_peak[0] / 1e6:.0f} MB), decode + table {peak / 1e6:.0f} MB "
          f"(table itself {table_mem / 1e6:.0f} MB, BLF file {size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
