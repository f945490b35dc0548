"""The report's figures (PNG, matplotlib Agg): spin rate, nutation, transverse rates, thrusters,
anomaly timeline. Every axis carries its unit.

Long traces are drawn as min/max envelopes per pixel column (``envelope``), so 900 s of a signal
that oscillates once a second stays readable and the drawing cost does not grow with the number
of samples. The estimates (onboard, rerun, ground best) agree to a small fraction of their value,
so each figure also shows their differences from the best estimate against its sigma band.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..events import Anomaly  # noqa: E402
from .envelope import envelope  # noqa: E402

SEVERITY_COLOURS = {"info": "#4c78a8", "warning": "#f2a02b", "critical": "#d62728"}
SOURCE_COLOURS = {"onboard": "#7f7f7f", "rerun": "#1f77b4", "best": "#2ca02c"}
TIME_LABEL = "time since start of pass (s)"
_LABELS = {"onboard": "onboard (telemetered)", "rerun": "rerun", "best": "ground best estimate"}


@dataclass(frozen=True)
class FigureStyle:
    """Sizes of the figures.

    dpi: pixels per inch of the PNGs (the envelopes take one bin per pixel column).
    width_in: figure width, in.
    spread_px: bins on either side that widen each envelope bin of an oscillating trace
        (``envelope``'s ``spread``; a monotonic trace is not widened, its slope would show as
        width).
    sigma_band: the band drawn around the best estimate in difference panels, in sigmas.
    difference_percentile: the y-range of a difference panel covers this percentile of |values|.
    detail_s: length of the zoomed window that shows the oscillation itself, s.
    settle_s: the zoomed window is chosen after this time since the start of the pass, s.
    margin_left_in, margin_right_in, margin_top_in, margin_bottom_in: the fixed margins around
        the panels, in; panel_gap_in: the space between stacked panels, in (room for tick
        labels, an x label and the next panel's title). Fixed, not found by ``tight_layout``,
        which measures every text twice: 0.6 s of a one-hour report.
    """

    dpi: int = 90  # 900 px wide figures: sharp on a laptop screen, small files
    width_in: float = 10.0
    spread_px: int = 3  # +-3 px: smooth edges for periods up to ~7 px (7 s over a 900 s pass)
    sigma_band: float = 3.0  # +-3 sigma: a correct estimate stays inside almost always
    difference_percentile: float = 97.5  # leaves out the onboard filters' start-up transient
    detail_s: float = 10.0  # several nutation periods at the start of a spin-down
    settle_s: float = 60.0  # the onboard estimators have converged by then in every scenario
    margin_left_in: float = 0.85  # a y label and tick labels of up to 5 characters
    margin_right_in: float = 0.15
    margin_top_in: float = 0.35  # one title line
    margin_bottom_in: float = 0.6  # tick labels and the x label
    panel_gap_in: float = 0.75  # tick labels, an x label and a title line between panels

    @property
    def bins(self) -> int:
        return int(self.width_in * self.dpi)


def _layout(fig: plt.Figure, style: FigureStyle, *, panels: int = 1, gap_in: float | None = None,
            left_in: float | None = None) -> None:
    """Place ``panels`` stacked panels within the style's fixed margins (in inches, so every
    figure height keeps the same room for its texts); ``gap_in`` between panels, ``left_in``
    for a figure whose tick labels are wider than numbers."""
    width, height = fig.get_size_inches()
    top, bottom = style.margin_top_in, style.margin_bottom_in
    gap = style.panel_gap_in if gap_in is None else gap_in
    axes_height = (height - top - bottom - (panels - 1) * gap) / panels
    fig.subplots_adjust(left=(style.margin_left_in if left_in is None else left_in) / width,
                        right=1.0 - style.margin_right_in / width, top=1.0 - top / height,
                        bottom=bottom / height, hspace=gap / axes_height)


def _save(fig: plt.Figure, path: Path, style: FigureStyle) -> str:
    """Save a figure as PNG and return it base64-encoded for embedding."""
    fig.savefig(path, dpi=style.dpi)
    plt.close(fig)
    return base64.b64encode(path.read_bytes()).decode("ascii")


def _have(rec: pd.DataFrame, column: str) -> bool:
    return column in rec and bool(np.isfinite(rec[column].to_numpy(dtype=float)).any())


def _trace(ax: plt.Axes, t: np.ndarray, y: np.ndarray, source: str, style: FigureStyle, *,
           label: str | None = None, fill: bool = True, oscillating: bool = False) -> None:
    """One trace as its min/max envelope (a line when it has few samples). The onboard trace
    is dashed and drawn on top: the rerun reproduces it, and both must stay visible."""
    e = envelope(t, y, style.bins, style.spread_px if oscillating else 0)
    label = label or _LABELS[source]
    line = {"color": SOURCE_COLOURS[source], "ls": "--" if source == "onboard" else "-",
            "zorder": 3 if source == "onboard" else 2}
    if e.exact:
        ax.plot(e.t, e.lo, lw=1.0, label=label, **line)
        return
    ax.fill_between(e.t, e.lo, e.hi, color=line["color"], alpha=0.3 if fill else 0.0, lw=0,
                    label=label if fill else None)
    ax.plot(e.t, e.lo, lw=0.8, label=None if fill else label, **line)
    ax.plot(e.t, e.hi, lw=0.8, **line)


def _band(ax: plt.Axes, t: np.ndarray, half_width: np.ndarray, label: str,
          style: FigureStyle) -> None:
    """A band +-half_width about zero (its envelope: the widest in each pixel column)."""
    e = envelope(t, half_width, style.bins)
    ax.fill_between(e.t, -e.hi, e.hi, color=SOURCE_COLOURS["best"], alpha=0.18, lw=0,
                    label=label)


def _finish(ax: plt.Axes, ylabel: str, title: str | None = None, *, xlabel: bool = True) -> None:
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    if xlabel:
        ax.set_xlabel(TIME_LABEL)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8)


def _differences(ax: plt.Axes, t: np.ndarray, rec: pd.DataFrame, quantity: str, scale: np.ndarray,
                 style: FigureStyle) -> None:
    """onboard - best and rerun - best of one quantity, with the best's sigma band, times scale."""
    best = rec[f"best_{quantity}"].to_numpy(dtype=float)
    extent = [np.zeros(1)]
    if _have(rec, f"sigma_{quantity}"):
        band = style.sigma_band * rec[f"sigma_{quantity}"].to_numpy(dtype=float) * np.abs(scale)
        _band(ax, t, band, f"best estimate +-{style.sigma_band:g} sigma", style)
        extent.append(band)
    for source, column in (("onboard", f"onboard_{quantity}"), ("rerun", quantity)):
        if _have(rec, column):
            diff = (rec[column].to_numpy(dtype=float) - best) * scale
            _trace(ax, t, diff, source, style, label=f"{source} - best", fill=False,
                   oscillating=True)
            extent.append(diff)
    values = np.abs(np.concatenate(extent))
    lim = float(np.nanpercentile(values[np.isfinite(values)], style.difference_percentile))
    if lim > 0:
        ax.set_ylim(-1.5 * lim, 1.5 * lim)


