"""A finished MCAP decoded in two halves at once, one a core, joined into the one Recording.

The chunks of an MCAP decode independently once its channels are known, and a finished file's
summary lists them all (the chunk index) with its channels: the data section is cut at the
chunk nearest its middle, each half is walked by its own ``_Decoder`` in a forked worker
(``parallel.beside``), and their columns are joined in file order. The data section's CRC spans
both halves: the first half's CRC is continued over the second's bytes here.

Only a clean pass is joined: where either half reports anything (damage, unknown channels),
the caller decodes the file whole, so every report of damage comes from the one sequential
walk that the damage tests check. Joined, the result is the sequential decode's (the tests
compare the two).
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass
from pathlib import Path

from .columns import ColumnsBuilder, FrameColumns
from .mcap_framing import MAGIC, read_summary
from .mcap_reader import _Decoder
from .recording import Recording

READ_BLOCK = 1 << 20
"""Bytes read at a time to continue the data section's CRC over the second half."""


@dataclass
class McapHalf:
    """What one half's walk found: its frames, whether anything was reported, the messages it
    read, the metadata records, the CRC of its bytes (the first half: from the file's start)
    and the DataEnd's (offset, stored CRC) where it reached it."""

    columns: FrameColumns
    clean: bool
    messages_seen: int
    metadata: dict[str, str]
    crc: int
    data_end: tuple[int, int | None] | None


def middle_chunk(path: Path) -> int | None:
    """The offset of the chunk nearest the middle of a finished MCAP's data section (from its
    summary), or None where there is no usable summary or fewer than two chunks."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            return None
        summary = read_summary(f, size)
    if summary.start is None or summary.problem is not None or len(summary.chunk_index) < 2:
        return None
    offsets = sorted(summary.chunk_index)
    middle = summary.start / 2
    return min(offsets[1:], key=lambda at: abs(at - middle))


def decode_half(path: Path, max_chunk_bytes: int, start: int, stop: int | None) -> McapHalf:
    """Walk the records of ``path`` from ``start`` (0: the file's start) to ``stop`` (None: the
    summary)."""
    with open(path, "rb") as f:
        d = _Decoder(f, str(path), os.fstat(f.fileno()).st_size, max_chunk_bytes)
        d._read_summary()
        d.check_data_crc = False
        d._walk(f, start, stop)
        return McapHalf(d.out.build(), not d.loss.issues, d.loss.messages_seen, d.metadata,
                        d.crc, d.data_end)


def join_halves(path: Path, max_chunk_bytes: int, first: McapHalf, second: McapHalf,
                cut: int) -> Recording | None:
    """The Recording of both halves (``cut``: where the second started), or None where either
    reported anything (the caller then decodes the file whole)."""
    if not (first.clean and second.clean) or second.data_end is None:
        return None
    columns = ColumnsBuilder()
    columns.add_columns(first.columns)
    columns.add_columns(second.columns)
    with open(path, "rb") as f:
        d = _Decoder(f, str(path), os.fstat(f.fileno()).st_size, max_chunk_bytes)
        d._read_summary()
        d.metadata = {**first.metadata, **second.metadata}
        d.loss.messages_seen = first.messages_seen + second.messages_seen
        d.data_end, d.data_end_seen = second.data_end, True
        d.check_data_section(_continue_crc(f, first.crc, cut, second.data_end[0]))
        return d.finish(columns.build())


def _continue_crc(f, crc: int, start: int, stop: int) -> int:
    """``crc`` continued over the file's bytes ``start`` to ``stop``."""
    f.seek(start)
    left = stop - start
    while left > 0:
        block = f.read(min(READ_BLOCK, left))
        if not block:
            break
        crc = zlib.crc32(block, crc)
        left -= len(block)
    return crc
