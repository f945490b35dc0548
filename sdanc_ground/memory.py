"""Returning freed memory to the system.

numpy's arrays of a few MB come from the C heap, and glibc keeps what is freed there for reuse:
after the replay drops a recording's decoded frames (hundreds of MB on a long pass) its resident
size would not shrink, and every worker forked later would start that large. ``give_back`` asks
the allocator to return the free pages (glibc ``malloc_trim``); elsewhere it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
from functools import lru_cache


@lru_cache(maxsize=1)
def _trim():
    """glibc's ``malloc_trim``, or None where there is none (another libc, another system)."""
    if not sys.platform.startswith("linux"):
        return None
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name).malloc_trim if name else None
    except (OSError, AttributeError):  # musl and others have no malloc_trim
        return None


def give_back() -> bool:
    """Return the heap's free pages to the system; True where the allocator could be asked."""
    trim = _trim()
    if trim is None:
        return False
    trim(0)
    return True
