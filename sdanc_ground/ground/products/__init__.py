"""The ``write`` stage of the replay: every post-pass product into the output directory.

* ``reconstruction.csv`` and ``reconstruction.parquet`` (``tables``): one row per control cycle,
  started ahead (``start_tables``) so that they are written while the detectors run;
* ``anomalies.json`` (``anomalies_json``): the anomalies and the DecodeReport;
* ``report.html`` with its PNG figures (``report``, ``figures``);
* ``reconstruction.mcap`` (``reconstruction_mcap``): the telemetry plus the ground channels, for
  Foxglove (layout: ``docs/foxglove-layout.json``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import pandas as pd

from ...parallel import beside
from ...telemetry.recording import Recording
from ...telemetry.report import DecodeReport
from ..estimator_settings import WorkerSettings
from ..events import Anomaly
from .anomalies_json import write_anomalies_json
from .reconstruction_mcap import write_reconstruction_mcap
from .report import write_report
from .tables import write_tables


@dataclass(frozen=True)
class Products:
    """The paths of the files ``write`` produced, and the seconds each writer took (keys
    ``tables``, ``anomalies_json``, ``report``, ``reconstruction_mcap``)."""

    csv: Path
    parquet: Path
    anomalies_json: Path
    report: Path
    reconstruction_mcap: Path
    seconds: Mapping[str, float] = field(default_factory=dict)


Pending = Callable[[], Any]
"""Waits for a product started ahead (``start_tables``) and returns what its writer returned."""


def start_tables(reconstruction: pd.DataFrame, out_dir: Path,
                 timeout_s: float = WorkerSettings().report_s) -> Pending:
    """Start writing the CSV and Parquet tables in a forked worker (the table is all they need,
    so they are written while the detectors run); returns the function that waits for them:
    ((csv path, parquet path), wall seconds). Where no worker can be forked, or it stalls past
    ``timeout_s``, that function writes them itself."""
    out_dir.mkdir(parents=True, exist_ok=True)
    job = beside(_timed_tables, reconstruction, out_dir, timeout_s=timeout_s)
    if job is None:
        return partial(_timed_tables, reconstruction, out_dir)
    return job.result


def _timed_tables(reconstruction: pd.DataFrame, out_dir: Path) -> tuple[tuple[Path, Path], float]:
    t0 = time.perf_counter()
    return write_tables(reconstruction, out_dir), time.perf_counter() - t0


def write(
    out_dir: Path,
    *,
    tables: Pending,
    reconstruction: pd.DataFrame,
    anomalies: Sequence[Anomaly],
    decode: DecodeReport,
    recording: Recording,
    metadata: Mapping[str, str],
    input_path: Path,
    summary: Sequence[tuple[str, str]],
    report_timeout_s: float = WorkerSettings().report_s,
) -> Products:
    """Write every product of one replay into ``out_dir`` (created if missing).

    tables: the wait for the CSV and Parquet tables (``start_tables``, of the same
    reconstruction); reconstruction: the per-cycle table (``replay.reconstruction_table``);
    anomalies: the detectors' events; decode: the recording's DecodeReport; recording: the
    decoded input (its format and frames); metadata: the recording's metadata fit to show (the
    configure stage's: a v1 recording's scenario cut to its onboard part); input_path: the file
    replayed;
    summary: (label, text) rows shown at the top of the report. report_timeout_s: the longest
    the worker drawing the report may take before it is killed and the report drawn here, s.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    seconds: dict[str, float] = {}
    doc = _timed(seconds, "anomalies_json", write_anomalies_json, out_dir, input_path, decode,
                 anomalies)
    # the figures and the page are drawn in a worker while the MCAP is written here (on one
    # core, or if the worker stalls past ``report_timeout_s``, drawn here after)
    draw = partial(_timed_report, out_dir, title=input_path.name, rec=reconstruction,
                   anomalies=anomalies, decode=decode.to_dict(), metadata=dict(metadata),
                   summary=summary)
    job = beside(draw, timeout_s=report_timeout_s)
    mcap = _timed(seconds, "reconstruction_mcap", write_reconstruction_mcap, out_dir,
                  rec=reconstruction, anomalies=anomalies, recording=recording,
                  metadata=metadata, input_path=input_path)
    (csv, parquet), seconds["tables"] = tables()
    report, seconds["report"] = job.result() if job is not None else draw()
    return Products(csv, parquet, doc, report, mcap, seconds)


def _timed(seconds: dict[str, float], name: str, fn: Callable[..., Any], *args: Any,
           **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)``, its wall seconds recorded under ``name``."""
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    seconds[name] = time.perf_counter() - t0
    return out


def _timed_report(*args: Any, **kwargs: Any) -> tuple[Path, float]:
    """``write_report`` and its wall seconds (measured where it runs)."""
    t0 = time.perf_counter()
    return write_report(*args, **kwargs), time.perf_counter() - t0


__all__ = ["Pending", "Products", "start_tables", "write"]
