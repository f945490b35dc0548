"""The post-pass report: one self-contained HTML file (the PNG figures embedded).

Every string that comes from the input (metadata, scenario names, file names) reaches the page
through jinja2 with autoescape on, so a recording whose metadata holds ``<script>`` renders as
text. Nothing is shown as a Python repr: counts by kind are tables, evidence values are formatted
numbers and words. The sequence counter's normal wraps are counted in one line, apart from the
decode issues.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from jinja2 import Environment, select_autoescape

from ..events import SEVERITIES, Anomaly

NORMAL_ISSUE_KINDS = ("sequence_wrap",)
"""Decode irregularities that are normal operation, counted apart from the issues."""
ISSUES_SHOWN = 50
"""Decode issues listed in the report (all of them are in anomalies.json)."""
METADATA_LINES = 12
"""Metadata values longer than this many lines (a scenario's TOML) are folded."""

_TEMPLATE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>SDANC post-pass report: {{ title }}</title>
<style>
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; } td, th { padding: 3px 8px;
  border: 1px solid #ddd; text-align: left; vertical-align: top; font-size: 0.9em; }
td.n { text-align: right; font-variant-numeric: tabular-nums; }
.critical { background: #fbe3e3; } .warning { background: #fdf1dc; } .info { background: #e8eff7; }
img { max-width: 100%; } ul.ev { margin: 0; padding-left: 1.1em; }
pre { margin: 0; white-space: pre-wrap; font-size: 0.85em; }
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
<td class="n">{{ '%.2f'|format(a.t_start) }}</td><td class="n">{{ '%.2f'|format(a.t_end) }}</td>
<td>{{ a.summary }}</td>
<td><ul class="ev">{% for key, value in a.evidence %}<li>{{ key }}: {{ value }}</li>
{% endfor %}</ul></td></tr>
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
<table><tr><th>frame kind</th><th>frames kept</th></tr>
{% for kind, count in frames_by_kind %}<tr><td>{{ kind }}</td><td class="n">{{ count }}</td></tr>
{% endfor %}</table>
{% if loss_by_kind %}<table><tr><th>frame kind</th><th>kept</th><th>lost</th><th>sent</th>
<th>sent inferred from</th></tr>
{% for kind, kept, lost, sent, how in loss_by_kind %}<tr><td>{{ kind }}</td>
<td class="n">{{ kept }}</td><td class="n">{{ lost }}</td><td class="n">{{ sent }}</td>
<td>{{ how }}</td></tr>
{% endfor %}</table>{% endif %}
{% for line in normal_lines %}<p>{{ line }}</p>{% endfor %}
{% if issue_counts %}<table><tr><th>issue kind</th><th>issues</th><th>frames lost</th></tr>
{% for kind, count, lost in issue_counts %}<tr><td>{{ kind }}</td><td class="n">{{ count }}</td>
<td class="n">{{ lost }}</td></tr>
{% endfor %}</table>
<table><tr><th>kind</th><th>where</th><th>detail</th><th>frames lost</th></tr>
{% for i in decode_issues %}<tr><td>{{ i.kind }}</td><td>{{ i.where }}</td><td>{{ i.detail }}</td>
<td class="n">{{ i.frames_lost }}</td></tr>
{% endfor %}</table>{% if decode_more %}<p>... and {{ decode_more }} more (see anomalies.json)</p>
{% endif %}{% else %}<p>No decode issue.</p>{% endif %}
<h2>Recording metadata</h2>
<table>{% for key, value, lines in metadata %}<tr><th>{{ key }}</th><td>
{% if lines > metadata_lines %}<details><summary>{{ lines }} lines</summary><pre>{{ value }}</pre>
</details>{% else %}<pre>{{ value }}</pre>{% endif %}</td></tr>
{% endfor %}</table>
</body></html>
"""


def format_value(value: Any) -> str:
    """A value as a person reads it: numbers to 6 significant digits, lists and mappings spelled
    out (``a 1, b 2``), never a Python repr."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, Mapping):
        return ", ".join(f"{k} {format_value(v)}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return ", ".join(format_value(v) for v in value)
    if hasattr(value, "item"):  # numpy scalars
        return format_value(value.item())
    return str(value)


def _decode_sections(decode: Mapping[str, Any]) -> dict[str, Any]:
    """The decode part of the page: summary rows, frames by kind, normal wraps, issues."""
    issues = [i for i in decode.get("issues", []) if i["kind"] not in NORMAL_ISSUE_KINDS]
    counts: dict[str, list[int]] = {}
    for issue in issues:
        entry = counts.setdefault(issue["kind"], [0, 0])
        entry[0] += 1
        entry[1] += int(issue.get("frames_lost") or 0)
    all_counts = decode.get("issue_counts", {})
    normal = [
        f"The wrapping sequence counter wrapped {all_counts[k]} times: normal operation, "
        "not an issue." for k in NORMAL_ISSUE_KINDS if all_counts.get(k)
    ]
    return {
        "decode_summary": [
            (label, format_value(decode.get(key)))
            for label, key in (
                ("format", "format"),
                ("schema version", "schema_version"),
                ("frames kept", "frames_kept"),
                ("records unreadable", "records_lost"),
                ("accelerometer samples missing (sequence counter)", "samples_missing"),
            )
        ],
        "frames_by_kind": sorted(decode.get("frames_by_kind", {}).items()),
        "loss_by_kind": [(kind, v["kept"], v["lost"], v["sent"], v["inferred_from"])
                         for kind, v in decode.get("loss_by_kind", {}).items()],
        "normal_lines": normal,
        "issue_counts": [(k, n, lost) for k, (n, lost) in sorted(counts.items())],
        "decode_issues": issues[:ISSUES_SHOWN],
        "decode_more": max(0, len(issues) - ISSUES_SHOWN),
    }


@dataclass(frozen=True)
class ReportInputs:
    """What the report takes from the stages after the reconstruction: the detectors' anomalies,
    ``DecodeReport.to_dict()``, the recording's string key/values, and the (label, text) rows
    of the summary."""

    anomalies: Sequence[Anomaly]
    decode: Mapping[str, Any]
    metadata: Mapping[str, str]
    summary: Sequence[tuple[str, str]]


def write_report(
    out_dir: Path,
    *,
    title: str,
    rec: pd.DataFrame,
    anomalies: Sequence[Anomaly],
    decode: Mapping[str, Any],
    metadata: Mapping[str, str],
    summary: Sequence[tuple[str, str]],
) -> Path:
    """Write the figures and ``report.html`` into ``out_dir``; returns the HTML path.

    decode: ``DecodeReport.to_dict()``. metadata: the recording's string key/values.
    """
    inputs = ReportInputs(anomalies, decode, metadata, summary)
    return draw_report(out_dir, title, rec, lambda: inputs)


def load_drawing_stack() -> None:
    """Import what drawing the figures needs (matplotlib, a third of the report's time on a
    1 h pass), so that a worker started early has it before its table arrives."""
    from . import figures  # noqa: F401  (imported for its cost, not its names)


def draw_report(out_dir: Path, title: str, rec: pd.DataFrame,
                later: Callable[[], ReportInputs]) -> Path:
    """``write_report`` in two steps: the reconstruction's figures first, then, once ``later()``
    gives them, the anomaly timeline and the page (the replay starts drawing while its
    detectors still run). Returns the HTML path."""
    # matplotlib is imported here, by the process that draws (the replay draws in a worker
    # beside the other stages: the replay process itself never loads it)
    from .figures import anomaly_figures, pass_figures

    figures = pass_figures(rec, out_dir)
    inputs = later()
    figures.update(anomaly_figures(rec, inputs.anomalies, out_dir))
    order = {s: i for i, s in enumerate(reversed(SEVERITIES))}
    rows = sorted(inputs.anomalies, key=lambda a: (order[a.severity], a.t_start))
    env = Environment(autoescape=select_autoescape(default=True, default_for_string=True))
    html = env.from_string(_TEMPLATE).render(
        title=title,
        summary=inputs.summary,
        anomalies=[
            {**a.to_dict(), "evidence": [(k, format_value(v)) for k, v in a.evidence.items()]}
            for a in rows
        ],
        figures=figures,
        metadata=[(k, v, v.count("\n") + 1) for k, v in sorted(inputs.metadata.items())],
        metadata_lines=METADATA_LINES,
        **_decode_sections(inputs.decode),
    )
    path = out_dir / "report.html"
    path.write_text(html, encoding="utf-8")
    return path
