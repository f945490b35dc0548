"""End-to-end replay of a one-hour pass (20 Hz cycle, about 170k frames) in MCAP and BLF.

Simulates a one-hour pass once (the nominal spin-down, then an hour's coast at 1 rpm), writes it
as MCAP and BLF, and replays each in a fresh process so that peak memory (ru_maxrss) is the
replay's own. Prints wall seconds, peak RSS and the share of each stage (decoding, estimation =
the SDANC rerun, smoothing = the ground best estimate, detection, report).
Targets (issue 5): under 5 s and under 500 MB on this 2-core machine.
Run: ``python benchmarks/bench_replay.py [--hours H]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = """
import json, resource, sys, time
from pathlib import Path
t0 = time.perf_counter()
from sdanc_ground.ground.replay import replay
t_import = time.perf_counter() - t0
t0 = time.perf_counter()
r = replay(Path(sys.argv[1]), Path(sys.argv[2]))
wall = time.perf_counter() - t0
print(json.dumps({"wall": wall, "import": t_import, "timings": r.timings,
                  "frames": r.recording.report.frames_kept, "cycles": len(r.reconstruction),
                  "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--hours", type=float, default=1.0)
    args = parser.parse_args()
    from sdanc_ground.scenario import load_scenario
    from sdanc_ground.simulate import simulate
    from sdanc_ground.telemetry.stream import write_stream

    duration = 3600.0 * args.hours
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        t0 = time.perf_counter()
        result = simulate(load_scenario("nominal", [f"duration_s={duration}"]))
        print(f"simulated {duration:g} s ({len(result.frames)} frames) in "
              f"{time.perf_counter() - t0:.1f} s")
        meta = {"scenario": result.scenario.to_toml(), "scenario_name": "nominal"}
        for fmt in ("mcap", "blf"):
            path = tmp_path / f"pass.{fmt}"
            write_stream(result.frames, path, fmt, meta)
            params = tmp_path / "scenario.toml"
            params.write_text(result.scenario.to_toml())
            out = subprocess.run(
                [sys.executable, "-c", CHILD, str(path), str(tmp_path / f"out-{fmt}")],
                check=True, capture_output=True, text=True)
            m = json.loads(out.stdout.strip().splitlines()[-1])
            total = sum(m["timings"].values())
            shares = ", ".join(f"{k} {v:.2f} s ({v / total * 100:.0f}%)"
                               for k, v in m["timings"].items())
            print(f"{fmt}: {m['frames']} frames, {m['cycles']} cycles: replay {m['wall']:.2f} s "
                  f"(+{m['import']:.2f} s imports), peak RSS {m['maxrss_mb']:.0f} MB")
            print(f"  {shares}")


if __name__ == "__main__":
    main()
