"""sdanc-ground: ground analysis for spin-stabilised spacecraft under the Galileo SDANC."""

import os
from importlib.metadata import PackageNotFoundError, version

# The linear algebra here is small (4x4 Riccati solves, least squares of a few hundred columns).
# Multi-threaded OpenBLAS spends far longer spinning its threads than computing at these sizes
# (measured: a 850 x 100 least squares took 0.85 s with threads, 3 ms without, on 2 cores), so
# unless the user chose otherwise, BLAS runs single-threaded. This must precede numpy's import.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

try:
    __version__ = version("sdanc-ground")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"
