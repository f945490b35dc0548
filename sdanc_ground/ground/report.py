"""The post-pass report: PNG figures and one self-contained HTML file (figures embedded).

Every string that comes from the input (metadata, scenario names, file names) reaches the page
through jinja2 with autoescape on, so a recording whose metadata holds ``<script>`` renders as
text. Figures use matplotlib's Agg backend; every axis carries its unit.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from jinja2 import Environment, select_autoescape  # noqa: E402

from .events import SEVERITIES, Anomaly  # noqa: E402

SEVERITY_COLOURS = {"info": "#4c78a8", "warning": "#f2a02b", "critical": "#d62728"}
_DPI = 90

_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>SDANC post-pass report: {{ title }}</title>
<style>
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; } td, th { padding: 3px 8px;
  border: 1px solid #ddd; text-align: left; vertical-align: top; font-size: 0.9em; }
.critical { background: #fbe3e3; } .warning { background: #fdf1dc; } .info { background: #e8eff7; }
img { max-width: 100%; } code { font-size: 0.9em; }
</style></head><body>
<h1>SDANC post-pass report: {{ title }}</h1>
<h2>Summary</h2>
<table>
{% for key, value in summary %}<tr><th>{{ key }}</th><td>{{ value }}</td></tr>
{% endfor %}</table>
<h2>Anomalies ({{ anomalies|length }})</h2>
{% if anomalies %}
<img alt="anomaly timeline" src="data:image/png;base64,{{ figures.timeline }}">
<table><tr><th>severity</th><th>kind</th><th>t start (s)</th><th>t end (s)</th><th>summary</th>
<th>evidence</th></tr>
{% for a in anomalies %}<tr class="{{ a.severity }}"><td>{{ a.severity }}</td><td>{{ a.kind }}</td>
<td>{{ '%.2f'|format(a.t_start) }}</td><td>{{ '%.2f'|format(a.t_end) }}</td><td>{{ a.summary }}</td>
<td><code>{{ a.evidence_text }}</code></td></tr>
{% endfor %}</table>{% else %}<p>No anomaly.</p>{% endif %}
<h2>Spin rate</h2><img alt="spin rate" src="data:image/png;base64,{{ figures.spin }}">
<h2>Nutation</h2><img alt="nutation" src="data:image/png;base64,{{ figures.nutation }}">
<h2>Transverse rates</h2>
<img alt="transverse rates" src="data:image/png;base64,{{ figures.rates }}">
<h2>Thruster activity</h2><img alt="thrusters" src="data:image/png;base64,{{ figures.thrusters }}">
<h2>Decode</h2>
<table>
{% for key, value in decode_summary %}<tr><th>{{ key }}</th><td>{{ value }}</td></tr>
{% endfor %}</table>
{% if decode_issues %}<table><tr><th>kind</th><th>where</th><th>detail</th><th>frames lost</th></tr>
{% for i in decode_issues %}<tr><td>{{ i.kind }}</td><td>{{ i.where }}</td><td>{{ i.detail }}</td>
<td>{{ i.frames_lost }}</td></tr>
{% endfor %}</table>{% if decode_more %}<p>... and {{ decode_more }} more (see anomalies.json)</p>
{% endif %}{% endif %}
<h2>Recording metadata</h2>
<table>{% for key, value in metadata %}<tr><th>{{ key }}</th><td><pre>{{ value }}</pre></td></tr>
{% endfor %}</table>
</body></html>
"""


def _save(fig: plt.Figure, path: Path) -> str:
    """Save a figure as PNG and return it base64-encoded for embedding."""
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return base64.b64encode(path.read_bytes()).decode("ascii")


