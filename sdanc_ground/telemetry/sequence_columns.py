"""``check_sequence`` on decoded columns: the same issues, in the same order, with Python work only
where the stream is irregular.

The regular steps (an accelerometer sample one cycle and one count after the previous one; a
housekeeping, clock correlation or sun pulse later than every earlier one of its kind) are found
with numpy; every other frame goes through ``sequence``'s own rules, frame objects built for it
alone. The issues found for each frame are put back in stream order, as the frame-by-frame walk
reports them. Tests check both give equal reports on irregular streams.
"""

from __future__ import annotations

import bisect
from operator import itemgetter

import numpy as np

from .columns import FIELDS, FrameColumns
from .contract import wire
from .frames import AccSample, ClockCorrelation, Frame, Housekeeping, SunPulse
from .report import DecodeIssue, DecodeReport
from .sequence import DEFAULT_CYCLE_MS, _acc_step, _continues, _order

INFER_STEPS = 200
"""Accelerometer steps the control cycle is inferred from (as ``sequence.infer_cycle_ms``)."""


def infer_cycle_ms_columns(columns: FrameColumns) -> int:
    """``sequence.infer_cycle_ms`` of the frames of ``columns``: the most common SCLK step of the
    first ``INFER_STEPS`` one-count steps of the accelerometer samples (ties: the first seen)."""
    acc = columns.fields[AccSample.KIND]
    seq, sclk = acc["seq"], acc["sclk_ms"]
    dt = np.diff(sclk)
    ok = ((seq[1:] - seq[:-1]) % wire().seq_modulus == 1) & (dt > 0)
    steps = dt[ok][:INFER_STEPS]
    if not len(steps):
        return DEFAULT_CYCLE_MS
    values, first, counts = np.unique(steps, return_index=True, return_counts=True)
    top = counts == counts.max()
    return int(values[top][np.argmin(first[top])])


def check_sequence_columns(columns: FrameColumns, report: DecodeReport,
                           cycle_ms: int | None = None) -> None:
    """Add every sequence irregularity of the frames of ``columns`` to ``report`` (the rules and
    issues of ``sequence.check_sequence``)."""
    cycle = cycle_ms or infer_cycle_ms_columns(columns)
    found: list[tuple[int, list[DecodeIssue]]] = []
    _acc_issues(columns, cycle, found)
    for cls in (Housekeeping, ClockCorrelation, SunPulse):
        _clock_issues(columns, cls, found)
    found.sort(key=itemgetter(0))  # stable: the issues of one frame keep their order
    for _, issues in found:
        report.issues.extend(issues)


def _maker(columns: FrameColumns, cls: type):
    cols = [columns.fields[cls.KIND][name] for name in FIELDS[cls.KIND]]

    def make(k: int) -> Frame:
        return cls(*(col[k].item() for col in cols))

    return make


def _acc_issues(columns: FrameColumns, cycle: int,
                found: list[tuple[int, list[DecodeIssue]]]) -> None:
    acc = columns.fields[AccSample.KIND]
    seq, sclk = acc["seq"], acc["sclk_ms"]
    n = len(seq)
    if n < 2:
        return
    modulus = wire().seq_modulus
    regular = np.zeros(n, dtype=bool)
    regular[1:] = (np.diff(sclk) == cycle) & ((seq[1:] - seq[:-1]) % modulus == 1) & (seq[1:] != 0)
    irregular = np.flatnonzero(~regular).tolist()
    at = columns.positions(AccSample.KIND)
    make = _maker(columns, AccSample)
    prev_k = 0
    before_jump: AccSample | None = None  # the reference before the latest forward clock jump
    k = 1
    while k < n:
        if prev_k == k - 1 and regular[k]:
            j = bisect.bisect_left(irregular, k)
            if j == len(irregular):
                return
            prev_k, k = irregular[j] - 1, irregular[j]
            continue
        frame, prev = make(k), make(prev_k)
        if (frame.sclk_ms - prev.sclk_ms == cycle and (frame.seq - prev.seq) % modulus == 1
                and frame.seq):
            prev_k, k = k, k + 1
            continue
        scratch = DecodeReport("", "")
        where = f"frame {at[k]}"
        if (before_jump is not None and before_jump.sclk_ms < frame.sclk_ms < prev.sclk_ms
                and _continues(before_jump, frame, cycle)):
            scratch.add("clock_jump", where, f"SCLK back to {frame.sclk_ms} ms after a "
                        f"lone sample at {prev.sclk_ms} ms", 0, frame.sclk_ms)
            prev_k, before_jump = k, None
        elif not _order(frame, frame.sclk_ms, prev, prev.sclk_ms, where, scratch):
            before_jump = None if _acc_step(prev, frame, cycle, where, scratch) else prev
            prev_k = k
        if scratch.issues:
            found.append((int(at[k]), scratch.issues))
        k += 1


def _clock_issues(columns: FrameColumns, cls: type,
                  found: list[tuple[int, list[DecodeIssue]]]) -> None:
    """Frames at or before the newest of their kind (the newest: the running maximum clock)."""
    clock = columns.fields[cls.KIND]["edge_us" if cls is SunPulse else "sclk_ms"]
    if len(clock) < 2:
        return
    running = np.maximum.accumulate(clock)
    late = np.flatnonzero(clock[1:] <= running[:-1]) + 1
    if not len(late):
        return
    new_max = np.ones(len(clock), dtype=bool)
    new_max[1:] = clock[1:] > running[:-1]
    holder = np.maximum.accumulate(np.where(new_max, np.arange(len(clock)), 0))
    at = columns.positions(cls.KIND)
    make = _maker(columns, cls)
    for k in late.tolist():
        last = int(holder[k - 1])
        scratch = DecodeReport("", "")
        _order(make(k), int(clock[k]), make(last), int(clock[last]), f"frame {at[k]}", scratch)
        found.append((int(at[k]), scratch.issues))
