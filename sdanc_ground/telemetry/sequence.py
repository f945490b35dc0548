"""Format-independent checks of a decoded frame stream, on the pass timeline.

The accelerometer samples are placed by ``timeline.place_samples`` (SCLK and the sequence counter
together, widths and wraps from the wire contract), and every discontinuity it names becomes one
DecodeIssue: a gap is one ``sequence_gap`` with the samples missing, a clock step one
``clock_jump``, a counter jump with a continuous clock one ``sequence_jump`` (nothing lost), a
repaired or dropped value one ``corrupt_field``, a repeated sample one ``duplicate`` and a late one
``out_of_order``. The other frame kinds are checked for duplicates and order on the continuous
clock of the segment they arrived in (SCLK and sun-pulse edges unwrapped, clock steps removed),
so a clock step or the SCLK wrap makes none of them out of order. The checks annotate the
DecodeReport and never change the frames.
"""

from __future__ import annotations

from collections.abc import Sequence

from .contract import wire
from .frames import AccSample, Frame, SunPulse, frame_slot
from .report import DecodeReport
from .timeline import (
    DEFAULT_CYCLE_MS,
    Discontinuity,
    Placement,
    infer_cycle_ms,
    place_samples,
    unwrap_near,
)

ISSUE_OF = {
    "telemetry_gap": "sequence_gap",
    "clock_jump": "clock_jump",
    "sequence_jump": "sequence_jump",
    "corrupt_field": "corrupt_field",
    "duplicate": "duplicate",
    "out_of_order": "out_of_order",
}
"""DecodeReport issue kind of each timeline discontinuity."""


def check_sequence(frames: Sequence[Frame], report: DecodeReport,
                   cycle_ms: int | None = None) -> Placement | None:
    """Add one issue per discontinuity of ``frames`` to ``report``; returns the placement of the
    accelerometer samples (None with fewer than two). ``cycle_ms``: the control cycle, ms
    (inferred from the samples when None)."""
    contract = wire()
    acc_at = [i for i, f in enumerate(frames) if isinstance(f, AccSample)]
    acc = [frames[i] for i in acc_at]
    placement = None
    if len(acc) >= 2:
        cycle = cycle_ms or infer_cycle_ms(acc, contract.seq_modulus, DEFAULT_CYCLE_MS)
        placement = place_samples(acc, cycle, contract.seq_modulus, contract.sclk_wrap_ms)
        for ev in placement.events:
            _add(report, ev, f"frame {acc_at[ev.frame]}")
    _check_others(frames, placement, report, contract.sclk_wrap_ms)
    return placement


def _add(report: DecodeReport, ev: Discontinuity, where: str) -> None:
    lost = ev.cycles_missing if ev.kind == "telemetry_gap" else 0
    report.add(ISSUE_OF[ev.kind], where, ev.detail, lost, ev.sclk_ms)


def _check_others(frames: Sequence[Frame], placement: Placement | None, report: DecodeReport,
                  sclk_modulus: int) -> None:
    """Duplicates and order of the frames other than accelerometer samples, per kind, on the
    continuous clock in force when each arrived (ms; sun-pulse edges in us)."""
    seen: dict[type, set[tuple[int, int]]] = {}
    newest: dict[type, int] = {}
    last_raw: dict[type, int] = {}
    first: dict[tuple[type, tuple[int, int]], Frame] = {}
    n_acc = 0
    for i, frame in enumerate(frames):
        cls = type(frame)
        if cls is AccSample:
            n_acc += 1
            continue
        scale = 1000 if cls is SunPulse else 1
        raw = frame.edge_us if cls is SunPulse else frame.sclk_ms
        ref, offset = last_raw.get(cls, raw), 0
        if placement is not None and n_acc:
            ref = int(placement.ref_after[n_acc - 1]) * scale
            offset = int(placement.offset_after[n_acc - 1]) * scale
        u = unwrap_near(raw, ref, sclk_modulus * scale)
        last_raw[cls] = u
        clock = u - offset
        kind_seen = seen.setdefault(cls, set())
        sclk = getattr(frame, "sclk_ms", None)
        slot = (clock, frame_slot(frame))
        if slot in kind_seen:
            same = first[cls, slot] == frame
            report.add("duplicate", f"frame {i}", f"{frame.KIND} repeated" if same else
                       f"{frame.KIND} with the same clock {raw} and different content", 0, sclk)
            continue
        kind_seen.add(slot)
        first[cls, slot] = frame
        if clock < newest.get(cls, clock):
            report.add("out_of_order", f"frame {i}",
                       f"{frame.KIND} at {raw} after one at a later clock", 0, sclk)
            continue
        newest[cls] = clock
