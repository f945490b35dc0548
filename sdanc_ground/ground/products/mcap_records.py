"""The MCAP record layer ``reconstruction.mcap`` is written with: copy whole chunks, build new ones.

The ``mcap`` library's ``Writer`` takes one message at a time (a few microseconds each, most of
the write stage on a long pass) and cannot take a chunk as it is. This module reads and writes
the records directly (layouts from the MCAP spec, https://mcap.dev/spec, and the library's
record classes for the few records that are not messages):

* ``top_records``: walk a file's data section record by record (opcode, body), stopping at
  DataEnd (``data_section``: with each Chunk's MessageIndex records); ``chunk_body`` and
  ``message_index`` open a Chunk record and index its messages;
* ``McapOut``: writes Header, Schema and Channel records, attachments (copied record for
  record), input Chunks copied as they are (their compressed bytes and MessageIndex records
  untouched; the index rebuilt from the messages for a chunk without one), new chunks built
  from messages in bulk (``ChunkBuilder``: one numpy array of record heads), Metadata, then
  DataEnd, the summary section (schemas, channels, statistics, chunk, attachment and metadata
  indexes, summary offsets) and the Footer.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections import deque
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from functools import partial, wraps
from pathlib import Path
from typing import BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)

from ...telemetry.inflate import inflate
from ...telemetry.mcap_output import (
    MAGIC,
    RECORD_HEAD,
    ChunkBuilder,
    RecordOutput,
    time_span,
)

CHUNK_SIZE = 1 << 20
"""Uncompressed bytes per new chunk (the library's default): a new chunk starts once reached."""
ZSTD_LEVEL = 1
"""zstd level of new chunks: on the ground messages both faster and smaller than the library's
level 3 (measured on a 1 h pass: 4.1 against 4.9 MB per 20 MB of JSON, half the CPU time)."""
COMPRESS_AHEAD = 2
"""New chunks compressed in the background thread while the caller builds the next (zstd and
crc32 release the GIL): more only holds more chunks, since the caller is the slower side."""
MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish time
_CHUNK_HEAD = struct.Struct("<QQQI")  # start, end time, uncompressed size, uncompressed crc
_INDEX_HEAD = struct.Struct("<BQHI")  # MessageIndex: opcode, length, channel, entries' bytes
_U32, _U64 = struct.Struct("<I"), struct.Struct("<Q")
COPY_BLOCK = 1 << 23
"""Bytes read at a time where a part written apart is copied in."""
Index = dict[int, list[tuple[int, int]]]
"""Message index of a chunk: channel id -> (log_time, offset in the chunk's records) in order."""


def top_records(f: BinaryIO, at: int | None = None) -> Iterator[tuple[int, int, bytes]]:
    """(opcode, offset of the record in the file, body) of each data-section record of an MCAP
    opened at its start (or from the record at offset ``at``); stops at DataEnd (or the Footer
    / end of a file without one)."""
    if at is None:
        if f.read(len(MAGIC)) != MAGIC:
            raise ValueError("not an MCAP file (bad magic)")
        offset = len(MAGIC)
    else:
        f.seek(at)
        offset = at
    while True:
        head = f.read(RECORD_HEAD.size)
        if len(head) < RECORD_HEAD.size:
            return
        opcode, length = RECORD_HEAD.unpack(head)
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            return
        body = f.read(length)
        yield opcode, offset, body
        offset += RECORD_HEAD.size + length


def data_section(f: BinaryIO, at: int | None = None, stop: int | None = None
                 ) -> Iterator[tuple[int, int, bytes, list[bytes]]]:
    """``top_records`` (from ``at``; up to the record at offset ``stop``, excluded) with each
    Chunk's MessageIndex records gathered: (opcode, offset, body, the bodies of the
    MessageIndex records after it; [] for a record that is not a Chunk)."""
    chunk: tuple[int, int, bytes, list[bytes]] | None = None
    for opcode, offset, body in top_records(f, at):
        if opcode == Opcode.MESSAGE_INDEX and chunk is not None:
            chunk[3].append(body)
            continue
        if chunk is not None:
            yield chunk
            chunk = None
        if stop is not None and offset >= stop:
            return
        if opcode == Opcode.CHUNK:
            chunk = (opcode, offset, body, [])
        else:
            yield opcode, offset, body, []
    if chunk is not None:
        yield chunk


def index_entries(index: bytes) -> tuple[int, np.ndarray]:
    """The channel id and (k, 2) (log_time, offset) entries of a MessageIndex record body."""
    (channel,) = struct.unpack_from("<H", index)
    return channel, np.frombuffer(index, dtype="<u8", offset=6).reshape(-1, 2)


@dataclass(frozen=True)
class ChunkHead:
    """The fields of a Chunk record before its records: times (ns), sizes (bytes), compression."""

    message_start_time: int
    message_end_time: int
    uncompressed_size: int
    compression: str
    compressed_size: int
    records_at: int  # where the compressed records start in the record body


def chunk_head(body: bytes) -> ChunkHead:
    """Parse the head of a Chunk record body."""
    start, end, size, _crc = _CHUNK_HEAD.unpack_from(body)
    at = _CHUNK_HEAD.size
    (n,) = _U32.unpack_from(body, at)
    compression = body[at + 4:at + 4 + n].decode()
    at += 4 + n
    (compressed_size,) = _U64.unpack_from(body, at)
    return ChunkHead(start, end, size, compression, compressed_size, at + 8)


def chunk_body(body: bytes, head: ChunkHead) -> bytes:
    """The uncompressed records of a Chunk record body (compression "", "zstd" or "lz4")."""
    data = body[head.records_at:head.records_at + head.compressed_size]
    if head.compression == "":
        return data
    if head.compression == "zstd":
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=head.uncompressed_size)
    if head.compression == "lz4":  # other writers' default (the decoder reads it too)
        return inflate("lz4", data, head.uncompressed_size)
    raise ValueError(f"unsupported chunk compression {head.compression!r}")


