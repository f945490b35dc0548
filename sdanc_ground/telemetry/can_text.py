"""CAN text logs: ASC, candump ``.log``, python-can CSV and PEAK TRC, read (written by
``can_text_writer``).

Readers are python-can's. Reading goes over a line source that knows which line each
message came from: a line the reader rejects (it raises one of ``_LINE_ERRORS``) or passes over
in silence is reported as ``garbage`` with its line number, and reading resumes after it. The
file is read in bounded blocks and the reader pauses to hand over its frames (``read_text`` is a
generator), so memory does not grow with the file.
"""

from __future__ import annotations

import binascii
import logging
import re
from collections import deque
from collections.abc import Callable, Iterator
from typing import BinaryIO

import can

from .can_assembler import CanFrameAssembler
from .report import DecodeReport

# python-can's readers log the lines they drop; we report them in the DecodeReport instead
logging.getLogger("can").addHandler(logging.NullHandler())

TEXT_FORMATS = ("asc", "log", "csv", "trc")
_LINE_ERRORS = (ValueError, IndexError, KeyError, binascii.Error, can.CanError)
"""What python-can's text readers raise on a line they cannot parse (bad numbers, missing
fields, bad base64 in CSV, unknown TRC columns)."""
READ_BLOCK_BYTES = 1 << 16
"""Bytes read from the file at a time (a block of blank lines is that many lines held)."""
MAX_LINE_BYTES = 1 << 16
"""A longer line is no record (a CAN log line is < 200 bytes): reported, never held whole."""
MAX_HEADER_LINES = 10_000
"""Leading ignorable lines kept as the header replayed to a restarted reader (real headers have
a handful; a file of blank lines must not be held)."""
MAX_GARBAGE_ISSUES = 10_000
"""Bad lines reported one by one; beyond, they are counted in one closing issue."""
PAUSE_FRAMES = 8192
"""``read_text`` pauses when the assembler holds this many frames (the caller may take them)."""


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


class _Lines:
    """The numbered lines of a text log, read from its binary file in bounded blocks.

    Lines are split on "\\n" (each keeps it) and decoded as UTF-8 with replacement, exactly as
    the whole text would be. A line longer than ``MAX_LINE_BYTES`` is never held: it is passed on
    as a placeholder no reader parses (so it is reported as garbage) and its bytes are dropped.
    """

    def __init__(self, file: BinaryIO) -> None:
        self.file = file
        self.lineno = 0  # lines handed out so far
        self.size = 0  # bytes read so far
        self.ends_open = False  # the last line has no "\\n"
        self.last_text = ""  # the last line with something besides whitespace
        self._ready: deque[tuple[int, str]] = deque()
        self._buf = b""
        self._eof = False

    def unread(self, items: list[tuple[int, str]]) -> None:
        """Put lines already handed out back in front (they come again, same numbers)."""
        self._ready.extendleft(reversed(items))

    def next(self) -> tuple[int, str] | None:
        """The next (line number, line), or None at the end of the file."""
        while not self._ready:
            if self._eof:
                return None
            self._fill()
        return self._ready.popleft()

    def _fill(self) -> None:
        block = self.file.read(READ_BLOCK_BYTES)
        self.size += len(block)
        if not block:
            self._eof = True
            if self._buf:
                self._emit([self._buf.decode("utf-8", errors="replace")])
                self.ends_open = True
                self._buf = b""
            return
        buf = self._buf + block if self._buf else block
        cut = buf.rfind(b"\n")
        if cut < 0:
            if len(buf) > MAX_LINE_BYTES:
                self._skip_long(len(buf))
            else:
                self._buf = buf
            return
        self._buf = buf[cut + 1:]
        parts = buf[:cut + 1].decode("utf-8", errors="replace").split("\n")
        parts.pop()  # the empty text after the last "\\n"
        self._emit([part + "\n" for part in parts])

    def _skip_long(self, held: int) -> None:
        """Drop a line longer than MAX_LINE_BYTES up to its "\\n" (or the end of the file)."""
        length = held
        self._buf = b""
        while True:
            block = self.file.read(READ_BLOCK_BYTES)
            self.size += len(block)
            if not block:
                self._eof = True
                self.ends_open = True
                self._emit([f"<a line of {length} bytes, over the {MAX_LINE_BYTES} of any "
                            "record>"])
                return
            cut = block.find(b"\n")
            if cut >= 0:
                self._emit([f"<a line of {length + cut} bytes, over the {MAX_LINE_BYTES} of "
                            "any record>\n"])
                self._buf = block[cut + 1:]
                return
            length += len(block)

    def _emit(self, lines: list[str]) -> None:
        first = self.lineno + 1
        self.lineno += len(lines)
        self._ready.extend(zip(range(first, first + len(lines)), lines, strict=True))
        for line in reversed(lines):
            if not line.isspace() and line:
                self.last_text = line
                break


