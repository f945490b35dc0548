"""The byte output both MCAP writers share: records appended with the running CRC and offset,
new chunks' Message records built in bulk (``ChunkBuilder``), and the summary section with its
offsets and the Footer.

A class using it sets ``stream`` (a binary file), ``crc`` (0) and ``offset`` (0) before writing.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping, Sequence
from typing import Any, BinaryIO

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import Footer, SummaryOffset

MAGIC = b"\x89MCAP0\r\n"
"""The MCAP magic that opens and closes a file."""
RECORD_HEAD = struct.Struct("<BQ")  # opcode, record length
MESSAGE_FIXED = 22  # channel, sequence, log and publish time: bytes before a message's data
DATA_AT = RECORD_HEAD.size + MESSAGE_FIXED
"""Bytes of a Message record before its data (opcode, length, head)."""
_MESSAGE_HEAD = np.dtype([("opcode", "u1"), ("length", "<u8"), ("channel", "<u2"),
                          ("sequence", "<u4"), ("log_time", "<u8"), ("publish_time", "<u8")])
"""A Message record's head, as packed in the file (31 bytes, no padding)."""


class ChunkBuilder:
    """Message records gathered for one new chunk, with their index.

    A loop packing one record head at a time cost most of an MCAP write (about 3 us a message);
    here a block's heads are one numpy array and its index entries are found per channel."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.index: dict[int, list[np.ndarray]] = {}  # channel -> (k, 2) (log_time, offset)
        self.size = 0

    def add(self, channels: np.ndarray, sequences: np.ndarray, log_times: np.ndarray,
            data: Sequence[bytes]) -> None:
        """Messages in bulk, in order: channel ids, sequences (u32), log times (ns, also the
        publish times) and data; their record heads are packed as one numpy array."""
        n = len(data)
        if n == 0:
            return
        lengths = np.fromiter(map(len, data), dtype=np.int64, count=n) + MESSAGE_FIXED
        head = np.empty(n, _MESSAGE_HEAD)
        head["opcode"], head["length"], head["channel"] = Opcode.MESSAGE, lengths, channels
        head["sequence"], head["log_time"], head["publish_time"] = sequences, log_times, log_times
        raw, w = head.tobytes(), _MESSAGE_HEAD.itemsize
        parts: list[bytes] = [b""] * (2 * n)
        parts[0::2] = [raw[i:i + w] for i in range(0, n * w, w)]
        parts[1::2] = data
        ends = np.cumsum(lengths + RECORD_HEAD.size)
        offsets = (self.size + ends - (lengths + RECORD_HEAD.size)).astype(np.uint64)
        times = np.asarray(log_times).astype(np.uint64)
        for channel in np.unique(channels).tolist():
            mine = channels == channel
            self.index.setdefault(channel, []).append(np.column_stack((times[mine],
                                                                       offsets[mine])))
        self.parts.extend(parts)
        self.size += int(ends[-1])

    def add_record(self, channel: int, log_time: int, record: bytes) -> None:
        """One whole Message record (opcode and length included) of ``channel``."""
        self.index.setdefault(channel, []).append(
            np.array([[log_time, self.size]], dtype=np.uint64))
        self.parts.append(record)
        self.size += len(record)

    def entries(self) -> dict[int, np.ndarray]:
        """The chunk's index: channel -> its (k, 2) uint64 (log_time, offset) entries."""
        return {channel: np.concatenate(parts) for channel, parts in self.index.items()}


def time_span(index: Mapping[int, np.ndarray]) -> tuple[int, int]:
    """The earliest and latest log time (ns) of a chunk's index (``ChunkBuilder.entries``)."""
    return (min(int(entries[:, 0].min()) for entries in index.values()),
            max(int(entries[:, 0].max()) for entries in index.values()))


class RecordOutput:
    """Append bytes and MCAP records to ``stream``, keeping the CRC of everything written and
    the offset of the next byte (the Footer's CRC and the summary's offsets need both)."""

    stream: BinaryIO
    crc: int
    offset: int

    def _put(self, data: bytes) -> None:
        self.stream.write(data)
        self.crc = zlib.crc32(data, self.crc)
        self.offset += len(data)

    def _record(self, record) -> tuple[int, int]:
        """Write one mcap ``records`` object; returns its (start offset, length) in bytes."""
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        start = self.offset
        self._put(data)
        return start, len(data)

    def _summary_and_footer(self, groups: Sequence[tuple[int, Sequence[Any]]]) -> None:
        """The summary section (``groups``: (opcode, records) in order, each group given a
        SummaryOffset), the summary offsets, the Footer with the summary CRC, the closing magic.
        The caller has written DataEnd."""
        summary_start = self.offset
        builder = RecordBuilder()
        offsets = []
        for opcode, records in groups:
            group_start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(SummaryOffset(opcode, summary_start + group_start,
                                         builder.count - group_start))
        offsets_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start),
                         crc)
        self._put(summary)
        self._record(Footer(summary_start=summary_start, summary_offset_start=offsets_start,
                            summary_crc=crc))
        self._put(MAGIC)
