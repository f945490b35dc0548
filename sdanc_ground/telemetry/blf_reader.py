"""BLF walking: a Vector Binary Logging Format file -> CAN messages fed to the assembler.

The walk uses python-can's record layouts (``can.io.blf``), container by container: a container
whose zlib stream is damaged is reported and skipped, one that would inflate past the cap
(``max_container_bytes``) is skipped as ``oversized`` without being inflated, the walk
resynchronises on the next ``LOBJ`` signature, objects of intact containers are all kept, and the
object count of the file header is compared with what was read (python-can reads a truncated BLF
silently). The file is read a container at a time, never whole. This walker is also the fast
path of long recordings; tests check it against ``BLFReader``.
"""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Callable, Iterator
from typing import BinaryIO

import numpy as np
from can.io import blf as _blf

from .can_assembler import CanFrameAssembler
from .can_batch import BatchDecoder
from .inflate import InflateError, inflate
from .report import DecodeReport

BLF_MAGIC = b"LOGG"
"""Signature of the BLF file header."""
OBJ_SIGNATURE = b"LOBJ"
"""Signature of every BLF object header (containers and the objects inside them)."""
OBJ_HEADER_V1 = 1
"""Object header version 1 (flags, client index, object version, u64 timestamp)."""
OBJ_HEADER_V2 = 2
"""Object header version 2 (adds an original timestamp)."""
OBJ_ALIGN = 4
"""Objects in the file (outside containers) are padded to a multiple of 4 bytes."""
PAD_WINDOW = 8
"""Padding looked over between objects inside a container before calling it garbage."""
CAN_ID_EXTENDED = _blf.CAN_MSG_EXT
"""Bit of the CAN id word that marks a 29-bit identifier (0x80000000)."""
CAN_ID_29_MASK = 0x1FFFFFFF
"""The 29 identifier bits of an extended id."""
REMOTE_FLAG = _blf.REMOTE_FLAG
"""Message flags bit of a remote frame (0x80)."""
CLASSIC_DLC_MAX = 8
"""Data length code of classic CAN: at most 8 bytes."""
TIME_TEN_MICS_NS = 10_000
"""Object timestamps with flags TIME_TEN_MICS (1) count 10 us units; else ns."""
DEFLATE_SLACK = 1 << 16
"""Bytes a container's compressed data may exceed the cap by (deflate expands incompressible
data by ~0.03%): a larger container is skipped as ``oversized`` unread."""
OBJECT_READ_BYTES = 256
"""Bytes read at an object outside a container (its headers and a classic CAN message fit)."""
FIND_BLOCK_BYTES = 1 << 20
"""Bytes scanned at a time for the next object signature."""
PAUSE_FRAMES = 8192
"""``iter_blf`` pauses when the assembler holds this many frames (the caller may take them)."""
_WHERE_SHIFT = 32
"""A place inside container c at uncompressed offset o travels as (c << 32) + o (an int, made a
text only when there is something to report)."""

_CAN_OBJ = struct.Struct("<4sHHLLLHHQHBBL8s")
"""A CAN_MESSAGE object with a v1 header in one unpack: base header, v1 header, CAN message."""
CAN_OBJ_SIZE = _CAN_OBJ.size  # 48
_BASE = _blf.OBJ_HEADER_BASE_STRUCT
_V1 = _blf.OBJ_HEADER_V1_STRUCT
_V2 = _blf.OBJ_HEADER_V2_STRUCT
_CONTAINER = _blf.LOG_CONTAINER_STRUCT
_CONTAINER_HEADER = _BASE.size + _CONTAINER.size  # 32: the compressed data starts after it
_CAN_MSG = _blf.CAN_MSG_STRUCT
_CAN_TYPES = (_blf.CAN_MESSAGE, _blf.CAN_MESSAGE2)
_OTHER_CAN = (_blf.CAN_ERROR_EXT, _blf.CAN_FD_MESSAGE, _blf.CAN_FD_MESSAGE_64)
_FH_OBJECT_COUNT = 12
"""Index of the object count in the unpacked file header (``FILE_HEADER_STRUCT``)."""
_FH_START_TIME = slice(14, 22)
"""The SYSTEMTIME of the measurement start in the unpacked file header."""
_COMPRESSION = {_blf.ZLIB_DEFLATE: "zlib", _blf.NO_COMPRESSION: ""}


