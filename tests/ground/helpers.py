"""Helpers shared by the ground tests: a BLF made beside a simulated MCAP, the comparison of a
replay's products with a golden fixture's, and this process's child processes."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from sdanc_ground.telemetry.stream import open_stream, write_stream


def blf_beside(source: Path) -> Path:
    """``source/telemetry.blf``: the CAN log the spacecraft's CAN logger would have written of
    ``source/telemetry.mcap`` (made once)."""
    src = source / "telemetry.blf"
    if not src.exists():
        rec = open_stream(source / "telemetry.mcap")
        write_stream(list(rec.frames), src, "blf", rec.metadata)
    return src


SIGMA_RTOL = 1e-9
"""How closely the one-sigma columns must agree. They come from the inverse of a fit's normal
matrix, which on a short pass is poorly conditioned: the last bits of the BLAS's sums move them
from one set of wheels to the next (numpy 2.3.5, pandas 2.3.3, numba 0.65.1 -> numpy 2.4.6,
pandas 3.1.2, numba 0.68.1 moved sigma_spin_rpm of the 20 s garbage.blf by 1e-10 relative, 2e-12
rpm), while every state column stayed within 1e-12."""


def assert_same_reconstruction(got: Path, want: Path) -> None:
    """The two reconstruction.csv agree: the same columns, floats to 1e-12 (the sigma_*
    columns to ``SIGMA_RTOL``), the rest exactly."""
    a_tab, b_tab = pd.read_csv(got), pd.read_csv(want)
    assert list(a_tab.columns) == list(b_tab.columns)
    for col in b_tab.columns:
        a, b = a_tab[col].to_numpy(), b_tab[col].to_numpy()
        if a.dtype.kind == "f":
            rtol = SIGMA_RTOL if col.startswith("sigma_") else 1e-12
            assert np.allclose(a, b, rtol=rtol, atol=1e-12, equal_nan=True), col
        else:
            assert (a == b).all(), col


def children() -> list[int]:
    """The pids of this process's children, running or zombies (from /proc)."""
    out = []
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                with open(f"/proc/{p}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == os.getpid():
                        out.append(int(p))
            except (FileNotFoundError, ProcessLookupError):
                pass
    return out
