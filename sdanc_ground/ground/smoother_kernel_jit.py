"""``smoother_kernel.passes`` compiled by numba: the same source, for passes long enough to repay
numba's load.

Jitted with ``cache=True`` (machine code kept in ``ground/__pycache__``: only the first process
after an edit or an install compiles, about 1 s) and no fastmath, so the compiled code performs
the same IEEE operations in the same order as the Python source. Importing this module loads
numba; ``smoother.COMPILE_FROM_CYCLES`` decides when that pays.
"""

from __future__ import annotations

from pathlib import Path

from numba import njit

from ..python_source import load_python_source

# the passes' source file itself (the installed ``smoother_kernel`` is built by mypyc from it)
_source = load_python_source(__package__, Path(__file__).with_name("smoother_kernel.py"))

passes = njit(cache=True, nogil=True)(_source.passes)
