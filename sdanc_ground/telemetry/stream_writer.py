"""Recordings written block by block, in any supported format (the write side only, so that the
simulator does not import the readers).

``open_frame_writer(path, fmt, metadata)`` returns a writer with ``write(frames)`` (the next block
of the stream), ``close()`` and ``abort()``; the file equals ``stream.write_stream`` of the whole
stream byte for byte.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import telemetry_schemas as ts

from .frames import Frame


class FrameWriter(Protocol):
    """A recording written block by block."""

    def write(self, frames: list[Frame]) -> None:
        """Append the next block of frames, in stream order."""

    def close(self) -> None:
        """Finish the file."""

    def abort(self) -> None:
        """Close the file as it is (the stream could not be completed)."""


def open_frame_writer(path: str | Path, fmt: str,
                      metadata: dict[str, str] | None = None) -> FrameWriter:
    """A block-by-block writer of ``fmt`` ("mcap" or a CAN log format) at ``path``.

    MCAP carries ``metadata`` (and the schema version and DBC); CAN logs carry the schema version
    in their first message but no metadata.
    """
    path = Path(path)
    if fmt == "mcap":
        from .mcap_writer import McapWriter

        meta = {str(k): str(v) for k, v in (metadata or {}).items()}
        return McapWriter(path, metadata=meta, dbc_text=ts.dbc_text())
    from .can_formats import CAN_FORMATS, CanLogWriter

    if fmt not in CAN_FORMATS:
        raise ValueError(f"not a recording format: {fmt!r}")
    return CanLogWriter(path, fmt)
