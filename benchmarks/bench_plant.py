"""Plant benchmark: wall time of a 900 s spin-down, and the accuracy of the chosen step.

Run: ``.venv/bin/python benchmarks/bench_plant.py`` (add ``--study`` for the step-size table of
``sdanc_ground/plant/integrator.py``). Prints figures; asserts nothing about time.

The run: 60 rpm and 3 deg nutation, spin-down thrusters on down to 20 rpm, one 40 ms axial pulse
every second (the thruster that opposes the body transverse momentum at that instant), energy sink
on (0.02 W at 3 deg), sun sensor and accelerometers read every 50 ms control cycle as the
simulator does.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sdanc_ground.params import DEG, RPM, PlantParams  # noqa: E402
from sdanc_ground.plant import Plant, StepPolicy  # noqa: E402
from sdanc_ground.plant.initial import (  # noqa: E402
    attitude_with_momentum_on_z,
    dissipation_lambda,
    initial_omega,
    sun_direction,
)

BASILISK_S = (3.0, 3.5)
"""Basilisk integrating a bare rigid hub over 900 s at a 10 ms step, whole process (issue 11)."""
CYCLE_S = 0.05


def spin_down_run(policy: StepPolicy | None = None, duration_s: float = 900.0):
    """The benchmark run; returns (wall s, steps, final truth, max nutation deg, pulses)."""
    params = PlantParams()
    ine = params.inertia
    w0 = initial_omega(ine, 60 * RPM, 3 * DEG, 0.0)
    plant = Plant(
        params, w0, attitude_with_momentum_on_z(ine, w0),
        dissipation_lambda=dissipation_lambda(0.02, 3 * DEG),
        sun_direction=sun_direction(20 * DEG, 40 * DEG), eclipse_exit_s=0.0,
        step_policy=policy,
    )
    n_cycles = int(round(duration_s / CYCLE_S))
    per_second = int(round(1.0 / CYCLE_S))
    steps = 0
    max_nut = 0.0
    pulses = 0
    t0 = time.perf_counter()
    for k in range(n_cycles):
        plant.accelerometer_counts()
        pulses += len(plant.pop_sun_pulses())
        truth = plant.truth()
        max_nut = max(max_nut, truth.nutation_rad)
        wy = truth.omega[1]
        axial = (-1 if wy > 0.0 else 1) if k % per_second == 0 else 0
        plant.advance(CYCLE_S, axial_thruster=axial, axial_on_s=0.04 if axial else 0.0,
                      spin_on=truth.omega[2] > 20 * RPM)
        steps += len(plant.last_step_times()) - 1
    wall = time.perf_counter() - t0
    return wall, steps, plant.truth(), math.degrees(max_nut), pulses


# --- accuracy: torque-free 60 rpm / 3 deg against DOP853 ---------------------------------------


def _reference(ine, w0, q0, t_end):
    iv = np.array([ine.ix, ine.iy, ine.iz])

    def f(t, y):
        w, q = y[:3], y[3:]
        wd = np.cross(iv * w, w) / iv
        qd = 0.5 * np.array([
            -q[1] * w[0] - q[2] * w[1] - q[3] * w[2],
            q[0] * w[0] + q[2] * w[2] - q[3] * w[1],
            q[0] * w[1] + q[3] * w[0] - q[1] * w[2],
            q[0] * w[2] + q[1] * w[1] - q[2] * w[0],
        ])
        return np.concatenate([wd, qd])

    return solve_ivp(f, (0.0, t_end), np.array([*w0, *q0]), method="DOP853", rtol=1e-12,
                     atol=1e-14, dense_output=True)


def _body_azimuth(q, s):
    w, x, y, z = q / np.linalg.norm(q)
    bx = (1 - 2 * (y * y + z * z)) * s[0] + 2 * (x * y + w * z) * s[1] + 2 * (x * z - w * y) * s[2]
    by = 2 * (x * y - w * z) * s[0] + (1 - 2 * (x * x + z * z)) * s[1] + 2 * (y * z + w * x) * s[2]
    return math.atan2(by, bx)


def accuracy(theta_step: float, duration_s: float = 120.0, ref=None):
    """Errors of the plant at ``theta_step`` against DOP853 (torque-free, 60 rpm, 3 deg)."""
    params = PlantParams()
    ine = params.inertia
    w0 = initial_omega(ine, 60 * RPM, 3 * DEG, 0.3)
    q0 = attitude_with_momentum_on_z(ine, w0)
    s = sun_direction(20 * DEG, 40 * DEG)
    plant = Plant(params, w0, q0, sun_direction=s, step_policy=StepPolicy(theta_step))
    ref = ref or _reference(ine, w0, q0, duration_s)
    h0, e0 = plant.truth().momentum_nms, plant.truth().energy_j
    w_err = att_err = h_drift = t_drift = 0.0
    pulses = []
    t0 = time.perf_counter()
    for _ in range(int(round(duration_s / CYCLE_S))):
        plant.advance(CYCLE_S)
        tr = plant.truth()
        pulses.extend(plant.pop_sun_pulses())
        yr = ref.sol(tr.t)
        w_err = max(w_err, float(np.abs(np.array(tr.omega) - yr[:3]).max()))
        qr = yr[3:] / np.linalg.norm(yr[3:])
        # angle of q_ref* q: 2 asin |vector part| (well conditioned near 0)
        qa = np.array(tr.q)
        vec = qr[0] * qa[1:] - qa[0] * qr[1:] - np.cross(qr[1:], qa[1:])
        att_err = max(att_err, 2.0 * math.asin(min(1.0, float(np.linalg.norm(vec)))))
        h_drift = max(h_drift, abs(tr.momentum_nms / h0 - 1.0))
        t_drift = max(t_drift, abs(tr.energy_j / e0 - 1.0))
    wall = time.perf_counter() - t0
    width = 10.0 * DEG

    def g(t, b):
        return (_body_azimuth(ref.sol(t)[3:], s) - b + math.pi) % (2 * math.pi) - math.pi

    edge_err = 0.0
    for lead, dur in pulses:
        for t_edge, b in ((lead, width), (lead + dur, 0.0)):
            t_ref = brentq(g, t_edge - 0.005, t_edge + 0.005, args=(b,), xtol=1e-14)
            edge_err = max(edge_err, abs(t_ref - t_edge))
    return {
        "theta_step": theta_step, "h_60rpm_ms": 1e3 * theta_step / (60 * RPM),
        "omega_err": w_err, "att_err": att_err, "h_drift": h_drift, "t_drift": t_drift,
        "edge_err": edge_err, "wall_s": wall, "pulses": len(pulses),
    }, ref


def _print_accuracy(row):
    print(
        f"  theta_step {row['theta_step']:.4f} rad (h = {row['h_60rpm_ms']:.1f} ms at 60 rpm): "
        f"max|omega - DOP853| {row['omega_err']:.2e} rad/s, attitude {row['att_err']:.2e} rad, "
        f"|H| drift {row['h_drift']:.1e}, T drift {row['t_drift']:.1e}, "
        f"sun edges {row['edge_err']:.1e} s ({row['pulses']} pulses)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", action="store_true", help="also print the step-size study table")
    args = ap.parse_args()

    print("plant benchmark: 900 s, 60 -> 20 rpm spin-down, 40 ms axial pulse every 1 s, "
          "sink 0.02 W at 3 deg, sensors read every 50 ms")
    wall, steps, final, max_nut, pulses = spin_down_run()
    print(f"  default step policy {StepPolicy()}:")
    print(f"  wall {wall:.2f} s = {900.0 / wall:.0f} x real time; {steps} RK4 steps "
          f"({1e6 * wall / steps:.1f} us/step incl. sensors); final spin "
          f"{final.omega[2] / RPM:.2f} rpm, max nutation {max_nut:.2f} deg, {pulses} sun pulses")
    import subprocess

    code = ("import time; t = time.perf_counter(); import sdanc_ground.plant; "
            "print(time.perf_counter() - t)")
    imp = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               cwd=Path(__file__).resolve().parents[1], check=True).stdout)
    print(f"  import of sdanc_ground.plant in a fresh interpreter: {imp:.2f} s")
    fixed = StepPolicy(theta_step_rad=1e9, h_max_s=0.01)
    wall_f, steps_f, *_ = spin_down_run(fixed)
    print(f"  fixed 10 ms RK4 (Basilisk's step, {steps_f} steps): wall {wall_f:.2f} s = "
          f"{900.0 / wall_f:.0f} x real time")
    print(f"  reference: Basilisk (C++ core), bare rigid hub, 900 s at 10 ms RK4: "
          f"{BASILISK_S[0]}-{BASILISK_S[1]} s, whole process on this 2-core machine "
          "(issue 11's figure, not measured here)")

    print("accuracy of the default step (torque-free 60 rpm, 3 deg, 120 s, vs DOP853 rtol 1e-12):")
    row, ref = accuracy(StepPolicy().theta_step_rad)
    _print_accuracy(row)
    if args.study:
        print("step-size study:")
        for th in (0.2, 0.126, 0.063, 0.0315, 0.0157):
            _print_accuracy(accuracy(th, ref=ref)[0])


if __name__ == "__main__":
    main()
