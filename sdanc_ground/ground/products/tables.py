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


def write_tables(rec: pd.DataFrame, out_dir: Path) -> tuple[Path, Path]:
    """Write the table as CSV and Parquet into ``out_dir``; returns (csv path, parquet path)."""
    table = pa.Table.from_pandas(rec, preserve_index=False)
    csv_path, parquet_path = out_dir / CSV_NAME, out_dir / PARQUET_NAME
    pa_csv.write_csv(table, csv_path)  # pandas' writer is 10x slower
    pq.write_table(table, parquet_path)
    return csv_path, parquet_path
