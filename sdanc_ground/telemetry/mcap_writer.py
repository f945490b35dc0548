"""MCAP writer: frames -> one ``.mcap`` file that Foxglove opens as it is.

Layout written (MCAP spec, https://mcap.dev/spec):

* Header, then the six Schema and Channel records in the data section, *outside* chunks (so a
  damaged first chunk does not take the channel definitions with it), then the ``sdanc`` Metadata
  record and the DBC attachment;
* zstd-compressed Chunks with their uncompressed CRC, each followed by its MessageIndex records;
* DataEnd with the data section CRC, then a summary section (schemas, channels, statistics, chunk
  indexes, attachment and metadata indexes, summary offsets) and a Footer with the summary CRC.

Message texts come from the JSON codec (``mcap_codec.encode_texts``). The message ``sequence`` is
the frame's index in the stream; ``log_time`` = ``publish_time`` = ground receive time, ns.

The record layouts come from the ``mcap`` library's record classes; only Message records (in bulk,
``mcap_output.ChunkBuilder``) and the chunk body (with its MessageIndex records) are packed
directly, for speed.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from os import PathLike

import numpy as np
import zstandard
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)

from telemetry_schemas import SCHEMA_VERSION

from .. import software_version
from . import contract
from .columns import FrameColumns
from .frames import FRAME_TYPES, Frame
from .mcap_channels import (
    DBC_ATTACHMENT_NAME,
    DBC_MEDIA_TYPE,
    MESSAGE_ENCODING,
    METADATA_NAME,
    SCHEMA_ENCODING,
    SEQUENCE_NOTE,
    channel_specs,
)
from .mcap_codec import encode_fields, encode_texts
from .mcap_output import DATA_AT, MAGIC, ChunkBuilder, RecordOutput, time_span

DEFAULT_CHUNK_SIZE = 1 << 20
"""Uncompressed bytes per chunk (a new chunk starts once this is reached)."""
ZSTD_LEVEL = 3

_MCAP_SEQUENCE_MASK = 0xFFFFFFFF  # MCAP's message sequence field is a u32 (the stream index)


def write_mcap(
    path: str | PathLike[str],
    frames: Sequence[Frame],
    *,
    metadata: dict[str, str],
    dbc_text: str,
    log_times_ns: Sequence[int] | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
) -> None:
    """Write ``frames`` (in stream order) to an MCAP file at ``path`` (``McapWriter`` in one go).

    metadata: string key/values for the ``sdanc`` metadata record, e.g. ``scenario`` (TOML text),
        ``scenario_name``, ``software_version`` (defaults to this package's version).
        ``schema_version`` is always the wire contract's and may be omitted.
    dbc_text: the DBC, attached verbatim as ``sdanc.dbc`` (text/plain).
    log_times_ns: ground receive time of each frame, ns since the Unix epoch. When None they are
        derived from the stream's clock_correlation frames (the latest one seen, or the first one
        for frames before it; the frame's own SCLK, ms or us, as ns when the stream has none).
        Either way they are made non-decreasing per channel (a time earlier than the channel's
        previous one is raised to it), as Foxglove expects; they are used for ``publish_time`` too.
    chunk_size: uncompressed bytes per chunk.

    Raises WireRangeError (one line naming kind, field and value) for a value the wire contract
    cannot carry (out of range, non-finite), TypeError / ValueError for arguments that cannot be
    written (a non-frame, a field of the wrong type, a non-string metadata value, a log_times_ns
    of the wrong length); nothing is written then.
    """
    writer = McapWriter(path, metadata=metadata, dbc_text=dbc_text, chunk_size=chunk_size)
    writer.write(frames, log_times_ns)
    writer.close()


def _metadata_record(metadata: dict[str, str]) -> dict[str, str]:
    meta = {"schema_version": SCHEMA_VERSION, "software_version": software_version()}
    for key, value in metadata.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise TypeError(f"write_mcap: metadata {key!r} must map a string to a string")
        if key == "schema_version" and value != SCHEMA_VERSION:
            raise ValueError(
                f"write_mcap: metadata schema_version {value!r} is not the contract's "
                f"{SCHEMA_VERSION!r}"
            )
        meta[key] = value
    meta["message_sequence"] = SEQUENCE_NOTE
    return meta


class McapWriter(RecordOutput):
    """An MCAP file written block by block: ``write(frames)`` any number of times, then
    ``close()`` (or ``abort()`` to drop the handle without the summary).

    The file is byte-identical to ``write_mcap`` of the whole stream: the receive clock, the
    per-channel monotonic log times, the open chunk, the message sequence, the indexes and the
    statistics are carried across blocks. The file is created by the first ``write`` (or by
    ``close``), after that block is encoded: a block refused by the contract writes nothing.
    """

    def __init__(self, path: str | PathLike[str], *, metadata: dict[str, str], dbc_text: str,
                 chunk_size: int = DEFAULT_CHUNK_SIZE) -> None:
        self.path = path
        self.specs = channel_specs()
        self.meta = _metadata_record(metadata)
        self.dbc_text = dbc_text
        self.kind_of = {spec.cls: i for i, spec in enumerate(self.specs)}
        self.clock = contract.ReceiveClock(latency_ns=0, edge_ms=False)
        self.chunk_size = max(1, int(chunk_size))
        self.stream = None
        self.offset = 0
        self.crc = 0
        self.compressor = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
        self.chunk_indexes: list[ChunkIndex] = []
        self.channel_counts = {i + 1: 0 for i in range(len(self.specs))}
        self.last_times = [0] * len(self.specs)  # per channel, for the monotonic log times
        self.sequence = 0
        self.time_span: tuple[int, int] | None = None  # (first, last) log time written
        self.attachment: Attachment | None = None
        self.meta_at = self.att_at = (0, 0)
        self.chunk = ChunkBuilder()  # the open chunk

    def write(self, frames: Sequence[Frame], log_times_ns: Sequence[int] | None = None) -> None:
        """Append ``frames`` (the next block of the stream) with their receive times (derived
        from the clock correlation frames when None; see ``write_mcap``)."""
        self._kinds(frames)  # a non-frame is refused before the clock reads it
        if log_times_ns is not None:
            if len(log_times_ns) != len(frames):
                raise ValueError(
                    f"write_mcap: {len(log_times_ns)} log times for {len(frames)} frames")
            times = [int(t) for t in log_times_ns]
        else:
            frames, times = self.clock.push(frames)
        self._write(frames, times)

    def write_columns(self, columns: FrameColumns) -> None:
        """Append a whole stream given as columns with its receive times (``columns`` must
        have them), a block at a time: the file equals ``write`` of the same frames."""
        if columns.log_times_ns is None:
            raise ValueError("write_mcap: columns without receive times: write the frames")
        spec_of = [self.kind_of[cls] for cls in FRAME_TYPES]
        at = 0
        for block, spans in columns.spans():
            texts_by_kind = []
            for cls, spec in zip(FRAME_TYPES, (self.specs[i] for i in spec_of), strict=True):
                a, b = spans[cls.KIND]
                cols = columns.fields[cls.KIND]
                texts_by_kind.append(iter(encode_fields(
                    spec, [cols[name][a:b].tolist() for name in spec.fields])).__next__
                    if b > a else None)
            codes = block.tolist()
            kinds = np.asarray(spec_of)[block]
            texts = [texts_by_kind[k]() for k in codes]
            times = columns.log_times_ns[at:at + len(codes)].tolist()
            at += len(codes)
            self._write_texts(kinds, texts, times)

    def close(self) -> None:
        """Write the frames still waiting for a clock, the last chunk, the summary and the
        footer, and close the file."""
        self._write(*self.clock.flush())
        self._open(0)
        if self.chunk.parts:
            self._chunk()
        self._record(DataEnd(data_section_crc=self.crc))
        self._summary()
        self.stream.close()

    def abort(self) -> None:
        """Close the file as it is (no summary): the stream could not be completed."""
        if self.stream is not None:
            self.stream.close()

    def _kinds(self, frames: Sequence[Frame]) -> list[int]:
        kind_of = self.kind_of
        try:
            return [kind_of[type(frame)] for frame in frames]
        except KeyError as exc:
            raise TypeError(f"write_mcap: not a frame record: {exc.args[0]!r}") from None

    def _write(self, frames: Sequence[Frame], times: list[int]) -> None:
        kinds = self._kinds(frames)
        self._write_texts(np.asarray(kinds, dtype=np.int64),
                          encode_texts(frames, kinds, self.specs), times)

    def _write_texts(self, kinds: np.ndarray, texts: list[bytes], times: list[int]) -> None:
        """Messages in stream order: channel indexes (0-based), JSON texts, log times (ns)."""
        if not texts:
            return
        log_times = self._monotonic_per_channel(times, kinds)
        self._open(int(log_times[0]))
        lo, hi = int(log_times.min()), int(log_times.max())
        if self.time_span is not None:
            lo, hi = min(lo, self.time_span[0]), max(hi, self.time_span[1])
        self.time_span = (lo, hi)
        self._messages(kinds, texts, log_times)

    def _monotonic_per_channel(self, times: list[int], kinds: np.ndarray) -> np.ndarray:
        """The log times made non-decreasing per channel (each raised to its channel's previous
        one), as u64; ValueError for one MCAP cannot hold."""
        if max(times) >= 1 << 64:
            t = next(t for t in times if t >= 1 << 64)
            raise ValueError(f"write_mcap: log time {t} does not fit MCAP's u64")
        if min(times) < 0:  # raised to the channel's previous time, itself at least 0
            times = [max(t, 0) for t in times]
        out = np.array(times, dtype=np.uint64)
        last = self.last_times
        for k in np.unique(kinds).tolist():
            mine = kinds == k
            raised = np.maximum.accumulate(np.maximum(out[mine], np.uint64(last[k])))
            out[mine] = raised
            last[k] = int(raised[-1])
        return out

    def _open(self, first_time: int) -> None:
        """Create the file and write everything before the first chunk (once)."""
        if self.stream is not None:
            return
        self.stream = open(self.path, "wb")  # noqa: SIM115 - closed by close() / abort()
        self._put(MAGIC)
        self._record(Header(profile="", library=f"sdanc-ground/{software_version()}"))
        schemas, channels = self._schemas_channels()
        for record in (*schemas, *channels):
            self._record(record)
        self.meta_at = self._record(Metadata(name=METADATA_NAME, metadata=self.meta))
        self.attachment = Attachment(
            create_time=0,  # byte-identical outputs for identical inputs: no wall clock
            log_time=first_time,
            name=DBC_ATTACHMENT_NAME,
            media_type=DBC_MEDIA_TYPE,
            data=self.dbc_text.encode("utf-8"),
        )
        self.att_at = self._record(self.attachment)

    def _schemas_channels(self) -> tuple[list[Schema], list[Channel]]:
        schemas, channels = [], []
        for i, spec in enumerate(self.specs, start=1):
            schemas.append(
                Schema(id=i, name=spec.schema_name, encoding=SCHEMA_ENCODING, data=spec.schema_data)
            )
            channels.append(
                Channel(
                    id=i,
                    topic=spec.topic,
                    message_encoding=MESSAGE_ENCODING,
                    schema_id=i,
                    metadata={"frame_kind": spec.kind},
                )
            )
        return schemas, channels

    def _messages(self, kinds: np.ndarray, texts: list[bytes], times: np.ndarray) -> None:
        """Append messages to the open chunk, writing each chunk once it reaches
        ``chunk_size`` uncompressed bytes (after the message that brings it there)."""
        n = len(texts)
        channels = kinds.astype(np.uint16) + 1
        sequences = np.arange(self.sequence, self.sequence + n, dtype=np.uint64) \
            & _MCAP_SEQUENCE_MASK
        ends = np.cumsum(np.fromiter(map(len, texts), dtype=np.int64, count=n) + DATA_AT)
        at = 0
        while at < n:
            before = int(ends[at - 1]) if at else 0
            full = int(np.searchsorted(ends, before + self.chunk_size - self.chunk.size, "left"))
            stop = min(full + 1, n)
            self.chunk.add(channels[at:stop], sequences[at:stop], times[at:stop],
                           texts[at:stop])
            if full < n:
                self._chunk()
            at = stop
        for channel, count in zip(*np.unique(channels, return_counts=True), strict=True):
            self.channel_counts[int(channel)] += int(count)
        self.sequence += n

    def _chunk(self) -> None:
        """Write the open chunk and its message indexes; start a new one."""
        body = b"".join(self.chunk.parts)
        index = self.chunk.entries()
        self.chunk = ChunkBuilder()
        compressed = self.compressor.compress(body)
        first, last = time_span(index)
        chunk = Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=first,
            message_end_time=last,
            uncompressed_crc=zlib.crc32(body),
            uncompressed_size=len(body),
        )
        chunk_start, chunk_length = self._record(chunk)
        index_start = self.offset
        offsets = {}
        for channel in sorted(index):
            offsets[channel] = self.offset
            flat = index[channel].astype("<u8").tobytes()
            self._put(struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + len(flat), channel,
                                  len(flat)) + flat)
        self.chunk_indexes.append(
            ChunkIndex(
                message_start_time=chunk.message_start_time,
                message_end_time=chunk.message_end_time,
                chunk_start_offset=chunk_start,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=self.offset - index_start,
                compression=chunk.compression,
                compressed_size=len(compressed),
                uncompressed_size=len(body),
            )
        )

    def _summary(self) -> None:
        schemas, channels = self._schemas_channels()
        first, last = self.time_span or (0, 0)
        stats = Statistics(
            message_count=self.sequence,
            schema_count=len(schemas),
            channel_count=len(channels),
            attachment_count=1,
            metadata_count=1,
            chunk_count=len(self.chunk_indexes),
            message_start_time=first,
            message_end_time=last,
            channel_message_counts={k: v for k, v in self.channel_counts.items() if v},
        )
        attachment = self.attachment
        indexes = [
            AttachmentIndex(
                offset=self.att_at[0],
                length=self.att_at[1],
                log_time=attachment.log_time,
                create_time=attachment.create_time,
                data_size=len(attachment.data),
                name=attachment.name,
                media_type=attachment.media_type,
            ),
            MetadataIndex(offset=self.meta_at[0], length=self.meta_at[1], name=METADATA_NAME),
        ]
        self._summary_and_footer((
            (Opcode.SCHEMA, schemas),
            (Opcode.CHANNEL, channels),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, self.chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, indexes[:1]),
            (Opcode.METADATA_INDEX, indexes[1:]),
        ))
