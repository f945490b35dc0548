"""A whole campaign: plan the missing runs, run them on Dask, keep every row, write the report.

Output directory: ``spec.toml`` (the resolved spec; --resume refuses a different one),
``runs.parquet`` (one row per run), ``parts/`` (rows of an unfinished campaign), ``runs/``
(the files of the runs the keep policy keeps) and ``campaign.html``.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from ..errors import UsageError
from .engine import open_client, run_tasks
from .report import write_campaign_report
from .run import column_types, failed_row, rerun_command, run_task
from .spec import CampaignSpec
from .store import RowStore


@dataclass(frozen=True)
class CampaignResult:
    """The runs table (sorted by index), the report path and how many runs this call did."""

    table: pd.DataFrame
    report_path: Path
    ran: int


def _plan_identity(toml: str) -> dict[str, Any]:
    data = tomllib.loads(toml)
    data.pop("runs", None)  # more (or fewer) runs extend the same campaign
    return data


def prepare(spec: CampaignSpec, out_dir: Path, resume: bool) -> tuple[RowStore, list[int]]:
    """The row store of ``out_dir`` and the run indices still to do."""
    store = RowStore(out_dir, column_types(spec))
    saved = out_dir / "spec.toml"
    if saved.exists():
        if not resume and (store.path.exists() or store.parts.exists()):
            raise UsageError(f"{out_dir} already holds a campaign: add --resume to complete it, "
                             "or choose another --out")
        if resume and _plan_identity(saved.read_text(encoding="utf-8")) != _plan_identity(
                spec.toml):
            raise UsageError(f"--resume: the spec differs from {saved}; use another --out")
    out_dir.mkdir(parents=True, exist_ok=True)
    saved.write_text(spec.toml, encoding="utf-8")
    done = store.done() if resume else set()
    return store, [i for i in range(spec.total_runs) if i not in done]


def run_campaign(
    spec: CampaignSpec,
    out_dir: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> CampaignResult:
    """Run the missing runs of ``spec`` into ``out_dir``. Rows are written as they finish; on
    Ctrl-C (KeyboardInterrupt) the finished rows are compacted and reported, then it re-raises.
    """
    out_dir = out_dir.resolve()
    store, todo = prepare(spec, out_dir, resume)
    ran = 0

    def collect(row: dict[str, Any]) -> None:
        nonlocal ran
        store.write(row)
        ran += 1
        if on_row is not None:
            on_row(row)

    def lost(index: int, exc: BaseException) -> dict[str, Any]:
        return failed_row(spec, index, f"{type(exc).__name__}: {exc}") | {
            "wall_s": float("nan"), "worker": ""}

    try:
        if todo:
            with open_client(scheduler, workers) as client:
                calls = [(i, (spec, i, str(out_dir))) for i in todo]
                run_tasks(client, run_task, calls, collect, lost)
    finally:
        table = store.compact()
        report = write_campaign_report(spec, table, out_dir, rerun_command(spec, 0))
    return CampaignResult(table, report, ran)
