"""Bounded decompression of one MCAP chunk or BLF container: never more than a cap of output.

A hostile chunk may declare a small size and inflate to gigabytes (a zstd frame whose header lies
or says nothing, an lz4 frame, a zlib stream): every method here is streamed and stops at
``limit`` bytes, so the caller sees an output longer than the size it expected and skips the
chunk, without ever holding more than ``limit`` bytes.
"""

from __future__ import annotations

import zlib

import lz4.frame
import zstandard

_ZSTD_BLOCK = 1 << 17
"""Bytes zstd reads and writes per step (the output grows by at most this past ``limit``)."""


class InflateError(ValueError):
    """Compressed data that does not decode (bad bytes, unknown method)."""


def inflate(method: str, data: bytes | memoryview, limit: int) -> bytes:
    """At most ``limit`` bytes of ``data`` decompressed with ``method``.

    method: MCAP's "zstd", "lz4" or "" (none), or "zlib" (BLF containers). A stream cut short
    gives the prefix it decodes to. Raises InflateError for bytes the method cannot decode.
    """
    if method == "":
        return bytes(data[:limit])
    if method == "zstd":
        parts: list[bytes] = []
        size = 0
        try:
            reader = zstandard.ZstdDecompressor().read_to_iter(
                data, read_size=_ZSTD_BLOCK, write_size=_ZSTD_BLOCK)
            for part in reader:
                parts.append(part)
                size += len(part)
                if size >= limit:
                    break
        except zstandard.ZstdError as exc:
            if not parts:
                raise InflateError(str(exc)) from None
        return b"".join(parts)[:limit]
    if method == "lz4":
        try:
            return lz4.frame.LZ4FrameDecompressor().decompress(bytes(data), max_length=limit)
        except RuntimeError as exc:  # what python-lz4 raises for a bad frame
            raise InflateError(str(exc)) from None
    if method == "zlib":
        try:
            return zlib.decompressobj().decompress(data, limit)
        except zlib.error as exc:
            raise InflateError(str(exc)) from None
    raise InflateError(f"unknown compression {method!r}")
