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
    writer = can.BLFWriter(path, max_container_size=container_bytes)
    try:
        for msg in messages:
            writer.on_message_received(msg)
    finally:
        writer.stop()
