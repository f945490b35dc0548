"""MCAP reader: a ``.mcap`` file -> ``Recording`` (frames in file order + DecodeReport).

The file is read record by record from the start (MCAP record framing: opcode u8, length u64 LE),
one chunk in memory at a time; chunks are decompressed here (zstandard) and their messages decoded
a channel at a time into columns (one orjson parse per channel and chunk, ``mcap_codec``), which is
many times faster than ``mcap.reader`` + one ``json.loads`` per message and does not depend on the
summary section being there. Record framing, the summary and resynchronisation are
``mcap_framing``'s; counting what damage cost is ``mcap_loss``'s. The summary, when its CRC
holds, is read first for the channel definitions, the chunk indexes and the statistics; an
unfinished or truncated file (no footer) is read the same way.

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
import struct
import zlib
from collections import Counter
from io import BytesIO
from os import PathLike
from typing import BinaryIO

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Metadata, Schema, Statistics

from ..errors import InputUnreadableError
from .columns import KIND_CODE, ColumnsBuilder, FrameColumns
from .inflate import InflateError, inflate
from .inputs import InputLimits
from .mcap_channels import (
    MESSAGE_ENCODING,
    METADATA_NAME,
    SCHEMA_ENCODING,
    ChannelSpec,
    specs_by_topic,
)
from .mcap_codec import decode_columns
from .mcap_framing import (
    HDR,
    KNOWN,
    MAGIC,
    MSG,
    MSG_DATA,
    PARSE_ERRORS,
    BadRecord,
    Resync,
    chunk_header,
    opname,
    read_summary,
    split_chunk,
)
from .mcap_loss import LossLedger
from .recording import Recording
from .report import DecodeReport

__all__ = ["MAGIC", "read_mcap"]


def read_mcap(source: str | PathLike[str] | BinaryIO, *, name: str | None = None,
              max_chunk_bytes: int = InputLimits().max_chunk_bytes) -> Recording:
    """Decode an MCAP recording written by ``write_mcap`` (or any writer of the same channels).

    source: a path, or a seekable binary file (then ``name`` names it in the report).
    max_chunk_bytes: a chunk that would decompress to more is skipped (``oversized``), never
    decompressed whole.

    Returns the intact frames as columns in file order (the stream order), their ``log_time``
    values, the ``sdanc`` metadata (other metadata records as ``<name>.<key>``) and the
    DecodeReport. Raises InputUnreadableError when the file cannot be opened or yields no frame.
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


