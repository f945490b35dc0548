"""Decoded frames to control cycles: the adapter between telemetry and the SDANC rerun.

The onboard SDANC ran once per accelerometer sample. ``assemble`` rebuilds that cycle grid from
the decoded frames: one row per control cycle with the accelerometer counts, the sun pulses that
cycle consumed (the same integer rule as onboard, ``pulse_due``), the telemetered housekeeping and
the onboard commands. Samples are placed by the pass timeline (``telemetry.timeline``: SCLK and the
sequence counter together). Cycles missing from the recording (a telemetry gap) are filled so
that the rerun can keep stepping: their counts are interpolated between the neighbouring samples
and the row is flagged ``filled``; everything computed on a filled cycle is treated as unverified.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields

import numpy as np

from ..errors import InputUnreadableError
from ..sdanc.controller import MODE_SPIN_ON
from ..sdanc.interfaces import CycleInput, SunPulseEdge
from ..telemetry.columns import FrameColumns
from ..telemetry.contract import wire
from ..telemetry.sequence import acc_before, place
from ..telemetry.state_words import reassemble
from ..telemetry.timeline import Discontinuity, Placement, TimelineSettings
from .events import runs

INPUT_BLOCK = 4096
"""Cycles whose ``CycleInput`` are built at a time (bounds the objects alive in a rerun)."""


@dataclass(frozen=True)
class OnboardTrack:
    """The telemetered onboard housekeeping on the cycle grid, NaN where a cycle has none.

    spin_rate_hat: rad/s; alpha_z_hat: rad/s^2; omega_x_hat, omega_y_hat: rad/s;
    misalignment_hat: rad; deadband_mrad: mrad; mode: mode bits; zcd_count, sun_count: the
    wrapping onboard event counters (as telemetered).
    """

    spin_rate_hat: np.ndarray
    alpha_z_hat: np.ndarray
    omega_x_hat: np.ndarray
    omega_y_hat: np.ndarray
    misalignment_hat: np.ndarray
    deadband_mrad: np.ndarray
    mode: np.ndarray
    zcd_count: np.ndarray
    sun_count: np.ndarray


HK_FIELDS = tuple(f.name for f in fields(OnboardTrack))


@dataclass(frozen=True)
class PassCycles:
    """A pass on its control-cycle grid (n cycles).

    sclk_ms: (n,) int64 cycle clocks as telemetered (unwrapped, clock steps included);
    clock_ms: (n,) the continuous clock (steps removed), ms, which the rerun runs on;
    t: (n,) s since the first cycle on the continuous clock; cycle_ms: the cycle.
    acc_raw: (n, 2) int64 wrapping counts; healthy: (n, 2) bool; filled: (n,) bool, True where
    the cycle was missing from the recording and its counts were interpolated.
    pulses: (n,) tuples of the SunPulseEdge each cycle consumed; sun_edges_us: every pulse.
    onboard: the telemetered housekeeping per cycle (NaN where absent).
    axial_thruster / axial_on_ms: (n,) onboard axial commands (0 where none).
    spin_on: (n,) onboard spin-thruster state; utc0_ns: UTC of the first cycle or None.
    sun_edges_us are on the continuous clock. events: the discontinuities of the timeline.
    snapshots: (cycle, doubles) of every complete onboard SDANC snapshot (schema 1.1.0), by
    cycle; snapshots_incomplete: the snapshots with a word missing or in conflict (not used);
    snapshot_send_cycles: the cycles a snapshot's words took to arrive (they follow its cycle).
    """

    sclk_ms: np.ndarray
    clock_ms: np.ndarray
    t: np.ndarray
    cycle_ms: int
    acc_raw: np.ndarray
    healthy: np.ndarray
    filled: np.ndarray
    pulses: tuple[tuple[SunPulseEdge, ...], ...]
    sun_edges_us: np.ndarray
    sun_widths_us: np.ndarray
    onboard: OnboardTrack
    axial_thruster: np.ndarray
    axial_on_ms: np.ndarray
    spin_on: np.ndarray
    utc0_ns: int | None
    events: tuple[Discontinuity, ...] = ()
    snapshots: tuple[tuple[int, tuple[float, ...]], ...] = ()
    snapshots_incomplete: int = 0
    snapshot_send_cycles: int = 0

    @property
    def n(self) -> int:
        return len(self.sclk_ms)

    def axial_impulse(self, torque_nm: float) -> np.ndarray:
        """The commanded axial impulse of each cycle about body y, N*m*s (signed)."""
        return self.axial_thruster * (self.axial_on_ms / 1000.0) * torque_nm

    def inputs(self, block: int = INPUT_BLOCK, start: int = 0,
               stop: int | None = None) -> Iterator[CycleInput]:
        """The CycleInput of cycles ``start`` to ``stop`` (excluded; None: the last), as the
        onboard SDANC saw them, built ``block`` cycles at a time while iterated (never all
        held)."""
        stop = self.n if stop is None else stop
        for lo in range(start, stop, block):
            hi = min(lo + block, stop)
            raw = self.acc_raw[lo:hi].tolist()
            ok = self.healthy[lo:hi].tolist()
            for s, r, h, p in zip(self.clock_ms[lo:hi].tolist(), raw, ok, self.pulses[lo:hi],
                                  strict=True):
                yield CycleInput(s, (r[0], r[1]), (h[0], h[1]), p)




def _unwrap(raw: np.ndarray, bits: int) -> np.ndarray:
    """Unwrap a wrapping counter (int array) into a continuous count."""
    period = 1 << bits
    d = np.diff(raw.astype(np.int64))
    d = (d + period // 2) % period - period // 2
    return np.concatenate(([int(raw[0])], int(raw[0]) + np.cumsum(d)))


def _first_per(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct values of ``key`` (ascending) and the position of the first of each."""
    values, first = np.unique(key, return_index=True)
    return values, first


