"""``smoother_kernel.passes`` compiled by numba: the same source, for passes long enough to repay
numba's load.

Jitted with ``cache=True`` (machine code kept in ``ground/__pycache__``: only the first process
after an edit or an install compiles, about 1 s) and no fastmath, so the compiled code performs
the same IEEE operations in the same order as the Python source. Importing this module loads
numba; ``smoother.COMPILE_FROM_CYCLES`` decides when that pays.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from numba import njit

# numba compiles Python functions: the kernel's source file itself, loaded as a module of its own
# (the installed ``smoother_kernel`` is a mypyc extension module built from the same file:
# setup.py). It is registered under its name: numba's cache finds the function's globals by
# importing it.
_spec = importlib.util.spec_from_file_location(f"{__package__}.smoother_kernel_source",
                                               Path(__file__).with_name("smoother_kernel.py"))
_source = sys.modules[_spec.name] = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_source)

passes = njit(cache=True, nogil=True)(_source.passes)
