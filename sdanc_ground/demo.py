"""``make demo``: simulate the nominal spin-down and write its outputs under ``out/demo``."""

from __future__ import annotations

import sys
from pathlib import Path

from .scenario import load_scenario
from .simulate import save_run, simulate


def main(out_dir: Path = Path("out/demo")) -> int:
    scenario = load_scenario("nominal")
    print(f"simulating '{scenario.name}' ({scenario.duration_s:g} s) ...", file=sys.stderr)
    result = simulate(scenario)
    paths = save_run(result, out_dir, ("mcap", "blf"))
    final = result.truth.iloc[-1]
    print(f"final spin {final.spin_rpm:.3f} rpm, nutation {final.nutation_deg:.3f} deg")
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