def assemble(columns: FrameColumns, counter_bits: int, source: str = "input",
             settings: TimelineSettings | None = None,
             placement: Placement | None = None) -> PassCycles:
    """Rebuild the control-cycle grid from decoded frames (columns, arrival order) on the pass
    timeline (``timeline.place_samples``; ``placement`` when the decode stage has it): every
    frame kind is put on the continuous clock of the segment it arrived in; duplicates keep
    the first to arrive."""
    acc = columns.fields["acc_sample"]
    if len(acc["seq"]) < 2:
        raise InputUnreadableError(
            f"{source}: fewer than two accelerometer samples decoded; nothing to replay"
        )
    sclk_modulus = wire().sclk_wrap_ms
    pl = placement if placement is not None and settings is None else place(columns,
                                                                            settings=settings)
    cycle_ms = pl.cycle_ms
    n = pl.n_cycles
    clock = pl.clock0_ms + np.arange(n, dtype=np.int64) * cycle_ms
    sclk = clock + pl.offsets()

    def cont(kind: str, name: str = "sclk_ms", scale: int = 1) -> np.ndarray:
        return pl.continuous(columns.fields[kind][name], acc_before(columns, kind), scale,
                             sclk_modulus)

    def cycle_of(kind: str) -> tuple[np.ndarray, np.ndarray]:
        """(cycle, position among the kind's frames) of the first frame of ``kind`` on each
        cycle of the grid (frames off the grid are dropped)."""
        k, r = np.divmod(cont(kind) - pl.clock0_ms, cycle_ms)
        on = np.flatnonzero((r == 0) & (k >= 0) & (k < n))
        rows, first = _first_per(k[on])
        return rows, on[first]

    idx = pl.index
    present = pl.present
    raw = np.zeros((n, 2), dtype=np.int64)
    period = 1 << counter_bits
    for col, name in enumerate(("acc1", "acc2")):
        values = acc[name][pl.arrival]
        filled_cont = np.interp(np.arange(n), idx, _unwrap(values, counter_bits))
        raw[:, col] = np.rint(filled_cont).astype(np.int64) % period
        raw[idx, col] = values
    # a filled cycle keeps the last known health (cycle 0 always has a sample)
    last_kept = np.searchsorted(idx, np.arange(n), side="right") - 1
    healthy = np.column_stack((acc["healthy1"][pl.arrival][last_kept],
                               acc["healthy2"][pl.arrival][last_kept]))

    sun = columns.fields["sun_pulse"]
    edges_all, first = _first_per(cont("sun_pulse", "edge_us", 1000))
    widths = sun["width_us"][first]
    due = _due_pulses(edges_all, widths, clock)

    hk_table = np.full((n, len(HK_FIELDS)), np.nan)
    rows, at = cycle_of("housekeeping")
    hk = columns.fields["housekeeping"]
    for col, name in enumerate(HK_FIELDS):
        hk_table[rows, col] = hk[name][at]
    onboard = OnboardTrack(*(hk_table[:, k].copy() for k in range(len(HK_FIELDS))))

    thruster = np.zeros(n, dtype=np.int64)
    on_ms = np.zeros(n, dtype=np.int64)
    rows, at = cycle_of("axial_command")
    thruster[rows] = columns.fields["axial_command"]["thruster"][at]
    on_ms[rows] = columns.fields["axial_command"]["on_ms"][at]
    spin_on = _spin_state(onboard.mode, present, clock,
                          *_first_per(cont("spin_thrusters")),
                          columns.fields["spin_thrusters"]["on"])

    words = columns.fields["sdanc_state"]
    k, r = np.divmod(cont("sdanc_state") - pl.clock0_ms, cycle_ms)
    k = np.where((r == 0) & (k >= 0) & (k < n), k, -1)
    snaps = reassemble(k, words["index"], words["word"])
    snapshots = tuple(sorted((c, v) for c, v in snaps.complete.items() if c >= 0))
    send_cycles = _send_cycles(columns, pl, k, [c for c, _ in snapshots])

    utc0 = None
    corr = columns.fields["clock_correlation"]
    if len(corr["sclk_ms"]):
        c = int(cont("clock_correlation")[0])
        utc0 = int(corr["utc_ns"][0]) + (int(clock[0]) - c) * 1_000_000
    return PassCycles(
        sclk_ms=sclk,
        clock_ms=clock,
        t=(clock - clock[0]) / 1000.0,
        cycle_ms=cycle_ms,
        acc_raw=raw,
        healthy=healthy,
        filled=~present,
        pulses=due,
        sun_edges_us=edges_all,
        sun_widths_us=widths,
        onboard=onboard,
        axial_thruster=thruster,
        axial_on_ms=on_ms,
        spin_on=spin_on,
        utc0_ns=utc0,
        events=pl.events,
        snapshots=snapshots,
        snapshots_incomplete=len(snaps.incomplete) + (-1 in snaps.complete),
        snapshot_send_cycles=send_cycles,
    )


