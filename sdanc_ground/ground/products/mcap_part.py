"""A stretch of an MCAP data section written apart, for another ``McapOut`` to copy in.

``reconstruction.mcap`` is written in two halves on two cores: the replay process writes the
file up to a cut, a worker writes the records from the cut on into a part file
(``McapPart``), and the file's writer copies the part in (``McapOut.append``). The part holds
the very records the file's writer would have written itself (Chunk, MessageIndex and
Attachment records hold no offset into the file); only its indexes, which do, are moved to
where it lands. No magic, Header, definitions or summary: those are the file's.
"""

from __future__ import annotations

from pathlib import Path

from .mcap_records import McapOut, Part


class McapPart(McapOut):
    """``McapOut`` for a part: records from offset 0 of the part file at ``path``, then
    ``done`` (or ``close`` on failure)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        super().__init__(open(path, "wb"), library=None)  # noqa: SIM115 - closed by close()

    def done(self) -> Part:
        """Write the records still queued and close the file; what it holds."""
        self._drain(everything=True)
        self.close()
        return Part(self.path, self.chunk_indexes, self.attachment_indexes, dict(self.counts),
                    self.first_time, self.last_time)

    def close(self) -> None:
        super().close()
        self.stream.close()
