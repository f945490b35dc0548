"""MCAP loss accounting: how many messages each piece of damage cost.

A lost chunk's messages are counted from the MessageIndex records that follow it, else from the
summary's chunk index, else from the summary statistics (what is still unaccounted for); see
``mcap_reader`` for the damage kinds. The ledger knows nothing of bytes beyond the message index
records it is handed (framing is ``mcap_framing``'s).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import BinaryIO

from mcap.opcode import Opcode
from mcap.records import ChunkIndex, Statistics

from .mcap_framing import HDR, BadRecord
from .report import DecodeReport


@dataclass
class Issue:
    """A DecodeIssue under construction (its count may still grow from message indexes)."""

    kind: str
    where: str
    detail: str
    frames_lost: int = 0
    sclk_ms: int | None = None
    counted: bool = True  # False: lost messages not (yet) known
    chunk_at: int | None = None


class LossLedger:
    """The issues of one MCAP file and the message counts they are settled with.

    messages_seen: messages read from intact records. pending: the issue that message index
    records found next belong to (a lost chunk, or garbage that swallowed one). last_good:
    channel -> messages of the chunk just decoded (its own message indexes are not losses).
    """

    def __init__(self) -> None:
        self.issues: list[Issue] = []
        self.messages_seen = 0
        self.pending: Issue | None = None
        self.last_good: dict[int, int] = {}

    def add(self, kind: str, where: str, detail: str, frames_lost: int = 0, **kw) -> Issue:
        issue = Issue(kind, where, detail, frames_lost, **kw)
        self.issues.append(issue)
        return issue

    def lost_chunk(self, kind: str, pos: int, detail: str) -> None:
        """A chunk at byte ``pos`` that could not be read (its messages counted later)."""
        self.last_good = {}
        self.pending = self.add(kind, f"byte {pos}", detail, counted=False, chunk_at=pos)

    def garbage(self, pos: int, detail: str) -> None:
        """Bytes from ``pos`` that are no record (they may have swallowed a chunk)."""
        issue = self.add("garbage", f"byte {pos}", detail, counted=False)
        if self.pending is None or self.pending.counted:
            self.pending = issue  # else message indexes after it still belong to the lost chunk

    def message_index(self, pos: int, body: bytes) -> None:
        """A MessageIndex record: the chunk just decoded's, or a count of lost messages."""
        if len(body) < 6:
            raise BadRecord("message index shorter than its fixed fields")
        channel, records_length = struct.unpack_from("<HI", body)
        if 6 + records_length > len(body) or records_length % 16:
            raise BadRecord(f"message index records length {records_length} does not fit")
        count = records_length // 16
        if count == 0:
            return
        if self.last_good.get(channel) == count:
            del self.last_good[channel]
            return  # the index of the chunk just decoded
        if self.pending is None:
            self.pending = self.add(
                "garbage",
                f"byte {pos}",
                "message index of a chunk that was not found (destroyed with the bytes before it)",
                counted=False,
            )
        self.pending.frames_lost += count
        self.pending.counted = True

    def truncated(self, pos: int, what: str, size: int, data_end_seen: bool) -> None:
        """The file (``size`` bytes) ends at ``pos``; after DataEnd nothing was lost."""
        if data_end_seen:
            detail = f"file ends at byte {size} ({what}) after the data section: no message lost"
        else:
            detail = (
                f"file ends at byte {size} ({what}) without a footer (never finished or "
                "cut short); messages written after it: unknown number"
            )
        self.add("truncated", f"byte {pos}", detail, counted=data_end_seen)

    def count_unknown_chunks(self, f: BinaryIO, chunk_index: dict[int, ChunkIndex]) -> None:
        """Lost chunks whose message indexes did not follow them: count from the summary."""
        for issue in self.issues:
            if issue.counted or issue.chunk_at is None or issue.chunk_at not in chunk_index:
                continue
            n = 0
            try:
                for offset in chunk_index[issue.chunk_at].message_index_offsets.values():
                    f.seek(offset)
                    opcode, length = HDR.unpack(f.read(9))
                    body = f.read(length)
                    if opcode != Opcode.MESSAGE_INDEX or len(body) < 6:
                        raise BadRecord("not a message index")
                    n += struct.unpack_from("<I", body, 2)[0] // 16
            except (BadRecord, struct.error):
                continue
            issue.frames_lost, issue.counted = n, True
            issue.detail += f"; {n} messages lost (summary chunk index)"

    def reconcile(self, stats: Statistics | None) -> None:
        """Compare with the summary statistics: attribute what is still unaccounted for."""
        uncounted = [i for i in self.issues if not i.counted]
        if stats is None:
            for issue in uncounted:
                issue.detail += "; number of messages lost unknown (no summary statistics)"
            return
        accounted = self.messages_seen + sum(i.frames_lost for i in self.issues)
        missing = stats.message_count - accounted
        if missing > 0 and len(uncounted) == 1:
            uncounted[0].frames_lost = missing
            uncounted[0].detail += f"; {missing} messages lost (summary statistics)"
        elif missing > 0:
            self.add(
                "garbage",
                "file",
                f"the summary statistics count "
                f"{stats.message_count} messages; {accounted} were read or reported "
                f"lost: {missing} more lost in the damage reported",
                missing,
            )
        else:
            for issue in uncounted:
                issue.detail += "; no message unaccounted for (summary statistics)"

    def fill(self, report: DecodeReport) -> None:
        """Add every issue to ``report``."""
        for issue in self.issues:
            report.add(issue.kind, issue.where, issue.detail, issue.frames_lost, issue.sclk_ms)
