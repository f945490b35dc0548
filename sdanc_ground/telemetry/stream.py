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
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

import telemetry_schemas as ts

from ..errors import InputUnreadableError, UsageError
from .blf_reader import BLF_MAGIC, iter_blf
from .can_assembler import CanFrameAssembler
from .can_codec import default_codec
from .can_formats import CAN_FORMATS, write_can
from .can_text import read_text
from .columns import ColumnsBuilder, FrameColumns
from .frames import ClockCorrelation, Frame, SunPulse
from .inputs import Input, InputLimits, open_input
from .mcap_reader import MAGIC as MCAP_MAGIC
from .mcap_reader import read_mcap
from .mcap_writer import write_mcap
from .recording import Recording
from .report import DecodeReport
from .sequence import check_sequence

FORMATS = ("mcap", *CAN_FORMATS)
MAX_ISSUES_PER_KIND = 10_000
"""Issues of one kind ``scan_stream`` lists one by one (a real pass has a few dozen); the rest
are counted in one issue, so inspecting a file where every frame is damaged stays bounded."""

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
    "FORMATS", "InputLimits", "Recording", "Scan", "detect_format", "open_stream", "scan_stream",
    "sniff_format", "write_stream",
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
    limits = reading_limits(max_chunk_mb, limits)
    src = open_input(path, limits)
    try:
        fmt = _format(src)
        rec = _read_mcap(src, limits) if fmt == "mcap" else _read_can(src, fmt, limits)
    finally:
        src.close()
    rec.placement = check_sequence(rec.columns, rec.report)
    return rec


def _read_mcap(src: Input, limits: InputLimits) -> Recording:
    with _reading(src.path):
        rec = read_mcap(src.file, name=str(src.path), max_chunk_bytes=limits.max_chunk_bytes)
    if src.note:
        rec.report.add("truncated", "end of input", src.note)
    return rec


def reading_limits(max_chunk_mb: float | None, limits: InputLimits | None) -> InputLimits:
    limits = limits or InputLimits()
    if max_chunk_mb is not None:
        if not (isinstance(max_chunk_mb, int | float) and 0 < max_chunk_mb < 1 << 20):
            raise UsageError(f"--max-chunk-mb {max_chunk_mb!r}: expected a size in MiB above 0 "
                             f"and below {1 << 20}")
        limits = replace(limits, max_chunk_bytes=int(max_chunk_mb * (1 << 20)))
    return limits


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


def _read_can(src: Input, fmt: str, limits: InputLimits,
              report: DecodeReport | None = None) -> Recording:
    report = report if report is not None else DecodeReport(str(src.path), fmt)
    asm = CanFrameAssembler(default_codec(), report)
    with _gc_paused(), _reading(src.path):
        columns = _can_columns(_decode_can(src, fmt, limits, asm, report), asm)
        _finish_can(src, fmt, asm, report, len(columns))
    report.frames_by_kind = columns.counts()
    return Recording.of_columns(columns, report, {}, fmt)


def _can_columns(decoding: Iterator[None], asm: CanFrameAssembler) -> FrameColumns:
    """The frames ``asm`` assembles while ``decoding`` runs, as columns: they are taken at each
    pause, so the frame objects alive stay one batch."""
    builder = ColumnsBuilder()
    for _ in decoding:
        for piece in asm.take_columns():
            builder.add_columns(piece)
    for piece in asm.take_columns():
        builder.add_columns(piece)
    return builder.build()


def _decode_can(src: Input, fmt: str, limits: InputLimits, asm: CanFrameAssembler,
                report: DecodeReport) -> Iterator[None]:
    """Decode into ``asm``, pausing (yielding) whenever the caller may take ``asm.frames``."""
    if fmt == "blf":
        yield from iter_blf(src.file, asm, report, limits.max_chunk_bytes)
    else:
        yield from read_text(src.file, fmt, asm, report)


def _finish_can(src: Input, fmt: str, asm: CanFrameAssembler, report: DecodeReport,
                kept: int) -> None:
    """The end of a CAN log: what bounded reading cut, frames left incomplete, the schema-version
    message; raises InputUnreadableError when no frame (``kept``) was decoded."""
    if src.note:
        report.add("truncated", "end of input", src.note)
    asm.finish(truncated=any(i.kind == "truncated" for i in report.issues))
    messages = asm.messages_seen - len(asm.frames) + kept
    if not asm.version_seen and messages:
        report.add("garbage", "start of file",
                   "no schema-version message: the log's beginning is damaged or it was not "
                   "written against this contract")
    if not kept:
        counts = report.counts()
        why = ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "no CAN messages"
        raise InputUnreadableError(f"{src.path}: no frame could be decoded as {fmt} ({why})")


