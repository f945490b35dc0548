"""sdanc-ground: ground analysis for spin-stabilised spacecraft under the Galileo SDANC."""

import os
from functools import cache

# The linear algebra here is small (4x4 Riccati solves, least squares of a few hundred columns).
# Multi-threaded OpenBLAS spends far longer spinning its threads than computing at these sizes
# (measured: a 850 x 100 least squares took 0.85 s with threads, 3 ms without, on 2 cores), so
# unless the user chose otherwise, BLAS runs single-threaded. This must precede numpy's import.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")



@cache
def software_version() -> str:
    """This package's installed version, looked up on first use (importlib.metadata costs about
    40 ms, a third of ``sdanc-ground --help``); "0.0.0+unknown" in a source tree never
    installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("sdanc-ground")
    except PackageNotFoundError:
        return "0.0.0+unknown"


def __getattr__(name: str) -> str:
    """``sdanc_ground.__version__``: ``software_version()`` (PEP 562, so that importing the
    package does not look it up)."""
    if name == "__version__":
        return software_version()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
