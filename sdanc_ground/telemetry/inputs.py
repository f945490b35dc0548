"""Opening an input recording once, with bounds: regular files as they are, anything else read
into memory with a size bound and a stall timeout.

A pipe (``<(cat pass.log)``), a FIFO, a character device (``/dev/zero``) or a socket cannot be
read twice (format sniffing, then decoding) nor trusted to end: ``open_input`` reads it at most
``max_stream_bytes``, and takes ``stall_timeout_s`` of silence as its end (a FIFO nobody opens for
writing, or a writer that stays open without writing). What was cut is said in ``Input.note``
(the decoder reports it as ``truncated``).
"""

from __future__ import annotations

import io
import os
import select
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from ..errors import InputUnreadableError

SNIFF_BYTES = 4096
"""Bytes of the head the format is recognised from."""
_READ_BLOCK = 1 << 20


@dataclass(frozen=True)
class InputLimits:
    """Bounds on what one input may cost."""

    max_stream_bytes: int = 128 << 20
    """Bytes read at most from a non-regular input (pipe, FIFO, device): above the 100 MB of the
    largest recording the toolkit is sized for, and twice it (while joined) within 1 GB."""
    max_chunk_bytes: int = 64 << 20
    """Decompressed bytes of one MCAP chunk or BLF container at most (a bigger one is skipped as
    ``oversized``): 64x the 1 MiB chunks our MCAP writer makes, 512x python-can's 128 KiB BLF
    containers."""
    stall_timeout_s: float = 10.0
    """Seconds without a byte after which a non-regular input is taken as ended (a live writer
    sends a CAN frame every few ms)."""


@dataclass
class Input:
    """An opened input: a seekable binary file, its head, and what bounded reading cut."""

    path: Path
    file: BinaryIO
    head: bytes
    size: int
    note: str | None = None  # why reading stopped early (size bound, stall), for the report

    def close(self) -> None:
        self.file.close()


def open_input(path: str | Path, limits: InputLimits) -> Input:
    """Open ``path`` for decoding; raises InputUnreadableError (one line) when it cannot be read."""
    path = Path(path)
    try:
        st = os.stat(path)
        if stat.S_ISDIR(st.st_mode):
            raise InputUnreadableError(f"{path}: is a directory, not a recording")
        if stat.S_ISREG(st.st_mode):
            fh = open(path, "rb")  # noqa: SIM115 - the caller closes it (Input.close)
            head = fh.read(SNIFF_BYTES)
            fh.seek(0)
            return Input(path, fh, head, os.fstat(fh.fileno()).st_size)
        data, note = _read_bounded(path, limits)
    except OSError as exc:
        raise InputUnreadableError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not data:
        raise InputUnreadableError(f"{path}: no data" + (f" ({note})" if note else ""))
    return Input(path, io.BytesIO(data), data[:SNIFF_BYTES], len(data), note)


def _read_bounded(path: Path, limits: InputLimits) -> tuple[bytes, str | None]:
    """All of a non-regular input up to the bounds, and why reading stopped early (or None)."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO without writer: no blocking open
    try:
        poller = select.poll()
        poller.register(fd, select.POLLIN)
        parts: list[bytes] = []
        size = 0
        cap = limits.max_stream_bytes
        while True:
            if not poller.poll(int(limits.stall_timeout_s * 1000)):
                return b"".join(parts), f"nothing more arrived within {limits.stall_timeout_s} s"
            try:
                # one byte past the bound tells whether the input goes on
                block = os.read(fd, min(_READ_BLOCK, cap - size) or 1)
            except BlockingIOError:
                continue
            if not block:
                return b"".join(parts), None
            if size == cap:
                return b"".join(parts), (f"reading stopped at {cap} bytes, the bound for a "
                                         "non-regular input")
            parts.append(block)
            size += len(block)
    finally:
        os.close(fd)
