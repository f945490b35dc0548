"""``sdanc-ground simulate nominal`` as a user runs it: whole-process wall time, CPU, peak RSS.

Run: ``.venv/bin/python benchmarks/bench_simulate.py`` (900 s, 1 h and 6 h of flight; ``--day``
adds 24 h, a few minutes; ``--hours H`` runs that duration alone). Prints figures; asserts
nothing. The 900 s figure is the range over ``--repeat`` runs: on a shared 2-core machine the
spread is the honest answer.

1. Whole process: the installed ``sdanc-ground`` script in a child process (imports, simulation,
   truth/onboard CSV and telemetry.mcap streamed to disk block by block); wall clock, the child's
   CPU (user + system) and its own peak RSS (``wait4``). Targets (issue 11): 900 s <= 0.5 x
   Basilisk's bare hub (stretch 0.25); 24 h with peak RSS <= 500 MB.
2. Stages (900 s): one more child runs the same command with the plant, the onboard SDANC and
   the writers timed by wrappers (about 0.3 us a call, so the shares are a little pessimistic
   for the loop): imports, plant, sdanc, the rest of the loop (frames and rows,
   ``simulate.py``), CSV writing, telemetry encoding and writing.
3. ``--numba``: the compiled kernel's cost a process: import, and first call with the on-disk
   cache cold (compile) and warm (load).
Reference: Basilisk's bare rigid hub over the same 900 s at a 10 ms step, 3.0-3.5 s (issue 11).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = Path(sys.executable).with_name("sdanc-ground")
BASILISK_S = (3.0, 3.5)
DEFAULT_HOURS = (0.25, 1.0, 6.0)
"""Flight durations run by default, h (900 s, 1 h, 6 h); ``--day`` adds 24 h."""

STAGES_CHILD = r"""
import sys, time, json
t0 = time.perf_counter()
import sdanc_ground.cli.main as main
t_import = time.perf_counter() - t0
from sdanc_ground import simulate as sim
from sdanc_ground.plant.plant import Plant
from sdanc_ground.sdanc.controller import Sdanc
from sdanc_ground.telemetry.mcap_writer import McapWriter
from sdanc_ground.telemetry.can_formats import CanLogWriter

spent = {"plant": 0.0, "sdanc": 0.0, "csv": 0.0, "telemetry files": 0.0}

def timed(owner, name, stage):
    fn = getattr(owner, name)
    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            spent[stage] += time.perf_counter() - t
    setattr(owner, name, wrapper)

for name in ("advance", "accelerometer_counts", "truth", "pop_sun_pulses"):
    timed(Plant, name, "plant")
timed(Sdanc, "step", "sdanc")
timed(sim.CsvRows, "write", "csv")
for cls in (McapWriter, CanLogWriter):
    timed(cls, "write", "telemetry files")
    timed(cls, "close", "telemetry files")
loop = [0.0]
run = sim.simulate_to
def simulate_to(*a, **k):
    t = time.perf_counter()
    try:
        return run(*a, **k)
    finally:
        loop[0] += time.perf_counter() - t
sim.simulate_to = simulate_to
t1 = time.perf_counter()
try:
    main.cli(sys.argv[1:], standalone_mode=False)
except SystemExit:
    pass
total = time.perf_counter() - t1
stages = {"imports": t_import, **spent}
stages["loop rest (frames, rows)"] = (loop[0] - spent["plant"] - spent["sdanc"] - spent["csv"]
                                      - spent["telemetry files"])
stages["other (scenario, cli)"] = total - loop[0]
print(json.dumps(stages))
"""

NUMBA_CHILD = r"""
import time
t0 = time.perf_counter()
from sdanc_ground.plant import kernel_jit
from sdanc_ground.plant.dynamics import RhsTerms, rhs_coefficients
from sdanc_ground.params import PlantParams
import numpy as np
t1 = time.perf_counter()
z = (0.0, 0.0, 0.0)
c = rhs_coefficients(RhsTerms(PlantParams().inertia, 0.0, z, (z, z), (0.0, 0.0, 1.0), (0.0, 0.0)))
kernel_jit.sink_gain(c, 0.1, 0.1, 6.0)
kernel_jit.rk4_scan(c, (1.0, 0.0, 0.0, 0.0, 0.2), (0.1, 0.1, 6.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                    0.0, 0.05, 5, (0.0, 0.0, 0.0, 0.0, 0.0), np.empty((10, 2)))
print(f"{t1 - t0:.2f} {time.perf_counter() - t1:.2f}")
"""


def run_child(argv: list[str]) -> tuple[float, float, str, float]:
    """(wall s, peak RSS MB, stdout, CPU s user + system) of one child process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, cwd=ROOT,
                            text=True)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{argv[0]} failed with exit code {proc.returncode}")
    return wall, usage.ru_maxrss / 1024.0, out, usage.ru_utime + usage.ru_stime


