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

The record layouts come from the ``mcap`` library's record classes; only Message records and the
chunk body are packed here directly, for speed.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from os import PathLike

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from telemetry_schemas import SCHEMA_VERSION

from .. import __version__
from . import contract
from .frames import Frame
from .mcap_channels import (
    DBC_ATTACHMENT_NAME,
    DBC_MEDIA_TYPE,
    MESSAGE_ENCODING,
    METADATA_NAME,
    SCHEMA_ENCODING,
    SEQUENCE_NOTE,
    ChannelSpec,
    channel_specs,
)
from .mcap_codec import encode_texts

MAGIC = b"\x89MCAP0\r\n"
DEFAULT_CHUNK_SIZE = 1 << 20
"""Uncompressed bytes per chunk (a new chunk starts once this is reached)."""
ZSTD_LEVEL = 3
LIBRARY = f"sdanc-ground/{__version__}"

_MSG_HEADER = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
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
    """Write ``frames`` (in stream order) to an MCAP file at ``path``.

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
    of the wrong length).
    """
    specs = channel_specs()
    meta = _metadata_record(metadata)
    kind_of = {spec.cls: i for i, spec in enumerate(specs)}
    try:
        kinds = [kind_of[type(frame)] for frame in frames]
    except KeyError as exc:
        raise TypeError(f"write_mcap: not a frame record: {exc.args[0]!r}") from None
    texts = encode_texts(frames, kinds, specs)
    if log_times_ns is None:
        times = contract.receive_times_ns(frames, latency_ns=0, edge_ms=False)
    else:
        if len(log_times_ns) != len(frames):
            raise ValueError(f"write_mcap: {len(log_times_ns)} log times for {len(frames)} frames")
        times = [int(t) for t in log_times_ns]
    times = _monotonic_per_channel(times, kinds, len(specs))

    with open(path, "wb") as stream:
        _FileWriter(stream, specs, chunk_size).write(kinds, texts, times, meta, dbc_text)


def _metadata_record(metadata: dict[str, str]) -> dict[str, str]:
    meta = {"schema_version": SCHEMA_VERSION, "software_version": __version__}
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


def _monotonic_per_channel(times: list[int], kinds: list[int], n_channels: int) -> list[int]:
    last = [0] * n_channels
    out = []
    for t, k in zip(times, kinds, strict=True):
        if t < last[k]:
            t = last[k]
        elif t >= 1 << 64:
            raise ValueError(f"write_mcap: log time {t} does not fit MCAP's u64")
        last[k] = t
        out.append(t)
    return out


class _FileWriter:
    """Writes the records, keeping the offsets, indexes, statistics and data section CRC."""

    def __init__(self, stream, specs: tuple[ChannelSpec, ...], chunk_size: int):
        self.stream = stream
        self.specs = specs
        self.chunk_size = max(1, int(chunk_size))
        self.offset = 0
        self.crc = 0
        self.compressor = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
        self.chunk_indexes: list[ChunkIndex] = []
        self.channel_counts = {i + 1: 0 for i in range(len(specs))}

    def _put(self, data: bytes) -> None:
        self.stream.write(data)
        self.crc = zlib.crc32(data, self.crc)
        self.offset += len(data)

    def _record(self, record) -> tuple[int, int]:
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        start = self.offset
        self._put(data)
        return start, len(data)

    def write(self, kinds, texts, times, meta: dict[str, str], dbc_text: str) -> None:
        first_time = times[0] if times else 0
        self._put(MAGIC)
        self._record(Header(profile="", library=LIBRARY))
        schemas, channels = self._schemas_channels()
        for record in (*schemas, *channels):
            self._record(record)
        meta_at = self._record(Metadata(name=METADATA_NAME, metadata=meta))
        attachment = Attachment(
            create_time=0,  # byte-identical outputs for identical inputs: no wall clock
            log_time=first_time,
            name=DBC_ATTACHMENT_NAME,
            media_type=DBC_MEDIA_TYPE,
            data=dbc_text.encode("utf-8"),
        )
        att_at = self._record(attachment)
        self._chunks(kinds, texts, times)
        self._record(DataEnd(data_section_crc=self.crc))
        stats = Statistics(
            message_count=len(texts),
            schema_count=len(schemas),
            channel_count=len(channels),
            attachment_count=1,
            metadata_count=1,
            chunk_count=len(self.chunk_indexes),
            message_start_time=min(times) if times else 0,
            message_end_time=max(times) if times else 0,
            channel_message_counts={k: v for k, v in self.channel_counts.items() if v},
        )
        indexes = [
            AttachmentIndex(
                offset=att_at[0],
                length=att_at[1],
                log_time=attachment.log_time,
                create_time=attachment.create_time,
                data_size=len(attachment.data),
                name=attachment.name,
                media_type=attachment.media_type,
            ),
            MetadataIndex(offset=meta_at[0], length=meta_at[1], name=METADATA_NAME),
        ]
        self._summary(schemas, channels, stats, indexes)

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

    def _chunks(self, kinds, texts, times) -> None:
        pack = _MSG_HEADER.pack
        parts: list[bytes] = []
        index: dict[int, list[tuple[int, int]]] = {}
        size = 0
        counts = self.channel_counts
        for seq, (k, data, t) in enumerate(zip(kinds, texts, times, strict=True)):
            channel = k + 1
            entries = index.get(channel)
            if entries is None:
                entries = index[channel] = []
            entries.append((t, size))
            header = pack(Opcode.MESSAGE, 22 + len(data), channel, seq & _MCAP_SEQUENCE_MASK, t, t)
            parts.append(header)
            parts.append(data)
            size += 31 + len(data)
            counts[channel] += 1
            if size >= self.chunk_size:
                self._chunk(parts, index)
                parts, index, size = [], {}, 0
        if parts:
            self._chunk(parts, index)

    def _chunk(self, parts: list[bytes], index: dict[int, list[tuple[int, int]]]) -> None:
        body = b"".join(parts)
        compressed = self.compressor.compress(body)
        log_times = [t for entries in index.values() for t, _ in entries]
        chunk = Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=min(log_times),
            message_end_time=max(log_times),
            uncompressed_crc=zlib.crc32(body),
            uncompressed_size=len(body),
        )
        chunk_start, chunk_length = self._record(chunk)
        index_start = self.offset
        offsets = {}
        for channel in sorted(index):
            offsets[channel], _ = self._record(MessageIndex(channel, index[channel]))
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

    def _summary(self, schemas, channels, stats, indexes) -> None:
        summary_start = self.offset
        builder = RecordBuilder()
        groups = []
        for opcode, records in (
            (Opcode.SCHEMA, schemas),
            (Opcode.CHANNEL, channels),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, self.chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, indexes[:1]),
            (Opcode.METADATA_INDEX, indexes[1:]),
        ):
            group_start = builder.count
            for record in records:
                record.write(builder)
            groups.append(
                SummaryOffset(opcode, summary_start + group_start, builder.count - group_start)
            )
        offsets_start = summary_start + builder.count
        for group in groups:
            group.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start), crc)
        self._put(summary)
        self._record(
            Footer(summary_start=summary_start, summary_offset_start=offsets_start, summary_crc=crc)
        )
        self._put(MAGIC)
