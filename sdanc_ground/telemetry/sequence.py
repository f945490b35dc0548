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

import numpy as np

from .columns import FIELDS, KIND_CODE, FrameColumns
from .contract import wire
from .frames import SLOT_FIELD, AccSample, SunPulse
from .report import DecodeReport
from .timeline import (
    DEFAULT_CYCLE_MS,
    Discontinuity,
    Placement,
    TimelineSettings,
    infer_cycle_ms,
    place_samples,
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


def place(columns: FrameColumns, cycle_ms: int | None = None,
          settings: TimelineSettings | None = None) -> Placement | None:
    """The pass timeline of the accelerometer samples of ``columns`` (None with fewer than two).
    ``cycle_ms``: the control cycle, ms (inferred from the samples when None); ``settings``: the
    timeline's bounds (default ``TimelineSettings()``)."""
    contract = wire()
    acc = columns.fields[AccSample.KIND]
    if len(acc["seq"]) < 2:
        return None
    cycle = cycle_ms or infer_cycle_ms(acc["seq"], acc["sclk_ms"], contract.seq_modulus,
                                       DEFAULT_CYCLE_MS)
    return place_samples(acc, cycle, contract.seq_modulus, contract.sclk_wrap_ms, settings)


def check_sequence(columns: FrameColumns, report: DecodeReport,
                   cycle_ms: int | None = None) -> Placement | None:
    """Add one issue per discontinuity of the frames of ``columns`` to ``report``; returns the
    placement of the accelerometer samples (``place``)."""
    placement = place(columns, cycle_ms)
    if placement is not None:
        acc_at = columns.positions(AccSample.KIND)
        for ev in placement.events:
            _add(report, ev, f"frame {acc_at[ev.frame]}")
    found: list[tuple[int, str, str, int | None]] = []
    for kind in FIELDS:
        if kind != AccSample.KIND:
            found += _check_kind(columns, kind, placement, wire().sclk_wrap_ms)
    found.sort(key=lambda f: f[0])
    for i, issue, detail, sclk in found:
        report.add(issue, f"frame {i}", detail, 0, sclk)
    return placement


def _add(report: DecodeReport, ev: Discontinuity, where: str) -> None:
    lost = ev.cycles_missing if ev.kind == "telemetry_gap" else 0
    report.add(ISSUE_OF[ev.kind], where, ev.detail, lost, ev.sclk_ms)


def acc_before(columns: FrameColumns, kind: str) -> np.ndarray:
    """For every frame of ``kind`` (stream order): the accelerometer samples before it."""
    return np.cumsum(columns.kinds == KIND_CODE[AccSample.KIND])[columns.positions(kind)]


def _continuous_clock(columns: FrameColumns, kind: str, placement: Placement | None,
                      sclk_modulus: int) -> np.ndarray:
    """The clock of every frame of ``kind`` (stream order) on the continuous clock of the
    segment it arrived in (``Placement.continuous``; a sun pulse's edge in us); a frame before
    any sample is unwrapped near the one of its kind before it."""
    cols = columns.fields[kind]
    scale = 1000 if kind == SunPulse.KIND else 1
    raw = cols["edge_us" if kind == SunPulse.KIND else "sclk_ms"]
    modulus = sclk_modulus * scale
    before = acc_before(columns, kind)
    if placement is None:
        before = np.zeros_like(before)
    head = int(np.count_nonzero(before == 0))  # a prefix: the count never falls
    out = np.empty(len(raw), dtype=np.int64)
    if head:
        half = modulus // 2
        steps = (np.diff(raw[:head]) + half) % modulus - half
        out[:head] = raw[0] + np.concatenate(([0], np.cumsum(steps)))
    if head < len(raw):
        out[head:] = placement.continuous(raw[head:], before[head:], scale, sclk_modulus)
    return out


def _check_kind(columns: FrameColumns, kind: str, placement: Placement | None,
                sclk_modulus: int) -> list[tuple[int, str, str, int | None]]:
    """Duplicates (a clock seen before: the first kept) and frames older than the newest of
    their kind, on the continuous clock: (stream index, issue, detail, SCLK) of each."""
    cols = columns.fields[kind]
    if len(cols[FIELDS[kind][0]]) < 2:
        return []
    clock = _continuous_clock(columns, kind, placement, sclk_modulus)
    # a frame's place at its clock: its slot (``frames.SLOT_FIELD``: a snapshot's many words
    # share one clock), else the clock alone
    slot = cols.get(SLOT_FIELD.get(kind, ""))
    key = clock if slot is None else np.column_stack((clock, slot))
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True,
                                  axis=None if slot is None else 0)
    first_of = first[inverse.reshape(-1)]
    order = np.arange(len(clock))
    dup = first_of != order
    newest = np.maximum.accumulate(clock)
    late = np.zeros(len(clock), dtype=bool)
    late[1:] = ~dup[1:] & (clock[1:] < newest[:-1])
    flagged = np.flatnonzero(dup | late)
    if not len(flagged):
        return []
    at = columns.positions(kind)
    raw = cols["edge_us" if kind == SunPulse.KIND else "sclk_ms"]
    sclk = cols.get("sclk_ms")
    out = []
    for k in flagged.tolist():
        value = None if sclk is None else int(sclk[k])
        if dup[k]:
            a = int(first_of[k])
            same = all(col[a] == col[k] for col in cols.values())
            detail = (f"{kind} repeated" if same else
                      f"{kind} with the same clock {int(raw[k])} and different content")
            out.append((int(at[k]), "duplicate", detail, value))
        else:
            out.append((int(at[k]), "out_of_order",
                        f"{kind} at {int(raw[k])} after one at a later clock", value))
    return out
