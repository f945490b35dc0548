"""A finished MCAP decoded in two halves at once, one a core, joined into the one Recording.

The chunks of an MCAP decode independently once its channels are known, and a finished file's
summary lists them all (the chunk index) with its schemas and channels: the data section is cut
at the chunk nearest its middle, each half is walked by its own ``_Decoder`` (the reader's, in
a forked worker: ``ground/decode_ahead``), and their columns are joined in file order. The data
section's CRC spans both halves: the first half's CRC is continued over the second's bytes here.

The second half's walk is the sequential walk's own from the cut on where the state it starts
from is the same: the first half leaves nothing behind but its frames (the summary's schemas
and channels, no issue pending), and the record at the cut is a chunk decoded with no issue
but ``unknown_id`` (which sets the per-chunk message accounting afresh in both walks). So the
first half must be ordinary (``McapHalf.ordinary``): reach the cut exactly, define no schema or
channel the summary lacks, meet no Footer, DataEnd or Statistics record, and report no issue
but ``unknown_id`` (messages of a channel the contract does not define, counted per chunk); its
records are judged against the whole data section, as in a walk that goes on past the cut.
The second half must start clean (``McapHalf.starts_clean``), and may then meet anything
(damage, definitions, a Footer), as the sequential walk would, its issues, Statistics and
DataEnd taken as they are; only two DataEnd records in it are not joined (each is checked
against the CRC so far). Otherwise the caller decodes the file whole. Joined, the result is the
sequential decode's (the tests compare the two, on clean and damaged files).
"""

from __future__ import annotations

import os
import zlib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from mcap.opcode import Opcode
from mcap.records import Statistics

from .columns import ColumnsBuilder, FrameColumns
from .mcap_framing import MAGIC, read_summary
from .mcap_loss import Issue
from .mcap_reader import _Decoder
from .recording import Recording

READ_BLOCK = 1 << 20
"""Bytes read at a time to continue the data section's CRC over the second half."""
JOINABLE_ISSUES = frozenset({"unknown_id"})
"""Issue kinds the first half may report and still be joined: they depend on the chunk
alone."""


@dataclass
class McapHalf:
    """What one half's walk found: its frames and issues, the messages it read, the metadata
    records, the CRC of its bytes (the first half: from the file's start), the DataEnd's
    (offset, stored CRC) where it met one, where its walk ended (None: it stopped early), the
    records it walked outside chunks by opcode, whether it met a schema or channel the summary
    lacks, the Statistics it counts against (the summary's, else one met in the walk), how
    many of its issues came before its DataEnd, and (a half from a record) that record's opcode
    and the kinds of the issues it raised."""

    columns: FrameColumns
    issues: list[Issue]
    messages_seen: int
    metadata: dict[str, str]
    crc: int
    data_end: tuple[int, int | None] | None
    walked_to: int | None
    top_records: Counter[int]
    new_definitions: bool
    stats: Statistics | None
    issues_at_data_end: int
    first_record: tuple[int, tuple[str, ...]] | None

    def starts_clean(self) -> bool:
        """True when this (second) half's first record was a chunk decoded with no issue but
        ``JOINABLE_ISSUES`` (which sets the per-chunk message accounting afresh)."""
        return (self.first_record is not None and self.first_record[0] == Opcode.CHUNK
                and all(kind in JOINABLE_ISSUES for kind in self.first_record[1]))

    def ordinary(self, end: int) -> bool:
        """True when this (first) half leaves the sequential walk at ``end`` in the state a walk
        starting there has (see the module doc)."""
        return (self.walked_to == end and not self.new_definitions
                and not self.top_records[Opcode.DATA_END]
                and not self.top_records[Opcode.FOOTER]
                and not self.top_records[Opcode.STATISTICS]
                and all(issue.kind in JOINABLE_ISSUES for issue in self.issues))


def middle_chunk(path: Path) -> tuple[int, int] | None:
    """(the offset of the chunk nearest the middle of a finished MCAP's data section, where its
    summary starts), from its summary; None where there is no usable summary or fewer than two
    chunks."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            return None
        summary = read_summary(f, size)
    if summary.start is None or summary.problem is not None or len(summary.chunk_index) < 2:
        return None
    offsets = sorted(summary.chunk_index)
    middle = summary.start / 2
    return min(offsets[1:], key=lambda at: abs(at - middle)), summary.start


def decode_half(path: Path, max_chunk_bytes: int, start: int, stop: int | None) -> McapHalf:
    """Walk the records of ``path`` from ``start`` (0: the file's start) to ``stop`` (None: the
    summary)."""
    with open(path, "rb") as f:
        d = _Decoder(f, str(path), os.fstat(f.fileno()).st_size, max_chunk_bytes)
        d._read_summary()
        d.check_data_crc = False
        d._walk(f, start, stop)
        return McapHalf(d.out.build(), d.loss.issues, d.loss.messages_seen, d.metadata, d.crc,
                        d.data_end, d.walked_to, d.top_records, d.new_definitions, d.stats,
                        d.issues_at_data_end, d.first_record)


def join_halves(path: Path, max_chunk_bytes: int, first: McapHalf, second: McapHalf,
                cut: int, end: int) -> Recording | None:
    """The Recording of both halves (``cut``: where the second started; ``end``: where the
    summary starts), or None where they cannot be joined (the caller then decodes the file
    whole)."""
    if not (first.ordinary(cut) and second.starts_clean()) \
            or second.top_records[Opcode.DATA_END] > 1:
        return None
    columns = ColumnsBuilder()
    columns.add_columns(first.columns)
    columns.add_columns(second.columns)
    with open(path, "rb") as f:
        d = _Decoder(f, str(path), os.fstat(f.fileno()).st_size, max_chunk_bytes)
        d._read_summary()
        if d.summary_start != end:
            return None  # the file changed since it was cut
        d.metadata = {**first.metadata, **second.metadata}
        d.loss.messages_seen = first.messages_seen + second.messages_seen
        d.stats = second.stats
        before = second.issues_at_data_end
        # the issues in the order the sequential walk reports them: the DataEnd's CRC check
        # (made only where nothing was reported before it) between those before and after it
        d.loss.issues = [*first.issues, *second.issues[:before]]
        if second.data_end is not None and not d.loss.issues:
            d.data_end = second.data_end  # no issue before it: every byte to it was walked
            d.check_data_section(_continue_crc(f, first.crc, cut, second.data_end[0]))
        d.loss.issues += second.issues[before:]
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
