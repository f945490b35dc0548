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
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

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


def _doubles(words: Sequence[int]) -> tuple[float, ...]:
    bits = word_bits()
    per = words_per_double()
    out = []
    for i in range(0, len(words), per):
        u = 0
        for j in range(per):
            u |= words[i + j] << (bits * j)
        out.append(struct.unpack("<d", struct.pack("<Q", u))[0])
    return tuple(out)


@dataclass(frozen=True)
class Snapshots:
    """Reassembled snapshots: ``complete`` maps the clock of a snapshot's cycle (ms, as the
    frames carried it) to its doubles; ``incomplete`` lists the clocks of those that were not."""

    complete: dict[int, tuple[float, ...]]
    incomplete: tuple[int, ...]


def reassemble(frames: Iterable[SdancState]) -> Snapshots:
    """Group snapshot words by their clock and keep the complete snapshots."""
    groups: dict[int, dict[int, int]] = {}
    conflicted: set[int] = set()
    for f in frames:
        words = groups.setdefault(f.sclk_ms, {})
        if words.setdefault(f.index, f.word) != f.word:
            conflicted.add(f.sclk_ms)
    per = words_per_double()
    complete: dict[int, tuple[float, ...]] = {}
    incomplete = []
    for sclk, words in groups.items():
        head = [words.get(j) for j in range(per)]
        ok = sclk not in conflicted and None not in head
        if ok:
            length = _doubles(head)[0]
            n = per * int(length) if math.isfinite(length) and 1 <= length <= len(words) else -1
            ok = n == len(words) and all(j in words for j in range(n))
        if ok:
            complete[sclk] = _doubles([words[j] for j in range(n)])
        else:
            incomplete.append(sclk)
    return Snapshots(complete, tuple(sorted(incomplete)))