def spin_figure(rec: pd.DataFrame, style: FigureStyle) -> plt.Figure:
    t = rec["t"].to_numpy()
    fig, (ax, dx) = plt.subplots(2, 1, figsize=(style.width_in, 5.6), sharex=True,
                                 gridspec_kw={"height_ratios": [3, 2]})
    for source, column in (("onboard", "onboard_spin_rpm"), ("rerun", "spin_rpm"),
                           ("best", "best_spin_rpm")):
        if _have(rec, column):
            _trace(ax, t, rec[column].to_numpy(dtype=float), source, style, fill=False)
    _finish(ax, "spin rate (rpm)", "Spin rate", xlabel=False)
    if _have(rec, "best_spin_rpm"):
        best = rec["best_spin_rpm"].to_numpy(dtype=float)
        _differences(dx, t, rec, "spin_rpm", 100.0 / np.maximum(np.abs(best), 1e-6), style)
    _finish(dx, "difference from best (% of spin rate)")
    _layout(fig, style, panels=2, gap_in=0.25)
    return fig


def nutation_figure(rec: pd.DataFrame, style: FigureStyle) -> plt.Figure:
    t = rec["t"].to_numpy()
    fig, ax = plt.subplots(figsize=(style.width_in, 3.8))
    for source, column in (("rerun", "nutation_deg"), ("best", "best_nutation_deg")):
        if _have(rec, column):
            _trace(ax, t, rec[column].to_numpy(dtype=float), source, style, fill=False)
    if _have(rec, "deadband_mrad"):
        deadband = np.degrees(rec["deadband_mrad"].to_numpy(dtype=float) / 1000.0)
        e = envelope(t, deadband, style.bins)
        ax.plot(e.t, e.hi, "k--", lw=0.8, label="deadband (rerun)")
    _finish(ax, "nutation angle (deg)", "Nutation (envelope: min and max per pixel column)")
    _layout(fig, style)
    return fig


