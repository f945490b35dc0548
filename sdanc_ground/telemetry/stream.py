"""Open and write recordings in any supported format.

``open_stream(path)`` finds the format from the content (BLF and MCAP magic, header lines of ASC,
TRC, python-can CSV, candump lines), falling back to the suffix, and returns a ``Recording`` whose
DecodeReport also holds the format-independent sequence checks. ``write_stream`` writes frames in
any format.
"""

from __future__ import annotations

import gc
from collections import Counter
from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path

import telemetry_schemas as ts

from ..errors import InputUnreadableError, UsageError
from .can_codec import CanFrameAssembler, default_codec
from .can_formats import (
    CAN_FORMATS,
    format_from_suffix,
    read_blf,
    read_text,
    sniff_format,
    write_can,
)
from .frames import Frame
from .recording import Recording
from .report import DecodeReport
from .sequence import check_sequence

FORMATS = ("mcap", *CAN_FORMATS)

__all__ = ["FORMATS", "Recording", "detect_format", "open_stream", "write_stream"]


def detect_format(path: str | Path) -> str:
    """The format of a recording, from its content first and its suffix second."""
    path = Path(path)
    try:
        fmt = sniff_format(path)
    except OSError as exc:
        raise InputUnreadableError(f"{path}: cannot read: {exc.strerror or exc}") from None
    fmt = fmt or format_from_suffix(path)
    if fmt is None:
        raise InputUnreadableError(
            f"{path}: not a recording this toolkit reads (expected one of {', '.join(FORMATS)})"
        )
    return fmt


def open_stream(path: str | Path) -> Recording:
    """Decode a recording of any supported format.

    Keeps every intact frame it can reach, reports everything else in ``Recording.report``;
    raises InputUnreadableError (one line naming the file) when nothing can be decoded.
    """
    path = Path(path)
    fmt = detect_format(path)
    if fmt == "mcap":
        from .mcap_reader import read_mcap

        rec = read_mcap(path)
        rec.format = rec.format or "mcap"
    else:
        rec = _read_can(path, fmt)
    with _gc_paused():
        check_sequence(rec.frames, rec.report)
    return rec


@contextmanager
def _gc_paused():
    """Decoding allocates ~10 objects per frame and none of them cyclic: pausing the cyclic
    garbage collector saves its repeated scans of the growing frame list (~20% on long files)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _read_can(path: Path, fmt: str) -> Recording:
    report = DecodeReport(str(path), fmt)
    asm = CanFrameAssembler(default_codec(), report)
    try:
        with _gc_paused():
            if fmt == "blf":
                read_blf(path, asm, report)
            else:
                read_text(path, fmt, asm, report)
    except OSError as exc:
        raise InputUnreadableError(f"{path}: cannot read: {exc.strerror or exc}") from None
    asm.finish(truncated=any(i.kind == "truncated" for i in report.issues))
    if not asm.version_seen and asm.messages_seen:
        report.add("garbage", "start of file",
                   "no schema-version message: the log's beginning is damaged or it was not "
                   "written against this contract")
    report.frames_by_kind = dict(Counter(f.KIND for f in asm.frames))
    if not asm.frames:
        counts = report.counts()
        why = ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "no CAN messages"
        raise InputUnreadableError(f"{path}: no frame could be decoded as {fmt} ({why})")
    return Recording(asm.frames, report, {}, list(asm.log_times_ns), fmt)


def write_stream(frames: Sequence[Frame], path: str | Path, fmt: str | None = None,
                 metadata: dict[str, str] | None = None) -> None:
    """Write ``frames`` to ``path`` as ``fmt`` (default: from the suffix).

    MCAP carries ``metadata`` (and the schema version and DBC); CAN logs carry the schema version
    in their first message but no metadata.
    """
    path = Path(path)
    fmt = fmt or format_from_suffix(path)
    if fmt not in FORMATS:
        raise UsageError(f"{path}: unknown output format {fmt!r} (one of {', '.join(FORMATS)})")
    frames = list(frames)
    if fmt == "mcap":
        from .mcap_writer import write_mcap

        meta = {str(k): str(v) for k, v in (metadata or {}).items()}
        write_mcap(path, frames, metadata=meta, dbc_text=ts.dbc_text())
    else:
        write_can(frames, path, fmt)
