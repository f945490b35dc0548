"""CAN log files: the messages written for a frame stream, and the writers of every format.

Formats: BLF (``blf_writer``, read by ``blf_reader``), ASC, candump ``.log``, python-can CSV and
PEAK TRC (``can_text``, read and written with python-can). The format is recognised by
``stream.sniff_format``.

Log timestamps written are the ground receive time (``contract.receive_times_ns``: UTC from the
clock correlation frames plus a small latency); they are advisory and never used for frame
content.
"""

from __future__ import annotations

from pathlib import Path

import can

from . import contract
from .blf_writer import BlfLogWriter, write_blf
from .can_codec import CanCodec, default_codec
from .can_text import TEXT_FORMATS
from .can_text_writer import TextLogWriter, write_text
from .frames import Frame

CAN_FORMATS = ("blf", *TEXT_FORMATS)

RECEIVE_LATENCY_NS = 2_000_000
"""Ground receive time written in the log: UTC of the frame's SCLK plus this latency."""
MESSAGE_SPACING_NS = 200_000
"""Minimum spacing of successive log timestamps (a classic 8-byte CAN frame is ~130 us at 1
Mbit/s); it also keeps the written receive times strictly increasing."""


def can_messages(frames: list[Frame], codec: CanCodec) -> list[can.Message]:
    """The CAN messages of ``frames`` with their receive times, schema-version message first."""
    stream = CanMessageStream(codec)
    return stream.push(frames) + stream.finish()


class CanMessageStream:
    """``can_messages`` of a stream given block by block (the receive clock and the last log
    timestamp carried across blocks): ``push(frames)`` per block, then ``finish()``."""

    def __init__(self, codec: CanCodec) -> None:
        self.codec = codec
        self.clock = contract.ReceiveClock(latency_ns=RECEIVE_LATENCY_NS, edge_ms=True)
        self.last: int | None = None  # the last log timestamp written, ns

    def push(self, frames: list[Frame]) -> list[can.Message]:
        """The messages of the frames the receive clock can time now."""
        return self._messages(*self.clock.push(frames))

    def _messages(self, frames: list[Frame], times: list[int]) -> list[can.Message]:
        msgs = []
        last = self.last
        if last is None:
            if not frames:
                return msgs
            vid, vdata = self.codec.encode_version()
            # the version message on a whole ms: ASC and BLF headers hold the start time to the
            # ms only
            last = (times[0] - MESSAGE_SPACING_NS) // 1_000_000 * 1_000_000
            msgs.append(can.Message(timestamp=last / 1e9, arbitration_id=vid, is_extended_id=False,
                                    dlc=len(vdata), data=vdata, channel=0))
        encode = self.codec.encode
        for frame, t in zip(frames, times, strict=True):
            for fid, data in encode(frame):
                t = max(t, last + MESSAGE_SPACING_NS)
                last = t
                msgs.append(can.Message(timestamp=t / 1e9, arbitration_id=fid,
                                        is_extended_id=False, dlc=len(data), data=data, channel=0))
        self.last = last
        return msgs

    def finish(self) -> list[can.Message]:
        """The end of the stream: the messages of the frames still waiting for a clock, or the
        version message alone when the stream had no frame at all."""
        msgs = self._messages(*self.clock.flush())
        if self.last is None:
            vid, vdata = self.codec.encode_version()
            self.last = -MESSAGE_SPACING_NS // 1_000_000 * 1_000_000
            msgs.append(can.Message(timestamp=self.last / 1e9, arbitration_id=vid,
                                    is_extended_id=False, dlc=len(vdata), data=vdata, channel=0))
        return msgs


def write_can(frames: list[Frame], path: Path, fmt: str, codec: CanCodec | None = None) -> None:
    """Write ``frames`` as a CAN log of format ``fmt``, schema-version message first.

    Raises WireRangeError (one line) for a frame the contract cannot carry: nothing is written.
    """
    msgs = can_messages(list(frames), codec or default_codec())
    if fmt == "blf":
        write_blf(msgs, Path(path))
    else:
        write_text(msgs, Path(path), fmt)


class CanLogWriter:
    """A CAN log of format ``fmt`` written block by block: ``write(frames)`` per block, then
    ``close()`` (``abort()`` drops the handle); byte-identical to ``write_can`` of the whole
    stream. A block the contract cannot carry raises WireRangeError before any of it is written.
    """

    def __init__(self, path: Path, fmt: str, codec: CanCodec | None = None) -> None:
        self.messages = CanMessageStream(codec or default_codec())
        self.sink = BlfLogWriter(Path(path)) if fmt == "blf" else TextLogWriter(Path(path), fmt)

    def write(self, frames: list[Frame]) -> None:
        """Append the messages of ``frames`` (the next block of the stream)."""
        self.sink.write(self.messages.push(frames))

    def close(self) -> None:
        """Write the messages still waiting for a clock and finish the file."""
        self.sink.write(self.messages.finish())
        self.sink.close()

    def abort(self) -> None:
        """Close the file as it is: the stream could not be completed."""
        self.sink.abort()