def rates_figure(rec: pd.DataFrame, style: FigureStyle) -> plt.Figure:
    """omega_x and omega_y envelopes, their differences from the best, and a zoomed window."""
    t = rec["t"].to_numpy()
    fig, axes = plt.subplots(4, 1, figsize=(style.width_in, 10.0),
                             gridspec_kw={"height_ratios": [2, 2, 2, 2]})
    for ax, axis in zip(axes[:2], ("x", "y"), strict=True):
        for source, column in (("onboard", f"onboard_omega_{axis}"), ("rerun", f"omega_{axis}"),
                               ("best", f"best_omega_{axis}")):
            if _have(rec, column):
                _trace(ax, t, rec[column].to_numpy(dtype=float) * 1000.0, source, style,
                       fill=source == "best", oscillating=True)
        _finish(ax, f"omega_{axis} (mrad/s)",
                "Transverse rates (envelope: min and max per pixel column)" if axis == "x"
                else None, xlabel=False)
    if _have(rec, "best_omega_x"):
        _differences(axes[2], t, rec, "omega_x", np.full(len(t), 1000.0), style)
    _finish(axes[2], "omega_x - best (mrad/s)",
            "Differences from the ground best estimate (y-range leaves out the start-up)")
    _detail(axes[3], t, rec, style)
    _layout(fig, style, panels=4)
    return fig


def _detail(ax: plt.Axes, t: np.ndarray, rec: pd.DataFrame, style: FigureStyle) -> None:
    """``detail_s`` of omega_x as plain lines, where it is largest after ``settle_s``: the
    oscillation itself and the estimates' phase."""
    ref = next((c for c in ("best_omega_x", "omega_x") if _have(rec, c)), None)
    start = t[0]
    if ref is not None:
        late = (t >= t[0] + style.settle_s) & np.isfinite(rec[ref].to_numpy(dtype=float))
        if late.any():
            amplitude = np.abs(np.where(late, rec[ref].to_numpy(dtype=float), 0.0))
            start = max(t[0], t[int(np.argmax(amplitude))] - style.detail_s / 2)
    window = (t >= start) & (t <= start + style.detail_s)
    for source, column in (("onboard", "onboard_omega_x"), ("rerun", "omega_x"),
                           ("best", "best_omega_x")):
        if _have(rec, column):
            y = rec[column].to_numpy(dtype=float)[window] * 1000.0
            ax.plot(t[window], y, lw=1.0, color=SOURCE_COLOURS[source], label=_LABELS[source],
                    ls="--" if source == "onboard" else "-", zorder=3 if source == "onboard" else 2)
    _finish(ax, "omega_x (mrad/s)", f"omega_x, {style.detail_s:g} s where it is largest after "
            f"{style.settle_s:g} s (every sample)")



