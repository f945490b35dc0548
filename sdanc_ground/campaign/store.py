"""The results table on disk: one small parquet part per finished row, compacted into one table.

A row is written to ``parts/.NAME.tmp`` and renamed to ``parts/NAME.parquet`` (atomic on one
file system), so an interrupted campaign keeps every row it finished and never a half row. The
part of an index has one name: a row computed twice (a retried task) overwrites, never doubles.
``compact`` merges the table and the parts, sorted by index, with fixed dtypes, so the table is
the same whatever the number of workers or the order they finished in.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd


@dataclass(frozen=True)
class RowStore:
    """Rows of ``table`` (``runs.parquet``) under ``root``; ``columns`` maps name -> dtype."""

    root: Path
    columns: Mapping[str, str]
    table: str = "runs.parquet"

    @property
    def parts(self) -> Path:
        return self.root / "parts"

    @property
    def path(self) -> Path:
        return self.root / self.table

    def _frame(self, rows: list[Mapping[str, Any]]) -> pd.DataFrame:
        df = pd.DataFrame(list(rows), columns=list(self.columns))
        return df.astype(dict(self.columns))

    def write(self, row: Mapping[str, Any]) -> Path:
        """Write one row atomically; returns its part file."""
        self.parts.mkdir(parents=True, exist_ok=True)
        name = f"{int(row['index']):06d}.parquet"
        tmp = self.parts / f".{name}.tmp"
        self._frame([row]).to_parquet(tmp, index=False)
        final = self.parts / name
        os.replace(tmp, final)
        return final

    def read(self) -> pd.DataFrame:
        """Every finished row (table and parts), one per index, sorted by index."""
        frames = []
        if self.path.exists():
            frames.append(pd.read_parquet(self.path))
        if self.parts.exists():
            frames += [pd.read_parquet(p) for p in sorted(self.parts.glob("*.parquet"))]
        frames = [f.astype(dict(self.columns)) for f in frames if len(f)]
        if not frames:
            return self._frame([])
        df = pd.concat(frames, ignore_index=True)
        df = df.drop_duplicates("index", keep="last").sort_values("index", kind="stable")
        return df.reset_index(drop=True)[list(self.columns)]

    def done(self) -> set[int]:
        """Indices that have a row."""
        return set(int(i) for i in self.read()["index"])

    def compact(self) -> pd.DataFrame:
        """Merge the parts into the table (written to a temporary name, then renamed)."""
        df = self.read()
        tmp = self.root / f".{self.table}.tmp"
        self.root.mkdir(parents=True, exist_ok=True)
        df.to_parquet(tmp, index=False)
        os.replace(tmp, self.path)
        if self.parts.exists():
            for p in self.parts.glob("*.parquet"):
                p.unlink()
        return df
