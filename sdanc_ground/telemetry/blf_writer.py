"""BLF writing: CAN messages -> a Vector Binary Logging Format file, with python-can's writer."""

from __future__ import annotations

from pathlib import Path

import can

BLF_CONTAINER_BYTES = 32 * 1024
"""Uncompressed size of the BLF containers written (python-can's default is 128 KiB): damage to
one container loses at most ~680 CAN messages, for a few percent of compression."""


def write_blf(messages: list[can.Message], path: Path,
              container_bytes: int = BLF_CONTAINER_BYTES) -> None:
    """Write ``messages`` (in order, with their timestamps) to ``path`` as BLF."""
    writer = BlfLogWriter(path, container_bytes)
    try:
        writer.write(messages)
    finally:
        writer.close()


class BlfLogWriter:
    """A BLF file written block by block (python-can's writer keeps the open container, the
    object count and the start/stop times across blocks): ``write(msgs)``, then ``close()``."""

    def __init__(self, path: Path, container_bytes: int = BLF_CONTAINER_BYTES) -> None:
        self.writer = can.BLFWriter(path, max_container_size=container_bytes)

    def write(self, messages: list[can.Message]) -> None:
        """Append ``messages`` (in order, with their timestamps)."""
        receive = self.writer.on_message_received
        for msg in messages:
            receive(msg)

    def close(self) -> None:
        """Flush the last container and write the header's counts and times."""
        self.writer.stop()

    abort = close
