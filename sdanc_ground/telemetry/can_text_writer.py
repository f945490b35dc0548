"""CAN text logs written: ASC, candump ``.log``, python-can CSV and PEAK TRC (python-can's writers).

The writers fill an in-memory text buffer that is drained to the file after every block, so a
long log is written in bounded memory. Two header fields python-can fills from the wall clock or
the file system are made reproducible (identical messages give identical bytes): the ASC date
(the first message's time, and the trigger block's milliseconds zero-padded) and the TRC file
path (the name alone).
"""

from __future__ import annotations

import io
import os
import re
from datetime import UTC, datetime
from pathlib import Path

import can

_WRITERS = {
    "asc": can.ASCWriter,
    "log": lambda buffer: can.CanutilsLogWriter(buffer, channel="can0"),
    "csv": can.CSVWriter,
    "trc": can.TRCWriter,
}


def write_text(msgs: list[can.Message], path: Path, fmt: str) -> None:
    """Write ``msgs`` as a text log of format ``fmt`` (byte-identical for identical messages)."""
    writer = TextLogWriter(path, fmt)
    writer.write(msgs)
    writer.close()


class TextLogWriter:
    """A CAN text log written block by block: ``write(msgs)`` any number of times, ``close()``.

    The bytes equal those of one python-can writer fed every message, with the header made
    reproducible. The file is created by the first block (which must hold the first message:
    the header depends on it).
    """

    def __init__(self, path: Path, fmt: str) -> None:
        if fmt not in _WRITERS:
            raise ValueError(f"not a CAN text log format: {fmt!r}")
        self.path = Path(path)
        self.fmt = fmt
        self.buffer = _NamedStringIO(self.path.name)
        self.writer = _WRITERS[fmt](self.buffer)
        self.file = None
        self.first: can.Message | None = None

    def write(self, msgs: list[can.Message]) -> None:
        """Append ``msgs`` (in order, with their timestamps)."""
        if not msgs:
            return
        if self.first is None:
            self.first = msgs[0]
        receive = self.writer.on_message_received
        for msg in msgs:
            receive(msg)
        self._drain()

    def close(self) -> None:
        """Write the writer's trailer (ASC: End TriggerBlock) and close the file."""
        self.writer.stop()
        self._drain()
        self.file.close()

    def abort(self) -> None:
        """Close the file as it is: the stream could not be completed."""
        if self.file is not None:
            self.file.close()

    def _drain(self) -> None:
        buffer = self.buffer
        text = buffer.getvalue()
        buffer.seek(0)
        buffer.truncate()
        if buffer.newline != "\n":
            text = text.replace("\n", buffer.newline)
        if self.file is None:
            text = self._reproducible_header(text)
            self.file = open(self.path, "wb")  # noqa: SIM115 - closed by close() / abort()
        self.file.write(text.encode("utf-8"))

    def _reproducible_header(self, text: str) -> str:
        """The first text drained, with python-can's wall-clock time (ASC) and absolute output
        path (TRC) replaced by the first message's time and the file name."""
        if self.fmt == "asc" and text.startswith("date "):
            stamp_s = self.first.timestamp if self.first is not None else 0.0
            first = datetime.fromtimestamp(stamp_s, tz=UTC)
            stamp = first.strftime(
                can.ASCWriter.FORMAT_DATE.format(f"{first.microsecond // 1000:03d}"))
            text = f"date {stamp}" + text[text.index("\n"):]
            # python-can writes the trigger block's milliseconds unpadded ("18:00:00.1" for 1 ms),
            # which its reader takes for 100 ms
            text = re.sub(r"(?m)^Begin Triggerblock .*$", f"Begin Triggerblock {stamp}", text,
                          count=1)
        elif self.fmt == "trc":
            name = self.path.name
            text = text.replace(f";   {os.path.abspath(name)}\r", f";   {name}\r", 1)
        return text


class _NamedStringIO(io.StringIO):
    """An in-memory text file with a ``name`` (python-can's TRC writer prints it)."""

    def __init__(self, name: str) -> None:
        super().__init__()
        self.name = name
        self.newline = "\n"

    def reconfigure(self, newline: str = "\n", **_kwargs) -> None:
        """Like ``TextIOWrapper.reconfigure``: the TRC writer asks for CRLF line ends."""
        self.newline = newline

    def close(self) -> None:  # keep the text readable after the writer's stop()
        return None