def message_index(records: bytes) -> tuple[Index, list[tuple[int, bytes]]]:
    """Walk the records of a chunk (or any run of records): each channel's (log_time, offset) of
    its Message records, in order, and the (opcode, body) of the other records (schemas,
    channels)."""
    index: Index = {}
    others: list[tuple[int, bytes]] = []
    head, at, end = MESSAGE_HEAD.unpack_from, 0, len(records)
    while at < end:
        opcode, length = RECORD_HEAD.unpack_from(records, at)
        if opcode == Opcode.MESSAGE:
            _, _, channel, _, log_time, _ = head(records, at)
            entries = index.get(channel)
            if entries is None:
                entries = index[channel] = []
            entries.append((log_time, at))
        else:
            others.append((opcode, records[at + RECORD_HEAD.size:at + RECORD_HEAD.size + length]))
        at += RECORD_HEAD.size + length
    return index, others


def parse(opcode: int, body: bytes):
    """A Schema, Channel or Attachment record body as the library's record."""
    stream = ReadDataStream(io.BytesIO(body))
    return {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.ATTACHMENT: Attachment}[
        opcode].read(stream)


def _in_order(method: Callable[..., None]) -> Callable[..., None]:
    """A McapOut method that writes records: run now, or after the new chunks still being
    compressed (their records come first in the file)."""

    @wraps(method)
    def call(self: McapOut, *args) -> None:
        if self._queue:
            self._queue.append((None, partial(method, self, *args)))
            self._drain()
        else:
            method(self, *args)

    return call


def _compressed(compressor: zstandard.ZstdCompressor, records: bytes) -> tuple[bytes, int]:
    """A new chunk's compressed records and the CRC of the uncompressed ones (in the thread)."""
    return compressor.compress(records), zlib.crc32(records)


@dataclass(frozen=True)
class Part:
    """What a part's writer wrote (``mcap_part.McapPart``): the file, and its indexes with
    offsets from its start.

    counts: messages per channel id; first_time, last_time: the earliest and latest message log
    time, ns (None and 0 without messages)."""

    path: Path
    chunk_indexes: list[ChunkIndex]
    attachment_indexes: list[AttachmentIndex]
    counts: dict[int, int]
    first_time: int | None
    last_time: int


