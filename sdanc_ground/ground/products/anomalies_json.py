"""``anomalies.json``: the anomalies and the whole DecodeReport, for machines.

Members: ``input`` (the input path), ``schema_version`` (the wire contract the recording states),
``software_version``, ``anomalies`` (``Anomaly.to_dict()`` each, in detection order) and
``decode`` (``DecodeReport.to_dict()``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ... import software_version
from ...telemetry.report import DecodeReport
from ..events import Anomaly

FILE_NAME = "anomalies.json"


def anomalies_document(input_path: Path, report: DecodeReport,
                       anomalies: Sequence[Anomaly]) -> dict:
    """The JSON document, as a dict."""
    return {
        "input": str(input_path),
        "schema_version": report.schema_version,
        "software_version": software_version(),
        "anomalies": [a.to_dict() for a in anomalies],
        "decode": report.to_dict(),
    }


def write_anomalies_json(out_dir: Path, input_path: Path, report: DecodeReport,
                         anomalies: Sequence[Anomaly]) -> Path:
    """Write ``anomalies.json`` into ``out_dir``; returns its path."""
    path = out_dir / FILE_NAME
    doc = anomalies_document(input_path, report, anomalies)
    path.write_text(json.dumps(doc, indent=2, default=json_default), encoding="utf-8")
    return path


def json_default(value):
    """JSON for the numpy scalars that evidence dicts may hold."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
