"""CAN log files: BLF, ASC, candump ``.log``, python-can CSV and PEAK TRC, read and written.

Writers are python-can's. Readers:

* text formats (ASC, candump, CSV, TRC) are read by python-can's readers over a line source that
  knows which line each message came from. A line the reader rejects (exception) or passes over
  in silence is reported as ``garbage`` with its line number, and reading resumes after it;
* BLF is walked here, with python-can's record layouts (``can.io.blf``), container by container:
  a container whose zlib stream is damaged is reported and skipped, the walk resynchronises on
  the next ``LOBJ`` signature, objects of intact containers are all kept, and the object count of
  the file header is compared with what was read (python-can reads a truncated BLF silently).
  This walker is also the fast path of long recordings; tests check it against ``BLFReader``.

Log timestamps written are the ground receive time (UTC from the clock correlation frames plus
a small latency); they are advisory and never used for frame content.
"""

from __future__ import annotations

import io
import logging
import os
import re
import struct
import zlib
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import can
from can.io import blf as _blf

from . import contract
from .can_codec import CanCodec, CanFrameAssembler, default_codec
from .frames import Frame
from .report import DecodeReport

# python-can's readers log the lines they drop; we report them in the DecodeReport instead
logging.getLogger("can").addHandler(logging.NullHandler())

CAN_FORMATS = ("blf", "asc", "log", "csv", "trc")
MCAP_MAGIC = b"\x89MCAP0\r\n"
BLF_MAGIC = b"LOGG"

BLF_CONTAINER_BYTES = 32 * 1024
"""Uncompressed size of the BLF containers written (python-can's default is 128 KiB): damage to
one container loses at most ~680 CAN messages, for a few percent of compression."""

RECEIVE_LATENCY_NS = 2_000_000
"""Ground receive time written in the log: UTC of the frame's SCLK plus this latency."""
MESSAGE_SPACING_NS = 200_000
"""Minimum spacing of successive log timestamps (a classic 8-byte CAN frame is ~130 us at 1
Mbit/s); it also keeps the written receive times strictly increasing."""


# -- format detection ------------------------------------------------------------------------

_CANDUMP_LINE = re.compile(r"^\(\d+(\.\d+)?\)\s+\S+\s+[0-9A-Fa-f]+#")


def sniff_format(path: Path) -> str | None:
    """The recording format from the file's content ("blf", "mcap", "asc", ...) or None."""
    with open(path, "rb") as fh:
        head = fh.read(4096)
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
    suffix = path.suffix.lower().lstrip(".")
    return suffix if suffix in (*CAN_FORMATS, "mcap") else None


# -- writing ---------------------------------------------------------------------------------


def _messages(frames: list[Frame], codec: CanCodec) -> list[can.Message]:
    times = contract.receive_times_ns(frames, latency_ns=RECEIVE_LATENCY_NS, edge_ms=True)
    msgs = []
    vid, vdata = codec.encode_version()
    # the version message on a whole ms: ASC and BLF headers hold the start time to the ms only
    last = ((times[0] if times else 0) - MESSAGE_SPACING_NS) // 1_000_000 * 1_000_000
    msgs.append(can.Message(timestamp=last / 1e9, arbitration_id=vid, is_extended_id=False,
                            dlc=len(vdata), data=vdata, channel=0))
    for frame, t in zip(frames, times, strict=True):
        for fid, data in codec.encode(frame):
            t = max(t, last + MESSAGE_SPACING_NS)
            last = t
            msgs.append(can.Message(timestamp=t / 1e9, arbitration_id=fid, is_extended_id=False,
                                    dlc=len(data), data=data, channel=0))
    return msgs


def write_can(frames: list[Frame], path: Path, fmt: str, codec: CanCodec | None = None) -> None:
    """Write ``frames`` as a CAN log of format ``fmt``, schema-version message first."""
    codec = codec or default_codec()
    msgs = _messages(list(frames), codec)
    path = Path(path)
    if fmt == "blf":
        writer = can.BLFWriter(path, max_container_size=BLF_CONTAINER_BYTES)
        try:
            for msg in msgs:
                writer.on_message_received(msg)
        finally:
            writer.stop()
        return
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
        raise ValueError(f"not a CAN log format: {fmt!r}")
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


# -- reading: text formats -------------------------------------------------------------------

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


def read_text(path: Path, fmt: str, asm: CanFrameAssembler, report: DecodeReport) -> None:
    """Feed every message of a text CAN log to ``asm``; bad lines go to ``report``."""
    raw = Path(path).read_bytes()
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
        except Exception as exc:  # python-can's readers raise many kinds on a bad line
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