class McapOut(RecordOutput):
    """Writes one MCAP file to a binary stream: records in order, then ``finish`` (or ``close``
    on failure: either stops the compression thread).

    New chunks are compressed in one background thread, ``COMPRESS_AHEAD`` at most in flight,
    while the caller goes on; every record is still written in the order of the calls (a record
    asked for after a new chunk waits in a queue until that chunk is written)."""

    def __init__(self, stream: BinaryIO, library: str | None) -> None:
        """``library``: the Header's; None for a part of a file written apart (``mcap_part``:
        no magic and no Header, offsets from the part's start)."""
        self.stream = stream
        self.offset = 0
        self.crc = 0
        self.compressor = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.chunk_indexes: list[ChunkIndex] = []
        self.attachment_indexes: list[AttachmentIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.counts: dict[int, int] = {}
        self.first_time: int | None = None  # the earliest message log time so far, ns
        self.last_time = 0  # the latest, ns
        self._pool: ThreadPoolExecutor | None = None
        self._queue: deque[tuple[Future | None, Callable[..., None]]] = deque()
        if library is not None:
            self._put(MAGIC)
            self._record(Header(profile="", library=library))

    @_in_order
    def schema(self, schema: Schema) -> None:
        self.schemas.append(schema)
        self._record(schema)

    @_in_order
    def channel(self, channel: Channel) -> None:
        self.channels.append(channel)
        self._record(channel)

    @_in_order
    def attachment(self, body: bytes) -> None:
        """Copy an Attachment record (its body as read) and index it."""
        a = parse(Opcode.ATTACHMENT, body)
        start = self.offset
        self._put(RECORD_HEAD.pack(Opcode.ATTACHMENT, len(body)) + body)
        self.attachment_indexes.append(AttachmentIndex(
            offset=start, length=self.offset - start, create_time=a.create_time,
            log_time=a.log_time, data_size=len(a.data), name=a.name, media_type=a.media_type))

    @_in_order
    def metadata(self, name: str, values: Mapping[str, str]) -> None:
        start, length = self._record(Metadata(name=name, metadata=dict(values)))
        self.metadata_indexes.append(MetadataIndex(offset=start, length=length, name=name))

    @_in_order
    def copy_chunk(self, body: bytes, head: ChunkHead, indexes: list[bytes]) -> None:
        """Copy a Chunk record as it is (``body`` as read) with its MessageIndex records
        (``indexes``, their bodies as read; rebuilt from the messages when there are none)."""
        start = self.offset
        self._put(RECORD_HEAD.pack(Opcode.CHUNK, len(body)) + body)
        if not indexes:
            walked, _ = message_index(chunk_body(body, head))
            self._indexes(start, head, {channel: np.array(entries, dtype=np.uint64)
                                        for channel, entries in walked.items()})
            return
        chunk_length = self.offset - start
        index_start = self.offset
        offsets = {}
        for index in indexes:
            channel, entries = index_entries(index)
            offsets[channel] = self.offset
            self._put(RECORD_HEAD.pack(Opcode.MESSAGE_INDEX, len(index)) + index)
            self.counts[channel] = self.counts.get(channel, 0) + len(entries)
        self._chunk_index(start, chunk_length, index_start, head, offsets)

    @_in_order
    def append(self, part: Part) -> None:
        """Copy a part written apart (``mcap_part.McapPart``: the records that this file's
        next calls would have written), its indexes moved to where it lands."""
        base = self.offset
        with open(part.path, "rb") as f:
            while block := f.read(COPY_BLOCK):
                self._put(block)
        self.chunk_indexes += [replace(
            ci, chunk_start_offset=ci.chunk_start_offset + base,
            message_index_offsets={k: v + base for k, v in ci.message_index_offsets.items()})
            for ci in part.chunk_indexes]
        self.attachment_indexes += [replace(a, offset=a.offset + base)
                                    for a in part.attachment_indexes]
        for channel, count in part.counts.items():
            self.counts[channel] = self.counts.get(channel, 0) + count
        if part.first_time is not None:
            self.first_time = part.first_time if self.first_time is None \
                else min(self.first_time, part.first_time)
        self.last_time = max(self.last_time, part.last_time)

    def new_chunk(self, builder: ChunkBuilder) -> None:
        """Compress and write the messages gathered in ``builder`` (nothing if it is empty):
        compressed in the background, written in its place among the records."""
        if not builder.parts:
            return
        records = b"".join(builder.parts)
        index = builder.entries()
        if self._pool is None:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="mcap-zstd")
        job = self._pool.submit(_compressed, self.compressor, records)
        self._queue.append((job, partial(self._write_chunk, len(records), index)))
        self._drain()

    def _write_chunk(self, size: int, index: Mapping[int, np.ndarray],
                     compressed: bytes, crc: int) -> None:
        first, last = time_span(index)
        head = ChunkHead(first, last, size, "zstd", len(compressed), 0)
        start = self.offset
        body = b"".join((_CHUNK_HEAD.pack(first, last, size, crc), _U32.pack(4), b"zstd",
                         _U64.pack(len(compressed)), compressed))
        self._put(RECORD_HEAD.pack(Opcode.CHUNK, len(body)) + body)
        self._indexes(start, head, index)

    def _drain(self, everything: bool = False) -> None:
        """Write the queue's head while it is ready: every record asked for before, in order.
        Waits for the oldest chunk once more than ``COMPRESS_AHEAD`` are in flight (or for
        all, ``everything``)."""
        while self._queue:
            job, write = self._queue[0]
            if job is not None and not job.done():
                in_flight = sum(j is not None for j, _ in self._queue)
                if not everything and in_flight <= COMPRESS_AHEAD:
                    return
            self._queue.popleft()
            if job is None:
                write()
            else:
                write(*job.result())

    def close(self) -> None:
        """Stop the compression thread (the records still queued are dropped: after a failure;
        ``finish`` writes them first)."""
        self._queue.clear()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def _indexes(self, start: int, head: ChunkHead, index: Mapping[int, np.ndarray]) -> None:
        """Write the MessageIndex records of the chunk written from ``start``: index maps each
        channel to its (k, 2) (log_time, offset) entries."""
        chunk_length = self.offset - start
        index_start = self.offset
        offsets = {}
        for channel in sorted(index):
            entries = index[channel].astype("<u8").tobytes()
            offsets[channel] = self.offset
            self._put(_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(entries), channel,
                                       len(entries)) + entries)
            self.counts[channel] = self.counts.get(channel, 0) + len(index[channel])
        self._chunk_index(start, chunk_length, index_start, head, offsets)

    def _chunk_index(self, start: int, chunk_length: int, index_start: int, head: ChunkHead,
                     offsets: dict[int, int]) -> None:
        if offsets:
            first = head.message_start_time
            self.first_time = first if self.first_time is None else min(self.first_time, first)
            self.last_time = max(self.last_time, head.message_end_time)
        self.chunk_indexes.append(ChunkIndex(
            message_start_time=head.message_start_time, message_end_time=head.message_end_time,
            chunk_start_offset=start, chunk_length=chunk_length, message_index_offsets=offsets,
            message_index_length=self.offset - index_start, compression=head.compression,
            compressed_size=head.compressed_size, uncompressed_size=head.uncompressed_size))

    def finish(self) -> None:
        """The records still queued, DataEnd, the summary section and the Footer."""
        self._drain(everything=True)
        self.close()
        self._record(DataEnd(data_section_crc=self.crc))
        stats = Statistics(
            message_count=sum(self.counts.values()), schema_count=len(self.schemas),
            channel_count=len(self.channels), attachment_count=len(self.attachment_indexes),
            metadata_count=len(self.metadata_indexes), chunk_count=len(self.chunk_indexes),
            message_start_time=self.first_time or 0, message_end_time=self.last_time,
            channel_message_counts=dict(sorted(self.counts.items())))
        self._summary_and_footer((
            (Opcode.SCHEMA, self.schemas), (Opcode.CHANNEL, self.channels),
            (Opcode.STATISTICS, [stats]), (Opcode.CHUNK_INDEX, self.chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, self.attachment_indexes),
            (Opcode.METADATA_INDEX, self.metadata_indexes)))
