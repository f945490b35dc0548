"""replay-batch: the post-pass replay over many recordings on the campaign engine.

One row per recording in ``passes.parquet`` (decode totals, anomalies by kind and severity, key
estimates, status), each pass's own products in ``NNNN-STEM/``, and ``batch.html`` linking
every pass's report.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd

from ..errors import SdancError
from ..ground.replay import replay
from .engine import open_client, run_tasks
from .outcome import BATCH_COLUMNS, batch_outcome
from .run import ENGINE_COLUMNS, WARM_MODULES, worker_name
from .store import RowStore

COLUMNS = {"index": "int64", "input": "string", "status": "string", "error": "string",
           **BATCH_COLUMNS, **ENGINE_COLUMNS}


def pass_dir_name(index: int, input_path: str) -> str:
    return f"{index:04d}-{Path(input_path).stem}"


def batch_task(index: int, input_path: str, out_dir: str) -> dict[str, Any]:
    """A Dask task: replay one recording into its own folder; a failure becomes a failed row."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"index": index, "input": input_path, "status": "ok", "error": ""}
    try:
        result = replay(Path(input_path), Path(out_dir) / pass_dir_name(index, input_path))
        row.update(batch_outcome(result))
    except (SdancError, OSError) as exc:  # an unreadable pass is a failed row; the batch goes
        # on (a coding error is not an unreadable pass: it fails the task, and the tests)
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}".splitlines()[0])
    row["wall_s"] = time.perf_counter() - t0
    row["worker"] = worker_name()
    return row


@dataclass(frozen=True)
class BatchResult:
    table: pd.DataFrame
    report_path: Path


_TEMPLATE = """<!doctype html>
<html><head><meta charset="utf-8"><title>replay batch</title>
<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}
td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}</style></head><body>
<h1>Replay batch: {{ rows|length }} recordings</h1>
<p>{{ ok }} replayed, {{ failed }} failed. One row per pass in <code>passes.parquet</code>.</p>
<table><tr><th>#</th><th>input</th><th>status</th><th>pass (s)</th><th>frames kept</th>
<th>records lost</th><th>samples missing</th><th>critical</th><th>warning</th>
<th>final spin (rpm)</th><th>max nutation (deg)</th><th>report</th></tr>
{% for r in rows %}<tr><td>{{ r.index }}</td><td>{{ r.input }}</td>
<td>{{ r.status }}{% if r.error %}: {{ r.error }}{% endif %}</td>
<td>{{ r.pass_length_s }}</td><td>{{ r.frames_kept }}</td><td>{{ r.records_lost }}</td>
<td>{{ r.samples_missing }}</td><td>{{ r.anomalies_critical }}</td>
<td>{{ r.anomalies_warning }}</td><td>{{ r.best_final_spin_rpm }}</td>
<td>{{ r.best_max_nutation_deg }}</td>
<td>{% if r.link %}<a href="{{ r.link }}">report</a>{% endif %}</td></tr>{% endfor %}
</table></body></html>
"""


def write_batch_report(table: pd.DataFrame, out_dir: Path) -> Path:
    rows = []
    for r in table.to_dict("records"):
        report = r.get("report")
        r["link"] = (Path(str(report)).relative_to(out_dir).as_posix()
                     if isinstance(report, str) and report else "")
        rows.append(r)
    html = jinja2.Environment(autoescape=True).from_string(_TEMPLATE).render(
        rows=rows, ok=int((table["status"] == "ok").sum()),
        failed=int((table["status"] == "failed").sum()))
    path = out_dir / "batch.html"
    path.write_text(html, encoding="utf-8")
    return path


def run_batch(inputs: Sequence[Path], out_dir: Path, *, scheduler: str | None = None,
              workers: int | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> BatchResult:
    """Replay every input on Dask; rows written as they finish, the table sorted by index."""
    out_dir = out_dir.resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    store = RowStore(out_dir, COLUMNS, table="passes.parquet")

    def collect(row: dict[str, Any]) -> None:
        store.write(row)
        if on_row is not None:
            on_row(row)

    def lost(index: int, exc: BaseException) -> dict[str, Any]:
        return {"index": index, "input": str(inputs[index]), "status": "failed",
                "error": f"{type(exc).__name__}: {exc}".splitlines()[0]}

    try:
        with open_client(scheduler, workers) as client:
            calls = [(i, (i, str(Path(p).resolve()), str(out_dir))) for i, p in enumerate(inputs)]
            run_tasks(client, batch_task, calls, collect, lost, warm=WARM_MODULES)
    finally:
        table = store.compact()
        report = write_batch_report(table, out_dir)
    return BatchResult(table, report)
