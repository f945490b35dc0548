"""Open and write recordings in any supported format.

``open_stream(path)`` finds the format from the content (BLF and MCAP magic, header lines of ASC,
TRC, python-can CSV, candump lines), falling back to the suffix, and returns a ``Recording`` whose
DecodeReport also holds the format-independent sequence checks. ``write_stream`` writes frames in
any format.
"""

from __future__ import annotations

import gc
import re
from collections import Counter
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import telemetry_schemas as ts

from ..errors import InputUnreadableError, UsageError
from .blf_reader import BLF_MAGIC, read_blf
from .can_codec import CanFrameAssembler, default_codec
from .can_formats import CAN_FORMATS, write_can
from .can_text import read_text
from .columns import columns_from_frames
from .frames import Frame
from .inputs import Input, InputLimits, open_input
from .mcap_reader import MAGIC as MCAP_MAGIC
from .mcap_reader import read_mcap
from .mcap_writer import write_mcap
from .recording import Recording
from .report import DecodeReport
from .sequence_columns import check_sequence_columns

FORMATS = ("mcap", *CAN_FORMATS)

_CANDUMP_LINE = re.compile(r"^\(\d+(\.\d+)?\)\s+\S+\s+[0-9A-Fa-f]+#")


def sniff_format(head: bytes) -> str | None:
    """The recording format from the head of its content ("blf", "mcap", "asc", ...) or None."""
    if head.startswith(BLF_MAGIC):
        return "blf"
    if head.startswith(MCAP_MAGIC):
        return "mcap"
    text = head.decode("utf-8", errors="replace")
    for line in text.splitlines()[:20]:
        s = line.strip()
        if not s:
            continue
        low = s.lower()
        if low.startswith(("date ", "base ", "begin triggerblock")):
            return "asc"
        if s.startswith(";$FILEVERSION") or s.startswith(";   Start time") or s.startswith(";"):
            return "trc"
        if low.startswith("timestamp,arbitration_id"):
            return "csv"
        if _CANDUMP_LINE.match(s):
            return "log"
        return None
    return None


def format_from_suffix(path: Path) -> str | None:
    """The format a file name's suffix names, or None."""
    suffix = path.suffix.lower().lstrip(".")
    return suffix if suffix in FORMATS else None

__all__ = [
    "FORMATS", "InputLimits", "Recording", "detect_format", "open_stream", "sniff_format",
    "write_stream",
]


def detect_format(path: str | Path, limits: InputLimits | None = None) -> str:
    """The format of a recording, from its content first and its suffix second."""
    src = open_input(path, limits or InputLimits())
    src.close()
    return _format(src)


def _format(src: Input) -> str:
    fmt = sniff_format(src.head) or format_from_suffix(src.path)
    if fmt is None:
        raise InputUnreadableError(
            f"{src.path}: not a recording this toolkit reads (expected one of {', '.join(FORMATS)})"
        )
    return fmt


def open_stream(path: str | Path, *, max_chunk_mb: float | None = None,
                limits: InputLimits | None = None) -> Recording:
    """Decode a recording of any supported format, reading the input once.

    max_chunk_mb: cap on the decompressed size of one MCAP chunk or BLF container, MiB (default
    ``InputLimits.max_chunk_bytes``); a bigger one is skipped and reported as ``oversized``.
    limits: the bounds of reading (default ``InputLimits()``: non-regular inputs' size bound and
        stall timeout, the chunk cap).

    Keeps every intact frame it can reach, reports everything else in ``Recording.report``;
    raises InputUnreadableError (one line naming the file) when nothing can be decoded.
    """
    limits = limits or InputLimits()
    if max_chunk_mb is not None:
        if not (isinstance(max_chunk_mb, int | float) and 0 < max_chunk_mb < 1 << 20):
            raise UsageError(f"--max-chunk-mb {max_chunk_mb!r}: expected a size in MiB above 0")
        limits = replace(limits, max_chunk_bytes=int(max_chunk_mb * (1 << 20)))
    src = open_input(path, limits)
    try:
        fmt = _format(src)
        try:
            if fmt == "mcap":
                rec = read_mcap(src.file, name=str(src.path),
                                max_chunk_bytes=limits.max_chunk_bytes)
                if src.note:
                    rec.report.add("truncated", "end of input", src.note)
            else:
                rec = _read_can(src, fmt, limits)
        except OSError as exc:
            raise InputUnreadableError(f"{path}: cannot read: {exc.strerror or exc}") from None
    finally:
        src.close()
    with _gc_paused():
        check_sequence_columns(rec.columns, rec.report)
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


def _read_can(src: Input, fmt: str, limits: InputLimits) -> Recording:
    report = DecodeReport(str(src.path), fmt)
    asm = CanFrameAssembler(default_codec(), report)
    data = src.file.read()
    with _gc_paused():
        if fmt == "blf":
            read_blf(data, asm, report, limits.max_chunk_bytes)
        else:
            read_text(data, fmt, asm, report)
    del data
    if src.note:
        report.add("truncated", "end of input", src.note)
    asm.finish(truncated=any(i.kind == "truncated" for i in report.issues))
    if not asm.version_seen and asm.messages_seen:
        report.add("garbage", "start of file",
                   "no schema-version message: the log's beginning is damaged or it was not "
                   "written against this contract")
    report.frames_by_kind = dict(Counter(f.KIND for f in asm.frames))
    if not asm.frames:
        counts = report.counts()
        why = ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "no CAN messages"
        raise InputUnreadableError(f"{src.path}: no frame could be decoded as {fmt} ({why})")
    with _gc_paused():
        columns = columns_from_frames(asm.frames, asm.log_times_ns)
    del asm
    return Recording.of_columns(columns, report, {}, fmt)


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
        meta = {str(k): str(v) for k, v in (metadata or {}).items()}
        write_mcap(path, frames, metadata=meta, dbc_text=ts.dbc_text())
    else:
        write_can(frames, path, fmt)
