"""The byte output both MCAP writers share: records appended with the running CRC and offset.

A class using it sets ``stream`` (a binary file), ``crc`` (0) and ``offset`` (0) before writing.
"""

from __future__ import annotations

import zlib
from typing import BinaryIO

from mcap.data_stream import RecordBuilder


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
