"""End-to-end replay of long passes (1, 6 and 24 h by default) in MCAP and BLF.

For each duration the recording is made once by ``sdanc-ground simulate nominal`` (the nominal
spin-down, then a coast), as MCAP and BLF, and each is replayed by ``sdanc-ground replay`` in a
fresh process, so the wall time includes the imports (as a user runs it) and the peak RSS
(the child's ru_maxrss from ``wait4``) is the replay's own. A second, in-process run
gives the share of each stage (``ReplayResult.timings``: decoding, estimation = the SDANC rerun,
smoothing, detection, report = the write stage, split by product); ``--no-stages`` skips it.
CPU time is the child's user + system time (``wait4``): on a shared, loaded machine it moves far
less than the wall time.
Targets (issue 11): 1 h <= 3 s; 6 h <= 12 s with peak RSS <= 500 MB; 24 h completes <= 1 GB.
Run: ``python benchmarks/bench_replay.py [--hours 1 6 24] [--keep DIR] [--no-stages]``.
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

FORMATS = ("mcap", "blf")
STAGES_CHILD = """
import json, sys
from pathlib import Path
from sdanc_ground.ground.replay import replay
r = replay(Path(sys.argv[1]), Path(sys.argv[2]))
print(json.dumps({"timings": r.timings, "write": r.write_seconds,
                  "frames": r.recording.report.frames_kept,
                  "cycles": len(r.reconstruction)}))
"""


def _run(cmd: list[str]) -> tuple[float, float, str, float]:
    """Wall seconds, the child's own peak RSS (MB, from wait4), stdout and CPU seconds (user +
    system, from wait4) of one fresh process."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as out:
        child = subprocess.Popen(cmd, stdout=out, stderr=subprocess.DEVNULL, text=True)
        _, status, usage = os.wait4(child.pid, 0)
        child.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - t0
        if child.returncode != 0:
            raise subprocess.CalledProcessError(child.returncode, cmd)
        out.seek(0)
        return wall, usage.ru_maxrss / 1024, out.read(), usage.ru_utime + usage.ru_stime


def _cli() -> list[str]:
    return [sys.executable, "-c", "from sdanc_ground.cli.main import run; run()"]


def bench(hours: float, root: Path, stages: bool) -> None:
    run_dir = root / f"{hours:g}h"
    if not all((run_dir / f"telemetry.{fmt}").exists() for fmt in FORMATS):  # else reused
        wall, rss, _, _ = _run([*_cli(), "simulate", "nominal", "--out", str(run_dir),
                                "--quiet", "--set", f"duration_s={3600.0 * hours}",
                                "--formats", ",".join(FORMATS)])
        print(f"{hours:g} h: simulate {wall:.1f} s, peak RSS {rss:.0f} MB")
    for fmt in FORMATS:
        path = run_dir / f"telemetry.{fmt}"
        wall, rss, _, cpu = _run([*_cli(), "replay", str(path), "--out",
                                  str(run_dir / f"out-{fmt}"), "--quiet"])
        figures = (f"{hours:g} h {fmt}: replay {wall:.2f} s whole process, CPU {cpu:.2f} s, "
                   f"peak RSS {rss:.0f} MB ({path.stat().st_size / 1e6:.0f} MB file)")
        if not stages:
            print(figures, flush=True)
            continue
        _, _, stdout, _ = _run([sys.executable, "-c", STAGES_CHILD, str(path),
                                str(run_dir / f"stages-{fmt}")])
        m = json.loads(stdout.strip().splitlines()[-1])
        total = sum(m["timings"].values())
        shares = ", ".join(f"{k} {v:.2f} s ({v / total * 100:.0f}%)"
                           for k, v in m["timings"].items())
        shares += "\n  write stage: " + ", ".join(
            f"{k} {v:.2f} s ({v / total * 100:.0f}%)" for k, v in m["write"].items())
        print(f"{figures}: {m['frames']} frames, {m['cycles']} cycles\n  {shares}", flush=True)


def machine_speed() -> str:
    """How fast this machine runs plain Python now (figures from two machines compare only
    through it): seconds of a 10-million-step loop, and the load average."""
    t0 = time.perf_counter()
    total = 0
    for i in range(10_000_000):
        total += i
    return (f"machine: a 10M-step Python loop takes {time.perf_counter() - t0:.2f} s; "
            f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--hours", type=float, nargs="+", default=[1.0, 6.0, 24.0])
    parser.add_argument("--keep", type=Path, help="keep the recordings here (reused if present)")
    parser.add_argument("--no-stages", dest="stages", action="store_false",
                        help="skip the second, in-process run that splits the time by stage")
    args = parser.parse_args()
    print(machine_speed(), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        for hours in sorted(args.hours):
            bench(hours, root, args.stages)


if __name__ == "__main__":
    main()