_CAN_DTYPE = np.dtype([
    ("sig", "S4"), ("hsize", "<u2"), ("hver", "<u2"), ("osize", "<u4"), ("otype", "<u4"),
    ("flags", "<u4"), ("client", "<u2"), ("objver", "<u2"), ("ts", "<u8"), ("channel", "<u2"),
    ("mflags", "u1"), ("dlc", "u1"), ("can_id", "<u4"), ("data", "<u8"),
])
"""``_CAN_OBJ`` as a numpy record: a container of plain CAN messages read as one array."""
assert _CAN_DTYPE.itemsize == CAN_OBJ_SIZE
_DATA_AT = _CAN_DTYPE.fields["data"][1]
"""Offset of the 8 data bytes in a CAN object."""


class _BlfWalker:
    def __init__(self, asm: CanFrameAssembler, report: DecodeReport,
                 max_container_bytes: int, batch: bool = True) -> None:
        self.asm = asm
        self.max_container = max_container_bytes
        self.report = report
        self.start_ns = 0
        self.objects = 0  # CAN objects read
        self.feed: Callable = asm.feed
        self.batch = BatchDecoder(asm) if batch else None

    def locate(self, where) -> str:
        if isinstance(where, str):
            return where
        container, offset = divmod(where, 1 << _WHERE_SHIFT)
        if container == 0:
            return f"byte {offset}"
        return f"container {container} +{offset} (uncompressed)"

    def bad(self, can_id: int, mflags: int, dlc: int, data8: bytes, where: int) -> None:
        if can_id & CAN_ID_EXTENDED:
            self.asm.feed_invalid(can_id & CAN_ID_29_MASK, where, "29-bit identifier")
        elif mflags & REMOTE_FLAG:
            self.asm.feed_invalid(can_id, where, "remote frame")
        else:  # DLC above 8: a length the contract never has
            self.asm.feed(can_id, data8 + bytes(dlc - CLASSIC_DLC_MAX), where, None)

    def batched(self, buf: bytes, base: int) -> int:
        """Decode the container's data at once when it is plain CAN messages (``can_batch``):
        the messages that finish frames pending from the container before (and a leading
        message the batch does not know), and those that start frames the next container
        finishes, go one by one; the run between them as one batch. Returns the bytes consumed
        (0: none, the walk takes them one by one)."""
        n = len(buf) // CAN_OBJ_SIZE
        if self.batch is None or not n:
            return 0
        obj = np.frombuffer(buf, dtype=_CAN_DTYPE, count=n)
        if not (np.all(obj["sig"] == OBJ_SIGNATURE) and np.all(obj["osize"] == CAN_OBJ_SIZE)
                and np.all(obj["otype"] == _blf.CAN_MESSAGE)
                and np.all(obj["hver"] == OBJ_HEADER_V1)
                and not np.any(obj["can_id"] & CAN_ID_EXTENDED)
                and not np.any(obj["mflags"] & REMOTE_FLAG)
                and np.all(obj["dlc"] <= CLASSIC_DLC_MAX)):
            return 0
        ids = obj["can_id"].astype(np.int64)
        dlc = obj["dlc"].astype(np.int64)
        ts = obj["ts"].astype(np.int64)
        times = self.start_ns + np.where(obj["flags"] == _blf.TIME_TEN_MICS,
                                         ts * TIME_TEN_MICS_NS, ts)

        def one_by_one(lo: int, hi: int) -> None:
            for i in range(lo, hi):
                at = i * CAN_OBJ_SIZE
                self.feed(int(ids[i]), buf[at + _DATA_AT: at + _DATA_AT + int(dlc[i])],
                          base + at, int(times[i]))

        lo = 0  # frames pending from before, and the schema-version message, go one by one
        while lo < n and (self.asm.pending() or not self.batch.knows(int(ids[lo]))):
            one_by_one(lo, lo + 1)
            lo += 1
        hi = lo + self.batch.complete_prefix(ids[lo:])
        bits = np.minimum(dlc[lo:hi] * 8, 63).astype(np.uint64)
        keep = np.where(dlc[lo:hi] >= CLASSIC_DLC_MAX, np.uint64(~np.uint64(0)),
                        (np.uint64(1) << bits) - np.uint64(1))
        piece = self.batch.decode(ids[lo:hi], dlc[lo:hi], obj["data"][lo:hi] & keep,
                                  times[lo:hi]) if hi > lo else None
        if piece is None:
            one_by_one(lo, n)
        else:
            self.asm.add_columns(piece)
            one_by_one(hi, n)
        self.objects += n
        return n * CAN_OBJ_SIZE

    def inner(self, buf: bytes, where: str, container: int = 0) -> bytes:
        """Parse the objects of one container's data; returns an incomplete trailing object."""
        base = container << _WHERE_SHIFT
        pos = self.batched(buf, base)
        n = len(buf)
        unpack_can = _CAN_OBJ.unpack_from
        feed = self.feed
        start_ns = self.start_ns
        count = 0
        while True:
            if pos + _BASE.size > n:
                self.objects += count
                return buf[pos:]
            if buf[pos:pos + 4] != OBJ_SIGNATURE:
                nxt = buf.find(OBJ_SIGNATURE, pos, pos + PAD_WINDOW)  # padding between objects
                if nxt < 0:
                    nxt = buf.find(OBJ_SIGNATURE, pos)
                    self.report.add("garbage", f"{where} +{pos}",
                                    f"{(nxt if nxt >= 0 else n) - pos} bytes that are no object",
                                    0)
                    if nxt < 0:
                        self.objects += count
                        return b""
                pos = nxt
                continue
            if pos + CAN_OBJ_SIZE <= n:
                (_, _, hver, osize, otype, flags, _, _, ts, _, mflags, dlc, can_id,
                 data8) = unpack_can(buf, pos)
                if osize == CAN_OBJ_SIZE and otype == _blf.CAN_MESSAGE and hver == OBJ_HEADER_V1:
                    count += 1
                    if can_id & CAN_ID_EXTENDED or mflags & REMOTE_FLAG or dlc > CLASSIC_DLC_MAX:
                        self.bad(can_id, mflags, dlc, data8, base + pos)
                    else:
                        feed(can_id, data8[:dlc], base + pos,
                             start_ns + (ts * TIME_TEN_MICS_NS if flags == _blf.TIME_TEN_MICS
                                        else ts))
                    pos += CAN_OBJ_SIZE
                    continue
            _, hsize, hver, osize, otype = _BASE.unpack_from(buf, pos)
            if osize < _BASE.size:
                self.report.add("garbage", f"{where} +{pos}", f"object size {osize}")
                pos += OBJ_ALIGN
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
            if hver == OBJ_HEADER_V1:
                flags, _, _, ts = _V1.unpack_from(buf, pos + _BASE.size)
                body = pos + _BASE.size + _V1.size
            elif hver == OBJ_HEADER_V2:
                flags, _, _, ts = _V2.unpack_from(buf, pos + _BASE.size)
                body = pos + _BASE.size + _V2.size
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
        if can_id & CAN_ID_EXTENDED or mflags & REMOTE_FLAG or dlc > CLASSIC_DLC_MAX:
            self.bad(can_id, mflags, dlc, data8, where)
        else:
            self.feed(can_id, data8[:dlc], where,
                      self.start_ns + (ts * TIME_TEN_MICS_NS if flags == _blf.TIME_TEN_MICS
                                       else ts))
        return 1

    def walk(self, data: _Source) -> Iterator[None]:
        """Walk the file, pausing (yielding) after a container when the assembler holds
        ``PAUSE_FRAMES`` frames."""
        report = self.report
        hsize = _blf.FILE_HEADER_SIZE
        expected: int | None = None
        n = data.size
        head = data.read(0, _blf.FILE_HEADER_STRUCT.size)
        if len(head) < _blf.FILE_HEADER_STRUCT.size:
            report.add("truncated", "byte 0", f"{n} bytes: shorter than a BLF header")
            return
        header = _blf.FILE_HEADER_STRUCT.unpack_from(head)
        if header[0] != BLF_MAGIC:
            report.add("garbage", "byte 0", "no LOGG signature: header damaged")
        else:
            expected = header[_FH_OBJECT_COUNT]
        if _blf.FILE_HEADER_STRUCT.size <= header[1] < n \
                and data.read(header[1], 4) == OBJ_SIGNATURE:
            hsize = header[1]
        elif header[1] != hsize:
            report.add("garbage", "byte 4", f"header size {header[1]} is not plausible")
        if header[0] == BLF_MAGIC:
            try:
                start = _blf.systemtime_to_timestamp(header[_FH_START_TIME])
            except (OverflowError, ValueError, OSError):
                start = 0.0
            self.start_ns = int(round(start * 1000)) * 1_000_000
        pos = hsize
        tail = b""
        container = 0
        resync = False
        while pos + _BASE.size <= n:
            sig, ohsize, hver, osize, otype = _BASE.unpack_from(data.read(pos, _BASE.size))
            if sig != OBJ_SIGNATURE or osize < _BASE.size:
                nxt = data.find(OBJ_SIGNATURE, pos + 1)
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
                method, usize = _CONTAINER.unpack_from(data.read(pos + _BASE.size,
                                                                 _CONTAINER.size)) \
                    if pos + _CONTAINER_HEADER <= n else (-1, 0)
                chunk = None
                if usize <= self.max_container and osize <= self.max_container + DEFLATE_SLACK:
                    payload = data.read(pos + _CONTAINER_HEADER, osize - _CONTAINER_HEADER)
                    try:
                        if method not in _COMPRESSION:
                            raise InflateError(f"compression method {method}")
                        chunk = inflate(_COMPRESSION[method], payload, self.max_container + 1)
                    except InflateError as exc:
                        # the deflate output cannot be trusted anywhere once its checksum fails
                        # (back-references copy damage forward): the container is dropped whole
                        report.add("bad_crc", where, f"container damaged ({exc}): dropped")
                        tail, resync = b"", True
                        pos = end + (osize % OBJ_ALIGN)
                        continue
                    del payload
                if chunk is None or len(chunk) > self.max_container:
                    report.add("oversized", where,
                               f"container inflates to over {self.max_container} bytes (the "
                               f"cap; it declares {usize}): skipped")
                    tail, resync = b"", True
                    pos = end + (osize % OBJ_ALIGN)
                    continue
                if cut:
                    report.add("truncated", where,
                               f"the file ends {end - n} bytes inside this container")
                if resync:
                    first = chunk.find(OBJ_SIGNATURE)
                    if first != 0:
                        report.add("incomplete", where,
                                   "object continued from a lost container")
                    chunk = chunk[first:] if first >= 0 else b""
                    resync = False
                tail = self.inner(tail + chunk if tail else chunk, where, container)
                del chunk
                if len(self.asm.frames) >= PAUSE_FRAMES:
                    yield
            else:
                if cut:
                    report.add("truncated", f"byte {pos}", "the file ends inside an object")
                    break
                where = f"byte {pos}"
                # what ``other`` reads of an object: headers and a classic CAN message
                obj = data.read(pos, OBJECT_READ_BYTES)
                self.objects += self.other(obj, 0, ohsize, hver, osize, otype, where)
            if cut:
                break
            pos = end + (osize % OBJ_ALIGN)
        if tail:
            report.add("truncated", "end of file", f"a {len(tail)}-byte object is cut short")
        if expected is not None and expected > self.objects:
            missing = expected - self.objects
            cut = any(i.kind == "truncated" for i in report.issues)
            report.add("truncated" if cut else "garbage", "end of file",
                       f"the BLF header counts {expected} objects, {self.objects} were read"
                       + ("" if cut else " (lost in damaged containers)"), missing)


