"""Two-column listings as the commands print them: names padded to the longest, two spaces."""

from __future__ import annotations

from collections.abc import Sequence


def aligned(rows: Sequence[tuple[str, str]]) -> list[str]:
    """One line per (name, text) row, the names left-aligned to the longest of them."""
    width = max((len(name) for name, _ in rows), default=0)
    return [f"{name:<{width}}  {text}" for name, text in rows]
