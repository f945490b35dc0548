"""The corpus is what it claims: the mcap library reads the valid variants whole, the poisoned
files carry exactly one bad message, and the bombs inflate as declared (checked a prefix at a
time, never whole)."""

from __future__ import annotations

import io
import struct
import zlib

import pytest
import zstandard
from mcap.reader import NonSeekingReader

from fixtures.regenerate import GOLDEN

from . import mcap_build as mb
from .corpus import BOMB_BYTES, GOLDEN_FRAMES, SMALL_BOMB_BYTES, blf_with_bomb
from .test_hostile import _ROOT, CASES

CORPUS = _ROOT / "corpus"
LIBRARY_SKIPS_CHUNK_PADDING = {"raw_padded_records"}
"""mcap's Python reader skips trailing fields of top-level records but not of records inside a
chunk (``breakup_chunk`` reads the known fields and moves on): our reader must do better."""


def _library_messages(path) -> list[bytes]:
    """The library's linear reader: its seeking one needs schemas in the summary."""
    with open(path, "rb") as f:
        return [m.data for _, _, m in NonSeekingReader(f).iter_messages()]


def test_golden_frame_count() -> None:
    assert len(_library_messages(GOLDEN / "run.mcap")) == GOLDEN_FRAMES


@pytest.mark.parametrize("name", [n for n in CASES if n.startswith("mcap_")])
def test_valid_variants_hold_every_message(name: str) -> None:
    path = CORPUS / (name.replace("mcap_writer_", "writer_").replace("mcap_", "raw_") + ".mcap")
    if path.stem in LIBRARY_SKIPS_CHUNK_PADDING:
        data = path.read_bytes()
        ops = [op for op, _ in mb.records(data, len(mb.MAGIC))]
        assert mb.OP_CHUNK in ops and data.count(mb.PADDING) > 3
        return
    assert _library_messages(path) == _library_messages(GOLDEN / "run.mcap")


@pytest.mark.parametrize("name", [n for n in CASES if n.startswith("value_")])
def test_poisoned_files_differ_in_one_message(name: str) -> None:
    got, want = _library_messages(CORPUS / f"{name}.mcap"), _library_messages(GOLDEN / "run.mcap")
    assert len(got) == len(want) and sum(a != b for a, b in zip(got, want, strict=True)) == 1


@pytest.mark.parametrize("declare", [BOMB_BYTES, 4096, None])
def test_zstd_bomb_inflates_past_its_size(declare) -> None:
    frame = mb.zstd_rle_bomb(BOMB_BYTES, declare)
    assert len(frame) < 200_000
    params = zstandard.get_frame_parameters(frame)
    unknown = zstandard.CONTENTSIZE_UNKNOWN
    assert params.content_size == (declare if declare is not None else unknown)
    reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(frame))
    if declare is not None and declare < BOMB_BYTES:
        with pytest.raises(zstandard.ZstdError):  # libzstd refuses a frame past its stated size
            for _ in range(64):
                reader.read(1 << 20)
        return
    for _ in range(64):
        block = reader.read(1 << 20)
        assert len(block) == 1 << 20 and not any(block)


def test_blf_bomb_container_inflates_to_its_size() -> None:
    data = blf_with_bomb(GOLDEN / "run.blf", SMALL_BOMB_BYTES, 4096)
    (hsize,) = struct.unpack_from("<I", data, 4)
    sig, _, _, osize, otype = struct.unpack_from("<4sHHII", data, hsize)
    method, declared = struct.unpack_from("<H6xL4x", data, hsize + 16)
    assert (sig, otype, method, declared) == (b"LOBJ", 10, 2, 4096)
    z, total = zlib.decompressobj(), 0
    payload = data[hsize + 32:hsize + osize]
    for start in range(0, len(payload), 1 << 16):
        total += len(z.decompress(payload[start:start + (1 << 16)], 1 << 24))
        while z.unconsumed_tail:
            total += len(z.decompress(z.unconsumed_tail, 1 << 24))
    assert total == SMALL_BOMB_BYTES
    assert data[hsize + osize + osize % 4:] == (GOLDEN / "run.blf").read_bytes()[hsize:]
