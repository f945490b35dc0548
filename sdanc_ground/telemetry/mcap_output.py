"""The byte output both MCAP writers share: records appended with the running CRC and offset,
and the summary section with its offsets and the Footer.

A class using it sets ``stream`` (a binary file), ``crc`` (0) and ``offset`` (0) before writing.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from typing import Any, BinaryIO

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import Footer, SummaryOffset

MAGIC = b"\x89MCAP0\r\n"
"""The MCAP magic that opens and closes a file."""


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
