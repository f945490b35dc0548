"""Reference: the pass timeline and sequence checks as first written, one frame object at a time.

The package's columnar ``timeline.place_samples`` and ``sequence.check_sequence`` must give the
same placements and issues on any stream (``test_timeline_reference.py``); this module is their
oracle, kept in the tests only: the original per-sample loop and per-frame checks, on the
package's own ``Discontinuity``, ``TimelineSettings`` and ``_gaps`` (the rules are documented in
``sdanc_ground/telemetry/timeline.py``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sdanc_ground.telemetry.contract import wire
from sdanc_ground.telemetry.frames import AccSample, Frame, SunPulse
from sdanc_ground.telemetry.report import DecodeReport
from sdanc_ground.telemetry.sequence import ISSUE_OF
from sdanc_ground.telemetry.timeline import (
    DEFAULT_CYCLE_MS,
    Discontinuity,
    TimelineSettings,
    _gaps,
    unwrap_near,
)


@dataclass(frozen=True)
class Placement:
    """The samples on the cycle grid.

    cycle_ms: the control cycle; n_cycles: grid length; index: (m,) grid index of each kept
    sample, ascending; samples: the kept samples (fields repaired where a corrupt field was);
    arrival: (m,) the input position of each; sclk_ms: (m,) their unwrapped telemetered SCLK;
    clock0_ms: the continuous clock of cycle 0
    (cycle k is at clock0_ms + k * cycle_ms); ref_after / offset_after: (len(input),) after each
    input sample, the unwrapped SCLK of the latest in-order sample and the clock offset
    (telemetered - continuous, ms) then in force: the other frame kinds that arrive after it
    are on that clock; events: the discontinuities, in grid order.
    """

    cycle_ms: int
    n_cycles: int
    index: np.ndarray
    samples: tuple[AccSample, ...]
    arrival: np.ndarray
    sclk_ms: np.ndarray
    clock0_ms: int
    ref_after: np.ndarray
    offset_after: np.ndarray
    events: tuple[Discontinuity, ...]

    @property
    def present(self) -> np.ndarray:
        """(n_cycles,) bool: the cycle has a kept sample."""
        out = np.zeros(self.n_cycles, dtype=bool)
        out[self.index] = True
        return out

    def offsets(self) -> np.ndarray:
        """(n_cycles,) clock offset of every cycle, ms (a filled cycle takes the one before)."""
        off = self.sclk_ms - (self.clock0_ms + self.index * self.cycle_ms)
        pos = np.searchsorted(self.index, np.arange(self.n_cycles), side="right") - 1
        return off[np.maximum(pos, 0)]


def infer_cycle_ms(samples: Sequence[AccSample], seq_modulus: int, default_ms: int) -> int:
    """The most common SCLK step between consecutive samples whose counter advanced by one."""
    steps: Counter[int] = Counter()
    for a, b in zip(samples, samples[1:], strict=False):
        if (b.seq - a.seq) % seq_modulus == 1 and b.sclk_ms > a.sclk_ms:
            steps[b.sclk_ms - a.sclk_ms] += 1
    return steps.most_common(1)[0][0] if steps else default_ms


@dataclass
class _Last:
    """The latest in-order sample: its grid index, unwrapped SCLK and counter."""

    k: int
    u: int
    seq: int


def place_samples(samples: Sequence[AccSample], cycle_ms: int, seq_modulus: int,
                  sclk_modulus: int, settings: TimelineSettings | None = None) -> Placement:
    """Place ``samples`` (in arrival order) on the cycle grid; see the module notes."""
    settings = settings or TimelineSettings()
    m = seq_modulus
    n_in = len(samples)
    max_gap = max(1, int(settings.max_gap_s * 1000 // cycle_ms))
    budget = max_gap + settings.fill_cycles_per_sample * n_in
    events: list[Discontinuity] = []
    slot: dict[int, int] = {}  # grid index -> position in kept
    kept: list[AccSample] = []
    kept_k: list[int] = []
    kept_u: list[int] = []
    kept_i: list[int] = []
    ref_after = np.zeros(n_in, dtype=np.int64)
    off_after = np.zeros(n_in, dtype=np.int64)
    offset = 0  # telemetered - continuous clock of the current segment, ms
    first = samples[0]
    u0 = first.sclk_ms
    last = _Last(0, u0, first.seq)
    slot[0] = 0
    kept.append(first)
    kept_k.append(0)
    kept_u.append(u0)
    kept_i.append(0)
    ref_after[0] = u0

    def event(kind: str, k: int, u: int, missing: int, step: int, dq: int, i: int,
              detail: str, field: str = "") -> None:
        events.append(Discontinuity(kind, k, u, missing, step, dq, i, detail, field))

    def put(k: int, u: int, sample: AccSample) -> None:
        slot[k] = len(kept)
        kept.append(sample)
        kept_k.append(k)
        kept_u.append(u)
        kept_i.append(i)

    def follows(a_u: int, a_seq: int, b: AccSample, limit: int) -> bool:
        """True when ``b`` follows (a_u, a_seq) by 1..limit cycles matching the counter."""
        u = unwrap_near(b.sclk_ms, a_u, sclk_modulus)
        dt = u - a_u
        return (0 < dt <= limit * cycle_ms and dt % cycle_ms == 0
                and (dt // cycle_ms) % m == (b.seq - a_seq) % m)

    for i in range(1, n_in):
        ref_after[i - 1], off_after[i - 1] = last.u, offset
        s = samples[i]
        u = unwrap_near(s.sclk_ms, last.u, sclk_modulus)
        dt = u - last.u
        dq = (s.seq - last.seq) % m
        if dt == cycle_ms and dq == 1:
            last = _Last(last.k + 1, u, s.seq)
            put(last.k, u, s)
            continue
        # the same sample or an older one: its slot by the continuous clock
        if dt <= 0 and dt % cycle_ms == 0 and (-dt // cycle_ms) % m == (last.seq - s.seq) % m:
            k = last.k + dt // cycle_ms
            if k in slot:
                same = kept[slot[k]] == s
                event("duplicate", k, u, 0, 0, dq, i,
                      f"sample seq {s.seq} SCLK {u} ms again"
                      + ("" if same else " with different content (first kept)"))
                continue
            if k >= 0:
                put(k, u, s)
                event("out_of_order", k, u, 0, 0, dq, i,
                      f"sample seq {s.seq} SCLK {u} ms arrived late; kept in its slot")
                continue
        n = dt // cycle_ms if dt > 0 and dt % cycle_ms == 0 else 0
        if n > 1 and n % m == dq and n - 1 <= min(max_gap, budget):
            budget -= n - 1
            last = _Last(last.k + n, u, s.seq)
            put(last.k, u, s)
            continue  # a gap; named from the empty slots once every late sample is in
        nxt = samples[i + 1] if i + 1 < n_in else None
        lim = settings.lookahead_cycles
        if nxt is not None and follows(last.u, last.seq, nxt, lim) and not follows(u, s.seq,
                                                                                   nxt, lim):
            k = last.k + 1
            if dq == 1:
                fixed = _replace_sclk(s, (last.u + cycle_ms) % sclk_modulus)
                event("corrupt_field", k, last.u + cycle_ms, 0, 0, dq, i,
                      f"sample seq {s.seq}: SCLK {s.sclk_ms} ms disagrees with both "
                      f"neighbours; repaired to {last.u + cycle_ms} ms", "sclk_ms")
            elif dt == cycle_ms:
                fixed = _replace_seq(s, (last.seq + 1) % m)
                event("corrupt_field", k, u, 0, 0, dq, i,
                      f"sample at SCLK {u} ms: seq {s.seq} disagrees with both neighbours; "
                      f"repaired to {(last.seq + 1) % m}", "seq")
            else:
                event("corrupt_field", k, last.u + cycle_ms, 0, 0, dq, i,
                      f"sample seq {s.seq} SCLK {s.sclk_ms} ms: both clocks disagree with "
                      "the neighbours; dropped", "both")
                continue
            last = _Last(k, last.u + cycle_ms, fixed.seq)
            put(k, last.u, fixed)
            continue
        if nxt is None and not (dq == 1 or n == 1):
            event("corrupt_field", last.k + 1, u, 0, 0, dq, i,
                  f"last sample seq {s.seq} SCLK {u} ms fits neither clock; dropped", "both")
            continue
        if dq == 1:
            step = dt - cycle_ms
            k = last.k + 1
            offset += step
            event("clock_jump", k, u, 0, step, dq, i,
                  f"SCLK stepped {step:+d} ms while the sequence counter continued")
        elif n >= 1 and n - 1 <= budget:
            k = last.k + n
            budget -= n - 1
            if n == 1:
                event("sequence_jump", k, u, 0, 0, dq, i,
                      f"sequence counter jumped {last.seq} -> {s.seq} while SCLK continued")
        else:
            # neither clock explains the step: a break of the grid; the counter's count of the
            # missing samples is the best evidence there is
            missing = n - 1 if n > 1 and n % m == dq else max(dq - 1, 0)
            step = dt - (missing + 1) * cycle_ms
            k = last.k + 1
            offset += dt - cycle_ms
            event("telemetry_gap", k, u, missing, step, dq, i,
                  f"SCLK {last.u} -> {u} ms and seq {last.seq} -> {s.seq} disagree: a break "
                  f"of the grid ({missing} samples missing by the counter)")
        last = _Last(k, u, s.seq)
        put(k, u, s)
    ref_after[n_in - 1], off_after[n_in - 1] = last.u, offset
    n_cycles = max(kept_k) + 1
    order = np.argsort(np.asarray(kept_k), kind="stable")
    index = np.asarray(kept_k, dtype=np.int64)[order]
    sclk = np.asarray(kept_u, dtype=np.int64)[order]
    present = np.zeros(n_cycles, dtype=bool)
    present[index] = True
    arrival = np.asarray(kept_i, dtype=np.int64)[order]
    events += _gaps(present, index, sclk, arrival, cycle_ms)
    events.sort(key=lambda e: (e.cycle, e.frame))
    return Placement(cycle_ms, n_cycles, index, tuple(kept[j] for j in order), arrival, sclk,
                     u0, ref_after, off_after, tuple(events))


def _replace_sclk(s: AccSample, sclk_ms: int) -> AccSample:
    return AccSample(s.seq, sclk_ms, s.acc1, s.acc2, s.healthy1, s.healthy2)


def _replace_seq(s: AccSample, seq: int) -> AccSample:
    return AccSample(seq, s.sclk_ms, s.acc1, s.acc2, s.healthy1, s.healthy2)


# -- the sequence checks (sequence.py as first written) --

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
    seen: dict[type, set[int]] = {}
    newest: dict[type, int] = {}
    last_raw: dict[type, int] = {}
    first: dict[tuple[type, int], Frame] = {}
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
        if clock in kind_seen:
            same = first[cls, clock] == frame
            report.add("duplicate", f"frame {i}", f"{frame.KIND} repeated" if same else
                       f"{frame.KIND} with the same clock {raw} and different content", 0, sclk)
            continue
        kind_seen.add(clock)
        first[cls, clock] = frame
        if clock < newest.get(cls, clock):
            report.add("out_of_order", f"frame {i}",
                       f"{frame.KIND} at {raw} after one at a later clock", 0, sclk)
            continue
        newest[cls] = clock