class _Decoder:
    def __init__(self, f: BinaryIO, path: str, size: int, max_chunk_bytes: int):
        self.f = f
        self.path = path
        self.max_chunk = max_chunk_bytes
        self.loss = LossLedger()
        self.out = ColumnsBuilder()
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
        self.data_end: tuple[int, int | None] | None = None  # DataEnd's offset and stored CRC
        self.issues_at_data_end = 0  # issues reported before the DataEnd
        self.check_data_crc = True  # False: a part of the file (the CRC spans the whole)
        self.top_records: Counter[int] = Counter()  # records walked outside chunks, by opcode
        self.walked_to: int | None = None  # where the walk ended, when it reached its end
        self.new_definitions = False  # a schema or channel the summary did not define
        # a walk from a record: that record's opcode and the kinds of the issues it raised
        self.first_record: tuple[int, tuple[str, ...]] | None = None
        self.crc = 0
        self.size = size
        self.resync = Resync(f, size, False)

    # ----------------------------------------------------------------- top level

    def run(self) -> Recording:
        self._read_summary()
        self._walk(self.f)
        return self.finish(self.out.build())

    def finish(self, columns: FrameColumns) -> Recording:
        """The Recording of the decoded ``columns``: what the damage cost, counted from the
        summary where the walk could not count it, in the report."""
        self.loss.count_unknown_chunks(self.f, self.chunk_index)
        self.loss.reconcile(self.stats)
        report = DecodeReport(
            source=self.path, format="mcap", schema_version=self.metadata.get("schema_version")
        )
        self.loss.fill(report)
        report.frames_by_kind = columns.counts()
        if not len(columns):
            why = "; ".join(f"{i.kind} at {i.where}" for i in self.loss.issues[:3]) \
                or "no messages"
            raise InputUnreadableError(f"{self.path}: no frame could be decoded ({why})")
        return Recording.of_columns(columns, report, self.metadata, "mcap")

    def _read_summary(self) -> None:
        summary = read_summary(self.f, self.size)
        self.has_footer = summary.has_footer
        self.resync.has_footer = summary.has_footer
        if summary.problem is not None:
            self.loss.add(*summary.problem)
        if summary.start is None:
            return
        self.schemas.update(summary.schemas)
        self.channels.update(summary.channels)
        self.verified = {(Opcode.SCHEMA, i) for i in summary.schemas} | {
            (Opcode.CHANNEL, i) for i in summary.channels
        }
        self.chunk_index = summary.chunk_index
        self.stats = summary.stats
        self.summary_start = summary.start

    # ----------------------------------------------------------------- data section walk

    def _walk(self, f, start: int = 0, stop: int | None = None) -> None:
        """Read the records from the file's start (or from the record at ``start``) up to the
        summary (or until the next record would start at or past ``stop``: the records are
        judged against the whole data section still, so they read as in a walk that goes on)."""
        size = self.size
        end = self.summary_start if self.summary_start is not None else size
        limit = end if stop is None else min(end, stop)
        pos: int | None = start
        if start == 0:
            f.seek(0)
            head = f.read(8)
            self.crc = zlib.crc32(head)
            pos = 8
            if head != MAGIC:
                pos = self._garbage(0, end, "not the MCAP magic")
        while pos is not None and pos < limit:
            if end - pos < 9:
                self._truncated(pos, f"{end - pos} bytes of a record header")
                return
            f.seek(pos)
            header = f.read(9)
            opcode, length = HDR.unpack(header)
            body_end = pos + 9 + length
            if opcode not in KNOWN:
                if self.resync.unknown_record(pos, end):
                    # a record type of a later spec (or a private one): skipped, as the spec says
                    f.seek(pos + 9)
                    self.crc = zlib.crc32(f.read(length), zlib.crc32(header, self.crc))
                    pos = body_end
                    continue
                pos = self._garbage(pos, end, f"unknown opcode 0x{opcode:02x}")
                continue
            if body_end > end:
                if not self.has_footer and opcode in KNOWN:
                    self._truncated_record(f, pos, opcode, length)
                    return
                pos = self._garbage(
                    pos,
                    end,
                    f"record length {length} runs past the "
                    f"{'data section' if end < size else 'file'} end",
                )
                continue
            body = f.read(length)
            if opcode != Opcode.MESSAGE_INDEX:
                self.loss.pending = None
            self.top_records[opcode] += 1
            if opcode == Opcode.DATA_END:
                self._data_end(pos, body)
            self.crc = zlib.crc32(body, zlib.crc32(header, self.crc))
            issues = len(self.loss.issues)
            try:
                footer = self._record(pos, opcode, body)
            except PARSE_ERRORS as exc:  # a body that does not parse as its record type
                pos = self._garbage(
                    pos,
                    end,
                    f"{opname(opcode)} record does not parse ({type(exc).__name__}: {exc})",
                )
                continue
            if pos == start and start:
                self.first_record = opcode, tuple(i.kind for i in self.loss.issues[issues:])
            if footer:
                return
            pos = body_end
        self.walked_to = pos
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
            self.loss.message_index(pos, body)
        elif opcode == Opcode.MESSAGE:  # a message outside any chunk
            channel, _sequence, log_time = MSG.unpack_from(body)
            self.loss.messages_seen += 1
            self._messages({channel: ([0], [body[MSG_DATA:]])}, [log_time], f"byte {pos}")
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            self._register(opcode, body)
        elif opcode == Opcode.METADATA:
            meta = Metadata.read(ReadDataStream(BytesIO(body)))
            for key, value in meta.metadata.items():
                self.metadata[key if meta.name == METADATA_NAME else f"{meta.name}.{key}"] = value
        elif opcode == Opcode.ATTACHMENT:
            stored = struct.unpack_from("<I", body, len(body) - 4)[0]
            if stored and zlib.crc32(memoryview(body)[:-4]) != stored:
                self.loss.add("bad_crc", f"byte {pos}", "attachment CRC mismatch (no frame lost)")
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
        self.new_definitions = True
        if opcode == Opcode.SCHEMA:
            self.schemas[record.id] = record
        else:
            self.channels[record.id] = record
        self.spec_cache.clear()

    def _data_end(self, pos: int, body: bytes) -> None:
        self.data_end_seen = True
        self.data_end = (pos, struct.unpack_from("<I", body)[0] if len(body) >= 4 else None)
        self.issues_at_data_end = len(self.loss.issues)
        if self.check_data_crc:
            self.check_data_section(self.crc)

    def check_data_section(self, crc: int) -> None:
        """Compare the DataEnd's CRC (when it has one and nothing was reported damaged) with
        ``crc``, the CRC of the bytes before it."""
        pos, stored = self.data_end or (0, None)
        if stored and not self.loss.issues and stored != crc:
            self.loss.add(
                "bad_crc",
                f"byte {pos}",
                "data section CRC mismatch: bytes outside "
                "the chunks changed (every chunk that was read passed its own CRC)",
            )

    # ----------------------------------------------------------------- damage

    def _garbage(self, pos: int, end: int, why: str) -> int | None:
        """Skip from ``pos`` to the next plausible record; report it; return that offset."""
        nxt = self.resync.next_record(pos + 1, end)
        stop = nxt if nxt is not None else end
        detail = f"{why}: bytes {pos}..{stop} ({stop - pos} bytes) skipped" + (
            " to the next record" if nxt is not None else " to the end"
        )
        self.loss.garbage(pos, detail)
        return nxt

    def _truncated(self, pos: int, what: str) -> None:
        self.loss.truncated(pos, what, self.size, self.data_end_seen)

    def _truncated_record(self, f, pos: int, opcode: int, length: int) -> None:
        have = self.size - pos
        if opcode != Opcode.CHUNK:
            self._truncated(pos, f"{have} of the {9 + length} bytes of a {opname(opcode)} record")
            return
        body = f.read(have - 9)
        kept = self._partial_chunk(pos, body)
        self.loss.add(
            "truncated",
            f"byte {pos}",
            f"file ends at byte {self.size}, {have} bytes into a {9 + length}-byte chunk at byte "
            f"{pos}; {kept} messages recovered from its intact part (its CRC cannot be checked); "
            "messages lost after the cut: unknown number",
            counted=False,
            chunk_at=pos,
        )

    # ----------------------------------------------------------------- chunks and messages

    def _chunk(self, pos: int, body: bytes) -> None:
        try:
            head = chunk_header(body)
        except (struct.error, UnicodeDecodeError, BadRecord) as exc:
            self.loss.lost_chunk("garbage", pos,
                                 f"chunk header does not parse ({exc}); chunk skipped")
            return
        what = f"chunk at byte {pos} (log_time {head.start}..{head.stop})"
        if head.usize > self.max_chunk:
            self.loss.lost_chunk("oversized", pos,
                                 f"{what}: declares {head.usize} bytes uncompressed, over the "
                                 f"{self.max_chunk}-byte cap; chunk skipped")
            return
        try:
            buf = inflate(head.compression, head.data, head.usize + 1)
        except InflateError as exc:
            self.loss.lost_chunk("bad_crc", pos, f"{what}: {head.compression} data does not "
                                 f"decode ({exc}); chunk skipped")
            return
        if len(buf) != head.usize or (head.ucrc and zlib.crc32(buf) != head.ucrc):
            self.loss.lost_chunk("bad_crc", pos,
                                 f"{what}: uncompressed CRC mismatch; chunk skipped")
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
        split = split_chunk(buf)
        for at, opcode, body in split.definitions:
            try:
                self._register(opcode, body)
            except PARSE_ERRORS as exc:
                self.loss.add(
                    "garbage",
                    f"byte {pos}",
                    f"chunk at byte {pos}: a {opname(opcode)} record at chunk offset {at} "
                    f"does not parse ({exc})",
                )
        if split.stop < len(buf) and not partial:
            self.loss.add(
                "garbage",
                f"byte {pos}",
                f"chunk at byte {pos}: records stop parsing "
                f"at chunk offset {split.stop} of {len(buf)}; the rest of the chunk skipped",
                counted=False,
            )
        kept = self._messages(split.groups, split.log_times, f"byte {pos}")
        self.loss.messages_seen += len(split.log_times)
        if not partial:
            self.loss.last_good = {ch: len(group[0]) for ch, group in split.groups.items()}
        return kept

    def _messages(self, groups: dict[int, tuple[list[int], list[bytes]]], log_times: list[int],
                  where: str) -> int:
        """Decode the messages of one chunk (grouped by channel) into columns; return how many
        frames were kept."""
        codes = np.full(len(log_times), -1, np.int8)
        by_kind: dict[str, list[tuple[np.ndarray, dict[str, np.ndarray]]]] = {}
        for channel, (positions, datas) in groups.items():
            spec = self._spec(channel)
            if isinstance(spec, str):
                times = [log_times[i] for i in positions]
                self.loss.add("unknown_id", where, f"{spec}: {len(datas)} messages (log_time "
                              f"{min(times)}..{max(times)}) skipped", len(datas))
                continue
            times = [log_times[i] for i in positions]
            cols, mask, damage = decode_columns(spec, datas, times, where)
            for bad in damage:
                self.loss.add(bad.kind, where, bad.detail, 1, sclk_ms=bad.sclk_ms)
            at = np.asarray(positions, np.int64)
            if mask is not None:
                at = at[mask]
            codes[at] = KIND_CODE[spec.kind]
            by_kind.setdefault(spec.kind, []).append((at, cols))
        fields = {}
        for kind, parts in by_kind.items():
            if len(parts) == 1:
                fields[kind] = parts[0][1]
                continue
            # two channels of one topic: their frames interleave in arrival order
            order = np.argsort(np.concatenate([at for at, _ in parts]), kind="stable")
            fields[kind] = {name: np.concatenate([cols[name] for _, cols in parts])[order]
                            for name in parts[0][1]}
        keep = codes >= 0
        times_arr = np.asarray(log_times, np.uint64)
        if not keep.all():
            codes, times_arr = codes[keep], times_arr[keep]
        if len(codes):
            self.out.add(codes, times_arr, fields)
        return len(codes)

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
