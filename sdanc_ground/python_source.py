"""A module's Python source loaded as a module of its own, for numba to compile.

The plant's kernel and the smoother's passes are built by mypyc at install time (setup.py): the
installed module is then an extension module, whose functions numba cannot compile. numba takes
them from the ``.py`` file instead, loaded here under ``<package>.<stem>_source`` and registered
in ``sys.modules``: numba's on-disk cache finds a function's globals by importing its module
(without the registration, loading the cache fails with ``'<dynamic>'``).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType


def load_python_source(package: str, path: Path) -> ModuleType:
    """The Python file ``path`` (a module of ``package``) loaded as ``<package>.<stem>_source``."""
    spec = importlib.util.spec_from_file_location(f"{package}.{path.stem}_source", path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {path} as Python source")
    module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
