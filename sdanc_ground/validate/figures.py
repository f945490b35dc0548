"""Figures like the paper's Figs. 4-10: actual against estimated, from the validation runs."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

if TYPE_CHECKING:
    from ..simulate import SimulationResult

_DPI = 90


def _rates(ax, run, title: str) -> None:
    t = run.truth.t.to_numpy()
    ax.plot(t, run.truth.omega_x * 1e3, lw=1.0, label="actual omega_x")
    ax.plot(t, run.onboard.omega_x_hat * 1e3, lw=1.0, ls="--", label="estimated omega_x")
    ax.set(xlabel="time (s)", ylabel="transverse rate omega_x (mrad/s)", title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _spin(ax, run, title: str) -> None:
    t = run.truth.t.to_numpy()
    ax.plot(t, run.truth.spin_rpm, lw=1.2, label="actual spin rate")
    ax.plot(t, run.onboard.spin_rpm_hat, lw=1.0, ls="--", label="estimated spin rate")
    ax.set(xlabel="time (s)", ylabel="spin rate (rpm)", title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _single(plot, run, title: str, path: Path) -> Path:
    """One panel drawn by ``plot(ax, run, title)``, saved to ``path``."""
    fig, ax = plt.subplots(figsize=(9, 3.5))
    plot(ax, run, title)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def paper_figures(run: Callable[[str], SimulationResult], grid: Sequence[tuple],
                  out_dir: Path) -> list[Path]:
    """Write fig4.png .. fig10.png into ``out_dir``; the grid's figure too if ``grid`` is not empty.

    run: the closed-loop run of a built-in scenario by name (made once, by ``Validation.run``).
    grid: ``Validation.grid`` rows (case, initial and final nutation deg, spin error %, rate err).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    fig45 = run("paper-fig4-5")
    paths.append(_single(
        _rates, fig45, "Fig. 4: actual and estimated transverse rates at high spin rates",
        out_dir / "fig4_transverse_high_spin.png"))
    paths.append(_single(
        _spin, fig45, "Fig. 5: actual and estimated spin rates at high spin rates",
        out_dir / "fig5_spin_high_spin.png"))

    low = run("paper-fig6-7")
    paths.append(_single(
        _spin, low, "Fig. 6: actual and estimated spin rates at low spin rates",
        out_dir / "fig6_spin_low_spin.png"))
    paths.append(_single(
        _rates, low, "Fig. 7: actual and estimated transverse rates at low spin rates",
        out_dir / "fig7_transverse_low_spin.png"))

    stable = run("paper-fig8-9")
    paths.append(_single(
        _rates, stable, "Fig. 8: transverse rates, stable case of energy dissipation (2.5 W)",
        out_dir / "fig8_transverse_2p5w.png"))
    fig, ax = plt.subplots(figsize=(9, 3.5))
    t = stable.truth.t.to_numpy()
    ax.plot(t, stable.truth.dissipation_w, lw=1.2)
    ax.set(xlabel="time (s)", ylabel="energy dissipation rate (W)",
           title="Fig. 9: rate of energy dissipation for the stable case")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out_dir / "fig9_dissipation_2p5w.png"))

    unstable = run("paper-fig10")
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    _rates(axes[0], unstable, "Fig. 10: transverse rates, unstable case (2.8 W)")
    axes[0].set_xlabel("")
    for case, label in ((stable, "2.5 W"), (unstable, "2.8 W")):
        axes[1].plot(case.truth.t, case.truth.nutation_deg, lw=1.0, label=label)
    axes[1].set(xlabel="time (s)", ylabel="nutation angle (deg)")
    axes[1].grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    paths.append(_save(fig, out_dir / "fig10_transverse_2p8w.png"))

    if grid:
        fig, ax = plt.subplots(figsize=(6, 4.5))
        n0 = np.array([g[1] for g in grid])
        err = np.array([g[0].error_rpm for g in grid])
        n1 = np.array([g[2] for g in grid])
        sc = ax.scatter(err, n0, c=n1, cmap="viridis", s=80)
        fig.colorbar(sc, ax=ax, label="nutation after 60 s (deg)")
        ax.set(xlabel="initial spin-estimate error (rpm)", ylabel="initial nutation (deg)",
               title="Convergence grid at 40 rpm")
        paths.append(_save(fig, out_dir / "convergence_grid.png"))
    return paths