def span(values: list[float], fmt: str = ".2f") -> str:
    return f"{min(values):{fmt}}-{max(values):{fmt}}" if len(values) > 1 else f"{values[0]:{fmt}}"


def whole_process(hours: float, repeat: int) -> None:
    """Print the whole-process figures of ``simulate nominal`` over ``hours`` of flight."""
    flight = hours * 3600.0
    with tempfile.TemporaryDirectory(prefix="bench_simulate_") as tmp:
        command = [str(CLI), "simulate", "nominal", "--set", f"duration_s={flight:g}",
                   "--out", tmp, "--quiet"]
        walls, rss, cpu = [], [], []
        for _ in range(repeat):
            w, r, _, c = run_child(command)
            walls.append(w)
            rss.append(r)
            cpu.append(c)
        sizes = {p.name: p.stat().st_size / 1e6 for p in Path(tmp).iterdir()}
    runs = f"{repeat} runs" if repeat > 1 else "1 run"
    print(f"simulate nominal, {flight:g} s of flight, whole process ({runs}):")
    speed = f"{flight / max(walls):.0f}-{flight / min(walls):.0f}"
    print(f"  wall {span(walls)} s = {speed} x real time (CPU {span(cpu)} s); "
          f"peak RSS {span(rss, '.0f')} MB")
    if flight == 900.0:
        print(f"  Basilisk bare hub: {BASILISK_S[0]}-{BASILISK_S[1]} s; ratio of wall "
              f"{min(walls) / BASILISK_S[1]:.2f}-{max(walls) / BASILISK_S[0]:.2f}, of CPU "
              f"{min(cpu) / BASILISK_S[1]:.2f}-{max(cpu) / BASILISK_S[0]:.2f} "
              "(target <= 0.5, stretch 0.25)")
    print("  files: " + ", ".join(f"{n} {s:.1f} MB" for n, s in sorted(sizes.items())))


def stages() -> None:
    """Print the share of each stage of one instrumented 900 s run."""
    with tempfile.TemporaryDirectory(prefix="bench_simulate_") as tmp:
        _, _, out, _ = run_child([sys.executable, "-c", STAGES_CHILD, "simulate", "nominal",
                                  "--out", tmp, "--quiet"])
    shares = json.loads(out.strip().splitlines()[-1])
    total = sum(shares.values())
    print(f"  stages (one instrumented 900 s run, {total:.2f} s):")
    for name, s in shares.items():
        print(f"    {name:<26} {s:6.2f} s  {100.0 * s / total:4.0f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=None,
                    help="run this flight time alone, h (default 900 s, 1 h and 6 h)")
    ap.add_argument("--day", action="store_true", help="also 24 h of flight (a few minutes)")
    ap.add_argument("--repeat", type=int, default=3, help="whole-process runs of 900 s")
    ap.add_argument("--numba", action="store_true", help="also the compiled kernel's load cost")
    args = ap.parse_args()
    hours = (args.hours,) if args.hours is not None else DEFAULT_HOURS + ((24.0,) * args.day)
    for h in hours:
        whole_process(h, args.repeat if h == 0.25 else 1)
        if h == 0.25:
            stages()
    if args.numba:
        cache = ROOT / "sdanc_ground" / "plant" / "__pycache__"
        for f in cache.glob("kernel.*.nb*"):
            f.unlink()
        cold = run_child([sys.executable, "-c", NUMBA_CHILD])[2].split()
        warm = run_child([sys.executable, "-c", NUMBA_CHILD])[2].split()
        print(f"  numba kernel: import {cold[0]}-{warm[0]} s; first call cold (compile) "
              f"{cold[1]} s, warm (cache) {warm[1]} s")


if __name__ == "__main__":
    main()
