"""The reconstruction table as ``reconstruction.csv`` and ``reconstruction.parquet``.

One row per control cycle (the columns of ``replay.reconstruction_table``: the rerun, the ground
best estimate ``best_*`` with one-sigma ``sigma_*``, the telemetered onboard ``onboard_*``), in
the table's own units (s, rpm, rad/s, deg, mrad, ms).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

CSV_NAME = "reconstruction.csv"
PARQUET_NAME = "reconstruction.parquet"
ROWS_PER_BATCH = 1 << 16
"""Rows converted to Arrow and written at once (a Parquet row group): the copy Arrow makes stays
a few MB however long the pass, and the cost per row stays flat."""


def write_tables(rec: pd.DataFrame, out_dir: Path) -> tuple[Path, Path]:
    """Write the table as CSV and Parquet into ``out_dir``; returns (csv path, parquet path).

    Both are written ``ROWS_PER_BATCH`` rows at a time (pyarrow: pandas' CSV writer is 10x
    slower); the CSV is byte for byte the one a single ``write_csv`` of the table gives."""
    csv_path, parquet_path = out_dir / CSV_NAME, out_dir / PARQUET_NAME
    schema = pa.Schema.from_pandas(rec, preserve_index=False)
    with pa_csv.CSVWriter(csv_path, schema) as csv, pq.ParquetWriter(parquet_path, schema) as pqw:
        for start in range(0, max(len(rec), 1), ROWS_PER_BATCH):
            batch = pa.Table.from_pandas(rec.iloc[start:start + ROWS_PER_BATCH], schema=schema,
                                         preserve_index=False)
            csv.write_table(batch)
            pqw.write_table(batch)
    return csv_path, parquet_path
