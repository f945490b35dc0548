"""MCAP files for the hostile corpus: rewritten with the mcap library's writer options, and
rebuilt record by record (padded records, unknown opcodes, bomb chunks, no summary).

Record layout from the MCAP specification: opcode (u8), length (u64), body. Fields after the
known ones are allowed (readers skip them); opcodes a reader does not know are skipped whole.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import lz4.frame
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, \
    0x06
OP_MESSAGE_INDEX, OP_METADATA, OP_DATA_END = 0x07, 0x0C, 0x0F
PADDABLE = frozenset({OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_CHUNK, OP_METADATA, OP_DATA_END})
"""Records whose last field has its own length, so bytes after it are trailing fields (a
Message's data runs to the end of its record: nothing can follow it)."""
PADDING = b"\xa5future-field\x00\x01\x02"  # what a later spec version might append
UNKNOWN_OPCODES = (0x30, 0x80, 0xFE)  # one reserved, two private (user) opcodes
ZSTD_BLOCK_MAX = 128 * 1024  # largest zstd block (RFC 8878); an RLE block repeats one byte


@dataclass(frozen=True)
class Source:
    """The messages of a recording as read by the mcap library, ready to be written again."""

    header: tuple[str, str]
    schemas: dict[int, tuple[str, str, bytes]]
    channels: dict[int, tuple[str, str, int, dict[str, str]]]
    messages: list[tuple[int, int, int, int, bytes]]  # channel, sequence, log, publish, data
    metadata: list[tuple[str, dict[str, str]]]


def read_source(path: Path) -> Source:
    """Everything the mcap library reads from ``path``."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        head = reader.get_header()
        schemas, channels, messages = {}, {}, []
        for schema, channel, m in reader.iter_messages():
            schemas[schema.id] = (schema.name, schema.encoding, schema.data)
            channels[channel.id] = (channel.topic, channel.message_encoding, channel.schema_id,
                                    dict(channel.metadata))
            messages.append((m.channel_id, m.sequence, m.log_time, m.publish_time, m.data))
        metadata = [(md.name, dict(md.metadata)) for md in reader.iter_metadata()]
    return Source((head.profile, head.library), schemas, channels, messages, metadata)


def write_with_library(src: Source, path: Path, **options) -> None:
    """Write ``src`` with ``mcap.writer.Writer(**options)`` (chunking, compression, indexes,
    CRCs, summary offsets as given)."""
    with open(path, "wb") as f:
        w = Writer(f, **options)
        w.start(*src.header)
        ids = {sid: w.register_schema(n, e, d) for sid, (n, e, d) in src.schemas.items()}
        chans = {cid: w.register_channel(t, e, ids[s], md)
                 for cid, (t, e, s, md) in src.channels.items()}
        for cid, seq, log, pub, data in src.messages:
            w.add_message(chans[cid], log, data, pub, seq)
        for name, md in src.metadata:
            w.add_metadata(name, md)
        w.finish()


WRITER_VARIANTS: dict[str, dict] = {
    "uncompressed": {"compression": CompressionType.NONE},
    "lz4": {"compression": CompressionType.LZ4},
    "tiny_chunks": {"chunk_size": 512},
    "unchunked": {"use_chunking": False},
    "no_index": {"index_types": IndexType.NONE},
    "no_repeats": {"repeat_channels": False, "repeat_schemas": False},
    "no_statistics": {"use_statistics": False},
    "no_summary_offsets": {"use_summary_offsets": False},
    "no_crcs": {"enable_crcs": False},
    "data_crcs": {"enable_data_crcs": True},
    "bare": {"use_chunking": False, "index_types": IndexType.NONE, "use_statistics": False,
             "use_summary_offsets": False, "repeat_channels": False, "repeat_schemas": False,
             "enable_crcs": False},
}
"""mcap Writer options each of which yields a valid file (the conformance variants)."""


# --- record level -----------------------------------------------------------------------------


def records(data: bytes, start: int = 0, end: int | None = None) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) of the records in ``data[start:end]``."""
    p, end = start, len(data) if end is None else end
    while p + 9 <= end:
        op, n = struct.unpack_from("<BQ", data, p)
        yield op, data[p + 9:p + 9 + n]
        p += 9 + n


def data_section(path: Path) -> list[tuple[int, bytes]]:
    """The records of ``path`` before its DataEnd (the data section)."""
    out = []
    for op, body in records(path.read_bytes(), len(MAGIC)):
        if op == OP_DATA_END:
            break
        out.append((op, body))
    return out


def record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def assemble(recs: list[tuple[int, bytes]]) -> bytes:
    """A valid file of ``recs`` with no summary section (DataEnd and Footer with zero CRCs)."""
    out = io.BytesIO()
    out.write(MAGIC)
    for op, body in recs:
        out.write(record(op, body))
    out.write(record(OP_DATA_END, struct.pack("<I", 0)))
    out.write(record(OP_FOOTER, struct.pack("<QQI", 0, 0, 0)))
    out.write(MAGIC)
    return out.getvalue()


def _string(text: str | bytes) -> bytes:
    raw = text.encode() if isinstance(text, str) else text
    return struct.pack("<I", len(raw)) + raw


def chunk(compression: str, compressed: bytes, usize: int) -> bytes:
    """A Chunk body: times 0..2^62, the declared uncompressed size, CRC 0 (not given)."""
    return (struct.pack("<QQQI", 0, 1 << 62, usize, 0) + _string(compression)
            + struct.pack("<Q", len(compressed)) + compressed)


def chunk_records(body: bytes) -> tuple[str, bytes]:
    """Compression and (compressed) records of a Chunk body."""
    (clen,) = struct.unpack_from("<I", body, 28)
    compression = body[32:32 + clen].decode()
    (rlen,) = struct.unpack_from("<Q", body, 32 + clen)
    return compression, body[40 + clen:40 + clen + rlen]


def rewrite_records(recs: list[tuple[int, bytes]],
                    edit: Callable[[int, bytes], list[tuple[int, bytes]]],
                    ) -> list[tuple[int, bytes]]:
    """Apply ``edit(op, body) -> records`` to every record, inside uncompressed chunks too (their
    MessageIndex records, whose offsets would be stale, are dropped: they are optional)."""
    out: list[tuple[int, bytes]] = []
    for op, body in recs:
        if op == OP_MESSAGE_INDEX:
            continue
        if op == OP_CHUNK:
            compression, inner = chunk_records(body)
            assert compression == "", "rewrite only uncompressed chunks"
            new = b"".join(record(o, b) for iop, ib in records(inner) for o, b in edit(iop, ib))
            body = chunk("", new, len(new))
        out.extend(edit(op, body))
    return out


def pad(op: int, body: bytes) -> list[tuple[int, bytes]]:
    """Trailing bytes after the known fields of every record that allows them."""
    return [(op, body + PADDING if op in PADDABLE else body)]


def with_unknown(op: int, body: bytes) -> list[tuple[int, bytes]]:
    """Each record preceded by records of opcodes no reader knows."""
    return [*((u, bytes([u]) * (u % 7 + 3)) for u in UNKNOWN_OPCODES), (op, body)]


# --- bombs ------------------------------------------------------------------------------------


def zstd_rle_bomb(size: int, declare: int | None) -> bytes:
    """A zstd frame of RLE blocks that inflates to ``size`` zero bytes in ~4 bytes per 128 KiB;
    its header declares ``declare`` bytes of content (None: no content size)."""
    if declare is None:
        head = bytes([0x00, 0x38])  # no content size; window descriptor 2^(10+7) = 128 KiB
    else:
        head = bytes([0xC0, 0x38]) + struct.pack("<Q", declare)  # 8-byte content size
    blocks = bytearray()
    left = size
    while left > 0:
        n = min(left, ZSTD_BLOCK_MAX)
        left -= n
        blocks += ((n << 3) | (1 << 1) | (left == 0)).to_bytes(3, "little") + b"\x00"
    return struct.pack("<I", 0xFD2FB528) + head + bytes(blocks)


def lz4_bomb(size: int) -> bytes:
    """An lz4 frame of ``size`` zero bytes, compressed a block at a time (no content size)."""
    block = bytes(1 << 22)
    c = lz4.frame.LZ4FrameCompressor()
    out = [c.begin()]
    for start in range(0, size, len(block)):
        out.append(c.compress(block[:min(len(block), size - start)]))
    out.append(c.flush())
    return b"".join(out)


def with_bomb_chunk(path: Path, compression: str, compressed: bytes, usize: int) -> bytes:
    """``path``'s data section with one bomb Chunk after its Header, and no summary."""
    recs = data_section(path)
    bomb = (OP_CHUNK, chunk(compression, compressed, usize))
    return assemble([recs[0], bomb, *recs[1:]])