class _LineFeed:
    """A text "file" for python-can's readers: the header lines given (replayed to a restarted
    reader), then the rest of ``lines``.

    ``last`` is the line handed out last (number, line, replayed): the one a message came from,
    or the one a reader raised on. The line before it, once the reader asks for another, was
    passed over in silence: it goes to ``passed`` at once (so nothing piles up, and the order of
    the report is the file's)."""

    def __init__(self, header: list[tuple[int, str]], lines: _Lines,
                 passed: Callable[[int, str], None]) -> None:
        self.header = deque(header)
        self.lines = lines
        self.passed = passed
        self.last: tuple[int, str, bool] | None = None

    def __iter__(self):
        return self

    def __next__(self) -> str:
        self.take()
        if self.header:
            lineno, line = self.header.popleft()
            self.last = (lineno, line, True)
            return line
        item = self.lines.next()
        if item is None:
            raise StopIteration
        self.last = (*item, False)
        return item[1]

    def take(self) -> tuple[int, str, bool] | None:
        """The last line handed out (None if none since the last take), reported as passed over
        when nobody took it before the next one."""
        last, self.last = self.last, None
        if last is not None and not last[2]:
            self.passed(last[0], last[1])
        return last

    def took(self) -> tuple[int, str, bool] | None:
        """The last line handed out, taken by the caller (a message or a bad line), not passed."""
        last, self.last = self.last, None
        return last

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


def _read_header(fmt: str, lines: _Lines) -> list[tuple[int, str]]:
    """The leading ignorable lines (at most MAX_HEADER_LINES), put back for the first reader."""
    ignorable = _IGNORABLE[fmt]
    lead: list[tuple[int, str]] = []
    header: list[tuple[int, str]] = []
    while len(lead) < MAX_HEADER_LINES:
        item = lines.next()
        if item is None:
            break
        lead.append(item)
        if not ignorable.match(item[1]):
            break
        header.append(item)
        if fmt in _HEADER_END and _HEADER_END[fmt].match(item[1]):
            break
    lines.unread(lead)
    if fmt == "csv" and (not header or "timestamp" not in header[0][1]):
        header = [(0, "timestamp,arbitration_id,extended,remote,error,dlc,data\n")]
    return header


def read_text(file: BinaryIO, fmt: str, asm: CanFrameAssembler,
              report: DecodeReport) -> Iterator[None]:
    """Feed every message of a text CAN log (a binary file) to ``asm``; bad lines go to
    ``report``. A generator: it pauses (yields) whenever ``asm.frames`` holds at least
    ``PAUSE_FRAMES`` frames, so that the caller may take them; memory is flat in file size."""
    lines = _Lines(file)
    ignorable = _IGNORABLE[fmt]
    header = _read_header(fmt, lines)
    state = {"garbage": 0}

    def passed(lineno: int, line: str) -> None:
        if not ignorable.match(line):
            _garbage(report, state, lineno, f"not a {fmt} record: {line.strip()[:60]!r}")

    feed = _LineFeed([], lines, passed)  # the first reader reads the header itself
    while True:
        reader = _text_reader(fmt, feed)
        try:
            for msg in reader:
                lineno = feed.took()[0]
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
                if len(asm.frames) >= PAUSE_FRAMES:
                    yield
            feed.take()
            while (item := lines.next()) is not None:  # what a reader that stopped left
                passed(*item)
            break
        except _LINE_ERRORS as exc:
            bad = feed.took()
            if bad is None:
                break
            lineno, line, replayed = bad
            if replayed:  # the header itself cannot be parsed: nothing more to do
                report.add("garbage", f"line {lineno}",
                           f"header not readable ({type(exc).__name__}: {exc})", 0)
                break
            _garbage(report, state, lineno,
                     f"{type(exc).__name__}: {str(exc)[:60]} in {line.strip()[:60]!r}")
            feed = _LineFeed(header, lines, passed)  # resume after the bad line
    while lines.next() is not None:  # to the end: where it ends is checked below
        pass
    if state["garbage"] > MAX_GARBAGE_ISSUES:
        more = state["garbage"] - MAX_GARBAGE_ISSUES
        report.add("garbage", f"line {lines.lineno}",
                   f"{more} more lines that are no {fmt} record (not listed one by one)", more)
    if lines.ends_open:
        report.add("truncated", f"line {lines.lineno}", "the file ends inside a line")
    elif fmt == "asc" and not re.search(r"end triggerblock\s*$", lines.last_text, re.IGNORECASE):
        report.add("truncated", f"line {lines.lineno}",
                   "no 'End TriggerBlock': the file ends early")


def _garbage(report: DecodeReport, state: dict[str, int], lineno: int, detail: str) -> None:
    """One line that is no record: an issue of its own for the first MAX_GARBAGE_ISSUES, then
    only counted (a file of junk lines must not grow the report without bound)."""
    state["garbage"] += 1
    if state["garbage"] <= MAX_GARBAGE_ISSUES:
        report.add("garbage", f"line {lineno}", detail, 1)


def _what(msg: can.Message) -> str:
    if msg.is_error_frame:
        return "error frame"
    if msg.is_remote_frame:
        return "remote frame"
    if msg.is_fd:
        return "CAN FD frame"
    return "29-bit identifier"