def _decimate(n: int, most: int = 6000) -> slice:
    """A stride that keeps plotted lines light (at most ``most`` points)."""
    return slice(None, None, max(1, n // most))


def _lines(ax: plt.Axes, t: np.ndarray, frame: pd.DataFrame, columns: Sequence[tuple[str, str]],
           scale: float = 1.0) -> None:
    s = _decimate(len(t))
    for column, label in columns:
        if column in frame and np.isfinite(frame[column].to_numpy()).any():
            ax.plot(t[s], frame[column].to_numpy()[s] * scale, label=label, lw=1.0)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def make_figures(rec: pd.DataFrame, anomalies: Sequence[Anomaly], out_dir: Path) -> dict[str, str]:
    """Write the report's PNG figures into ``out_dir``; returns them base64-encoded by name."""
    t = rec["t"].to_numpy()
    figs: dict[str, str] = {}

    fig, (ax, dx) = plt.subplots(2, 1, figsize=(10, 5.4), sharex=True,
                                 gridspec_kw={"height_ratios": [3, 2]})
    _lines(ax, t, rec, [("onboard_spin_rpm", "onboard (telemetered)"), ("spin_rpm", "rerun"),
                        ("best_spin_rpm", "ground best estimate")])
    ax.set(ylabel="spin rate (rpm)", title="Spin rate")
    if "best_spin_rpm" in rec and "sigma_spin_rpm" in rec:
        # the estimates agree to a small fraction of the rate: show them against the best one
        s = _decimate(len(t))
        best = rec["best_spin_rpm"].to_numpy()
        scale = 100.0 / np.maximum(np.abs(best), 1e-6)
        sg = rec["sigma_spin_rpm"].to_numpy() * scale
        dx.fill_between(t[s], -3 * sg[s], 3 * sg[s], alpha=0.25, color="#2ca02c",
                        label="best estimate +-3 sigma")
        for column, label in (("onboard_spin_rpm", "onboard - best"), ("spin_rpm", "rerun - best")):
            if column in rec and np.isfinite(rec[column].to_numpy()).any():
                diff = (rec[column].to_numpy() - best) * scale
                dx.plot(t[s], diff[s], lw=1.0, label=label)
        lim = float(np.nanpercentile(np.abs(np.concatenate([3 * sg, [0.05]])), 99)) * 3
        dx.set_ylim(-lim, lim)
        dx.grid(alpha=0.3)
        dx.legend(loc="best", fontsize=8)
    dx.set(xlabel="time since start of pass (s)", ylabel="difference (% of spin rate)")
    fig.tight_layout()
    figs["spin"] = _save(fig, out_dir / "spin_rate.png")

    fig, ax = plt.subplots(figsize=(10, 3.6))
    _lines(ax, t, rec, [("nutation_deg", "rerun"), ("best_nutation_deg", "ground best estimate")])
    if "deadband_mrad" in rec:
        s = _decimate(len(t))
        ax.plot(t[s], np.degrees(rec["deadband_mrad"].to_numpy()[s] / 1000.0), "k--", lw=0.8,
                label="deadband (rerun)")
        ax.legend(loc="best", fontsize=8)
    ax.set(xlabel="time since start of pass (s)", ylabel="nutation angle (deg)", title="Nutation")
    fig.tight_layout()
    figs["nutation"] = _save(fig, out_dir / "nutation.png")

    fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    _lines(axes[0], t, rec, [("onboard_omega_x", "onboard"), ("omega_x", "rerun"),
                             ("best_omega_x", "best estimate")], scale=1000.0)
    axes[0].set(ylabel="omega_x (mrad/s)", title="Transverse rates")
    _lines(axes[1], t, rec, [("onboard_omega_y", "onboard"), ("omega_y", "rerun"),
                             ("best_omega_y", "best estimate")], scale=1000.0)
    axes[1].set(xlabel="time since start of pass (s)", ylabel="omega_y (mrad/s)")
    fig.tight_layout()
    figs["rates"] = _save(fig, out_dir / "transverse_rates.png")

    fig, ax = plt.subplots(figsize=(10, 3.0))
    if "axial_on_ms" in rec:
        signed = rec["axial_on_ms"].to_numpy() * np.sign(rec.get("axial_thruster", 1))
        on = np.flatnonzero(signed)
        ax.vlines(t[on], 0, signed[on], lw=0.6, color="#4c78a8", label="axial on-time (rerun)")
    if "spin_thrusters_on" in rec:
        ax.step(t, rec["spin_thrusters_on"].to_numpy() * 50.0, where="post", color="#d62728",
                lw=1.0, label="spin-down thrusters on (50 = on)")
    ax.set(xlabel="time since start of pass (s)", ylabel="axial on-time (ms, signed by thruster)",
           title="Thruster activity")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    figs["thrusters"] = _save(fig, out_dir / "thrusters.png")

    fig, ax = plt.subplots(figsize=(10, 1.8 + 0.3 * max(1, len({a.kind for a in anomalies}))))
    kinds = sorted({a.kind for a in anomalies})
    for a in anomalies:
        y = kinds.index(a.kind)
        width = max(a.t_end - a.t_start, (t[-1] - t[0]) / 400.0 if len(t) > 1 else 1.0)
        ax.barh(y, width, left=a.t_start, color=SEVERITY_COLOURS[a.severity], height=0.6)
    ax.set_yticks(range(len(kinds)), kinds, fontsize=8)
    ax.set_xlim(t[0], t[-1] if len(t) > 1 else t[0] + 1)
    ax.set(xlabel="time since start of pass (s)", title="Anomalies (colour = severity)")
    fig.tight_layout()
    figs["timeline"] = _save(fig, out_dir / "anomaly_timeline.png")
    return figs


def write_report(
    out_dir: Path,
    *,
    title: str,
    rec: pd.DataFrame,
    anomalies: Sequence[Anomaly],
    decode: dict[str, Any],
    metadata: dict[str, str],
    summary: Sequence[tuple[str, str]],
) -> Path:
    """Write the figures and ``report.html`` into ``out_dir``; returns the HTML path."""
    figures = make_figures(rec, anomalies, out_dir)
    order = {s: i for i, s in enumerate(reversed(SEVERITIES))}
    rows = sorted(anomalies, key=lambda a: (order[a.severity], a.t_start))
    env = Environment(autoescape=select_autoescape(default=True, default_for_string=True))
    issues = decode.get("issues", [])
    html = env.from_string(_TEMPLATE).render(
        title=title,
        summary=summary,
        anomalies=[
            {**a.to_dict(), "evidence_text": ", ".join(f"{k}={v}" for k, v in a.evidence.items())}
            for a in rows
        ],
        figures=figures,
        decode_summary=[
            ("format", decode.get("format")),
            ("schema version", decode.get("schema_version")),
            ("frames kept", decode.get("frames_kept")),
            ("records unreadable", decode.get("records_lost")),
            ("accelerometer samples missing (sequence counter)", decode.get("samples_missing")),
            ("frames by kind", decode.get("frames_by_kind")),
            ("issues by kind", decode.get("issue_counts")),
        ],
        decode_issues=issues[:50],
        decode_more=max(0, len(issues) - 50),
        metadata=sorted(metadata.items()),
    )
    path = out_dir / "report.html"
    path.write_text(html, encoding="utf-8")
    return path
