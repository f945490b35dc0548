"""The pass timeline: every accelerometer sample placed on one control-cycle index.

The onboard SDANC ran once per accelerometer sample, and each sample carries two clocks: the
spacecraft clock ``sclk_ms`` (wraps at the contract's ``sclk_wrap_ms``) and the wrapping sequence
counter ``seq`` (modulo ``seq_modulus``). ``place_samples`` reads the two together, in arrival
order, and names every discontinuity once:

* both advance by the same number of cycles n > 1: a **telemetry_gap** of n - 1 cycles;
* the clock steps (forward or back) while the counter continues: a **clock_jump** at the step,
  the step size in evidence; the index follows the counter;
* the counter jumps while the clock continues: a **sequence_jump**, nothing lost;
* one sample disagrees with both neighbours, which agree with each other: a **corrupt_field**
  (its SCLK or seq repaired from the neighbours and kept, or dropped when both are wrong);
* the same sample again: a **duplicate** (dropped); an older sample arriving late into an empty
  slot: **out_of_order** (kept in its slot).

Memory and time are bounded by the number of samples: a gap is filled only within a budget of
cycles (``TimelineSettings``); a longer one is a break of the grid (the clock offset absorbs the
rest), never an allocation sized by an SCLK value. The samples come as columns (``seq``,
``sclk_ms`` and the payload fields, arrival order): a run of regular steps (both clocks advance by
one cycle) is placed in one numpy step, and only the samples that break the pattern go through
the rules one by one, so the cost is a few array passes plus the irregular samples.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

DEFAULT_CYCLE_MS = 50
"""The control cycle when the recording has no two consecutive samples to measure it, ms."""

DISCONTINUITY_KINDS = (
    "telemetry_gap", "clock_jump", "sequence_jump", "corrupt_field", "duplicate", "out_of_order",
)


@dataclass(frozen=True)
class TimelineSettings:
    """Bounds of the timeline.

    max_gap_s: the longest gap filled with interpolated cycles, s (one hour: longer is a break,
    so a flipped SCLK bit that happens to fit the counter cannot size the grid).
    fill_cycles_per_sample: the filled cycles of a pass are at most this many per sample kept
    plus one ``max_gap_s`` (bounds memory by the number of frames).
    lookahead_cycles: a sample that breaks the pattern is an isolated corrupt value when the next
    one continues from the sample before it within this many cycles.
    """

    max_gap_s: float = 3600.0
    fill_cycles_per_sample: int = 4
    lookahead_cycles: int = 4


@dataclass(frozen=True)
class Discontinuity:
    """One named discontinuity of the pass timeline.

    kind: one of ``DISCONTINUITY_KINDS``; cycle: the grid index where it shows (the first cycle
    after it); sclk_ms: the telemetered (unwrapped) SCLK there; cycles_missing: cycles with no
    sample because of it; clock_step_ms: the step of the clock beyond the cycles the counter
    accounts for, ms; seq_step: the counter's step; frame: the arrival index of the sample that
    showed it; detail: for people; field: for a corrupt_field, the one repaired (``sclk_ms``,
    ``seq``) or ``both`` (the sample dropped), else empty.
    """

    kind: str
    cycle: int
    sclk_ms: int
    cycles_missing: int
    clock_step_ms: int
    seq_step: int
    frame: int
    detail: str
    field: str = ""


@dataclass(frozen=True)
class Placement:
    """The samples on the cycle grid.

    cycle_ms: the control cycle; n_cycles: grid length; index: (m,) grid index of each kept
    sample, ascending; arrival: (m,) the input position of each (its payload is the input's at
    that position; only ``seq`` / ``sclk_ms`` are ever repaired); sclk_ms: (m,) their unwrapped
    telemetered SCLK (repaired where a corrupt field was); clock0_ms: the continuous clock of
    cycle 0 (cycle k is at clock0_ms + k * cycle_ms); ref_after / offset_after: (len(input),)
    after each input sample, the unwrapped SCLK of the latest in-order sample and the clock
    offset (telemetered - continuous, ms) then in force: the other frame kinds that arrive after
    it are on that clock; events: the discontinuities, in grid order.
    """

    cycle_ms: int
    n_cycles: int
    index: np.ndarray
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

    def continuous(self, raw: np.ndarray, acc_before: np.ndarray, scale: int,
                   sclk_modulus: int) -> np.ndarray:
        """The continuous clock of other frames' clocks ``raw`` (int64; ``scale`` ticks a ms: 1
        for SCLK ms, 1000 for sun-pulse us) read after ``acc_before`` input samples each: unwrapped
        near the latest in-order sample then, less the clock offset then in force (a frame before
        the first sample: on the first sample's clock)."""
        j = np.maximum(acc_before - 1, 0)
        return (unwrap_near_array(raw, self.ref_after[j] * scale, sclk_modulus * scale)
                - self.offset_after[j] * scale)

    def offsets(self) -> np.ndarray:
        """(n_cycles,) clock offset of every cycle, ms (a filled cycle takes the one before)."""
        off = self.sclk_ms - (self.clock0_ms + self.index * self.cycle_ms)
        pos = np.searchsorted(self.index, np.arange(self.n_cycles), side="right") - 1
        return off[np.maximum(pos, 0)]


def unwrap_near(raw: int, ref: int, modulus: int) -> int:
    """The value congruent to ``raw`` modulo ``modulus`` nearest to ``ref``."""
    half = modulus // 2
    return ref + (raw - ref + half) % modulus - half


def unwrap_near_array(raw: np.ndarray, ref: np.ndarray, modulus: int) -> np.ndarray:
    """``unwrap_near`` of int64 arrays, element by element."""
    half = modulus // 2
    return ref + (raw - ref + half) % modulus - half


def infer_cycle_ms(seq: np.ndarray, sclk_ms: np.ndarray, seq_modulus: int,
                   default_ms: int) -> int:
    """The most common SCLK step between consecutive samples (arrival order) whose counter
    advanced by one (ties: the step seen first); ``default_ms`` when there is none."""
    seq = np.asarray(seq, dtype=np.int64)
    dt = np.diff(np.asarray(sclk_ms, dtype=np.int64))
    steps = dt[((seq[1:] - seq[:-1]) % seq_modulus == 1) & (dt > 0)]
    if not len(steps):
        return default_ms
    values, first, counts = np.unique(steps, return_index=True, return_counts=True)
    top = counts == counts.max()
    return int(values[top][np.argmin(first[top])])


@dataclass
class _Last:
    """The latest in-order sample: its grid index, unwrapped SCLK and counter, and ``pos``: its
    input position when its raw clocks are the input's (not repaired), else -1."""

    k: int
    u: int
    seq: int
    pos: int


class _Slots:
    """Grid index -> input position of the kept samples: runs placed in one step (``run``, in
    ascending grid order) and single samples (``one``: grid index -> (position, unwrapped
    SCLK); a slot is filled once, in order or late)."""

    def __init__(self) -> None:
        self.run_k: list[int] = []
        self.run_pos: list[int] = []
        self.run_n: list[int] = []
        self.run_u: list[int] = []
        self.single: dict[int, tuple[int, int]] = {}

    def run(self, k: int, pos: int, n: int, u: int) -> None:
        self.run_k.append(k)
        self.run_pos.append(pos)
        self.run_n.append(n)
        self.run_u.append(u)

    def one(self, k: int, pos: int, u: int) -> None:
        self.single[k] = (pos, u)

    def get(self, k: int) -> int | None:
        """The input position in slot k, or None."""
        held = self.single.get(k)
        if held is not None:
            return held[0]
        r = bisect_right(self.run_k, k) - 1
        if r >= 0 and k < self.run_k[r] + self.run_n[r]:
            return self.run_pos[r] + k - self.run_k[r]
        return None

    def arrays(self, cycle_ms: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(grid index, input position, unwrapped SCLK) of every kept sample, by grid index."""
        n = np.asarray(self.run_n, dtype=np.int64)
        total = int(n.sum())
        rel = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(n) - n, n)
        one = np.array([(k, pos, u) for k, (pos, u) in self.single.items()],
                       dtype=np.int64).reshape(-1, 3)
        k = np.concatenate((np.repeat(np.asarray(self.run_k, dtype=np.int64), n) + rel,
                            one[:, 0]))
        pos = np.concatenate((np.repeat(np.asarray(self.run_pos, dtype=np.int64), n) + rel,
                              one[:, 1]))
        u = np.concatenate((np.repeat(np.asarray(self.run_u, dtype=np.int64), n)
                            + rel * cycle_ms, one[:, 2]))
        order = np.argsort(k, kind="stable")
        return k[order], pos[order], u[order]


def place_samples(acc: Mapping[str, np.ndarray], cycle_ms: int, seq_modulus: int,
                  sclk_modulus: int, settings: TimelineSettings | None = None) -> Placement:
    """Place the samples of ``acc`` (the accelerometer columns: ``seq``, ``sclk_ms`` and the
    payload, arrival order, at least one) on the cycle grid; see the module notes."""
    settings = settings or TimelineSettings()
    m = seq_modulus
    seqs = np.asarray(acc["seq"], dtype=np.int64)
    sclks = np.asarray(acc["sclk_ms"], dtype=np.int64)
    n_in = len(seqs)
    # regular[i]: sample i is one cycle after sample i - 1 on both clocks (the common case)
    regular = np.zeros(n_in, dtype=bool)
    regular[1:] = (((sclks[1:] - sclks[:-1]) % sclk_modulus == cycle_ms)
                   & ((seqs[1:] - seqs[:-1]) % m == 1))
    breaks = np.flatnonzero(~regular)
    seq_l, sclk_l = seqs.tolist(), sclks.tolist()
    max_gap = max(1, int(settings.max_gap_s * 1000 // cycle_ms))
    budget = max_gap + settings.fill_cycles_per_sample * n_in
    events: list[Discontinuity] = []
    slots = _Slots()
    ref_after = np.zeros(n_in, dtype=np.int64)
    off_after = np.zeros(n_in, dtype=np.int64)
    offset = 0  # telemetered - continuous clock of the current segment, ms
    u0 = sclk_l[0]
    last = _Last(0, u0, seq_l[0], 0)
    slots.one(0, 0, u0)
    ref_after[0] = u0

    def event(kind: str, k: int, u: int, missing: int, step: int, dq: int, i: int,
              detail: str, field: str = "") -> None:
        events.append(Discontinuity(kind, k, u, missing, step, dq, i, detail, field))

    repaired: dict[int, tuple[int, int]] = {}  # input position -> repaired (seq, sclk_ms)

    def same(a: int, b: int) -> bool:
        """Kept sample ``a`` (as repaired) has the content of input sample ``b``."""
        fix = repaired.get(a)
        return all((fix[0] if name == "seq" else fix[1]) == col[b]
                   if fix is not None and name in ("seq", "sclk_ms") else col[a] == col[b]
                   for name, col in acc.items())

    def follows(a_u: int, a_seq: int, b: int, limit: int) -> bool:
        """True when sample ``b`` follows (a_u, a_seq) by 1..limit cycles matching the
        counter."""
        u = unwrap_near(sclk_l[b], a_u, sclk_modulus)
        dt = u - a_u
        return (0 < dt <= limit * cycle_ms and dt % cycle_ms == 0
                and (dt // cycle_ms) % m == (seq_l[b] - a_seq) % m)

    def irregular(i: int) -> None:
        """The rules for sample i, which breaks the pattern of the latest in-order one."""
        nonlocal last, offset, budget
        s_seq = seq_l[i]
        u = unwrap_near(sclk_l[i], last.u, sclk_modulus)
        dt = u - last.u
        dq = (s_seq - last.seq) % m
        if dt == cycle_ms and dq == 1:
            last = _Last(last.k + 1, u, s_seq, i)
            slots.one(last.k, i, u)
            return
        # the same sample or an older one: its slot by the continuous clock
        if dt <= 0 and dt % cycle_ms == 0 and (-dt // cycle_ms) % m == (last.seq - s_seq) % m:
            k = last.k + dt // cycle_ms
            held = slots.get(k)
            if held is not None:
                event("duplicate", k, u, 0, 0, dq, i,
                      f"sample seq {s_seq} SCLK {u} ms again"
                      + ("" if same(held, i) else " with different content (first kept)"))
                return
            if k >= 0:
                slots.one(k, i, u)
                event("out_of_order", k, u, 0, 0, dq, i,
                      f"sample seq {s_seq} SCLK {u} ms arrived late; kept in its slot")
                return
        n = dt // cycle_ms if dt > 0 and dt % cycle_ms == 0 else 0
        if n > 1 and n % m == dq and n - 1 <= min(max_gap, budget):
            budget -= n - 1
            last = _Last(last.k + n, u, s_seq, i)
            slots.one(last.k, i, u)
            return  # a gap; named from the empty slots once every late sample is in
        nxt = i + 1 if i + 1 < n_in else None
        lim = settings.lookahead_cycles
        if nxt is not None and follows(last.u, last.seq, nxt, lim) and not follows(u, s_seq,
                                                                                   nxt, lim):
            k = last.k + 1
            if dq == 1:
                fixed = (s_seq, (last.u + cycle_ms) % sclk_modulus)
                event("corrupt_field", k, last.u + cycle_ms, 0, 0, dq, i,
                      f"sample seq {s_seq}: SCLK {sclk_l[i]} ms disagrees with both "
                      f"neighbours; repaired to {last.u + cycle_ms} ms", "sclk_ms")
            elif dt == cycle_ms:
                fixed = ((last.seq + 1) % m, sclk_l[i])
                event("corrupt_field", k, u, 0, 0, dq, i,
                      f"sample at SCLK {u} ms: seq {s_seq} disagrees with both neighbours; "
                      f"repaired to {(last.seq + 1) % m}", "seq")
            else:
                event("corrupt_field", k, last.u + cycle_ms, 0, 0, dq, i,
                      f"sample seq {s_seq} SCLK {sclk_l[i]} ms: both clocks disagree with "
                      "the neighbours; dropped", "both")
                return
            repaired[i] = fixed
            last = _Last(k, last.u + cycle_ms, fixed[0], -1)
            slots.one(k, i, last.u)
            return
        if nxt is None and not (dq == 1 or n == 1):
            event("corrupt_field", last.k + 1, u, 0, 0, dq, i,
                  f"last sample seq {s_seq} SCLK {u} ms fits neither clock; dropped", "both")
            return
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
                      f"sequence counter jumped {last.seq} -> {s_seq} while SCLK continued")
        else:
            # neither clock explains the step: a break of the grid; the counter's count of the
            # missing samples is the best evidence there is
            missing = n - 1 if n > 1 and n % m == dq else max(dq - 1, 0)
            step = dt - (missing + 1) * cycle_ms
            k = last.k + 1
            offset += dt - cycle_ms
            event("telemetry_gap", k, u, missing, step, dq, i,
                  f"SCLK {last.u} -> {u} ms and seq {last.seq} -> {s_seq} disagree: a break "
                  f"of the grid ({missing} samples missing by the counter)")
        last = _Last(k, u, s_seq, i)
        slots.one(k, i, u)

    i = 1
    while i < n_in:
        if regular[i] and last.pos == i - 1:
            # a run of regular samples up to the next irregular one: placed in one step
            j = int(breaks[np.searchsorted(breaks, i)]) if breaks[-1] > i else n_in
            run = j - i
            slots.run(last.k + 1, i, run, last.u + cycle_ms)
            ref_after[i:j] = last.u + cycle_ms * np.arange(1, run + 1, dtype=np.int64)
            off_after[i:j] = offset
            last = _Last(last.k + run, last.u + run * cycle_ms, seq_l[j - 1], j - 1)
            i = j
            continue
        irregular(i)
        ref_after[i], off_after[i] = last.u, offset
        i += 1
    index, arrival, sclk = slots.arrays(cycle_ms)
    n_cycles = int(index[-1]) + 1
    present = np.zeros(n_cycles, dtype=bool)
    present[index] = True
    events += _gaps(present, index, sclk, arrival, cycle_ms)
    events.sort(key=lambda e: (e.cycle, e.frame))
    return Placement(cycle_ms, n_cycles, index, arrival, sclk, u0, ref_after, off_after,
                     tuple(events))


def _gaps(present: np.ndarray, index: np.ndarray, sclk: np.ndarray, arrival: np.ndarray,
          cycle_ms: int) -> list[Discontinuity]:
    """A telemetry_gap per run of empty slots (after every late sample is in its slot), shown
    by the sample after it."""
    out = []
    empty = np.flatnonzero(~present)
    if not empty.size:
        return out
    starts = empty[np.concatenate(([True], np.diff(empty) > 1))]
    ends = empty[np.concatenate((np.diff(empty) > 1, [True]))] + 1
    pos = np.searchsorted(index, ends)
    for a, b, p in zip(starts.tolist(), ends.tolist(), pos.tolist(), strict=True):
        out.append(Discontinuity(
            "telemetry_gap", b, int(sclk[p]), b - a, 0, 0, int(arrival[p]),
            f"{b - a} control cycles missing ({(b - a) * cycle_ms} ms)"))
    return out