# -- reading: BLF ----------------------------------------------------------------------------

_CAN_OBJ = struct.Struct("<4sHHLLLHHQHBBL8s")  # base + v1 header + CAN_MESSAGE, 48 bytes
_BASE = _blf.OBJ_HEADER_BASE_STRUCT
_V1 = _blf.OBJ_HEADER_V1_STRUCT
_V2 = _blf.OBJ_HEADER_V2_STRUCT
_CONTAINER = _blf.LOG_CONTAINER_STRUCT
_CAN_MSG = _blf.CAN_MSG_STRUCT
_CAN_TYPES = (_blf.CAN_MESSAGE, _blf.CAN_MESSAGE2)
_OTHER_CAN = (_blf.CAN_ERROR_EXT, _blf.CAN_FD_MESSAGE, _blf.CAN_FD_MESSAGE_64)


class _BlfWalker:
    def __init__(self, asm: CanFrameAssembler, report: DecodeReport) -> None:
        self.asm = asm
        self.report = report
        self.start_ns = 0
        self.objects = 0  # CAN objects read
        self.feed: Callable = asm.feed

    def locate(self, where) -> str:
        if isinstance(where, str):
            return where
        container, offset = divmod(where, 1 << 32)
        if container == 0:
            return f"byte {offset}"
        return f"container {container} +{offset} (uncompressed)"

    def bad(self, can_id: int, mflags: int, dlc: int, data8: bytes, where: int) -> None:
        if can_id & 0x80000000:
            self.asm.feed_invalid(can_id & 0x1FFFFFFF, where, "29-bit identifier")
        elif mflags & 0x80:
            self.asm.feed_invalid(can_id, where, "remote frame")
        else:  # DLC above 8: a length the contract never has
            self.asm.feed(can_id, data8 + bytes(dlc - 8), where, None)

    def inner(self, buf: bytes, where: str, container: int = 0) -> bytes:
        """Parse the objects of one container's data; returns an incomplete trailing object."""
        base = container << 32
        pos = 0
        n = len(buf)
        unpack_can = _CAN_OBJ.unpack_from
        feed = self.feed
        start_ns = self.start_ns
        count = 0
        while True:
            if pos + 16 > n:
                self.objects += count
                return buf[pos:]
            if buf[pos:pos + 4] != b"LOBJ":
                nxt = buf.find(b"LOBJ", pos, pos + 8)  # padding between objects
                if nxt < 0:
                    nxt = buf.find(b"LOBJ", pos)
                    self.report.add("garbage", f"{where} +{pos}",
                                    f"{(nxt if nxt >= 0 else n) - pos} bytes that are no object",
                                    0)
                    if nxt < 0:
                        self.objects += count
                        return b""
                pos = nxt
                continue
            if pos + 48 <= n:
                (_, _, hver, osize, otype, flags, _, _, ts, _, mflags, dlc, can_id,
                 data8) = unpack_can(buf, pos)
                if osize == 48 and otype == 1 and hver == 1:
                    count += 1
                    if can_id & 0x80000000 or mflags & 0x80 or dlc > 8:
                        self.bad(can_id, mflags, dlc, data8, base + pos)
                    else:
                        feed(can_id, data8[:dlc], base + pos,
                             start_ns + (ts * 10_000 if flags == 1 else ts))
                    pos += 48
                    continue
            _, hsize, hver, osize, otype = _BASE.unpack_from(buf, pos)
            if osize < 16:
                self.report.add("garbage", f"{where} +{pos}", f"object size {osize}")
                pos += 4
                continue
            if pos + osize > n:
                self.objects += count
                return buf[pos:]
            count += self.other(buf, pos, hsize, hver, osize, otype, f"{where} +{pos}")
            pos += osize

    def other(self, buf: bytes, pos: int, hsize: int, hver: int, osize: int, otype: int,
              where: str) -> int:
        """Objects off the fast path; returns 1 when it was a CAN object."""
        if otype not in _CAN_TYPES and otype not in _OTHER_CAN:
            return 0  # markers, statistics, ...: not telemetry
        try:
            if hver == 1:
                flags, _, _, ts = _V1.unpack_from(buf, pos + 16)
                body = pos + 16 + _V1.size
            elif hver == 2:
                flags, _, _, ts = _V2.unpack_from(buf, pos + 16)
                body = pos + 16 + _V2.size
            else:
                self.report.add("garbage", where, f"object header version {hver}", 1)
                return 1
            if otype not in _CAN_TYPES:
                self.report.add("garbage", where, f"BLF object type {otype}: not classic CAN", 1)
                return 1
            _, mflags, dlc, can_id, data8 = _CAN_MSG.unpack_from(buf, body)
        except struct.error:
            self.report.add("truncated", where, "CAN object cut short", 1)
            return 1
        if can_id & 0x80000000 or mflags & 0x80 or dlc > 8:
            self.bad(can_id, mflags, dlc, data8, where)
        else:
            self.feed(can_id, data8[:dlc], where, self.start_ns + (ts * 10_000 if flags == 1
                                                                   else ts))
        return 1

    def walk(self, data: bytes, source: str) -> None:
        report = self.report
        hsize = _blf.FILE_HEADER_SIZE
        expected: int | None = None
        if len(data) < _blf.FILE_HEADER_STRUCT.size:
            report.add("truncated", "byte 0", f"{len(data)} bytes: shorter than a BLF header")
            return
        header = _blf.FILE_HEADER_STRUCT.unpack_from(data)
        if header[0] != BLF_MAGIC:
            report.add("garbage", "byte 0", "no LOGG signature: header damaged")
        else:
            expected = header[12]
        if _blf.FILE_HEADER_STRUCT.size <= header[1] < len(data) \
                and data[header[1]:header[1] + 4] == b"LOBJ":
            hsize = header[1]
        elif header[1] != hsize:
            report.add("garbage", "byte 4", f"header size {header[1]} is not plausible")
        if header[0] == BLF_MAGIC:
            try:
                start = _blf.systemtime_to_timestamp(header[14:22])
            except (OverflowError, ValueError, OSError):
                start = 0.0
            self.start_ns = int(round(start * 1000)) * 1_000_000
        pos = hsize
        tail = b""
        n = len(data)
        container = 0
        resync = False
        while pos + 16 <= n:
            sig, ohsize, hver, osize, otype = _BASE.unpack_from(data, pos)
            if sig != b"LOBJ" or osize < 16:
                nxt = data.find(b"LOBJ", pos + 1)
                report.add("garbage", f"byte {pos}",
                           f"{(nxt if nxt >= 0 else n) - pos} bytes that are no BLF object")
                tail, resync = b"", True
                if nxt < 0:
                    break
                pos = nxt
                continue
            end = pos + osize
            cut = end > n
            if otype == _blf.LOG_CONTAINER:
                container += 1
                where = f"container {container} (byte {pos})"
                method, _usize = _CONTAINER.unpack_from(data, pos + 16) if pos + 32 <= n \
                    else (-1, 0)
                payload = data[pos + 32:min(end, n)]
                try:
                    if method == _blf.ZLIB_DEFLATE:
                        chunk = zlib.decompressobj().decompress(payload)
                    elif method == _blf.NO_COMPRESSION:
                        chunk = payload
                    else:
                        raise ValueError(f"compression method {method}")
                except (zlib.error, ValueError) as exc:
                    # the deflate output cannot be trusted anywhere once its checksum fails
                    # (back-references copy damage forward): the container is dropped whole
                    report.add("bad_crc", where, f"container damaged ({exc}): dropped")
                    tail, resync = b"", True
                    pos = end + (osize % 4)
                    continue
                if cut:
                    report.add("truncated", where,
                               f"the file ends {end - n} bytes inside this container")
                if resync:
                    first = chunk.find(b"LOBJ")
                    if first != 0:
                        report.add("incomplete", where,
                                   "object continued from a lost container")
                    chunk = chunk[first:] if first >= 0 else b""
                    resync = False
                tail = self.inner(tail + chunk if tail else chunk, where, container)
            else:
                if cut:
                    report.add("truncated", f"byte {pos}", "the file ends inside an object")
                    break
                where = f"byte {pos}"
                self.objects += self.other(data, pos, ohsize, hver, osize, otype, where)
            if cut:
                break
            pos = end + (osize % 4)
        if tail:
            report.add("truncated", "end of file", f"a {len(tail)}-byte object is cut short")
        if expected is not None and expected > self.objects:
            missing = expected - self.objects
            cut = any(i.kind == "truncated" for i in report.issues)
            report.add("truncated" if cut else "garbage", "end of file",
                       f"the BLF header counts {expected} objects, {self.objects} were read"
                       + ("" if cut else " (lost in damaged containers)"), missing)


def read_blf(path: Path, asm: CanFrameAssembler, report: DecodeReport) -> None:
    """Feed every CAN message of a BLF file to ``asm``; damage goes to ``report``."""
    data = Path(path).read_bytes()
    walker = _BlfWalker(asm, report)
    asm.locate = walker.locate
    walker.walk(data, str(path))
