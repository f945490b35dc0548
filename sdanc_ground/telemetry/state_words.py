"""SDANC state snapshots <-> ``sdanc_state`` words (wire contract 1.1.0).

A snapshot is a tuple of IEEE-754 doubles whose element 0 is its own length L. On the wire each
double travels exactly, as ``words_per_double`` words of ``wire().rule("sdanc_state",
"word").bits`` bits (the low bits first: word 3i carries bits 0-21 of double i with the shipped
22-bit word); all words of one snapshot carry the clock of the cycle it was taken after.
``reassemble`` groups received words by that clock and keeps only complete snapshots: a snapshot
with a word missing, repeated with other bits, or a length that disagrees with its words is
incomplete and is counted, never used.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .contract import wire
from .frames import SdancState

_DOUBLE_BITS = 64


def word_bits() -> int:
    """Width of one snapshot word on the wire, bits (from the DBC)."""
    bits = wire().rule(SdancState.KIND, "word").bits
    if bits is None:
        raise RuntimeError("the DBC carries sdanc_state.word in parts: it has no single width")
    return bits


def words_per_double() -> int:
    """Words that carry one double."""
    return math.ceil(_DOUBLE_BITS / word_bits())


def state_frames(sclk_ms: int, values: Sequence[float]) -> list[SdancState]:
    """The ``sdanc_state`` frames of one snapshot taken after the cycle at ``sclk_ms``."""
    bits = word_bits()
    mask = (1 << bits) - 1
    per = words_per_double()
    out = []
    for i, x in enumerate(values):
        (u,) = struct.unpack("<Q", struct.pack("<d", x))
        for j in range(per):
            out.append(SdancState(sclk_ms, per * i + j, (u >> (bits * j)) & mask))
    return out


def _doubles(words: np.ndarray) -> tuple[float, ...]:
    """The doubles whose words (low bits first, ``words_per_double`` each) are ``words``."""
    bits = word_bits()
    per = words_per_double()
    w = np.asarray(words, dtype=np.uint64).reshape(-1, per)
    u = np.zeros(len(w), dtype=np.uint64)
    for j in range(per):
        u |= w[:, j] << np.uint64(bits * j)
    return tuple(u.view(np.float64).tolist())


@dataclass(frozen=True)
class Snapshots:
    """Reassembled snapshots: ``complete`` maps the clock of a snapshot's cycle (ms, as the
    frames carried it) to its doubles; ``incomplete`` lists the clocks of those that were not."""

    complete: dict[int, tuple[float, ...]]
    incomplete: tuple[int, ...]


def reassemble(clock: np.ndarray, index: np.ndarray, word: np.ndarray) -> Snapshots:
    """Group snapshot words (``clock``: the snapshot's clock or cycle each word carries,
    ``index``, ``word``: int arrays, any order) by clock and keep the complete snapshots."""
    order = np.lexsort((index, clock))
    c, i, w = (np.asarray(a, dtype=np.int64)[order] for a in (clock, index, word))
    repeat = np.zeros(len(c), dtype=bool)
    repeat[1:] = (c[1:] == c[:-1]) & (i[1:] == i[:-1])
    conflicted = set(c[repeat & np.r_[False, w[1:] != w[:-1]]].tolist())
    c, i, w = c[~repeat], i[~repeat], w[~repeat]
    if not len(c):
        return Snapshots({}, ())
    per = words_per_double()
    starts = np.flatnonzero(np.r_[True, c[1:] != c[:-1]])
    ends = np.r_[starts[1:], len(c)]
    complete: dict[int, tuple[float, ...]] = {}
    incomplete = []
    for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
        sclk, idx, words = int(c[a]), i[a:b], w[a:b]
        ok = sclk not in conflicted and b - a >= per and np.array_equal(idx[:per], range(per))
        if ok:
            length = _doubles(words[:per])[0]
            n = per * int(length) if math.isfinite(length) and 1 <= length <= b - a else -1
            ok = n == b - a and np.array_equal(idx, np.arange(n))
        if ok:
            complete[sclk] = _doubles(words)
        else:
            incomplete.append(sclk)
    return Snapshots(complete, tuple(sorted(incomplete)))
