"""The BLF batch decode (``can_batch``) gives exactly what the message-by-message assembler gives:
the same columns, receive times and DecodeReport, on every fixture and on BLF logs damaged with
python-can (messages dropped, swapped, cut short, corrupted, unknown identifiers), whatever
falls on the containers' boundaries."""

from __future__ import annotations

import random
from pathlib import Path

import can
import numpy as np
import pytest

from sdanc_ground.telemetry import blf_reader
from sdanc_ground.telemetry.can_assembler import CanFrameAssembler
from sdanc_ground.telemetry.can_codec import default_codec
from sdanc_ground.telemetry.report import DecodeReport
from sdanc_ground.telemetry.stream import _can_columns

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"
BLFS = sorted(FIXTURES.glob("*/*.blf"))


def _decode(path: Path, batch: bool):
    report = DecodeReport(str(path), "blf")
    asm = CanFrameAssembler(default_codec(), report)
    with open(path, "rb") as f:
        columns = _can_columns(blf_reader.iter_blf(f, asm, report, 1 << 26, batch), asm)
    asm.finish()
    return columns, report


def _same(path: Path) -> None:
    (a, ra), (b, rb) = _decode(path, False), _decode(path, True)
    assert np.array_equal(a.kinds, b.kinds)
    for kind, cols in a.fields.items():
        for name, col in cols.items():
            assert col.dtype == b.fields[kind][name].dtype, (kind, name)
            assert np.array_equal(col, b.fields[kind][name]), (kind, name)
    assert np.array_equal(a.log_times_ns, b.log_times_ns)
    assert ra.issues == rb.issues


@pytest.mark.parametrize("path", BLFS, ids=[p.name for p in BLFS])
def test_fixtures_decode_the_same(path: Path) -> None:
    _same(path)


def _messages(path: Path) -> list[can.Message]:
    with can.BLFReader(str(path)) as reader:
        return list(reader)


@pytest.mark.parametrize("seed", range(6))
def test_damaged_logs_decode_the_same(tmp_path: Path, seed: int) -> None:
    rng = random.Random(seed)
    msgs = _messages(FIXTURES / "golden" / "run.blf") * 3
    out: list[can.Message] = []
    for m in msgs:
        r = rng.random()
        if r < 0.01:
            continue  # dropped: a multi-message frame left incomplete
        data = bytearray(m.data)
        if r < 0.015 and data:
            data = data[:-1]  # cut short
        elif r < 0.02 and data:
            data[rng.randrange(len(data))] ^= 0xFF  # corrupted (out of range or keys broken)
        arbitration_id = 0x555 if 0.02 <= r < 0.022 else m.arbitration_id  # not in the DBC
        out.append(can.Message(timestamp=m.timestamp, arbitration_id=arbitration_id,
                               data=bytes(data), is_extended_id=False))
        if 0.03 <= r < 0.035 and len(out) > 1:
            out[-1], out[-2] = out[-2], out[-1]  # reordered
    path = tmp_path / "damaged.blf"
    # small containers: frames straddle many container boundaries
    with can.BLFWriter(str(path), max_container_size=4096) as writer:
        for m in out:
            writer.on_message_received(m)
    _same(path)


def test_the_batch_path_is_taken() -> None:
    """Most of an undamaged log goes through the batch (else the equality proves little)."""
    report = DecodeReport("golden", "blf")
    asm = CanFrameAssembler(default_codec(), report)
    walker = blf_reader._BlfWalker(asm, report, 1 << 26)
    with open(FIXTURES / "golden" / "run.blf", "rb") as f:
        for _ in walker.walk(blf_reader._Source(f)):
            pass
    total = sum(len(p) for p in asm.take_columns())
    assert walker.batch.decoded > 0.8 * total, (walker.batch.decoded, total)
