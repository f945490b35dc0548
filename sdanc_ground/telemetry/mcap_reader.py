"""MCAP reader: a ``.mcap`` file -> ``Recording`` (frames in file order + DecodeReport).

The file is read record by record from the start (MCAP record framing: opcode u8, length u64 LE),
one chunk in memory at a time; chunks are decompressed here (zstandard) and their messages decoded
a channel at a time (one ``json.loads`` per channel and chunk), which is several times faster than
``mcap.reader`` + one ``json.loads`` per message and does not depend on the summary section being
there. The summary, when its CRC holds, is read first for the channel definitions, the chunk
indexes and the statistics; an unfinished or truncated file (no footer) is read the same way.

Damage (DESIGN.md principle 4: keep every intact frame reachable, count every one lost, never
raise on damage):

* ``truncated``: the file ends early. Messages of a chunk cut in two are recovered from its intact
  part (zstd decodes a prefix); the number lost after the cut is unknown (reported as 0, and the
  detail says so).
* ``bad_crc``: a chunk whose uncompressed CRC (or zstd decoding) fails is skipped; the messages
  lost are counted from the chunk's MessageIndex records (or the summary's chunk index). A failing
  summary or data section CRC is reported with no frame lost.
* ``garbage``: bytes that are not a record (unknown opcode, impossible length, unparseable body)
  are skipped up to the next plausible record (checked by the record after it); messages of a
  chunk swallowed with them are counted from its MessageIndex records when they survive, else from
  the summary statistics. A message whose JSON does not parse is ``garbage`` too.
* ``wrong_length``: a message that parses but lacks a field or has a field of the wrong JSON type.
* ``unknown_id``: messages on a channel with no Channel record, or a topic / encoding the contract
  does not define.

Sequence gaps, duplicates and clock jumps are the format-independent checks of ``sequence.py``.
"""

from __future__ import annotations

import os
import re
import struct
import zlib
from collections import Counter
from dataclasses import dataclass
from io import BytesIO
from os import PathLike
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Metadata, Schema, Statistics

from ..errors import InputUnreadableError
from .frames import Frame
from .inflate import InflateError, inflate
from .inputs import InputLimits
from .mcap_channels import (
    MESSAGE_ENCODING,
    METADATA_NAME,
    SCHEMA_ENCODING,
    ChannelSpec,
    specs_by_topic,
)
from .mcap_codec import decode_messages
from .recording import Recording
from .report import DecodeReport

MAGIC = b"\x89MCAP0\r\n"
_HDR = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQ")  # channel id, sequence, log_time (publish_time not used)
_FOOTER_LEN = 9 + 20
_KNOWN = frozenset(int(op) for op in Opcode)
# A record header whose length is below 2^32: a resync candidate (overlapping matches).
_CANDIDATE = re.compile(rb"(?=[\x01-\x0f][\x00-\xff]{4}\x00\x00\x00\x00)")
_SCAN_BLOCK = 1 << 20
_MAX_UNKNOWN_RUN = 64
"""Records of unknown opcodes in a row that may be skipped as a later spec's (more: garbage)."""


class BadRecord(ValueError):
    """A record body whose fields contradict its length (raised by the checks here)."""


_PARSE_ERRORS = (McapError, struct.error, UnicodeDecodeError, BadRecord)
"""What parsing a record body raises for bad bytes: the mcap library's record readers
(EndOfFile, struct.error, UnicodeDecodeError for a non-UTF-8 string) and the checks here."""


def read_mcap(source: str | PathLike[str] | BinaryIO, *, name: str | None = None,
              max_chunk_bytes: int = InputLimits().max_chunk_bytes) -> Recording:
    """Decode an MCAP recording written by ``write_mcap`` (or any writer of the same channels).

    source: a path, or a seekable binary file (then ``name`` names it in the report).
    max_chunk_bytes: a chunk that would decompress to more is skipped (``oversized``), never
    decompressed whole.

    Returns the intact frames in file order (the stream order), their ``log_time`` values, the
    ``sdanc`` metadata (other metadata records as ``<name>.<key>``) and the DecodeReport. Raises
    InputUnreadableError when the file cannot be opened or yields no frame at all.
    """
    if hasattr(source, "read"):
        size = source.seek(0, os.SEEK_END)
        return _Decoder(source, name or str(getattr(source, "name", "<stream>")), size,
                        max_chunk_bytes).run()
    path = os.fspath(source)
    try:
        with open(path, "rb") as fh:
            return _Decoder(fh, name or path, os.fstat(fh.fileno()).st_size,
                            max_chunk_bytes).run()
    except OSError as exc:
        raise InputUnreadableError(f"{path}: cannot read: {exc.strerror or exc}") from None


