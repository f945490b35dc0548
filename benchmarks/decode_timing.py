"""Timing helpers of the decode benchmarks: in-process ranges (wall and CPU) and whole-process
runs (a fresh interpreter: imports included, the child's own CPU time and peak RSS)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable

DECODE_CHILD = """
import sys
from sdanc_ground.telemetry.stream import open_stream
rec = open_stream(sys.argv[1])
assert len(rec.columns) == int(sys.argv[2])
"""


def in_process(fn: Callable[[], object], runs: int) -> tuple[list[float], list[float]]:
    """(wall seconds, CPU seconds) of ``runs`` calls of ``fn``."""
    walls, cpus = [], []
    for _ in range(runs):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return walls, cpus


def whole_process(path: str, frames: int, runs: int) -> tuple[list[float], list[float],
                                                               list[float]]:
    """(wall s, CPU s, peak RSS MB) of ``runs`` fresh processes that ``open_stream`` the file."""
    walls, cpus, rss = [], [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        child = subprocess.Popen([sys.executable, "-c", DECODE_CHILD, path, str(frames)])
        _, status, usage = os.wait4(child.pid, 0)
        walls.append(time.perf_counter() - t0)
        if os.waitstatus_to_exitcode(status) != 0:
            raise RuntimeError(f"decode of {path} failed in the child")
        cpus.append(usage.ru_utime + usage.ru_stime)
        rss.append(usage.ru_maxrss / 1024)
    return walls, cpus, rss


def rate(label: str, n: int, seconds: list[float], cpu: list[float] | None = None) -> str:
    """One line: frames/s over the range of runs (wall, and CPU when given)."""
    text = (f"{label:34s} {n / max(seconds):9.0f} .. {n / min(seconds):9.0f} frames/s wall "
            f"({min(seconds):.2f}..{max(seconds):.2f} s)")
    if cpu is not None:
        text += f", {n / max(cpu):9.0f} .. {n / min(cpu):9.0f} frames/s CPU"
    return text
