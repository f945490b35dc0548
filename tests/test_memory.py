"""``memory.give_back`` and ``memory.map_large_blocks``: freed memory goes back to the system
(glibc), measured on a fresh process's own resident size."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from sdanc_ground.memory import give_back

PRELUDE = """
import numpy as np
from sdanc_ground.memory import give_back, map_large_blocks

def rss_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
"""


def _run_fresh(body: str) -> None:
    """``body`` after ``PRELUDE`` in a fresh interpreter; it must exit 0."""
    done = subprocess.run([sys.executable, "-c", PRELUDE + textwrap.dedent(body)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_give_back_answers_where_it_can():
    assert give_back() in (True, False)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc malloc_trim")
def test_freed_arrays_leave_the_resident_size():
    # many arrays under glibc's mmap threshold (64 KB: the heap), one kept above them: freed,
    # they stay resident (the heap cannot shrink past the live one) until it is trimmed
    _run_fresh("""
        arrays = [np.ones(8000) for _ in range(8000)]  # 512 MB
        top = np.ones(8000)
        before = rss_mb()
        del arrays
        freed = rss_mb()
        assert freed > before - 50, (before, freed)  # without the trim nothing came back
        assert give_back()
        after = rss_mb()
        assert after < before - 400, (before, freed, after)
        assert top.sum() == 8000.0
    """)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_mapped_blocks_leave_at_once():
    _run_fresh("""
        assert map_large_blocks(32 << 10)
        arrays = [np.ones(8000) for _ in range(8000)]  # 64 KB each: mapped now
        top = np.ones(8000)
        before = rss_mb()
        del arrays
        assert rss_mb() < before - 400
        assert top.sum() == 8000.0
    """)
