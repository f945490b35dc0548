"""``kernel`` compiled by numba: the same source, for runs long enough to repay numba's load.

The helpers are registered as jitable (they stay plain Python functions, and compiled code that
calls them compiles them inline); the two entry points the plant calls are jitted with
``cache=True`` (machine code kept in ``plant/__pycache__``: only the first process after an edit or
an install compiles, about 3 s) and no fastmath, so the compiled code performs the same IEEE
operations in the same order as the Python source.

Importing this module costs what numba costs to load, about 0.1 s for numba itself and 0.3 s at the
first call (numba's registries, which import scipy.linalg): more than the Python kernel spends on a
900 s flight, far less than it spends on a day. ``plant.COMPILE_FROM_S`` makes the choice.
"""

from __future__ import annotations

from pathlib import Path

from numba import njit
from numba.extending import register_jitable

from ..python_source import load_python_source

# the kernel's source file itself (the installed ``kernel`` is built by mypyc from it)
kernel = load_python_source(__package__, Path(__file__).with_name("kernel.py"))

for _helper in (kernel.theta_over_ht, kernel.sink_gain, kernel.rhs, kernel.body_sun_xy,
                kernel.azimuth_rate, kernel.wrap, kernel.hermite_root):
    register_jitable(_helper)

rk4_scan = njit(cache=True, nogil=True)(kernel.rk4_scan)
sink_gain = njit(cache=True, nogil=True)(kernel.sink_gain)
rhs = njit(cache=True, nogil=True)(kernel.rhs)  # not on the plant's path: the tests compare it
