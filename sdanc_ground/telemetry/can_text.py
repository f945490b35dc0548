"""CAN text logs: ASC, candump ``.log``, python-can CSV and PEAK TRC, read and written.

Writers and readers are python-can's. Reading goes over a line source that knows which line each
message came from: a line the reader rejects (it raises one of ``_LINE_ERRORS``) or passes over
in silence is reported as ``garbage`` with its line number, and reading resumes after it.
"""

from __future__ import annotations

import binascii
import io
import logging
import os
import re
from datetime import UTC, datetime
from pathlib import Path

import can

from .can_codec import CanFrameAssembler
from .report import DecodeReport

# python-can's readers log the lines they drop; we report them in the DecodeReport instead
logging.getLogger("can").addHandler(logging.NullHandler())

TEXT_FORMATS = ("asc", "log", "csv", "trc")
_LINE_ERRORS = (ValueError, IndexError, KeyError, binascii.Error, can.CanError)
"""What python-can's text readers raise on a line they cannot parse (bad numbers, missing
fields, bad base64 in CSV, unknown TRC columns)."""


# -- writing ---------------------------------------------------------------------------------


def write_text(msgs: list[can.Message], path: Path, fmt: str) -> None:
    """Write ``msgs`` as a text log of format ``fmt`` (byte-identical for identical messages)."""
    buffer = _NamedStringIO(path.name)
    if fmt == "asc":
        writer = can.ASCWriter(buffer)
    elif fmt == "log":
        writer = can.CanutilsLogWriter(buffer, channel="can0")
    elif fmt == "csv":
        writer = can.CSVWriter(buffer)
    elif fmt == "trc":
        writer = can.TRCWriter(buffer)
    else:
        raise ValueError(f"not a CAN text log format: {fmt!r}")
    for msg in msgs:
        writer.on_message_received(msg)
    writer.stop()
    text = buffer.getvalue()
    if buffer.newline != "\n":
        text = text.replace("\n", buffer.newline)
    # byte-identical output for identical frames: python-can puts the wall-clock time (ASC) and
    # the absolute output path (TRC) in the header; use the first message's time and the name
    if fmt == "asc" and text.startswith("date "):
        first = datetime.fromtimestamp(msgs[0].timestamp, tz=UTC)
        stamp = first.strftime(can.ASCWriter.FORMAT_DATE.format(f"{first.microsecond // 1000:03d}"))
        text = f"date {stamp}" + text[text.index("\n"):]
        # python-can writes the trigger block's milliseconds unpadded ("18:00:00.1" for 1 ms),
        # which its reader takes for 100 ms
        text = re.sub(r"(?m)^Begin Triggerblock .*$", f"Begin Triggerblock {stamp}", text, count=1)
    elif fmt == "trc":
        text = text.replace(f";   {os.path.abspath(path.name)}\r", f";   {path.name}\r", 1)
    path.write_bytes(text.encode("utf-8"))


class _NamedStringIO(io.StringIO):
    """An in-memory text file with a ``name`` (python-can's TRC writer prints it)."""

    def __init__(self, name: str) -> None:
        super().__init__()
        self.name = name
        self.newline = "\n"

    def reconfigure(self, newline: str = "\n", **_kwargs) -> None:
        """Like ``TextIOWrapper.reconfigure``: the TRC writer asks for CRLF line ends."""
        self.newline = newline

    def close(self) -> None:  # keep the text readable after the writer's stop()
        return None


# -- reading ---------------------------------------------------------------------------------

_IGNORABLE = {
    "asc": re.compile(
        r"^\s*($|//|date |base |internal events|no internal events|begin triggerblock|"
        r"end triggerblock|[\d.]+\s+start of measurement)", re.IGNORECASE),
    "trc": re.compile(r"^\s*($|;|\$)"),
    "csv": re.compile(r"^\s*($|timestamp,arbitration_id)"),
    "log": re.compile(r"^\s*$"),
}
_HEADER_END = {"asc": re.compile(r"^\s*begin triggerblock", re.IGNORECASE)}


class _LineFeed:
    """A text "file" for python-can's readers that remembers the last line handed out."""

    def __init__(self, items: list[tuple[int, str]]) -> None:
        self.items = items
        self.pos = -1

    def __iter__(self):
        return self

    def __next__(self) -> str:
        self.pos += 1
        if self.pos >= len(self.items):
            self.pos = len(self.items)
            raise StopIteration
        return self.items[self.pos][1]

    def read(self, *_args) -> str:  # pragma: no cover - readers iterate
        return ""

    def write(self, *_args) -> None:  # pragma: no cover
        return None

    def close(self) -> None:
        return None


