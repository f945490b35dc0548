"""Build hook: the SDANC's per-cycle modules compiled by mypyc (docs/performance.md).

The same Python files are the source of the compiled build and of the pure one: mypyc turns each
into a C extension module that sits beside its ``.py`` (an editable install builds them in place)
and is imported instead of it. The results are the pure Python's bit for bit
(tests/sdanc/test_compiled.py runs both). ``SDANC_PURE_PYTHON=1`` at install time builds nothing
(a machine without a C compiler); everything then runs the ``.py`` files.
"""

import os

from setuptools import setup

COMPILED = ("acc_read", "controller", "event_chain", "gain_comp", "interfaces", "ncl", "sre",
            "tl", "tre", "zcd", "spin_down")
"""The modules of ``sdanc_ground/sdanc`` stepped every control cycle (snapshot and tunables are
not: they run at a restore and at construction)."""

ext_modules = []
if os.environ.get("SDANC_PURE_PYTHON") != "1":
    from mypyc.build import mypycify

    ext_modules = mypycify(
        [f"sdanc_ground/sdanc/{name}.py" for name in COMPILED] + ["--ignore-missing-imports"],
        opt_level="3", group_name="sdanc_ground.sdanc")
setup(ext_modules=ext_modules)
