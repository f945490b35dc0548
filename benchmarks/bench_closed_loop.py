"""The closed-loop nominal spin-down (plant + sensors + onboard SDANC + frames): wall time.

Prints wall seconds and times real time for ``simulate(load_scenario("nominal"))`` (900 s of
flight at the 50 ms control cycle), best of three, and the share of the onboard controller.
Reference (issue 11): Basilisk's bare rigid hub over the same 900 s at a 10 ms step, 3.0-3.5 s
whole process on this 2-core machine (``bench_simulate.py`` gives the whole-process figures).
Run: ``python benchmarks/bench_closed_loop.py``.
"""

from __future__ import annotations

import time

from sdanc_ground.scenario import load_scenario
from sdanc_ground.sdanc.controller import Sdanc
from sdanc_ground.simulate import simulate

BASILISK_BARE_HUB_S = (3.0, 3.5)
"""Basilisk integrating a bare rigid hub over 900 s at a 10 ms step, whole process (issue 11)."""


def main() -> None:
    scenario = load_scenario("nominal")
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        result = simulate(scenario)
        best = min(best, time.perf_counter() - t0)
    # the controller alone, fed the inputs of the same run
    from sdanc_ground.ground.cycles import assemble
    from sdanc_ground.telemetry.columns import columns_from_frames

    cycles = assemble(columns_from_frames(result.frames),
                      scenario.controller_params().acc_counter_bits)
    inputs = list(cycles.inputs())
    ctrl = Sdanc(scenario.controller_params())
    t0 = time.perf_counter()
    for inp in inputs:
        ctrl.step(inp)
    ctrl_s = time.perf_counter() - t0
    flight = scenario.duration_s
    print(f"closed loop, nominal spin-down: {flight:g} s of flight, {len(inputs)} cycles, "
          f"{len(result.frames)} frames")
    print(f"  wall {best:.2f} s (best of 3) = {flight / best:.0f} x real time")
    print(f"  of which the onboard SDANC: {ctrl_s:.2f} s ({ctrl_s / len(inputs) * 1e6:.1f} us "
          "per cycle)")
    print(f"  reference: Basilisk bare rigid hub, 900 s at 10 ms RK4: "
          f"{BASILISK_BARE_HUB_S[0]}-{BASILISK_BARE_HUB_S[1]} s whole process on this 2-core "
          "machine (issue 11)")
    final = result.truth.iloc[-1]
    print(f"  final spin {final.spin_rpm:.4f} rpm, nutation {final.nutation_deg:.3f} deg")


if __name__ == "__main__":
    main()
