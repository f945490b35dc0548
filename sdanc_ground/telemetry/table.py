"""The frame table: one row per frame, in stream order, engineering units (pandas).

Columns: ``kind``, ``sclk_ms`` (the frame's spacecraft clock; a sun pulse's leading edge floored
to ms), ``sclk_s``, ``utc`` (from the latest clock correlation, or the first one before any; NaT
without any), then every frame field of every kind (empty where a kind has no such field).
Integer fields are nullable ``Int64`` (exact), booleans ``boolean``, scaled values ``float64``.
"""

from __future__ import annotations

import dataclasses
import gc
from collections.abc import Sequence
from operator import attrgetter

import numpy as np
import pandas as pd

from .frames import FRAME_TYPES, ClockCorrelation, Frame, frame_sclk_ms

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
    """The frame table of ``frames`` (see the module docstring)."""
    was = gc.isenabled()
    gc.disable()  # no cycles are made here; the collector's scans of the frames cost ~20%
    try:
        return _frames_table(frames)
    finally:
        if was:
            gc.enable()


def _frames_table(frames: Sequence[Frame]) -> pd.DataFrame:
    n = len(frames)
    kinds = np.empty(n, dtype=object)
    sclk = np.zeros(n, dtype=np.int64)
    code = {cls: i for i, cls in enumerate(FRAME_TYPES)}
    codes = np.fromiter(map(code.__getitem__, map(type, frames)), np.int8, n)
    groups = {cls: np.flatnonzero(codes == c) for cls, c in code.items()}
    groups = {cls: idx for cls, idx in groups.items() if len(idx)}
    values: dict[str, np.ndarray] = {}
    present: dict[str, np.ndarray] = {}
    for name, typ in FIELD_COLUMNS.items():
        values[name] = np.zeros(n, dtype=_NUMPY[typ])
        present[name] = np.zeros(n, dtype=bool)
    for cls, idx in groups.items():
        fields = [f.name for f in dataclasses.fields(cls)]
        index = idx
        items = list(map(frames.__getitem__, idx.tolist()))
        kinds[index] = cls.KIND
        for name in fields:
            if name == "sclk_ms":
                sclk[index] = np.fromiter(map(attrgetter(name), items), np.int64, len(items))
            else:
                column = values[name]
                column[index] = np.fromiter(map(attrgetter(name), items), column.dtype,
                                            len(items))
                present[name][index] = True
        if "sclk_ms" not in fields:
            sclk[index] = np.fromiter(map(frame_sclk_ms, items), np.int64, len(items))
    out: dict[str, object] = {
        "kind": kinds,
        "sclk_ms": pd.arrays.IntegerArray(sclk, np.zeros(n, dtype=bool)),
        "sclk_s": sclk / 1000.0,
        "utc": _utc(frames, sclk, groups.get(ClockCorrelation)),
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


def _utc(frames: Sequence[Frame], sclk: np.ndarray, at: np.ndarray | None):
    if at is None:
        return pd.array([pd.NaT] * len(frames), dtype="datetime64[ns, UTC]")
    corr = [(i, frames[i]) for i in at.tolist()]
    starts = at
    which = np.searchsorted(starts, np.arange(len(frames)), side="right") - 1
    which[which < 0] = 0
    c_sclk = np.array([f.sclk_ms for _, f in corr], dtype=np.int64)[which]
    c_utc = np.array([f.utc_ns for _, f in corr], dtype=np.int64)[which]
    utc_ns = c_utc + (sclk - c_sclk) * 1_000_000
    return pd.to_datetime(utc_ns, unit="ns", utc=True)
