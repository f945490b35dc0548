"""campaign.html: one self-contained page (PNG figures inlined as base64, text escaped).

It shows the spec, the counts, histograms of the outcomes, the final nutation against each
swept or dispersed value, the failed runs with the command that reruns each, and, where the
dissipated power is swept, the probability of stability against it with 95 % Wilson bands and
the powers where it falls to 50 % and 99 %, beside the paper's 2.5 W (stable) / 2.8 W (not).
"""

from __future__ import annotations

import base64
import io
import math
from dataclasses import dataclass
from pathlib import Path

import jinja2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from .spec import CampaignSpec  # noqa: E402
from .stats import crossing, wilson  # noqa: E402

POWER_KEY = "dissipation.power_w"
PAPER_STABLE_W = 2.5
"""The paper's Figs. 8-9: 2.5 W at 3 deg is still controlled."""
PAPER_UNSTABLE_W = 2.8
"""The paper's Fig. 10: 2.8 W is beyond the control torque."""
LEVELS = (0.99, 0.5)

_UNITS = (("_rpm", "rpm"), ("_deg", "deg"), ("_w", "W"), ("_mrad_s", "mrad/s"),
          ("_mrad", "mrad"), ("_m", "m"), ("_s", "s"), ("_n", "N"), ("_kgm2", "kg m^2"),
          ("_mps", "m/s"), ("_degps2", "deg/s^2"), ("_ms", "ms"))


def unit_of(column: str) -> str:
    """The unit a column's name states (``..._rpm`` -> rpm); '-' for a ratio or a count."""
    base = column.split("[")[0]
    if base.startswith("nerr_"):
        return "-"
    if base.startswith("err_") and base.endswith("_rms"):
        base = base[: -len("_rms")]
        if base.endswith(("omega_x", "omega_y")):
            return "rad/s"
    for suffix, unit in _UNITS:
        if base.endswith(suffix):
            return unit
    return "-"


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _grid(n: int, width: float = 11.0):
    cols = min(3, max(1, n))
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width, 3.0 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat)


def histograms(df: pd.DataFrame, columns: list[str]) -> str | None:
    cols = [c for c in columns if c in df and np.isfinite(df[c].astype(float)).any()]
    if not cols:
        return None
    fig, axes = _grid(len(cols))
    for ax, c in zip(axes, cols, strict=False):
        v = df[c].astype(float).to_numpy()
        ax.hist(v[np.isfinite(v)], bins=20, color="tab:blue")
        ax.set_xlabel(f"{c} ({unit_of(c)})")
        ax.set_ylabel("runs (count)")
    fig.tight_layout()
    return _png(fig)


def against_values(df: pd.DataFrame, values: list[str], outcome: str) -> str | None:
    cols = [c for c in values if c in df and pd.api.types.is_numeric_dtype(df[c])]
    if not cols or outcome not in df:
        return None
    fig, axes = _grid(len(cols))
    stable = df["stable"].fillna(False).astype(bool).to_numpy()
    for ax, c in zip(axes, cols, strict=False):
        x = df[c].astype(float).to_numpy()
        y = df[outcome].astype(float).to_numpy()
        ax.scatter(x[stable], y[stable], s=10, color="tab:green", label="stable")
        ax.scatter(x[~stable], y[~stable], s=10, color="tab:red", label="not stable")
        ax.set_xlabel(f"{c} ({unit_of(c)})")
        ax.set_ylabel(f"{outcome} ({unit_of(outcome)})")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


@dataclass(frozen=True)
class Margin:
    """P(stable) per swept power, with Wilson bands, and the powers where it falls."""

    table: pd.DataFrame  # power_w, runs, stable, p, low, high
    crossings: dict[float, tuple[float | None, float | None, float | None]]  # level -> (p, lo, hi)


def stability_margin(df: pd.DataFrame) -> Margin | None:
    """P(stable) vs ``dissipation.power_w`` over the finished (ok) runs; None if not swept."""
    ok = df[df["status"] == "ok"]
    if POWER_KEY not in ok or ok.empty:
        return None
    rows = []
    for power, group in ok.groupby(POWER_KEY, sort=True):
        k = int(group["stable"].astype(bool).sum())
        p, lo, hi = wilson(k, len(group))
        rows.append((float(power), len(group), k, p, lo, hi))
    table = pd.DataFrame(rows, columns=["power_w", "runs", "stable", "p", "low", "high"])
    x = table["power_w"].tolist()
    found = {level: (crossing(x, table["p"].tolist(), level),
                     crossing(x, table["low"].tolist(), level),
                     crossing(x, table["high"].tolist(), level)) for level in LEVELS}
    return Margin(table, found)


def margin_figure(m: Margin) -> str:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    t = m.table
    ax.fill_between(t.power_w, t.low, t.high, color="tab:blue", alpha=0.25,
                    label="95 % Wilson band")
    ax.plot(t.power_w, t.p, "o-", color="tab:blue", label="P(stable)")
    for level in LEVELS:
        ax.axhline(level, color="grey", lw=0.8, ls=":")
        at = m.crossings[level][0]
        if at is not None:
            ax.axvline(at, color="tab:blue", lw=0.8, ls="--")
    ax.axvline(PAPER_STABLE_W, color="tab:green", lw=1.2, label="paper: stable at 2.5 W")
    ax.axvline(PAPER_UNSTABLE_W, color="tab:red", lw=1.2, label="paper: unstable at 2.8 W")
    ax.set_xlabel("dissipated power at 3 deg (W)")
    ax.set_ylabel("P(stable) (probability, -)")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return _png(fig)