def _send_cycles(columns: FrameColumns, pl: Placement, word_cycle: np.ndarray,
                 complete: list[int]) -> int:
    """The cycles the onboard took to send a snapshot: the most, over the complete snapshots,
    from a snapshot's own cycle (``word_cycle`` of each word) to the cycle of the latest
    accelerometer sample before its last word (0 without a complete snapshot)."""
    if not complete:
        return 0
    j = np.maximum(acc_before(columns, "sdanc_state") - 1, 0)
    arrived = (pl.ref_after[j] - pl.offset_after[j] - pl.clock0_ms) // pl.cycle_ms
    mine = np.isin(word_cycle, complete)
    order = np.argsort(word_cycle[mine], kind="stable")
    cyc, got = word_cycle[mine][order], arrived[mine][order]
    starts = np.flatnonzero(np.r_[True, cyc[1:] != cyc[:-1]])
    return int(np.max(np.maximum.reduceat(got, starts) - cyc[starts]))


def _due_pulses(edges_us: np.ndarray, widths_us: np.ndarray, clock_ms: np.ndarray
                ) -> tuple[tuple[SunPulseEdge, ...], ...]:
    """The pulses each cycle consumes, by ``interfaces.pulse_due`` over the pulses in edge
    order: a cycle takes the pulses whose trailing edge it has passed, stopping at the first
    that is not yet due, so the pulses taken by cycle s are those before the first whose
    running maximum of trailing edges lies after s."""
    stops = np.searchsorted(np.maximum.accumulate(edges_us + widths_us), clock_ms * 1000,
                            side="right") if len(edges_us) else np.zeros(len(clock_ms), int)
    due: list[tuple[SunPulseEdge, ...]] = [()] * len(clock_ms)
    starts = np.concatenate(([0], stops[:-1]))
    edges, widths = edges_us.tolist(), widths_us.tolist()
    for j in np.flatnonzero(stops > starts).tolist():
        due[j] = tuple(SunPulseEdge(edges[p], widths[p])
                       for p in range(int(starts[j]), int(stops[j])))
    return tuple(due)


def _spin_state(modes: np.ndarray, present: np.ndarray, clock_ms: np.ndarray,
                change_ms: np.ndarray, change_first: np.ndarray, change_on: np.ndarray
                ) -> np.ndarray:
    """The onboard spin-thruster state of every cycle. The state is sent on change only
    (``change_ms``: the distinct continuous clocks of the change frames, ascending, the first
    of each at ``change_first`` in ``change_on``): a change applies from the first cycle at or
    after it. Before the first change, and again from the first housekeeping after each
    telemetry gap (a change frame may be lost in it), the housekeeping mode's "spin-down
    thrusters on" bit of that cycle holds."""
    n = len(clock_ms)
    first = np.flatnonzero(np.isfinite(modes))
    state0 = bool(int(modes[first[0]]) & MODE_SPIN_ON) if len(first) else False
    reseed = set()
    for _, j in runs(~present):
        after = first[np.searchsorted(first, j):]
        if len(after):
            reseed.add(int(after[0]))
    seeds = np.array(sorted(reseed), dtype=np.int64)
    seed_on = np.array([bool(int(modes[j]) & MODE_SPIN_ON) for j in seeds.tolist()], bool)
    # every event in the order the cycles apply them: (cycle, reseed before change, order)
    at = np.searchsorted(clock_ms, change_ms, side="left")
    cycles = np.concatenate((seeds, at))
    kind = np.concatenate((np.zeros(len(seeds), int), np.ones(len(at), int)))
    value = np.concatenate((seed_on, change_on[change_first].astype(bool)))
    if not len(cycles):
        return np.full(n, state0)
    order = np.lexsort((np.arange(len(cycles)), kind, cycles))
    cycles, value = cycles[order], value[order]
    latest = np.searchsorted(cycles, np.arange(n), side="right") - 1
    return np.where(latest >= 0, value[np.maximum(latest, 0)], state0)