@dataclass
class _Issue:
    """A DecodeIssue under construction (its count may still grow from message indexes)."""

    kind: str
    where: str
    detail: str
    frames_lost: int = 0
    sclk_ms: int | None = None
    counted: bool = True  # False: lost messages not (yet) known
    chunk_at: int | None = None


class _Decoder:
    def __init__(self, f: BinaryIO, path: str, size: int, max_chunk_bytes: int):
        self.f = f
        self.path = path
        self.max_chunk = max_chunk_bytes
        self.issues: list[_Issue] = []
        self.frames: list[Frame] = []
        self.log_times: list[int] = []
        self.metadata: dict[str, str] = {}
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.spec_cache: dict[int, ChannelSpec | str] = {}
        self.topics = specs_by_topic()
        self.stats: Statistics | None = None
        self.chunk_index: dict[int, ChunkIndex] = {}
        self.verified: set[tuple[int, int]] = set()  # (opcode, id) read from the summary
        self.summary_start: int | None = None
        self.has_footer = False
        self.data_end_seen = False
        self.messages_seen = 0
        self.pending: _Issue | None = None
        self.last_good: dict[int, int] = {}  # channel -> messages in the chunk just decoded
        self.crc = 0
        self.size = size

    # ----------------------------------------------------------------- top level

    def run(self) -> Recording:
        self._read_summary(self.f)
        self._walk(self.f)
        self._count_unknown_chunks(self.f)
        self._reconcile()
        report = DecodeReport(
            source=self.path, format="mcap", schema_version=self.metadata.get("schema_version")
        )
        for issue in self.issues:
            report.add(issue.kind, issue.where, issue.detail, issue.frames_lost, issue.sclk_ms)
        report.frames_by_kind = dict(Counter(type(f).KIND for f in self.frames))
        if not self.frames:
            why = "; ".join(f"{i.kind} at {i.where}" for i in self.issues[:3]) or "no messages"
            raise InputUnreadableError(f"{self.path}: no frame could be decoded ({why})")
        return Recording(
            frames=self.frames,
            report=report,
            metadata=self.metadata,
            log_times_ns=self.log_times,
            format="mcap",
        )

    def _issue(self, kind: str, where: str, detail: str, frames_lost: int = 0, **kw) -> _Issue:
        issue = _Issue(kind, where, detail, frames_lost, **kw)
        self.issues.append(issue)
        return issue

    # ----------------------------------------------------------------- summary

    def _read_summary(self, f) -> None:
        """Footer and summary section, when the file was finished and its summary CRC holds."""
        size = self.size
        if size < 8 + _FOOTER_LEN + 8:
            return
        f.seek(size - 8 - _FOOTER_LEN)
        tail = f.read(_FOOTER_LEN + 8)
        if tail[-8:] != MAGIC or tail[0] != Opcode.FOOTER or _HDR.unpack_from(tail)[1] != 20:
            return
        self.has_footer = True
        summary_start, offsets_start, crc = struct.unpack_from("<QQI", tail, 9)
        footer_at = size - 8 - _FOOTER_LEN
        if summary_start == 0:
            return
        if not 8 <= summary_start <= footer_at:
            self._issue(
                "garbage",
                f"byte {footer_at}",
                "footer points outside the file; "
                "summary ignored, data section read record by record",
            )
            return
        f.seek(summary_start)
        data = f.read(footer_at - summary_start)
        if crc:
            actual = zlib.crc32(
                struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start),
                zlib.crc32(data),
            )
            if actual != crc:
                self._issue(
                    "bad_crc",
                    f"byte {summary_start}",
                    "summary section CRC mismatch (or the footer's "
                    "offsets are off: bytes inserted or removed before it); summary "
                    "ignored, data section read record by record",
                )
                return
        schemas, channels, chunk_index, stats = {}, {}, {}, None
        try:
            for opcode, body in _records(data):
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
        except _PARSE_ERRORS as exc:  # a summary that passed its CRC but does not parse
            self._issue(
                "garbage",
                f"byte {summary_start}",
                f"summary section unreadable ({exc}); "
                "summary ignored, data section read record by record",
            )
            return
        self.schemas.update(schemas)
        self.channels.update(channels)
        self.verified = {(Opcode.SCHEMA, i) for i in schemas} | {
            (Opcode.CHANNEL, i) for i in channels
        }
        self.chunk_index = chunk_index
        self.stats = stats
        self.summary_start = summary_start

    # ----------------------------------------------------------------- data section walk

    def _walk(self, f) -> None:
        size = self.size
        end = self.summary_start if self.summary_start is not None else size
        f.seek(0)
        head = f.read(8)
        self.crc = zlib.crc32(head)
        pos: int | None = 8
        if head != MAGIC:
            pos = self._garbage(f, 0, end, "not the MCAP magic")
        while pos is not None and pos < end:
            if end - pos < 9:
                self._truncated(pos, f"{end - pos} bytes of a record header")
                return
            f.seek(pos)
            header = f.read(9)
            opcode, length = _HDR.unpack(header)
            body_end = pos + 9 + length
            if opcode not in _KNOWN:
                if self._unknown_record(f, pos, end):
                    # a record type of a later spec (or a private one): skipped, as the spec says
                    f.seek(pos + 9)
                    self.crc = zlib.crc32(f.read(length), zlib.crc32(header, self.crc))
                    pos = body_end
                    continue
                pos = self._garbage(f, pos, end, f"unknown opcode 0x{opcode:02x}")
                continue
            if body_end > end:
                if not self.has_footer and opcode in _KNOWN:
                    self._truncated_record(f, pos, opcode, length)
                    return
                pos = self._garbage(
                    f,
                    pos,
                    end,
                    f"record length {length} runs past the "
                    f"{'data section' if end < size else 'file'} end",
                )
                continue
            body = f.read(length)
            if opcode != Opcode.MESSAGE_INDEX:
                self.pending = None
            if opcode == Opcode.DATA_END:
                self._data_end(pos, body)
            self.crc = zlib.crc32(body, zlib.crc32(header, self.crc))
            try:
                stop = self._record(pos, opcode, body)
            except _PARSE_ERRORS as exc:  # a body that does not parse as its record type
                pos = self._garbage(
                    f,
                    pos,
                    end,
                    f"{_opname(opcode)} record does not parse ({type(exc).__name__}: {exc})",
                )
                continue
            if stop:
                return
            pos = body_end
        if self.summary_start is not None or self.has_footer:
            return
        if pos is None:
            self._truncated(size, "garbage up to the end")
        else:
            self._truncated(pos, "at a record boundary")

    def _record(self, pos: int, opcode: int, body: bytes) -> bool:
        """Handle one complete record; True at the footer (end of the walk)."""
        if opcode == Opcode.CHUNK:
            self._chunk(pos, body)
        elif opcode == Opcode.MESSAGE_INDEX:
            self._message_index(pos, body)
        elif opcode == Opcode.MESSAGE:  # a message outside any chunk
            channel, sequence, log_time = _MSG.unpack_from(body)
            self.messages_seen += 1
            out = self._decode(channel, [0], [body[22:]], [log_time], f"byte {pos}")
            if out[0] is not None:
                self.frames.append(out[0])
                self.log_times.append(log_time)
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            self._register(opcode, body)
        elif opcode == Opcode.METADATA:
            meta = Metadata.read(ReadDataStream(BytesIO(body)))
            for key, value in meta.metadata.items():
                self.metadata[key if meta.name == METADATA_NAME else f"{meta.name}.{key}"] = value
        elif opcode == Opcode.ATTACHMENT:
            stored = struct.unpack_from("<I", body, len(body) - 4)[0]
            if stored and zlib.crc32(memoryview(body)[:-4]) != stored:
                self._issue("bad_crc", f"byte {pos}", "attachment CRC mismatch (no frame lost)")
        elif opcode == Opcode.STATISTICS and self.stats is None:
            self.stats = Statistics.read(ReadDataStream(BytesIO(body)))
        elif opcode == Opcode.FOOTER:
            return True
        return False

    def _register(self, opcode: int, body: bytes) -> None:
        """A Schema or Channel record (one from the CRC-checked summary is not overridden)."""
        stream = ReadDataStream(BytesIO(body))
        record = Schema.read(stream) if opcode == Opcode.SCHEMA else Channel.read(stream)
        if (opcode, record.id) in self.verified:
            return
        if opcode == Opcode.SCHEMA:
            self.schemas[record.id] = record
        else:
            self.channels[record.id] = record
        self.spec_cache.clear()

    def _data_end(self, pos: int, body: bytes) -> None:
        self.data_end_seen = True
        if len(body) >= 4 and not self.issues:
            stored = struct.unpack_from("<I", body)[0]
            if stored and stored != self.crc:
                self._issue(
                    "bad_crc",
                    f"byte {pos}",
                    "data section CRC mismatch: bytes outside "
                    "the chunks changed (every chunk that was read passed its own CRC)",
                )

    # ----------------------------------------------------------------- damage

    def _garbage(self, f, pos: int, end: int, why: str) -> int | None:
        """Skip from ``pos`` to the next plausible record; report it; return that offset."""
        nxt = self._resync(f, pos + 1, end)
        stop = nxt if nxt is not None else end
        where = f"byte {pos}"
        detail = f"{why}: bytes {pos}..{stop} ({stop - pos} bytes) skipped" + (
            " to the next record" if nxt is not None else " to the end"
        )
        issue = self._issue("garbage", where, detail, counted=False)
        if self.pending is None or self.pending.counted:
            self.pending = issue  # else message indexes after it still belong to the lost chunk
        return nxt

    def _resync(self, f, start: int, end: int) -> int | None:
        p = start
        while p < end:
            f.seek(p)
            buf = f.read(min(_SCAN_BLOCK + 16, end - p))
            for match in _CANDIDATE.finditer(buf):
                candidate = p + match.start()
                if match.start() >= _SCAN_BLOCK:
                    break
                if self._plausible(f, candidate, end):
                    return candidate
            p += _SCAN_BLOCK
        return None

    def _unknown_record(self, f, at: int, end: int) -> bool:
        """True when a record of an unknown opcode at ``at`` is a real one: it and the unknown
        records right after it fit, and lead to a plausible known record (or the end)."""
        p = at
        for _ in range(_MAX_UNKNOWN_RUN):
            if p == end:
                return True
            f.seek(p)
            head = f.read(9)
            if len(head) < 9:
                return False
            opcode, length = _HDR.unpack(head)
            if opcode in _KNOWN:
                return self._plausible(f, p, end)
            if opcode == 0 or p + 9 + length > end:
                return False
            p += 9 + length
        return False

    def _plausible(self, f, at: int, end: int) -> bool:
        """A record header at ``at`` that fits, followed by another one (or the end)."""
        f.seek(at)
        head = f.read(64)
        if len(head) < 9:
            return False
        opcode, length = _HDR.unpack_from(head)
        if opcode not in _KNOWN or at + 9 + length > end:
            return False
        if not _body_plausible(opcode, length, head[9:]):
            return False
        nxt = at + 9 + length
        if nxt == end or (opcode == Opcode.FOOTER and nxt == self.size - 8):
            return True
        f.seek(nxt)
        head2 = f.read(64)
        if len(head2) < 9:
            return not self.has_footer  # a truncated file may end inside the next record
        opcode2, length2 = _HDR.unpack_from(head2)
        if opcode2 not in _KNOWN or not _body_plausible(opcode2, length2, head2[9:]):
            return False
        return nxt + 9 + length2 <= end or not self.has_footer

    def _truncated(self, pos: int, what: str) -> None:
        if self.data_end_seen:
            detail = (
                f"file ends at byte {self.size} ({what}) after the data section: no message lost"
            )
        else:
            detail = (
                f"file ends at byte {self.size} ({what}) without a footer (never finished or "
                "cut short); messages written after it: unknown number"
            )
        self._issue("truncated", f"byte {pos}", detail, counted=self.data_end_seen)

    def _truncated_record(self, f, pos: int, opcode: int, length: int) -> None:
        have = self.size - pos
        if opcode != Opcode.CHUNK:
            self._truncated(pos, f"{have} of the {9 + length} bytes of a {_opname(opcode)} record")
            return
        body = f.read(have - 9)
        kept = self._partial_chunk(pos, body)
        self._issue(
            "truncated",
            f"byte {pos}",
            f"file ends at byte {self.size}, {have} bytes into a {9 + length}-byte chunk at byte "
            f"{pos}; {kept} messages recovered from its intact part (its CRC cannot be checked); "
            "messages lost after the cut: unknown number",
            counted=False,
            chunk_at=pos,
        )

    def _lost_chunk(self, kind: str, pos: int, detail: str) -> None:
        self.last_good = {}
        self.pending = self._issue(kind, f"byte {pos}", detail, counted=False, chunk_at=pos)

    def _count_unknown_chunks(self, f) -> None:
        """Lost chunks whose message indexes did not follow them: count from the summary."""
        for issue in self.issues:
            if issue.counted or issue.chunk_at is None or issue.chunk_at not in self.chunk_index:
                continue
            n = 0
            try:
                for offset in self.chunk_index[issue.chunk_at].message_index_offsets.values():
                    f.seek(offset)
                    opcode, length = _HDR.unpack(f.read(9))
                    body = f.read(length)
                    if opcode != Opcode.MESSAGE_INDEX or len(body) < 6:
                        raise BadRecord("not a message index")
                    n += struct.unpack_from("<I", body, 2)[0] // 16
            except (BadRecord, struct.error):
                continue
            issue.frames_lost, issue.counted = n, True
            issue.detail += f"; {n} messages lost (summary chunk index)"

    def _reconcile(self) -> None:
        """Compare with the summary statistics: attribute what is still unaccounted for."""
        uncounted = [i for i in self.issues if not i.counted]
        if self.stats is None:
            for issue in uncounted:
                issue.detail += "; number of messages lost unknown (no summary statistics)"
            return
        accounted = self.messages_seen + sum(i.frames_lost for i in self.issues)
        missing = self.stats.message_count - accounted
        if missing > 0 and len(uncounted) == 1:
            uncounted[0].frames_lost = missing
            uncounted[0].detail += f"; {missing} messages lost (summary statistics)"
        elif missing > 0:
            self._issue(
                "garbage",
                "file",
                f"the summary statistics count "
                f"{self.stats.message_count} messages; {accounted} were read or reported "
                f"lost: {missing} more lost in the damage reported",
                missing,
            )
        else:
            for issue in uncounted:
                issue.detail += "; no message unaccounted for (summary statistics)"

    # ----------------------------------------------------------------- chunks and messages

    def _chunk(self, pos: int, body: bytes) -> None:
        try:
            start, stop, usize, ucrc, clen = struct.unpack_from("<QQQII", body)
            compression = body[32 : 32 + clen].decode("ascii")
            (dlen,) = struct.unpack_from("<Q", body, 32 + clen)
            if 40 + clen + dlen > len(body):  # more is fields a later spec appends: skipped
                raise BadRecord(f"compressed size {dlen} runs past the record")
        except (struct.error, UnicodeDecodeError, BadRecord) as exc:
            self._lost_chunk("garbage", pos, f"chunk header does not parse ({exc}); chunk skipped")
            return
        data = memoryview(body)[40 + clen : 40 + clen + dlen]
        what = f"chunk at byte {pos} (log_time {start}..{stop})"
        if usize > self.max_chunk:
            self._lost_chunk("oversized", pos, f"{what}: declares {usize} bytes uncompressed, "
                             f"over the {self.max_chunk}-byte cap; chunk skipped")
            return
        try:
            buf = inflate(compression, data, usize + 1)
        except InflateError as exc:
            self._lost_chunk(
                "bad_crc", pos, f"{what}: {compression} data does not decode ({exc}); chunk skipped"
            )
            return
        if len(buf) != usize or (ucrc and zlib.crc32(buf) != ucrc):
            self._lost_chunk("bad_crc", pos, f"{what}: uncompressed CRC mismatch; chunk skipped")
            return
        self._chunk_messages(pos, buf, partial=False)

    def _partial_chunk(self, pos: int, body: bytes) -> int:
        """Messages from the intact start of a chunk cut by the end of the file."""
        if len(body) < 32:
            return 0  # too little left to decode anything
        clen = struct.unpack_from("<I", body, 28)[0]
        try:
            compression = body[32 : 32 + clen].decode("ascii")
            buf = inflate(compression, memoryview(body)[40 + clen :], self.max_chunk)
        except (UnicodeDecodeError, InflateError):
            return 0
        return self._chunk_messages(pos, buf, partial=True)

    def _chunk_messages(self, pos: int, buf: bytes, partial: bool) -> int:
        """Decode the records of an uncompressed chunk; return the number of frames kept."""
        groups: dict[int, tuple[list[int], list[bytes]]] = {}
        log_times: list[int] = []
        n = len(buf)
        p = 0
        hdr = _HDR.unpack_from
        msg = _MSG.unpack_from
        append_time = log_times.append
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
                group[1].append(buf[p + 31 : q])
                append_time(log_time)
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                try:
                    self._register(opcode, buf[p + 9 : q])
                except _PARSE_ERRORS as exc:
                    self._issue(
                        "garbage",
                        f"byte {pos}",
                        f"chunk at byte {pos}: a "
                        f"{_opname(opcode)} record at chunk offset {p} does not parse "
                        f"({exc})",
                    )
            p = q
        if p < n and not partial:
            self._issue(
                "garbage",
                f"byte {pos}",
                f"chunk at byte {pos}: records stop parsing "
                f"at chunk offset {p} of {n}; the rest of the chunk skipped",
                counted=False,
            )
        out: list[Frame | None] = [None] * len(log_times)
        for channel, (positions, datas) in groups.items():
            times = [log_times[i] for i in positions]
            decoded = self._decode(channel, positions, datas, times, f"byte {pos}")
            for i, frame in zip(positions, decoded, strict=True):
                out[i] = frame
        self.messages_seen += len(log_times)
        if not partial:
            self.last_good = {ch: len(group[0]) for ch, group in groups.items()}
        kept = 0
        if None in out:
            for frame, log_time in zip(out, log_times, strict=True):
                if frame is not None:
                    self.frames.append(frame)
                    self.log_times.append(log_time)
                    kept += 1
        else:
            self.frames.extend(out)
            self.log_times.extend(log_times)
            kept = len(out)
        return kept

    def _message_index(self, pos: int, body: bytes) -> None:
        if len(body) < 6:
            raise BadRecord("message index shorter than its fixed fields")
        channel, records_length = struct.unpack_from("<HI", body)
        if 6 + records_length > len(body) or records_length % 16:
            raise BadRecord(f"message index records length {records_length} does not fit")
        count = records_length // 16
        if count == 0:
            return
        if self.last_good.get(channel) == count:
            del self.last_good[channel]
            return  # the index of the chunk just decoded
        if self.pending is None:
            self.pending = self._issue(
                "garbage",
                f"byte {pos}",
                "message index of a chunk that was not found (destroyed with the bytes before it)",
                counted=False,
            )
        self.pending.frames_lost += count
        self.pending.counted = True

    def _spec(self, channel_id: int) -> ChannelSpec | str:
        """The spec of a channel, or why it cannot be decoded."""
        cached = self.spec_cache.get(channel_id)
        if cached is not None:
            return cached
        channel = self.channels.get(channel_id)
        if channel is None:
            result: ChannelSpec | str = f"channel id {channel_id} has no Channel record"
        elif channel.topic not in self.topics:
            result = f"topic {channel.topic!r} (channel {channel_id}) is not in the contract"
        elif channel.message_encoding != MESSAGE_ENCODING:
            result = (
                f"topic {channel.topic!r} has message encoding "
                f"{channel.message_encoding!r}, not {MESSAGE_ENCODING!r}"
            )
        elif (schema := self.schemas.get(channel.schema_id)) is not None and (
            schema.encoding != SCHEMA_ENCODING
        ):
            result = (
                f"topic {channel.topic!r} has schema encoding {schema.encoding!r}, "
                f"not {SCHEMA_ENCODING!r}"
            )
        else:
            result = self.topics[channel.topic]
        self.spec_cache[channel_id] = result
        return result

    def _decode(
        self, channel: int, positions: list[int], datas: list[bytes], times: list[int], where: str
    ) -> list[Frame | None]:
        """Frames of one channel's messages (None where a message could not be decoded)."""
        spec = self._spec(channel)
        if isinstance(spec, str):
            self._issue(
                "unknown_id",
                where,
                f"{spec}: {len(datas)} messages (log_time {min(times)}..{max(times)}) skipped",
                len(datas),
            )
            return [None] * len(datas)
        frames, damage = decode_messages(spec, datas, times, where)
        for bad in damage:
            self._issue(bad.kind, where, bad.detail, 1, sclk_ms=bad.sclk_ms)
        return frames


def _records(data: bytes):
    """(opcode, body) of the records in a byte string (the summary section)."""
    p = 0
    while p < len(data):
        opcode, length = _HDR.unpack_from(data, p)
        if p + 9 + length > len(data):
            raise BadRecord(f"record at summary offset {p} runs past the summary")
        yield opcode, data[p + 9 : p + 9 + length]
        p += 9 + length


def _body_plausible(opcode: int, length: int, head: bytes) -> bool:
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


def _opname(opcode: int) -> str:
    try:
        return Opcode(opcode).name
    except ValueError:
        return f"0x{opcode:02x}"
