"""``Recording``: what every decoder returns, whatever the file format."""

from __future__ import annotations

from dataclasses import dataclass, field

from .frames import Frame
from .report import DecodeReport


@dataclass
class Recording:
    """A decoded recording.

    frames: the intact frames, in stream order (the order they appear in the file).
    report: what could not be kept and every irregularity seen (DESIGN.md principle 4).
    metadata: string key/values carried by the file (MCAP metadata; CAN logs carry few).
    log_times_ns: ground receive time of each frame, ns since the Unix epoch, parallel to
        ``frames`` (advisory: several CAN log formats alter it), or None when the file has none.
    format: "blf", "asc", "log", "csv", "trc" or "mcap".
    """

    frames: list[Frame]
    report: DecodeReport
    metadata: dict[str, str] = field(default_factory=dict)
    log_times_ns: list[int] | None = None
    format: str = ""
