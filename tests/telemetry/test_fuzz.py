"""Fuzzing the decoders with damaged copies of the golden recordings.

Bit flips, truncation at random offsets, inserted bytes and swapped records, a few thousand cases
in all. Whatever the damage: no exception other than InputUnreadableError escapes, the decoder
returns, and no intact frame before the damage is lost (text formats: frames whose lines all lie
before the first damaged line; BLF: frames whose objects lie in containers before the damaged
one). MCAP is checked for the first two only (its own damage tests are test_mcap_damage.py).
"""

from __future__ import annotations

import random
import signal
import struct
from pathlib import Path

import pytest

from fixtures.regenerate import GOLDEN
from sdanc_ground.errors import InputUnreadableError
from sdanc_ground.telemetry.blf_reader import read_blf
from sdanc_ground.telemetry.blf_writer import write_blf
from sdanc_ground.telemetry.can_assembler import CanFrameAssembler
from sdanc_ground.telemetry.can_codec import default_codec
from sdanc_ground.telemetry.can_formats import can_messages
from sdanc_ground.telemetry.can_text import read_text
from sdanc_ground.telemetry.inputs import InputLimits
from sdanc_ground.telemetry.report import DecodeReport
from sdanc_ground.telemetry.stream import open_stream, write_stream

CASES = {"blf": 1000, "asc": 500, "log": 600, "csv": 600, "trc": 500, "mcap": 400}
N_FRAMES = 160  # a head of the golden run keeps each case small
WATCHDOG_S = 60  # a single decode of a few kB taking this long means it hangs


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The first N_FRAMES golden frames written in every format, with where each frame ends."""
    frames = open_stream(GOLDEN / "run.mcap").frames[:N_FRAMES]
    out = {}
    tmp = tmp_path_factory.mktemp("fuzz")
    for fmt in CASES:
        path = tmp / f"small.{fmt}"
        if fmt == "blf":  # small containers so that a file has several
            write_blf(can_messages(frames, default_codec()), path, container_bytes=2048)
        else:
            write_stream(frames, path, fmt)
        data = path.read_bytes()
        out[fmt] = (frames, data, _frame_ends(path, fmt, data))
    return out


def _frame_ends(path: Path, fmt: str, data: bytes) -> list[int] | None:
    """For each decoded frame, the file offset up to which its records reach."""
    if fmt == "mcap":
        return None
    ends: list[int] = []
    report = DecodeReport(str(path), fmt)
    if fmt == "blf":
        containers = _blf_containers(data)

    class Spy(CanFrameAssembler):
        def feed(self, frame_id, payload, where, t):
            before = len(self.frames)
            super().feed(frame_id, payload, where, t)
            if len(self.frames) > before:
                if fmt == "blf":
                    ends.append(containers[(where >> 32) - 1][1])
                else:
                    line = int(str(where).split()[-1])
                    ends.append(line_ends[line - 1])

    asm = Spy(default_codec(), report)
    if fmt == "blf":
        read_blf(path.read_bytes(), asm, report, InputLimits().max_chunk_bytes)
    else:
        line_ends, pos = [], 0
        for line in data.split(b"\n"):
            pos += len(line) + 1
            line_ends.append(pos)
        read_text(path.read_bytes(), fmt, asm, report)
    asm.finish()
    assert not report.issues
    return ends


def _blf_containers(data: bytes) -> list[tuple[int, int]]:
    """(start, end) file offsets of the top-level BLF objects."""
    out, pos = [], 144
    while pos + 16 <= len(data):
        size = struct.unpack_from("<L", data, pos + 8)[0]
        out.append((pos, pos + size))
        pos += size + size % 4
    return out


def _mutate(fmt: str, data: bytes, rng: random.Random) -> tuple[bytes, int]:
    """A damaged copy and the offset where the damage starts."""
    how = rng.choice(("flip", "truncate", "insert", "swap"))
    n = len(data)
    if how == "flip":
        out = bytearray(data)
        offsets = sorted(rng.randrange(n) for _ in range(rng.randint(1, 4)))
        for off in offsets:
            out[off] ^= 1 << rng.randrange(8)
        return bytes(out), offsets[0]
    if how == "truncate":
        off = rng.randrange(n)
        return data[:off], off
    if how == "insert":
        off = rng.randrange(n)
        junk = bytes(rng.randrange(256) for _ in range(rng.randint(1, 40)))
        return data[:off] + junk + data[off:], off
    # swap two records: lines of text formats, top-level objects of BLF, byte ranges of MCAP
    if fmt == "blf":
        objs = _blf_containers(data)
        if len(objs) < 2:
            return data, n
        i, j = sorted(rng.sample(range(len(objs)), 2))
        (a0, a1), (b0, b1) = objs[i], objs[j]
        a1 += (a1 - a0) % 4
        b1 += (b1 - b0) % 4
        return data[:a0] + data[b0:b1] + data[a1:b0] + data[a0:a1] + data[b1:], a0
    if fmt == "mcap":
        a, b = sorted(rng.sample(range(n - 64), 2))
        k = min(64, b - a)
        return data[:a] + data[b:b + k] + data[a + k:b] + data[a:a + k] + data[b + k:], a
    lines = data.split(b"\n")
    i, j = sorted(rng.sample(range(len(lines)), 2))
    lines[i], lines[j] = lines[j], lines[i]
    return b"\n".join(lines), sum(len(x) + 1 for x in lines[:i])


def _damage_start(fmt: str, data: bytes, off: int) -> int:
    """Text: the start of the line holding the first damaged byte. BLF: that byte itself."""
    if fmt == "blf":
        return off
    return data.rfind(b"\n", 0, off) + 1


def _on_alarm(signum, frame):  # pragma: no cover - only when a decoder hangs
    raise TimeoutError("decoder did not return")


@pytest.mark.parametrize("fmt", list(CASES))
def test_damage_never_escapes_and_keeps_the_intact_head(small, tmp_path, fmt) -> None:
    frames, data, ends = small[fmt]
    rng = random.Random(f"fuzz-{fmt}")
    path = tmp_path / f"damaged.{fmt}"
    old = signal.signal(signal.SIGALRM, _on_alarm)
    kept_total = 0
    try:
        for case in range(CASES[fmt]):
            damaged, off = _mutate(fmt, data, rng)
            path.write_bytes(damaged)
            signal.alarm(WATCHDOG_S)
            try:
                rec = open_stream(path)
                got = rec.frames
                assert rec.report.frames_kept == len(got)
            except InputUnreadableError as exc:
                assert "\n" not in str(exc)
                got = []
            finally:
                signal.alarm(0)
            kept_total += len(got)
            if ends is None:
                continue
            start = _damage_start(fmt, damaged, off)
            if fmt == "blf" and start < 144:
                continue  # the file header: its damage may misplace everything after it
            safe = 0
            while safe < len(ends) and ends[safe] <= start:
                safe += 1
            assert got[:safe] == frames[:safe], (
                f"case {case}: {fmt} damage at byte {off} lost intact frames "
                f"(kept {len(got)}, {safe} were before the damage)")
    finally:
        signal.signal(signal.SIGALRM, old)
    assert kept_total > 0
