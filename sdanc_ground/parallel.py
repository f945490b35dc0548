"""Forked worker processes for the two places that use both cores (replay, validate).

Forking is cheap (no re-import) but unsafe in a process that runs other threads: a lock held by
one of them at the fork stays held in the child forever. ``fork_pool`` therefore gives a pool
only on a multi-core machine, in a process with a single thread; callers run sequentially
otherwise, with identical results.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context


def fork_pool(workers: int) -> ProcessPoolExecutor | None:
    """A pool of ``workers`` forked processes, or None where that is unsafe or pointless."""
    if workers < 1 or (os.cpu_count() or 1) < 2 or threading.active_count() > 1:
        return None
    return ProcessPoolExecutor(workers, mp_context=get_context("fork"))
