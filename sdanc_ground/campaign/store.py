"""The results table on disk: each finished row appended to a log, compacted into one table.

A row is one JSON line appended to ``rows.jsonl`` by a single ``write`` (floats written with
``repr``, so they read back bit for bit): an interrupted campaign keeps every row it finished.
A line cut short by a kill is not a row: reading skips it and the next append first cuts it
off. The log may hold an index twice (a run retried after its row was written): the last one
counts. ``compact`` merges the table and the log, sorted by index, with fixed dtypes, so the
table is the same whatever the number of workers or the order they finished in.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python value JSON knows; a missing value (pd.NA) as null."""
    if value is pd.NA:
        return None
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"cannot store {type(value).__name__} in a row")


@dataclass(frozen=True)
class RowStore:
    """Rows of ``table`` (``runs.parquet``) under ``root``; ``columns`` maps name -> dtype."""

    root: Path
    columns: Mapping[str, str]
    table: str = "runs.parquet"

    @property
    def log(self) -> Path:
        """The rows finished since the last compaction, one JSON object per line."""
        return self.root / f"{Path(self.table).stem}.jsonl"

    @property
    def path(self) -> Path:
        return self.root / self.table

    def _frame(self, rows: list[Mapping[str, Any]]) -> pd.DataFrame:
        df = pd.DataFrame(list(rows), columns=list(self.columns))
        return df.astype(dict(self.columns))

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (one line, one ``write``)."""
        line = json.dumps({k: row[k] for k in self.columns if k in row}, default=_plain)
        self.root.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.log, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            size = os.fstat(fd).st_size
            if size and os.pread(fd, 1, size - 1) != b"\n":
                _cut_torn_line(fd, size)
            os.write(fd, (line + "\n").encode("utf-8"))
        finally:
            os.close(fd)

    def _logged(self) -> list[dict[str, Any]]:
        if not self.log.exists():
            return []
        rows = []
        for line in self.log.read_text(encoding="utf-8").splitlines(keepends=True):
            if line.endswith("\n"):  # a line without its newline was cut short by a kill
                rows.append(json.loads(line))
        return rows

    def read(self) -> pd.DataFrame:
        """Every finished row (table and log), one per index, sorted by index."""
        frames = []
        if self.path.exists():
            frames.append(pd.read_parquet(self.path).astype(dict(self.columns)))
        logged = self._logged()
        if logged:
            frames.append(self._frame(logged))
        frames = [f for f in frames if len(f)]
        if not frames:
            return self._frame([])
        df = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
        df = df.drop_duplicates("index", keep="last").sort_values("index", kind="stable")
        return df.reset_index(drop=True)[list(self.columns)]

    def done(self) -> set[int]:
        """Indices that have a row."""
        return set(int(i) for i in self.read()["index"])

    def has_rows(self) -> bool:
        """Whether a table or a log of rows is there."""
        return self.path.exists() or self.log.exists()

    def compact(self) -> pd.DataFrame:
        """Merge the log into the table (written to a temporary name, then renamed)."""
        df = self.read()
        tmp = self.root / f".{self.table}.tmp"
        self.root.mkdir(parents=True, exist_ok=True)
        df.to_parquet(tmp, index=False)
        os.replace(tmp, self.path)
        self.log.unlink(missing_ok=True)
        return df


def _cut_torn_line(fd: int, size: int) -> None:
    """Truncate the open log ``fd`` of ``size`` bytes after its last newline."""
    tail = os.pread(fd, size, 0)
    os.ftruncate(fd, tail.rfind(b"\n") + 1)