# -- scanning: the facts of a recording without holding its frames --------------------------


@dataclass
class Scan:
    """What ``inspect`` shows of a recording, gathered without keeping its frames.

    report: as ``open_stream``'s (sequence checks included; ``frames_by_kind`` counts).
    sclk_first_ms / sclk_last_ms: the smallest and largest frame SCLK, ms.
    clock: the first clock correlation frame, or None.
    """

    report: DecodeReport
    metadata: dict[str, str]
    format: str
    sclk_first_ms: int
    sclk_last_ms: int
    clock: ClockCorrelation | None


class _BoundedReport(DecodeReport):
    """A DecodeReport that lists at most ``MAX_ISSUES_PER_KIND`` issues of each kind; ``fold``
    adds one issue per kind for the rest (their number in its detail, their frames lost summed),
    so that a file where every frame is damaged (or out of order) keeps the report bounded."""

    def __init__(self, source: str, fmt: str) -> None:
        super().__init__(source, fmt)
        self._listed: Counter[str] = Counter()
        self._more: dict[str, list[int]] = {}  # kind -> [issues, frames lost] beyond the cap

    def add(self, kind: str, where: str, detail: str, frames_lost: int = 0,
            sclk_ms: int | None = None) -> None:
        if self._listed[kind] < MAX_ISSUES_PER_KIND:
            self._listed[kind] += 1
            super().add(kind, where, detail, frames_lost, sclk_ms)
            return
        more = self._more.setdefault(kind, [0, 0])
        more[0] += 1
        more[1] += frames_lost

    def fold(self) -> DecodeReport:
        """The report with one issue per kind for the unlisted ones, as a plain DecodeReport."""
        for kind, (n, lost) in self._more.items():
            super().add(kind, "beyond the list", f"{n} more {kind} issues (not listed one by "
                        f"one past the first {MAX_ISSUES_PER_KIND})", lost)
        self._more = {}
        return DecodeReport(self.source, self.format, self.schema_version,
                            dict(self.frames_by_kind), list(self.issues))


def _span(columns: FrameColumns) -> tuple[int, int]:
    """The smallest and largest frame SCLK of ``columns``, ms (a sun pulse's edge floored)."""
    lows, highs = [], []
    for kind, cols in columns.fields.items():
        clock = cols["edge_us"] // 1000 if kind == SunPulse.KIND else cols["sclk_ms"]
        if len(clock):
            lows.append(int(clock.min()))
            highs.append(int(clock.max()))
    return min(lows), max(highs)


def _first_clock(columns: FrameColumns) -> ClockCorrelation | None:
    corr = columns.fields[ClockCorrelation.KIND]
    if not len(corr["sclk_ms"]):
        return None
    return ClockCorrelation(int(corr["sclk_ms"][0]), int(corr["utc_ns"][0]))


def scan_stream(path: str | Path, *, max_chunk_mb: float | None = None,
                limits: InputLimits | None = None) -> Scan:
    """The facts ``open_stream`` would give (report, SCLK span, first clock correlation), with
    the frames held only as columns (tens of bytes a frame) and a report that lists at most
    ``MAX_ISSUES_PER_KIND`` issues of a kind, so that a file where every frame is damaged stays
    bounded. Same arguments and errors as ``open_stream``."""
    limits = reading_limits(max_chunk_mb, limits)
    src = open_input(path, limits)
    try:
        fmt = _format(src)
        if fmt == "mcap":
            rec = _read_mcap(src, limits)
            report = rec.report
        else:
            bounded = _BoundedReport(str(src.path), fmt)
            rec = _read_can(src, fmt, limits, bounded)
            report = bounded.fold()
    finally:
        src.close()
    seq_report = _BoundedReport(report.source, fmt)
    check_sequence(rec.columns, seq_report)
    report.issues.extend(seq_report.fold().issues)
    report.frames_by_kind = rec.columns.counts()
    first, last = _span(rec.columns)
    return Scan(report, rec.metadata, fmt, first, last, _first_clock(rec.columns))


@contextmanager
def _reading(path: str | Path):
    """OSError while decoding is the input's fault: one line naming it."""
    try:
        yield
    except OSError as exc:
        raise InputUnreadableError(f"{path}: cannot read: {exc.strerror or exc}") from None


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
