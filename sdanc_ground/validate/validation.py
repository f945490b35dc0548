"""The validation runs: the paper's closed-loop cases, run once, and rows 4-9 derived from them.

Each row runs what the claim is about (an analytic formula, a short open-loop estimator run, or
a closed-loop simulation of a built-in scenario), measures the same quantity, and passes or fails
against the paper's value with a stated tolerance. ``write_figures`` draws figures like the
paper's Figs. 4-10 from the same runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..parallel import fork_pool
from ..params import ControllerParams
from ..scenario import load_scenario
from ..simulate import SimulationResult, simulate
from .estimators import estimator_rows
from .figures import paper_figures
from .rows import Row


@dataclass(frozen=True)
class GridCase:
    """One run of the convergence grid: initial nutation (deg) and spin-estimate error (rpm)."""

    nutation_deg: float
    error_rpm: float


GRID_SPIN_RPM = 40.0
"""True spin of the convergence grid (Fig. 4-5's), rpm."""
GRID_DURATION_S = 60.0
"""Length of each grid run: the paper's convergence window, s."""


def _grid_run(case: GridCase) -> tuple[GridCase, float, float, float, float]:
    """Run one grid case; returns (case, initial and final nutation deg, spin error %, rate err)."""
    sc = load_scenario("paper-fig4-5", [
        f"initial.nutation_deg={case.nutation_deg}",
        f"controller.initial_spin_rpm={GRID_SPIN_RPM + case.error_rpm}",
        f"duration_s={GRID_DURATION_S}",
    ])
    run = simulate(sc)
    truth, onboard = run.truth, run.onboard
    tail = truth.t > GRID_DURATION_S - 10.0
    spin_err = float(np.max(np.abs(onboard.spin_rpm_hat[tail] - truth.spin_rpm[tail])
                            / truth.spin_rpm[tail])) * 100.0
    rate_err = _tracking_error(truth[tail], onboard[tail])
    return (case, float(truth.nutation_deg.iloc[0]), float(truth.nutation_deg.iloc[-1]),
            spin_err, rate_err)


def _tracking_error(truth: pd.DataFrame, onboard: pd.DataFrame) -> float:
    """RMS of the omega_x estimation error over the RMS of omega_x (dimensionless)."""
    err = onboard.omega_x_hat.to_numpy() - truth.omega_x.to_numpy()
    ref = float(np.sqrt(np.mean(truth.omega_x.to_numpy() ** 2))) or 1.0
    return float(np.sqrt(np.mean(err**2))) / ref


def _nutation_trend(truth: pd.DataFrame) -> tuple[float, float, float]:
    """Nutation at the start, at the end, and its least-squares slope (deg/s) over the run."""
    nut = truth.nutation_deg.to_numpy()
    slope = float(np.polyfit(truth.t.to_numpy(), nut, 1)[0])
    return float(nut[0]), float(nut[-1]), slope


class Validation:
    """Runs the paper's cases once and derives every row (and the figures) from them."""

    def __init__(self, workers: int = 2, progress: Callable[[str], None] | None = None) -> None:
        self.workers = workers
        self.progress = progress or (lambda _msg: None)
        self.runs: dict[str, SimulationResult] = {}
        self.grid: list[tuple[GridCase, float, float, float, float]] = []

    def run(self, name: str) -> SimulationResult:
        if name not in self.runs:
            self.progress(f"simulating {name}")
            self.runs[name] = simulate(load_scenario(name))
        return self.runs[name]

    # --- rows ------------------------------------------------------------------------------
    def rows(self) -> list[Row]:
        rows = estimator_rows(ControllerParams())
        rows.append(self.row_fig45())
        rows.extend(self.rows_nominal())
        rows.append(self.row_dissipation())
        rows.append(self.row_resolution())
        rows.append(self.row_grid())
        return rows

    def row_fig45(self) -> Row:
        run = self.run("paper-fig4-5")
        truth, onboard = run.truth, run.onboard
        late = truth.t > 20.0
        spin_err = float(np.max(np.abs(onboard.spin_rpm_hat[late] - truth.spin_rpm[late])
                                / truth.spin_rpm[late])) * 100.0
        n0, n1, _ = _nutation_trend(truth)
        track = _tracking_error(truth[late], onboard[late])
        ok = spin_err < 1.0 and n1 < n0 and track < 0.2
        return Row(4, "Figs. 4-5: from 30 deg nutation and a 10 rpm spin-estimate error the "
                   "estimators converge, nutation falls, spin estimate better than 1%",
                   "converges; spin error < 1%",
                   f"spin error {spin_err:.2f}% after 20 s; nutation {n0:.1f} -> {n1:.1f} deg; "
                   f"omega_x tracking error {track * 100:.1f}% rms", ok)

    def rows_nominal(self) -> list[Row]:
        run = self.run("nominal")
        truth = run.truth
        on = run.onboard.spin_thrusters_on.to_numpy()
        stop = int(np.flatnonzero(on)[-1]) + 1 if on.any() else len(on) - 1
        final = float(truth.spin_rpm.iloc[min(stop, len(truth) - 1)])
        err = (final - 1.0) / 1.0 * 100.0
        wt = float(np.hypot(truth.omega_x.iloc[-1], truth.omega_y.iloc[-1]))
        tail = truth.t > truth.t.iloc[-1] - 60.0
        wt_max = float(np.max(np.hypot(truth.omega_x[tail], truth.omega_y[tail])))
        return [
            Row(5, "The nominal spin-down (70 -> 1 rpm) ends at 1 rpm within 2%", "1 rpm +- 2%",
                f"{final:.4f} rpm ({err:+.2f}%)", abs(err) <= 2.0 and bool(on.any())
                and not on[-1]),
            Row(6, "The transverse rate is below 2 mrad/s at the end of the nominal run",
                "< 2 mrad/s", f"{wt * 1e3:.2f} mrad/s at the end (max {wt_max * 1e3:.2f} over "
                "the last 60 s)", wt_max < 2e-3),
        ]

    def row_dissipation(self) -> Row:
        stable, unstable = self.run("paper-fig8-9"), self.run("paper-fig10")
        s0, s1, _ = _nutation_trend(stable.truth)
        u0, u1, uslope = _nutation_trend(unstable.truth)
        track = _tracking_error(unstable.truth[unstable.truth.t > 20.0],
                                unstable.onboard[unstable.onboard.t > 20.0])
        ok = s1 < s0 and u1 > u0 and uslope > 0 and track < 0.2
        return Row(7, "2.5 W at 3 deg from 60 rpm is stable; 2.8 W is unstable while the "
                   "estimate tracks", "2.5 W stable, 2.8 W unstable",
                   f"2.5 W: {s0:.2f} -> {s1:.2f} deg; 2.8 W: {u0:.2f} -> {u1:.2f} deg, "
                   f"omega_x tracking error {track * 100:.1f}% rms", ok)

    def row_resolution(self) -> Row:
        """Largest change of either accumulator over any 30 s at 1 rpm and 2 deg nutation.

        The paper's figure is the nutation signal alone (its eq. 7 analysis); the 12 mrad
        misalignment adds a steady drift -m omega_z^2 r_y on top, reported beside it.
        """
        def worst_change(misalignment_mrad: float) -> int:
            sc = load_scenario("torque-free", [
                "initial.spin_rpm=1.0", "initial.nutation_deg=2.0", "duration_s=150",
                f"sensors.acc_misalignment_mrad={misalignment_mrad}"])
            run = simulate(sc)
            frames = [f for f in run.frames if f.KIND == "acc_sample"]
            period = 1 << sc.plant_params().accelerometers.counter_bits
            window = int(round(30.0 / sc.controller_params().cycle_s))
            worst = 0
            for name in ("acc1", "acc2"):
                raw = np.array([getattr(f, name) for f in frames])
                d = np.mod(np.diff(raw) + period // 2, period) - period // 2
                cont = np.concatenate(([0], np.cumsum(d)))
                worst = max(worst, int(np.abs(cont[window:] - cont[:-window]).max()))
            return worst

        nutation_only, with_drift = worst_change(0.0), worst_change(12.0)
        return Row(8, "At 1 rpm and 2 deg nutation the accelerometer output changes by no more "
                   "than about 5 bits in 30 s", "<= ~5 bits",
                   f"{nutation_only} bits from the nutation (largest change over any 30 s, "
                   f"either accelerometer); {with_drift} bits with the 12 mrad misalignment drift",
                   nutation_only <= 5)

    def row_grid(self) -> Row:
        cases = [GridCase(n, e) for n in (2.0, 9.0, 16.0, 23.0, 30.0)
                 for e in (-10.0, -5.0, 0.0, 5.0, 10.0)]
        self.progress(f"convergence grid: {len(cases)} runs")
        pool = fork_pool(self.workers) if self.workers > 1 else None
        if pool is not None:
            with pool:
                self.grid = list(pool.map(_grid_run, cases))
        else:
            self.grid = [_grid_run(c) for c in cases]
        bad = [(c, n0, n1, se, te) for c, n0, n1, se, te in self.grid
               if not (se < 1.0 and te < 0.25 and (n1 < n0 or n1 < 2.0))]
        worst_spin = max(se for *_, se, _te in self.grid)
        return Row(9, "Convergence over initial nutation up to 30 deg and spin-estimate error up "
                   "to 10 rpm (5 x 5 grid at 40 rpm)", "all converge",
                   f"{len(self.grid) - len(bad)}/{len(self.grid)} converge (worst final spin "
                   f"error {worst_spin:.2f}%)" + (
                       "; failing: " + ", ".join(f"{c.nutation_deg:g} deg/{c.error_rpm:+g} rpm"
                                                 for c, *_ in bad) if bad else ""),
                   not bad)

    # --- figures ---------------------------------------------------------------------------
    def write_figures(self, out_dir: Path) -> list[Path]:
        """Figures like the paper's Figs. 4-10 (and the grid's, once run) into ``out_dir``."""
        return paper_figures(self.run, self.grid, out_dir)

