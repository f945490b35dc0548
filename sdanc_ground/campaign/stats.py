"""Probability of an outcome from counts: Wilson score intervals and level crossings."""

from __future__ import annotations

import math
from collections.abc import Sequence

Z95 = 1.959963984540054
"""The two-sided 95 % normal quantile."""


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float, float]:
    """(estimate, low, high) of a binomial proportion with the Wilson score interval."""
    if n == 0:
        return math.nan, 0.0, 1.0
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n))
    return p, max(0.0, centre - half), min(1.0, centre + half)


def crossing(x: Sequence[float], p: Sequence[float], level: float) -> float | None:
    """The first x (linear interpolation) where ``p`` falls from at or above ``level`` to below
    it, scanning in increasing x; None if it never does inside the range."""
    pairs = sorted(zip(x, p, strict=True))
    for (x0, p0), (x1, p1) in zip(pairs, pairs[1:], strict=False):
        if p0 >= level > p1:
            return x0 + (p0 - level) / (p0 - p1) * (x1 - x0)
    return None
