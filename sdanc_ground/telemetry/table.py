"""The frame table: one row per frame, in stream order, engineering units (pandas).

Columns: ``kind``, ``sclk_ms`` (the frame's spacecraft clock; a sun pulse's leading edge floored
to ms), ``sclk_s``, ``utc`` (from the latest clock correlation, or the first one before any; NaT
without any), then every frame field of every kind (empty where a kind has no such field).
Integer fields are nullable ``Int64`` (exact), booleans ``boolean``, scaled values ``float64``.
Built from the decoders' columns (``columns_table``) with numpy scatters, no per-frame Python work.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pandas as pd

from .columns import FrameColumns, columns_from_frames
from .frames import FRAME_TYPES, ClockCorrelation, Frame, SunPulse

BASE_COLUMNS = ("kind", "sclk_ms", "sclk_s", "utc")


def _field_columns() -> dict[str, str]:
    cols: dict[str, str] = {}
    for cls in FRAME_TYPES:
        for f in dataclasses.fields(cls):
            if f.name == "sclk_ms":
                continue
            cols.setdefault(f.name, str(f.type))
    return cols


FIELD_COLUMNS = _field_columns()
"""Frame field columns and their declared types (``int``, ``float``, ``bool``)."""
COLUMNS = (*BASE_COLUMNS, *FIELD_COLUMNS)

_NUMPY = {"int": np.int64, "float": np.float64, "bool": np.bool_}


def frames_table(frames: Sequence[Frame]) -> pd.DataFrame:
    """The frame table of frame objects (see the module docstring)."""
    return columns_table(columns_from_frames(frames))


def columns_table(columns: FrameColumns) -> pd.DataFrame:
    """The frame table of decoded columns (``Recording.columns``; see the module docstring)."""
    n = len(columns)
    kind_names = np.array([cls.KIND for cls in FRAME_TYPES], dtype=object)
    kinds = kind_names[columns.kinds.astype(np.intp)] if n else np.empty(0, dtype=object)
    sclk = np.zeros(n, dtype=np.int64)
    values: dict[str, np.ndarray] = {}
    present: dict[str, np.ndarray] = {}
    for name, typ in FIELD_COLUMNS.items():
        values[name] = np.zeros(n, dtype=_NUMPY[typ])
        present[name] = np.zeros(n, dtype=bool)
    for cls in FRAME_TYPES:
        idx = columns.positions(cls.KIND)
        if not len(idx):
            continue
        for name, col in columns.fields[cls.KIND].items():
            if name == "sclk_ms":
                sclk[idx] = col
            else:
                values[name][idx] = col
                present[name][idx] = True
        if cls is SunPulse:
            sclk[idx] = columns.fields[cls.KIND]["edge_us"] // 1000
    out: dict[str, object] = {
        "kind": kinds,
        "sclk_ms": pd.arrays.IntegerArray(sclk, np.zeros(n, dtype=bool)),
        "sclk_s": sclk / 1000.0,
        "utc": _utc(columns, sclk),
    }
    for name, typ in FIELD_COLUMNS.items():
        missing = ~present[name]
        if typ == "int":
            out[name] = pd.arrays.IntegerArray(values[name], missing)
        elif typ == "bool":
            out[name] = pd.arrays.BooleanArray(values[name], missing)
        else:
            column = values[name]
            column[missing] = np.nan
            out[name] = column
    return pd.DataFrame(out, index=pd.RangeIndex(n))


def _utc(columns: FrameColumns, sclk: np.ndarray):
    n = len(columns)
    starts = columns.positions(ClockCorrelation.KIND)
    if not len(starts):
        return pd.array([pd.NaT] * n, dtype="datetime64[ns, UTC]")
    corr = columns.fields[ClockCorrelation.KIND]
    which = np.searchsorted(starts, np.arange(n), side="right") - 1
    which[which < 0] = 0
    utc_ns = corr["utc_ns"][which] + (sclk - corr["sclk_ms"][which]) * 1_000_000
    return pd.to_datetime(utc_ns, unit="ns", utc=True)
