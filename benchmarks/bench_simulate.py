"""``sdanc-ground simulate nominal`` as a user runs it: whole-process wall time, peak RSS, stages.

Run: ``.venv/bin/python benchmarks/bench_simulate.py`` (900 s of flight) or ``--hours 6`` (the
scenario's duration_s set to that many hours). Prints figures; asserts nothing. Each figure is the
range over ``--repeat`` runs: on a shared 2-core machine the spread is the honest answer.

1. Whole process: the installed ``sdanc-ground`` script in a child process (imports, simulation,
   truth/onboard CSV, telemetry.mcap); wall clock and the child's own peak RSS (``wait4``).
2. Stages: one more child runs the same command with the plant, the onboard SDANC and the writers
   timed by wrappers (about 0.3 us a call, so the shares are a little pessimistic for the loop):
   imports, plant, sdanc, the rest of the loop (frames and table rows, ``simulate.py``), CSV
   writing, telemetry encoding and writing.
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

STAGES_CHILD = r"""
import sys, time, json
t0 = time.perf_counter()
import sdanc_ground.cli.main as main
t_import = time.perf_counter() - t0
from sdanc_ground import simulate as sim
from sdanc_ground.plant.plant import Plant
from sdanc_ground.sdanc.controller import Sdanc
import pandas as pd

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
timed(pd.DataFrame, "to_csv", "csv")
timed(sim, "write_stream", "telemetry files")
loop = [0.0]
run = sim.simulate
def simulate(*a, **k):
    t = time.perf_counter()
    try:
        return run(*a, **k)
    finally:
        loop[0] += time.perf_counter() - t
sim.simulate = simulate
import sdanc_ground.cli.simulate_cmd as cmd
cmd.simulate = simulate
t1 = time.perf_counter()
try:
    main.cli(sys.argv[1:], standalone_mode=False)
except SystemExit:
    pass
total = time.perf_counter() - t1
stages = {"imports": t_import, **spent}
stages["loop rest (frames, rows)"] = loop[0] - spent["plant"] - spent["sdanc"]
stages["other (scenario, cli)"] = total - loop[0] - spent["csv"] - spent["telemetry files"]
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=None, help="flight time, h (default 900 s)")
    ap.add_argument("--repeat", type=int, default=3, help="whole-process runs")
    ap.add_argument("--numba", action="store_true", help="also the compiled kernel's load cost")
    args = ap.parse_args()
    sets = [] if args.hours is None else ["--set", f"duration_s={args.hours * 3600.0:g}"]
    flight = 900.0 if args.hours is None else args.hours * 3600.0
    with tempfile.TemporaryDirectory(prefix="bench_simulate_") as tmp:
        command = [str(CLI), "simulate", "nominal", *sets, "--out", tmp, "--quiet"]
        walls, rss, cpu = [], [], []
        for _ in range(args.repeat):
            w, r, _, c = run_child(command)
            walls.append(w)
            rss.append(r)
            cpu.append(c)
        sizes = {p.name: p.stat().st_size / 1e6 for p in Path(tmp).iterdir()}
        print(f"simulate nominal, {flight:g} s of flight, whole process ({args.repeat} runs):")
        speed = f"{flight / max(walls):.0f}-{flight / min(walls):.0f}"
        print(f"  wall {span(walls)} s = {speed} x real time (CPU {span(cpu)} s); "
              f"peak RSS {span(rss, '.0f')} MB")
        if args.hours is None:
            print(f"  Basilisk bare hub: {BASILISK_S[0]}-{BASILISK_S[1]} s; ratio "
                  f"{min(walls) / BASILISK_S[1]:.2f}-{max(walls) / BASILISK_S[0]:.2f} "
                  "(target <= 0.5, stretch 0.25)")
        print("  files: " + ", ".join(f"{n} {s:.1f} MB" for n, s in sorted(sizes.items())))
        _, _, out, _ = run_child([sys.executable, "-c", STAGES_CHILD, "simulate", "nominal", *sets,
                               "--out", tmp, "--quiet"])
    stages = json.loads(out.strip().splitlines()[-1])
    total = sum(stages.values())
    print(f"  stages (one instrumented run, {total:.2f} s):")
    for name, s in stages.items():
        print(f"    {name:<26} {s:6.2f} s  {100.0 * s / total:4.0f} %")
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
