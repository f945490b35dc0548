"""``make demo``: simulate the nominal spin-down, replay its recording, print the report's path.

Writes the simulator's outputs under ``out/demo/pass`` (truth.csv, onboard.csv, scenario.toml,
telemetry.mcap and telemetry.blf) and the replay's under ``out/demo/replay``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from .cli.listing import aligned
from .ground.replay import replay
from .scenario import load_scenario
from .simulate import save_run, simulate


def main(root: Path = Path("out/demo")) -> int:
    scenario = load_scenario("nominal")
    spin = scenario.section("initial")["spin_rpm"]
    print(f"simulating {scenario.name!r}: {spin:g} rpm spin-down,"
          f" {scenario.duration_s:g} s of flight ...", file=sys.stderr)
    t0 = time.perf_counter()
    paths = save_run(simulate(scenario), root / "pass", ("mcap", "blf"))
    print(f"  {time.perf_counter() - t0:.1f} s; recording: {paths[3]}", file=sys.stderr)
    print("replaying the recording ...", file=sys.stderr)
    t0 = time.perf_counter()
    result = replay(paths[3], root / "replay")
    print(f"  {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    for line in aligned(result.summary):
        print(line)
    print(f"report: {result.report_path.resolve()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
