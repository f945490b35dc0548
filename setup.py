"""Build hook: the SDANC's per-cycle modules, the plant's kernel and the smoother's passes
compiled by mypyc.

The same Python files are the source of the compiled build and of the pure one: mypyc turns each
into a C extension module that sits beside its ``.py`` (an editable install builds them in place)
and is imported instead of it. The results are the pure Python's bit for bit
(tests/sdanc/test_compiled.py runs both). ``SDANC_PURE_PYTHON=1`` at install time builds nothing
(a machine without a C compiler); everything then runs the ``.py`` files.
"""

import os

from setuptools import setup

COMPILED = tuple(f"sdanc_ground/sdanc/{name}.py" for name in (
    "acc_read", "controller", "event_chain", "gain_comp", "interfaces", "ncl", "sre", "tl", "tre",
    "zcd", "spin_down")) + ("sdanc_ground/plant/kernel.py",
                            "sdanc_ground/ground/smoother_kernel.py")
"""The modules of ``sdanc_ground/sdanc`` stepped every control cycle (snapshot and tunables are
not: they run at a restore and at construction), the plant's RK4 kernel and the ground
smoother's passes (both of which numba also compiles, from the same file, for long runs:
``plant/kernel_jit``, ``ground/smoother_kernel_jit``)."""

ext_modules = []
if os.environ.get("SDANC_PURE_PYTHON") != "1":
    from mypyc.build import mypycify

    # mypy checks the compiled files; what they import is analysed for types only (silent)
    ext_modules = mypycify([*COMPILED, "--ignore-missing-imports", "--follow-imports=silent"],
                           opt_level="3", group_name="sdanc_ground.compiled")
    for ext in ext_modules:
        # no fused multiply-add where the C compiler would contract a * b + c (the default on
        # aarch64): the built code must round as the Python source does
        ext.extra_compile_args = [*(ext.extra_compile_args or []), "-ffp-contract=off"]
setup(ext_modules=ext_modules)
