"""Format-independent checks of a decoded frame stream: sequence gaps and wraps, duplicates,
out-of-order frames and clock jumps. They annotate the DecodeReport and never change the frames
(the ground replay decides what to do with a duplicate)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

from .contract import wire
from .frames import AccSample, ClockCorrelation, Frame, Housekeeping, SunPulse
from .report import DecodeReport

DEFAULT_CYCLE_MS = 50


def infer_cycle_ms(frames: Sequence[Frame]) -> int:
    """The control cycle, ms: the most common SCLK step between consecutive accelerometer
    samples whose sequence counter advanced by one (``DEFAULT_CYCLE_MS`` when there are none)."""
    steps: Counter[int] = Counter()
    modulus = wire().seq_modulus
    prev = None
    for frame in frames:
        if isinstance(frame, AccSample):
            if prev is not None and (frame.seq - prev.seq) % modulus == 1:
                dt = frame.sclk_ms - prev.sclk_ms
                if dt > 0:
                    steps[dt] += 1
            prev = frame
            if len(steps) and sum(steps.values()) >= 200:
                break
    return steps.most_common(1)[0][0] if steps else DEFAULT_CYCLE_MS


def check_sequence(frames: Sequence[Frame], report: DecodeReport,
                   cycle_ms: int | None = None) -> None:
    """Add every sequence irregularity of ``frames`` to ``report``.

    Accelerometer samples (every cycle, ``seq`` wrapping modulo ``wire().seq_modulus``): a
    counter step of n > 1 is a ``sequence_gap`` of n - 1 frames (the SCLK step disambiguates gaps
    longer than a counter period); a wrap (to a lower seq) is a ``sequence_wrap``; an SCLK step
    other than n cycles is a ``clock_jump``; an SCLK at or before the newest one seen is
    ``duplicate`` (same frame, or the same SCLK again) or ``out_of_order``. Housekeeping, sun
    pulses and clock correlations are
    checked for duplicates and order on their own clocks.
    """
    cycle = cycle_ms or infer_cycle_ms(frames)
    modulus = wire().seq_modulus
    prev_acc: AccSample | None = None
    before_jump: AccSample | None = None  # the reference before the latest forward clock jump
    newest: dict[type, tuple[int, Frame]] = {}
    clocked = (Housekeeping, ClockCorrelation)
    for i, frame in enumerate(frames):
        cls = type(frame)
        if cls is AccSample:
            if prev_acc is not None:
                # the common case, one cycle on: nothing to report
                if (frame.sclk_ms - prev_acc.sclk_ms == cycle
                        and (frame.seq - prev_acc.seq) % modulus == 1 and frame.seq):
                    prev_acc = frame
                    continue
                where = f"frame {i}"
                if (before_jump is not None and before_jump.sclk_ms < frame.sclk_ms
                        < prev_acc.sclk_ms and _continues(before_jump, frame, cycle)):
                    # the stream resumes from before the jump: the jumped-to sample was the
                    # odd one (already reported as a clock jump); carry on from here
                    report.add("clock_jump", where, f"SCLK back to {frame.sclk_ms} ms after a "
                               f"lone sample at {prev_acc.sclk_ms} ms", 0, frame.sclk_ms)
                    prev_acc, before_jump = frame, None
                    continue
                if _order(frame, frame.sclk_ms, prev_acc, prev_acc.sclk_ms, where, report):
                    continue
                if not _acc_step(prev_acc, frame, cycle, where, report):
                    before_jump = prev_acc
                else:
                    before_jump = None
            prev_acc = frame
        elif cls in clocked or cls is SunPulse:
            clock = frame.edge_us if cls is SunPulse else frame.sclk_ms
            last = newest.get(cls)
            if last is not None and clock <= last[0] and _order(
                    frame, clock, last[1], last[0], f"frame {i}", report):
                continue
            newest[cls] = (clock, frame)


def _order(frame: Frame, clock: int, last: Frame, last_clock: int, where: str,
           report: DecodeReport) -> bool:
    """Report a frame at or before the newest of its kind; True when it was one."""
    sclk = getattr(frame, "sclk_ms", None)
    if frame == last:
        report.add("duplicate", where, f"{frame.KIND} repeated", 0, sclk)
        return True
    if clock == last_clock:
        report.add("duplicate", where, f"{frame.KIND} with the same clock {clock} and different "
                   "content", 0, sclk)
        return True
    if clock < last_clock:
        report.add("out_of_order", where,
                   f"{frame.KIND} at {clock} after one at {last_clock}", 0, sclk)
        return True
    return False


def _continues(prev: AccSample, cur: AccSample, cycle: int) -> bool:
    """True when ``cur`` follows ``prev`` by whole cycles matching the sequence counter."""
    dt = cur.sclk_ms - prev.sclk_ms
    modulus = wire().seq_modulus
    return dt > 0 and dt % cycle == 0 and (dt // cycle) % modulus == (cur.seq - prev.seq) % modulus


def _acc_step(prev: AccSample, cur: AccSample, cycle: int, where: str,
              report: DecodeReport) -> bool:
    """Report the step from ``prev`` to ``cur``; False when it was a clock jump."""
    modulus = wire().seq_modulus
    dseq = (cur.seq - prev.seq) % modulus
    dt = cur.sclk_ms - prev.sclk_ms
    if cur.seq < prev.seq:
        report.add("sequence_wrap", where, f"seq {prev.seq} -> {cur.seq}", 0, cur.sclk_ms)
    n_cycles = dt // cycle if dt % cycle == 0 else None
    if n_cycles is not None and n_cycles % modulus == dseq and n_cycles >= 1:
        if n_cycles > 1:
            report.add("sequence_gap", where,
                       f"seq {prev.seq} -> {cur.seq}, SCLK {prev.sclk_ms} -> {cur.sclk_ms}: "
                       f"{n_cycles - 1} accelerometer samples missing", n_cycles - 1,
                       cur.sclk_ms)
        return True
    if dseq > 1:
        report.add("sequence_gap", where,
                   f"seq {prev.seq} -> {cur.seq}: {dseq - 1} accelerometer samples missing",
                   dseq - 1, cur.sclk_ms)
    elif dseq == 0:
        report.add("duplicate", where, f"seq {cur.seq} repeated with SCLK {cur.sclk_ms}",
                   0, cur.sclk_ms)
    report.add("clock_jump", where,
               f"SCLK stepped {dt} ms over {dseq} cycle(s) of {cycle} ms", 0, cur.sclk_ms)
    return False
