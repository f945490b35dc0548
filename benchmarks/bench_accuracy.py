"""Dissipated power from the ground estimate against the plant's exact value (issue 13).

Simulates the ``dissipation-3w`` pass (60 rpm, 3 deg, controller on, no spin-down) at several
powers and axial-thrust errors, replays it, and prints per case the median relative error of
the window powers against the plant's truth at the window's middle, the median normalized error
(estimate - truth) / sigma, the RMS normalized error, and the largest nutation reached.
Target: every median relative error within 2 %, normalized-error RMS near 1.
Run: ``python benchmarks/bench_accuracy.py [--duration S]``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

CASES = [(0.5, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0), (4.0, 0.0), (2.0, 0.1), (2.0, -0.1),
         (3.0, 0.1)]
"""(power at 3 deg, W; axial thrust error of both thrusters)."""


def measure(power_w: float, thrust_error: float, duration_s: float, root: Path) -> dict:
    """One case: simulate, replay, compare the window powers with the plant's truth."""
    from sdanc_ground.ground.replay import replay
    from sdanc_ground.scenario import load_scenario
    from sdanc_ground.simulate import save_run, simulate

    name = f"p{power_w:g}-e{thrust_error:g}"
    sets = [f"dissipation.power_w={power_w}", f"duration_s={duration_s}",
            f"actuators.axial_thrust_error=[{thrust_error},{thrust_error}]"]
    save_run(simulate(load_scenario("dissipation-3w", sets)), root / name)
    result = replay(root / name / "telemetry.mcap", root / f"{name}-replay")
    truth = pd.read_csv(root / name / "truth.csv")
    win = result.view.analysis.dissipation
    mid = 0.5 * (win.t_start + win.t_end)
    true_p = np.interp(mid, truth.t, truth.dissipation_w)
    err = win.power_w - true_p
    z = err / win.sigma_w
    return {"power_w": power_w, "thrust_error": thrust_error, "windows": len(mid),
            "median_rel_err": float(np.median(err / true_p)),
            "max_abs_rel_err": float(np.max(np.abs(err / true_p))),
            "median_z": float(np.median(z)), "rms_z": float(np.sqrt(np.mean(z * z))),
            "max_nutation_deg": float(np.max(win.nutation_deg)),
            "thrust_level": win.thrust_level, "thrust_sigma": win.thrust_level_sigma}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=100.0)
    args = parser.parse_args()
    print(f"{'P W':>5} {'thr err':>7} {'win':>4} {'med rel':>8} {'max rel':>8} {'med z':>6} "
          f"{'rms z':>6} {'max nut':>7} {'thrust':>12}")
    with tempfile.TemporaryDirectory() as tmp:
        for p, e in CASES:
            m = measure(p, e, args.duration, Path(tmp))
            print(f"{p:5.1f} {e:7.2f} {m['windows']:4d} {m['median_rel_err']:8.4f} "
                  f"{m['max_abs_rel_err']:8.4f} {m['median_z']:6.2f} {m['rms_z']:6.2f} "
                  f"{m['max_nutation_deg']:7.1f} {m['thrust_level']:6.3f}+-{m['thrust_sigma']:.3f}",
                  flush=True)


if __name__ == "__main__":
    main()