class _Source:
    """Random access to a seekable binary file, a few bytes at a time (never the whole file)."""

    def __init__(self, file: BinaryIO) -> None:
        self.file = file
        self.size = file.seek(0, os.SEEK_END)

    def read(self, pos: int, n: int) -> bytes:
        """Up to ``n`` bytes at offset ``pos`` (fewer at the end of the file)."""
        self.file.seek(pos)
        return self.file.read(max(n, 0))

    def find(self, sig: bytes, start: int) -> int:
        """Offset of the first ``sig`` at or after ``start``, or -1."""
        pos = start
        while pos < self.size:
            i = self.read(pos, FIND_BLOCK_BYTES + len(sig) - 1).find(sig)
            if i >= 0:
                return pos + i
            pos += FIND_BLOCK_BYTES
        return -1


def read_blf(data: bytes | BinaryIO, asm: CanFrameAssembler, report: DecodeReport,
             max_container_bytes: int) -> None:
    """Feed every CAN message of a BLF file (its bytes, or a seekable binary file) to ``asm``;
    damage goes to ``report``. See ``iter_blf``."""
    file = io.BytesIO(data) if isinstance(data, bytes | bytearray) else data
    for _ in iter_blf(file, asm, report, max_container_bytes):
        pass


def iter_blf(file: BinaryIO, asm: CanFrameAssembler, report: DecodeReport,
             max_container_bytes: int, batch: bool = True) -> Iterator[None]:
    """``read_blf`` as a generator that pauses whenever ``asm.frames`` holds ``PAUSE_FRAMES``
    frames (the caller may take them). The file is read a container at a time.

    max_container_bytes: a container that would inflate to more is skipped (``oversized``).
    batch: decode containers of plain CAN messages at once (``can_batch``; False: message by
    message, the reference the batch path is tested against).
    """
    walker = _BlfWalker(asm, report, max_container_bytes, batch)
    asm.locate = walker.locate
    yield from walker.walk(_Source(file))
