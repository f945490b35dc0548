"""MCAP framing: records, the footer and summary, chunk headers, and resynchronisation.

Pure byte-level reading of the MCAP container (record framing: opcode u8, length u64 LE); it knows
nothing of frames or of loss accounting (``mcap_loss``) and never decides what damage means. The
reader (``mcap_reader``) drives it.
"""

from __future__ import annotations

import re
import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Schema, Statistics

MAGIC = b"\x89MCAP0\r\n"
HDR = struct.Struct("<BQ")
"""A record header: opcode, body length."""
MSG = struct.Struct("<HIQ")
"""A Message record's fixed fields: channel id, sequence, log_time (publish_time not used)."""
MSG_DATA = 22
"""Offset of a Message record's data in its body (after channel, sequence and both times)."""
FOOTER_LEN = 9 + 20
KNOWN = frozenset(int(op) for op in Opcode)
# A record header whose length is below 2^32: a resync candidate (overlapping matches).
_CANDIDATE = re.compile(rb"(?=[\x01-\x0f][\x00-\xff]{4}\x00\x00\x00\x00)")
SCAN_BLOCK = 1 << 20
"""Bytes scanned for resync candidates at a time."""
MAX_UNKNOWN_RUN = 64
"""Records of unknown opcodes in a row that may be skipped as a later spec's (more: garbage)."""


class BadRecord(ValueError):
    """A record body whose fields contradict its length (raised by the checks here)."""


PARSE_ERRORS = (McapError, struct.error, UnicodeDecodeError, BadRecord)
"""What parsing a record body raises for bad bytes: the mcap library's record readers
(EndOfFile, struct.error, UnicodeDecodeError for a non-UTF-8 string) and the checks here."""


@dataclass
class Summary:
    """What a finished file's footer and CRC-checked summary section give.

    has_footer: the file ends with a footer and the magic. start: offset of the summary section
    (None when there is none or it was rejected). problem: (kind, where, detail) of a summary that
    was rejected, or None.
    """

    has_footer: bool = False
    start: int | None = None
    problem: tuple[str, str, str] | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunk_index: dict[int, ChunkIndex] = field(default_factory=dict)
    stats: Statistics | None = None


def read_summary(f: BinaryIO, size: int) -> Summary:
    """Footer and summary section, when the file was finished and its summary CRC holds."""
    out = Summary()
    if size < 8 + FOOTER_LEN + 8:
        return out
    f.seek(size - 8 - FOOTER_LEN)
    tail = f.read(FOOTER_LEN + 8)
    if tail[-8:] != MAGIC or tail[0] != Opcode.FOOTER or HDR.unpack_from(tail)[1] != 20:
        return out
    out.has_footer = True
    summary_start, offsets_start, crc = struct.unpack_from("<QQI", tail, 9)
    footer_at = size - 8 - FOOTER_LEN
    if summary_start == 0:
        return out
    if not 8 <= summary_start <= footer_at:
        out.problem = ("garbage", f"byte {footer_at}", "footer points outside the file; "
                       "summary ignored, data section read record by record")
        return out
    f.seek(summary_start)
    data = f.read(footer_at - summary_start)
    if crc:
        actual = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start),
            zlib.crc32(data),
        )
        if actual != crc:
            out.problem = ("bad_crc", f"byte {summary_start}",
                           "summary section CRC mismatch (or the footer's offsets are off: bytes "
                           "inserted or removed before it); summary ignored, data section read "
                           "record by record")
            return out
    schemas, channels, chunk_index, stats = {}, {}, {}, None
    try:
        for opcode, body in records(data):
            stream = ReadDataStream(BytesIO(body))
            if opcode == Opcode.SCHEMA:
                schema = Schema.read(stream)
                schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                channel = Channel.read(stream)
                channels[channel.id] = channel
            elif opcode == Opcode.STATISTICS:
                stats = Statistics.read(stream)
            elif opcode == Opcode.CHUNK_INDEX:
                index = ChunkIndex.read(stream)
                chunk_index[index.chunk_start_offset] = index
    except PARSE_ERRORS as exc:  # a summary that passed its CRC but does not parse
        out.problem = ("garbage", f"byte {summary_start}", f"summary section unreadable ({exc}); "
                       "summary ignored, data section read record by record")
        return out
    out.schemas, out.channels, out.chunk_index, out.stats = schemas, channels, chunk_index, stats
    out.start = summary_start
    return out


@dataclass(frozen=True)
class ChunkHeader:
    """A Chunk record's fields: log_time range, uncompressed size and CRC, compression, data."""

    start: int
    stop: int
    usize: int
    ucrc: int
    compression: str
    data: memoryview


def chunk_header(body: bytes) -> ChunkHeader:
    """Parse a Chunk record body (struct.error, UnicodeDecodeError or BadRecord when it lies)."""
    start, stop, usize, ucrc, clen = struct.unpack_from("<QQQII", body)
    compression = body[32 : 32 + clen].decode("ascii")
    (dlen,) = struct.unpack_from("<Q", body, 32 + clen)
    if 40 + clen + dlen > len(body):  # more is fields a later spec appends: skipped
        raise BadRecord(f"compressed size {dlen} runs past the record")
    return ChunkHeader(start, stop, usize, ucrc, compression,
                       memoryview(body)[40 + clen : 40 + clen + dlen])