def thrusters_figure(rec: pd.DataFrame, style: FigureStyle) -> plt.Figure:
    t = rec["t"].to_numpy()
    fig, ax = plt.subplots(figsize=(style.width_in, 3.4))
    if "axial_on_ms" in rec:
        thruster = rec["axial_thruster"].to_numpy() if "axial_thruster" in rec else 1
        signed = rec["axial_on_ms"].to_numpy() * np.sign(thruster)
        on = np.flatnonzero(signed)
        ax.vlines(t[on], 0, signed[on], lw=0.6, color=SOURCE_COLOURS["rerun"],
                  label="axial on-time (rerun)")
    if "spin_thrusters_on" in rec:
        on = rec["spin_thrusters_on"].to_numpy() * 50.0
        # the same steps drawn from their switching points only: a cost flat in samples
        keep = np.unique(np.r_[0, np.flatnonzero(np.diff(on)) + 1, len(on) - 1]) if len(on) \
            else np.arange(0)
        ax.step(t[keep], on[keep], where="post",
                color=SEVERITY_COLOURS["critical"], lw=1.0,
                label="spin-down thrusters on (50 = on)")
    _finish(ax, "axial on-time (ms)", "Thruster activity (axial on-time > 0 for thruster +1, "
            "< 0 for thruster -1)")
    ax.legend(loc="center right", fontsize=8)
    _layout(fig, style)
    return fig


def timeline_figure(t: np.ndarray, anomalies: Sequence[Anomaly], style: FigureStyle) -> plt.Figure:
    kinds = sorted({a.kind for a in anomalies})
    fig, ax = plt.subplots(figsize=(style.width_in, 1.8 + 0.3 * max(1, len(kinds))))
    span = t[-1] - t[0] if len(t) > 1 else 1.0
    for a in anomalies:
        width = max(a.t_end - a.t_start, span / 400.0)  # a one-cycle event still shows
        ax.barh(kinds.index(a.kind), width, left=a.t_start, color=SEVERITY_COLOURS[a.severity],
                height=0.6)
    ax.set_yticks(range(len(kinds)), kinds, fontsize=8)
    ax.set_xlim(t[0], t[0] + span)
    ax.set(xlabel=TIME_LABEL, title="Anomalies (colour = severity)")
    ax.grid(alpha=0.3, axis="x")
    # the kinds' names are the tick labels: measured (a few texts), not the whole figure
    renderer = fig.canvas.get_renderer()
    widest = max((label.get_window_extent(renderer).width for label in ax.get_yticklabels()),
                 default=0.0)
    _layout(fig, style, left_in=widest / fig.dpi + 0.25)
    return fig


FIGURE_FILES = {
    "spin": "spin_rate.png",
    "nutation": "nutation.png",
    "rates": "transverse_rates.png",
    "thrusters": "thrusters.png",
    "timeline": "anomaly_timeline.png",
}


def pass_figures(rec: pd.DataFrame, out_dir: Path,
                 style: FigureStyle = FigureStyle()) -> dict[str, str]:
    """Write the figures of the reconstruction (all but the anomaly timeline) into ``out_dir``;
    returns them base64-encoded by name."""
    figures = {
        "spin": spin_figure(rec, style),
        "nutation": nutation_figure(rec, style),
        "rates": rates_figure(rec, style),
        "thrusters": thrusters_figure(rec, style),
    }
    return {name: _save(fig, out_dir / FIGURE_FILES[name], style) for name, fig in figures.items()}


def anomaly_figures(rec: pd.DataFrame, anomalies: Sequence[Anomaly], out_dir: Path,
                    style: FigureStyle = FigureStyle()) -> dict[str, str]:
    """Write the anomaly timeline into ``out_dir``; returns it base64-encoded by name."""
    fig = timeline_figure(rec["t"].to_numpy(), anomalies, style)
    return {"timeline": _save(fig, out_dir / FIGURE_FILES["timeline"], style)}
