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
from .blf_writer import write_blf
from .can_codec import CanCodec, default_codec
from .can_text import TEXT_FORMATS, write_text
from .frames import Frame

CAN_FORMATS = ("blf", *TEXT_FORMATS)

RECEIVE_LATENCY_NS = 2_000_000
"""Ground receive time written in the log: UTC of the frame's SCLK plus this latency."""
MESSAGE_SPACING_NS = 200_000
"""Minimum spacing of successive log timestamps (a classic 8-byte CAN frame is ~130 us at 1
Mbit/s); it also keeps the written receive times strictly increasing."""


def can_messages(frames: list[Frame], codec: CanCodec) -> list[can.Message]:
    """The CAN messages of ``frames`` with their receive times, schema-version message first."""
    times = contract.receive_times_ns(frames, latency_ns=RECEIVE_LATENCY_NS, edge_ms=True)
    msgs = []
    vid, vdata = codec.encode_version()
    # the version message on a whole ms: ASC and BLF headers hold the start time to the ms only
    last = ((times[0] if times else 0) - MESSAGE_SPACING_NS) // 1_000_000 * 1_000_000
    msgs.append(can.Message(timestamp=last / 1e9, arbitration_id=vid, is_extended_id=False,
                            dlc=len(vdata), data=vdata, channel=0))
    for frame, t in zip(frames, times, strict=True):
        for fid, data in codec.encode(frame):
            t = max(t, last + MESSAGE_SPACING_NS)
            last = t
            msgs.append(can.Message(timestamp=t / 1e9, arbitration_id=fid, is_extended_id=False,
                                    dlc=len(data), data=data, channel=0))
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
