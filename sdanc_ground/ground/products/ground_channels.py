"""The ground channels of ``reconstruction.mcap`` and their JSON messages.

Three channels, each defined by a JSON Schema in ``schemas/`` (shipped as package data):

* ``/sdanc/ground/rerun`` (``rerun.schema.json``) and ``/sdanc/ground/best``
  (``best.schema.json``): one message per control cycle, built from the reconstruction table.
  Each schema property names its table column (``x-column``); ``x-plus`` / ``x-minus`` add or
  subtract another column (the one-sigma band edges), ``x-convert`` converts units
  (``rpm->rad/s``, so the ground spin rate overlays the telemetered ``spin_rate_hat``).
  Non-finite values are written as JSON ``null``.
* ``/sdanc/ground/anomalies`` (``anomaly.schema.json``): one message per anomaly, a
  ``foxglove.Log`` message (so Foxglove's Log panel lists them) that also carries the anomaly's
  own fields.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ...params import RPM
from ..events import Anomaly

SCHEMA_DIR = Path(__file__).resolve().parent / "schemas"
SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"
CONVERSIONS = {"rpm->rad/s": RPM}
"""Unit conversions a schema property may ask for (``x-convert``), factor applied to the value."""
LOG_LEVELS = {"info": 2, "warning": 3, "critical": 4}
"""foxglove.LogLevel of each severity: INFO, WARNING, ERROR."""


@dataclass(frozen=True)
class GroundChannel:
    """One ground channel: topic, schema name and text, and the schema's properties in order."""

    topic: str
    schema_name: str
    schema_data: bytes
    properties: Mapping[str, Mapping[str, Any]]


def _channel(topic: str, schema_name: str, file_name: str) -> GroundChannel:
    data = (SCHEMA_DIR / file_name).read_bytes()
    return GroundChannel(topic, schema_name, data, json.loads(data)["properties"])


@lru_cache(maxsize=1)
def ground_channels() -> dict[str, GroundChannel]:
    """The three ground channels keyed ``rerun``, ``best``, ``anomalies``."""
    return {
        "rerun": _channel("/sdanc/ground/rerun", "sdanc.ground.rerun", "rerun.schema.json"),
        "best": _channel("/sdanc/ground/best", "sdanc.ground.best", "best.schema.json"),
        # Foxglove recognises the Log panel's messages by this schema name
        "anomalies": _channel("/sdanc/ground/anomalies", "foxglove.Log", "anomaly.schema.json"),
    }


def _column_texts(rec: pd.DataFrame, spec: Mapping[str, Any]) -> list[str]:
    """One property over all cycles, as JSON texts."""
    values = rec[spec["x-column"]].to_numpy()
    if "x-plus" in spec:
        values = values + rec[spec["x-plus"]].to_numpy()
    if "x-minus" in spec:
        values = values - rec[spec["x-minus"]].to_numpy()
    if "x-convert" in spec:
        values = values * CONVERSIONS[spec["x-convert"]]
    kind = spec["type"]
    if kind == "boolean":
        return ["true" if v else "false" for v in values.astype(bool).tolist()]
    if kind == "integer":
        return [str(v) for v in values.astype(np.int64).tolist()]
    values = values.astype(float)
    texts = list(map(repr, values.tolist()))  # the shortest text that reads back the same float
    for i in np.flatnonzero(~np.isfinite(values)).tolist():
        texts[i] = "null"
    return texts


def table_messages(channel: GroundChannel, rec: pd.DataFrame) -> list[bytes]:
    """The JSON message of every row of the reconstruction table, for ``rerun`` or ``best``."""
    names = list(channel.properties)
    template = "{" + ",".join(f'"{name}":%s' for name in names) + "}"
    columns = [_column_texts(rec, channel.properties[name]) for name in names]
    return [(template % row).encode() for row in zip(*columns, strict=True)]


def anomaly_message(anomaly: Anomaly, log_time_ns: int, file_name: str) -> bytes:
    """One anomaly as a foxglove.Log message with the anomaly's fields."""
    doc = {
        "timestamp": {"sec": log_time_ns // 1_000_000_000, "nsec": log_time_ns % 1_000_000_000},
        "level": LOG_LEVELS[anomaly.severity],
        "message": f"{anomaly.severity} {anomaly.kind}: {anomaly.summary}",
        "name": anomaly.kind,
        "file": file_name,
        "line": 0,
        "kind": anomaly.kind,
        "severity": anomaly.severity,
        "t_start": float(anomaly.t_start),
        "t_end": float(anomaly.t_end),
        "summary": anomaly.summary,
        "evidence": _plain(anomaly.evidence),
    }
    return json.dumps(doc, separators=(",", ":"), allow_nan=False).encode()


def _plain(value: Any) -> Any:
    """Evidence as strict JSON values: numpy scalars as Python ones, non-finite floats as None."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
