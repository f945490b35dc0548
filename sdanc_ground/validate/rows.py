"""One row of the ``validate`` table: a claim of the paper, its value, ours, pass or fail."""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Row:
    """One claim: its id, the claim, the paper's value, ours, and whether it passes."""

    id: int
    claim: str
    paper: str
    measured: str
    passed: bool

    def to_dict(self) -> dict:
        return asdict(self)