def _text_reader(fmt: str, feed: _LineFeed):
    if fmt == "asc":
        return can.ASCReader(feed, relative_timestamp=False)
    if fmt == "log":
        return can.CanutilsLogReader(feed)
    if fmt == "csv":
        return can.CSVReader(feed)
    if fmt == "trc":
        return can.TRCReader(feed)
    raise ValueError(fmt)


def _split_lines(text: str) -> list[tuple[int, str]]:
    parts = text.split("\n")
    lines = [p + "\n" for p in parts[:-1]]
    if parts[-1]:
        lines.append(parts[-1])
    return list(enumerate(lines, 1))


def read_text(raw: bytes, fmt: str, asm: CanFrameAssembler, report: DecodeReport) -> None:
    """Feed every message of a text CAN log (its bytes) to ``asm``; bad lines go to ``report``."""
    text = raw.decode("utf-8", errors="replace")
    items = _split_lines(text)
    ignorable = _IGNORABLE[fmt]
    # the header (replayed to a restarted reader): leading ignorable lines
    header: list[tuple[int, str]] = []
    for item in items:
        if not ignorable.match(item[1]):
            break
        header.append(item)
        if fmt in _HEADER_END and _HEADER_END[fmt].match(item[1]):
            break
    if fmt == "csv" and (not header or "timestamp" not in header[0][1]):
        header = [(0, "timestamp,arbitration_id,extended,remote,error,dlc,data\n")]
    bad_lines: list[int] = []

    def skipped(feed: _LineFeed, lo: int, hi: int, replay: int) -> None:
        for k in range(max(lo, replay), hi):
            lineno, line = feed.items[k]
            if not ignorable.match(line):
                bad_lines.append(lineno)
                report.add("garbage", f"line {lineno}",
                           f"not a {fmt} record: {line.strip()[:60]!r}", 1)

    start = len(header) if fmt != "csv" or header[0][0] != 0 else 0
    replay = 0  # the first reader reads the header itself
    first = True
    while True:
        if first:
            feed = _LineFeed(items)
            lo = 0
        else:
            feed = _LineFeed(header + items[start:])
            replay = len(header)
            lo = replay
        first = False
        reader = _text_reader(fmt, feed)
        try:
            for msg in reader:
                p = min(feed.pos, len(feed.items) - 1)
                skipped(feed, lo, p, replay)
                lo = p + 1
                lineno = feed.items[p][0]
                data = bytes(msg.data or b"")
                if msg.dlc != len(data) and not msg.is_remote_frame:
                    report.add("wrong_length", f"line {lineno}",
                               f"DLC {msg.dlc} but {len(data)} data bytes", 1)
                    continue
                if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id or msg.is_fd:
                    asm.feed_invalid(msg.arbitration_id, f"line {lineno}", _what(msg))
                    continue
                asm.feed(msg.arbitration_id, data, f"line {lineno}",
                         int(round(msg.timestamp * 1e9)))
            skipped(feed, lo, len(feed.items), replay)
            break
        except _LINE_ERRORS as exc:
            p = min(max(feed.pos, 0), len(feed.items) - 1)
            if not feed.items:
                break
            skipped(feed, lo, p, replay)
            lineno, line = feed.items[p]
            if p < replay:  # the header itself cannot be parsed: nothing more to do
                report.add("garbage", f"line {lineno}",
                           f"header not readable ({type(exc).__name__}: {exc})", 0)
                break
            report.add("garbage", f"line {lineno}",
                       f"{type(exc).__name__}: {str(exc)[:60]} in {line.strip()[:60]!r}", 1)
            bad_lines.append(lineno)
            # resume after the bad line
            start = next(i for i, it in enumerate(items) if it[0] == lineno) + 1
            if start >= len(items):
                break
    if raw and not raw.endswith(b"\n"):
        report.add("truncated", f"line {len(items)}", "the file ends inside a line")
    elif fmt == "asc" and not re.search(r"end triggerblock\s*$", text, re.IGNORECASE):
        report.add("truncated", f"line {len(items)}", "no 'End TriggerBlock': the file ends early")


def _what(msg: can.Message) -> str:
    if msg.is_error_frame:
        return "error frame"
    if msg.is_remote_frame:
        return "remote frame"
    if msg.is_fd:
        return "CAN FD frame"
    return "29-bit identifier"