@dataclass
class ChunkRecords:
    """The records of an uncompressed chunk, split (no message decoded yet).

    groups: channel id -> (index of each of its messages in the chunk, their data).
    log_times: log_time of every message of the chunk, in order. definitions: (offset, opcode,
    body) of the Schema and Channel records. stop: offset where the records stopped parsing
    (len(buf) when they all did).
    """

    groups: dict[int, tuple[list[int], list[bytes]]]
    log_times: list[int]
    definitions: list[tuple[int, int, bytes]]
    stop: int


def split_chunk(buf: bytes) -> ChunkRecords:
    """Split an uncompressed chunk into its messages (grouped by channel) and definitions."""
    groups: dict[int, tuple[list[int], list[bytes]]] = {}
    log_times: list[int] = []
    definitions: list[tuple[int, int, bytes]] = []
    n = len(buf)
    p = 0
    hdr = HDR.unpack_from
    msg = MSG.unpack_from
    append_time = log_times.append
    data_at = 9 + MSG_DATA
    while p < n:
        if n - p < 9:
            break
        opcode, length = hdr(buf, p)
        q = p + 9 + length
        if q > n:
            break
        if opcode == 5:
            channel, _seq, log_time = msg(buf, p + 9)
            group = groups.get(channel)
            if group is None:
                group = groups[channel] = ([], [])
            group[0].append(len(log_times))
            group[1].append(buf[p + data_at : q])
            append_time(log_time)
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            definitions.append((p, opcode, buf[p + 9 : q]))
        p = q
    return ChunkRecords(groups, log_times, definitions, p)


def records(data: bytes):
    """(opcode, body) of the records in a byte string (the summary section)."""
    p = 0
    while p < len(data):
        opcode, length = HDR.unpack_from(data, p)
        if p + 9 + length > len(data):
            raise BadRecord(f"record at summary offset {p} runs past the summary")
        yield opcode, data[p + 9 : p + 9 + length]
        p += 9 + length


class Resync:
    """Finding records again after damage, in a file of ``size`` bytes (``has_footer``: it was
    finished, so a record may not run past the end)."""

    def __init__(self, f: BinaryIO, size: int, has_footer: bool) -> None:
        self.f = f
        self.size = size
        self.has_footer = has_footer

    def next_record(self, start: int, end: int) -> int | None:
        """Offset of the first plausible record at or after ``start`` (before ``end``), or None."""
        f = self.f
        p = start
        while p < end:
            f.seek(p)
            buf = f.read(min(SCAN_BLOCK + 16, end - p))
            for match in _CANDIDATE.finditer(buf):
                candidate = p + match.start()
                if match.start() >= SCAN_BLOCK:
                    break
                if self.plausible(candidate, end):
                    return candidate
            p += SCAN_BLOCK
        return None

    def unknown_record(self, at: int, end: int) -> bool:
        """True when a record of an unknown opcode at ``at`` is a real one: it and the unknown
        records right after it fit, and lead to a plausible known record (or the end)."""
        f = self.f
        p = at
        for _ in range(MAX_UNKNOWN_RUN):
            if p == end:
                return True
            f.seek(p)
            head = f.read(9)
            if len(head) < 9:
                return False
            opcode, length = HDR.unpack(head)
            if opcode in KNOWN:
                return self.plausible(p, end)
            if opcode == 0 or p + 9 + length > end:
                return False
            p += 9 + length
        return False

    def plausible(self, at: int, end: int) -> bool:
        """A record header at ``at`` that fits, followed by another one (or the end)."""
        f = self.f
        f.seek(at)
        head = f.read(64)
        if len(head) < 9:
            return False
        opcode, length = HDR.unpack_from(head)
        if opcode not in KNOWN or at + 9 + length > end:
            return False
        if not body_plausible(opcode, length, head[9:]):
            return False
        nxt = at + 9 + length
        if nxt == end or (opcode == Opcode.FOOTER and nxt == self.size - 8):
            return True
        f.seek(nxt)
        head2 = f.read(64)
        if len(head2) < 9:
            return not self.has_footer  # a truncated file may end inside the next record
        opcode2, length2 = HDR.unpack_from(head2)
        if opcode2 not in KNOWN:  # a later spec's or private record may follow any record
            return opcode2 != 0 and (nxt + 9 + length2 <= end or not self.has_footer)
        if not body_plausible(opcode2, length2, head2[9:]):
            return False
        return nxt + 9 + length2 <= end or not self.has_footer


def body_plausible(opcode: int, length: int, head: bytes) -> bool:
    """Cheap checks of a record body's first bytes (resync candidates only)."""
    if opcode == Opcode.CHUNK:
        if length < 40 or len(head) < 40:
            return False
        clen = struct.unpack_from("<I", head, 28)[0]
        if clen > 8 or 40 + clen > len(head):
            return False
        (dlen,) = struct.unpack_from("<Q", head, 32 + clen)
        return head[32 : 32 + clen] in (b"zstd", b"lz4", b"") and 40 + clen + dlen <= length
    if opcode == Opcode.MESSAGE_INDEX:
        if length < 6 or len(head) < 6:
            return False
        return 6 + struct.unpack_from("<I", head, 2)[0] <= length
    if opcode == Opcode.FOOTER:
        return length >= 20
    if opcode == Opcode.DATA_END:
        return length >= 4
    if opcode == Opcode.MESSAGE:
        return length >= 22
    return True


def opname(opcode: int) -> str:
    """The name of a record opcode (``CHUNK``), or its hex value for an unknown one."""
    try:
        return Opcode(opcode).name
    except ValueError:
        return f"0x{opcode:02x}"