_TEMPLATE = """<!doctype html>
<html><head><meta charset="utf-8"><title>campaign {{ spec.name }}</title>
<style>body{font-family:sans-serif;margin:2em;max-width:1100px}
table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}
pre{background:#f4f4f4;padding:1em;overflow-x:auto}code{font-size:90%}</style></head><body>
<h1>Campaign {{ spec.name }}</h1>
<p>{{ spec.description }}</p>
<p>{{ counts.total }} runs planned, {{ counts.rows }} finished: {{ counts.ok }} ok,
{{ counts.failed }} failed; {{ counts.stable }} stable of the {{ counts.ok }} ok runs.
Results: <code>runs.parquet</code> (one row per run, sorted by run index).</p>
{% if margin %}
<h2>Stability margin: P(stable) vs dissipated power</h2>
<img alt="P(stable) vs power" src="data:image/png;base64,{{ margin_png }}">
<table><tr><th>power (W)</th><th>runs</th><th>stable</th><th>P(stable)</th>
<th>95 % low</th><th>95 % high</th></tr>
{% for r in margin.table.itertuples() %}<tr><td>{{ "%.2f"|format(r.power_w) }}</td>
<td>{{ r.runs }}</td><td>{{ r.stable }}</td><td>{{ "%.3f"|format(r.p) }}</td>
<td>{{ "%.3f"|format(r.low) }}</td><td>{{ "%.3f"|format(r.high) }}</td></tr>
{% endfor %}</table>
<table><tr><th>P(stable) falls to</th><th>at power (W)</th><th>95 % range (W)</th>
<th>paper</th></tr>
{% for level, c in crossings %}<tr><td>{{ "%g"|format(level * 100) }} %</td><td>{{ c[0] }}</td>
<td>{{ c[1] }} .. {{ c[2] }}</td><td>{{ c[3] }}</td></tr>{% endfor %}</table>
{% endif %}
{% if hist_png %}<h2>Outcomes</h2>
<img alt="histograms" src="data:image/png;base64,{{ hist_png }}">{% endif %}
{% if vs_png %}<h2>Final nutation vs each swept or dispersed value</h2>
<img alt="outcome vs values" src="data:image/png;base64,{{ vs_png }}">{% endif %}
<h2>Failed runs</h2>
{% if failed %}<table><tr><th>run</th><th>seed</th><th>error</th><th>rerun</th></tr>
{% for r in failed %}<tr><td>{{ r.index }}</td><td>{{ r.seed }}</td><td>{{ r.error }}</td>
<td><code>{{ r.rerun }}</code></td></tr>{% endfor %}</table>
{% else %}<p>none</p>{% endif %}
<h2>Spec</h2><pre>{{ spec.toml }}</pre>
<p>Any run reruns alone, byte for byte: <code>{{ example_rerun }}</code></p>
</body></html>
"""

HIST_COLUMNS = ["final_spin_error_rpm", "settle_time_s", "peak_nutation_deg",
                "final_nutation_deg", "axial_on_s", "spin_on_s", "err_spin_rpm_rms",
                "nerr_spin_rpm_rms", "err_nutation_deg_rms", "nerr_nutation_deg_rms"]


def _fmt(value: float | None) -> str:
    return "not inside the sweep" if value is None else f"{value:.2f}"


def write_campaign_report(spec: CampaignSpec, df: pd.DataFrame, out_dir: Path,
                          example_rerun: str) -> Path:
    """Write ``out_dir/campaign.html`` from the runs table; returns its path."""
    ok = df[df["status"] == "ok"]
    counts = {"total": spec.total_runs, "rows": len(df), "ok": len(ok),
              "failed": int((df["status"] == "failed").sum()),
              "stable": int(ok["stable"].astype(bool).sum()) if len(ok) else 0}
    margin = stability_margin(df)
    crossings = []
    if margin is not None:
        paper = {0.99: f"stable at {PAPER_STABLE_W} W", 0.5: f"unstable at {PAPER_UNSTABLE_W} W"}
        crossings = [(level, (_fmt(c[0]), _fmt(c[1]), _fmt(c[2]), paper[level]))
                     for level, c in margin.crossings.items()]
    env = jinja2.Environment(autoescape=True)
    html = env.from_string(_TEMPLATE).render(
        spec=spec, counts=counts, margin=margin,
        margin_png=margin_figure(margin) if margin is not None else None,
        crossings=crossings,
        hist_png=histograms(ok, HIST_COLUMNS),
        vs_png=against_values(ok, spec.value_columns(), "final_nutation_deg"),
        failed=list(df[df["status"] == "failed"].itertuples()),
        example_rerun=example_rerun,
    )
    path = out_dir / "campaign.html"
    path.write_text(html, encoding="utf-8")
    return path
