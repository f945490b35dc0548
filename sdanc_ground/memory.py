"""Returning freed memory to the system.

numpy's arrays of a few MB come from the C heap, and glibc keeps what is freed there for reuse:
after the replay drops a recording's decoded frames (hundreds of MB on a long pass) its resident
size would not shrink, and every worker forked later would start that large. ``give_back`` asks
the allocator to return the free pages (glibc ``malloc_trim``). ``map_large_blocks`` makes a
process (a worker whose many per-cycle temporaries would otherwise pile up in the heap) take
every block from a size on straight from the system, so that freeing it returns it. Elsewhere
than glibc both do nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
from functools import lru_cache

M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameter (malloc.h): blocks from this size on are mapped, not heap."""


@lru_cache(maxsize=2)
def _glibc(name: str):
    """A glibc allocator function, or None where there is none (another libc, another system)."""
    if not sys.platform.startswith("linux"):
        return None
    lib = ctypes.util.find_library("c")
    try:
        return getattr(ctypes.CDLL(lib), name) if lib else None
    except (OSError, AttributeError):  # musl and others have no malloc_trim / mallopt
        return None


def give_back() -> bool:
    """Return the heap's free pages to the system; True where the allocator could be asked."""
    trim = _glibc("malloc_trim")
    if trim is None:
        return False
    trim(0)
    return True


def map_large_blocks(min_bytes: int) -> bool:
    """From now on, take blocks of ``min_bytes`` and more straight from the system (freed, they
    go back at once; each costs its page faults anew). For a worker process: it changes the
    whole process. True where the allocator took it."""
    mallopt = _glibc("mallopt")
    return mallopt is not None and mallopt(M_MMAP_THRESHOLD, int(min_bytes)) == 1
