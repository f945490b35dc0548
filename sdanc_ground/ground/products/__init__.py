"""The ``write`` stage of the replay: every post-pass product into the output directory.

* ``reconstruction.csv`` and ``reconstruction.parquet`` (``tables``): one row per control cycle;
* ``anomalies.json`` (``anomalies_json``): the anomalies and the DecodeReport;
* ``report.html`` with its PNG figures (``report``, ``figures``);
* ``reconstruction.mcap`` (``reconstruction_mcap``): the telemetry plus the ground channels, for
  Foxglove (layout: ``docs/foxglove-layout.json``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ...telemetry.recording import Recording
from ...telemetry.report import DecodeReport
from ..events import Anomaly
from .anomalies_json import write_anomalies_json
from .reconstruction_mcap import write_reconstruction_mcap
from .report import write_report
from .tables import write_tables


@dataclass(frozen=True)
class Products:
    """The paths of the files ``write`` produced."""

    csv: Path
    parquet: Path
    anomalies_json: Path
    report: Path
    reconstruction_mcap: Path


def write(
    out_dir: Path,
    *,
    reconstruction: pd.DataFrame,
    anomalies: Sequence[Anomaly],
    decode: DecodeReport,
    recording: Recording,
    metadata: Mapping[str, str],
    input_path: Path,
    summary: Sequence[tuple[str, str]],
) -> Products:
    """Write every product of one replay into ``out_dir`` (created if missing).

    reconstruction: the per-cycle table (``replay.reconstruction_table``); anomalies: the
    detectors' events; decode: the recording's DecodeReport; recording: the decoded input (its
    format and frames); metadata: the recording's metadata fit to show (the configure stage's:
    a v1 recording's scenario cut to its onboard part); input_path: the file replayed;
    summary: (label, text) rows shown at the top of the report.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    csv, parquet = write_tables(reconstruction, out_dir)
    doc = write_anomalies_json(out_dir, input_path, decode, anomalies)
    report = write_report(
        out_dir, title=input_path.name, rec=reconstruction, anomalies=anomalies,
        decode=decode.to_dict(), metadata=dict(metadata), summary=summary,
    )
    mcap = write_reconstruction_mcap(out_dir, rec=reconstruction, anomalies=anomalies,
                                     recording=recording, metadata=metadata,
                                     input_path=input_path)
    return Products(csv, parquet, doc, report, mcap)


__all__ = ["Products", "write"]
