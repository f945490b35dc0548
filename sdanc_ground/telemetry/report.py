"""The DecodeReport: every frame a decoder could not keep, and every irregularity it saw.

A decoder never drops damage silently (DESIGN.md principle 4): each problem becomes one
``DecodeIssue`` that says what (``kind``), where (record number, byte offset, line number or
chunk), why (``detail``) and how many frames were lost with it.

``frames_lost`` counts records that could not become a kept frame: for CAN logs these are CAN
frames (one frame kind such as housekeeping travels in several CAN messages, and each damaged or
orphaned message counts once), for MCAP the messages; for ``sequence_gap`` the frames missing
upstream as told by the wrapping sequence counter.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any

ISSUE_KINDS = (
    "sequence_gap",  # clock and counter advanced together past missing samples (a gap)
    "sequence_wrap",  # the counter wrapped (informational; no longer raised by the checks)
    "duplicate",  # the same frame twice
    "out_of_order",  # a frame older than one already seen
    "clock_jump",  # the spacecraft clock stepped while the sequence counter continued
    "sequence_jump",  # the sequence counter jumped while the clock continued (nothing lost)
    "corrupt_field",  # one sample's SCLK or counter disagreed with both neighbours
    "unknown_id",  # a CAN identifier / MCAP channel the contract does not define
    "wrong_length",  # a payload of the wrong size for its identifier
    "bad_crc",  # a chunk or record whose checksum failed
    "truncated",  # the file ends early
    "garbage",  # bytes or lines that are not a record at all
    "incomplete",  # a frame sent as several records (CAN messages) missing one of them
    "oversized",  # a chunk or container over the decompression cap (skipped, never inflated)
    "out_of_range",  # a record whose value the wire contract cannot carry (type, range, NaN)
)


@dataclass(frozen=True)
class DecodeIssue:
    """One problem: its kind, where it is, why, and the frames lost with it."""

    kind: str
    where: str
    detail: str
    frames_lost: int = 0
    sclk_ms: int | None = None


@dataclass
class DecodeReport:
    """What a decoder read and what it could not. ``frames_by_kind`` counts the frames kept;
    ``loss_by_kind`` (set by the replay, from the pass timeline): per kind ``kept``, ``lost``
    and ``sent`` (``kept + lost``; the string "unknown" where not inferable) and how."""

    source: str
    format: str
    schema_version: str | None = None
    frames_by_kind: dict[str, int] = field(default_factory=dict)
    issues: list[DecodeIssue] = field(default_factory=list)
    loss_by_kind: dict[str, dict[str, Any]] = field(default_factory=dict)

    def add(
        self, kind: str, where: str, detail: str, frames_lost: int = 0, sclk_ms: int | None = None
    ) -> None:
        """Record one problem. ``kind`` must be one of ``ISSUE_KINDS``."""
        if kind not in ISSUE_KINDS:
            raise ValueError(f"unknown decode issue kind {kind!r}")
        self.issues.append(DecodeIssue(kind, where, detail, frames_lost, sclk_ms))

    @property
    def frames_kept(self) -> int:
        return sum(self.frames_by_kind.values())

    @property
    def frames_lost(self) -> int:
        return sum(issue.frames_lost for issue in self.issues)

    @property
    def records_lost(self) -> int:
        """Records the decoder itself could not read (excludes gaps seen by the counter)."""
        return sum(i.frames_lost for i in self.issues if i.kind != "sequence_gap")

    @property
    def samples_missing(self) -> int:
        """Accelerometer samples the sequence counter says are missing, wherever they were lost
        (upstream, or in damage already counted in ``records_lost``)."""
        return sum(i.frames_lost for i in self.issues if i.kind == "sequence_gap")

    def counts(self) -> dict[str, int]:
        """Number of issues of each kind that occurred."""
        return dict(Counter(issue.kind for issue in self.issues))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DecodeReport:
        """Inverse of ``to_dict`` (derived members are recomputed, not read)."""
        return cls(
            source=data["source"],
            format=data["format"],
            schema_version=data.get("schema_version"),
            frames_by_kind=dict(data.get("frames_by_kind", {})),
            issues=[DecodeIssue(**issue) for issue in data.get("issues", [])],
            loss_by_kind=dict(data.get("loss_by_kind", {})),
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the ``decode`` member of anomalies.json; ``loss_by_kind`` only
        where the replay set it)."""
        out = {
            "source": self.source,
            "format": self.format,
            "schema_version": self.schema_version,
            "frames_kept": self.frames_kept,
            "frames_lost": self.frames_lost,
            "records_lost": self.records_lost,
            "samples_missing": self.samples_missing,
            "frames_by_kind": dict(sorted(self.frames_by_kind.items())),
            "issue_counts": dict(sorted(self.counts().items())),
            "issues": [asdict(issue) for issue in self.issues],
        }
        if self.loss_by_kind:
            out["loss_by_kind"] = dict(self.loss_by_kind)
        return out
