"""Dissipated power from the ground estimate against the plant's exact value (issue 13).

Simulates the ``dissipation-3w`` pass (60 rpm, 3 deg, controller on, no spin-down) at several
powers and axial-thrust errors, replays it, and prints per case the median relative error of
the window powers against the plant's truth averaged over the window (the estimate is lambda
times the window's mean theta^2: at 25 deg the power doubles in 10 s, and its value at the
window's middle would read 2 % under that mean), the median normalized error
(estimate - truth) / sigma, the RMS normalized error, and the largest nutation reached.
Target: every median relative error within 2 %, normalized-error RMS near 1.
``--large-angle``: the 4 W pass run until the nutation passes 58 deg (``DURATION_S``), 5 s
windows, one line per window (the unstable pass's large angles).
Run: ``python benchmarks/bench_accuracy.py [--duration S] [--large-angle]``.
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
DURATION_S = 121.0
"""The large-angle pass: at 4 W the nutation reaches 38 deg by the last window (the pass's last
5 s are the smoother's end transient) and 58 deg at the end; at 123.5 s it passes 90 deg and
the plant's energy-sink model leaves its domain."""


def window_truth(t_start: np.ndarray, t_end: np.ndarray, truth: pd.DataFrame) -> np.ndarray:
    """The plant's dissipated power averaged over each window [t_start, t_end], W."""
    t, p = truth.t.to_numpy(), truth.dissipation_w.to_numpy()
    return np.array([p[(t >= a) & (t <= b)].mean() for a, b in zip(t_start, t_end, strict=True)])


def replay_case(power_w: float, thrust_error: float, duration_s: float, root: Path,
                overrides: tuple[str, ...] = ()):
    """Simulate and replay one case: (its dissipation windows, the window-mean truth, W)."""
    from sdanc_ground.ground.replay import replay
    from sdanc_ground.scenario import load_scenario
    from sdanc_ground.simulate import save_run, simulate

    name = f"p{power_w:g}-e{thrust_error:g}"
    sets = [f"dissipation.power_w={power_w}", f"duration_s={duration_s}",
            f"actuators.axial_thrust_error=[{thrust_error},{thrust_error}]"]
    save_run(simulate(load_scenario("dissipation-3w", sets)), root / name)
    result = replay(root / name / "telemetry.mcap", root / f"{name}-replay",
                    overrides=overrides)
    win = result.view.analysis.dissipation
    return win, window_truth(win.t_start, win.t_end, pd.read_csv(root / name / "truth.csv"))


def measure(power_w: float, thrust_error: float, duration_s: float, root: Path) -> dict:
    """One case: simulate, replay, compare the window powers with the plant's truth."""
    win, true_p = replay_case(power_w, thrust_error, duration_s, root)
    err = win.power_w - true_p
    z = err / win.sigma_w
    return {"power_w": power_w, "thrust_error": thrust_error, "windows": len(true_p),
            "median_rel_err": float(np.median(err / true_p)),
            "max_abs_rel_err": float(np.max(np.abs(err / true_p))),
            "median_z": float(np.median(z)), "rms_z": float(np.sqrt(np.mean(z * z))),
            "max_nutation_deg": float(np.max(win.nutation_deg)),
            "thrust_level": win.thrust_level, "thrust_sigma": win.thrust_level_sigma}


def large_angle(root: Path) -> None:
    """The 4 W pass to 58 deg in 5 s windows: power, truth, relative and normalized error."""
    win, true_p = replay_case(4.0, 0.0, DURATION_S, root,
                              ("detectors.dissipation.coast_window_s=5",))
    print(f"{'t s':>11} {'nut deg':>7} {'P W':>8} {'true W':>8} {'rel':>7} {'z':>6}")
    for a, b, nut, p, s, tp in zip(win.t_start, win.t_end, win.nutation_deg, win.power_w,
                                   win.sigma_w, true_p, strict=True):
        print(f"{a:5.1f}-{b:5.1f} {nut:7.1f} {p:8.2f} {tp:8.2f} {p / tp - 1:+7.4f} "
              f"{(p - tp) / s:+6.2f}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=100.0)
    parser.add_argument("--large-angle", action="store_true")
    args = parser.parse_args()
    if args.large_angle:
        with tempfile.TemporaryDirectory() as tmp:
            large_angle(Path(tmp))
        return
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
