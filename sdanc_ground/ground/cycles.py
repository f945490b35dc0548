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

from dataclasses import dataclass, fields, replace

import numpy as np

from ..errors import InputUnreadableError
from ..sdanc.controller import MODE_SPIN_ON
from ..sdanc.interfaces import CycleInput, SunPulseEdge, pulse_due
from ..telemetry.contract import wire
from ..telemetry.frames import (
    AccSample,
    AxialCommand,
    ClockCorrelation,
    Frame,
    Housekeeping,
    SdancState,
    SpinThrusterState,
    SunPulse,
)
from ..telemetry.state_words import reassemble
from ..telemetry.timeline import (
    DEFAULT_CYCLE_MS,
    Discontinuity,
    TimelineSettings,
    infer_cycle_ms,
    place_samples,
    unwrap_near,
)
from .events import runs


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

    @property
    def n(self) -> int:
        return len(self.sclk_ms)

    def axial_impulse(self, torque_nm: float) -> np.ndarray:
        """The commanded axial impulse of each cycle about body y, N*m*s (signed)."""
        return self.axial_thruster * (self.axial_on_ms / 1000.0) * torque_nm

    def inputs(self) -> list[CycleInput]:
        """The CycleInput of every cycle, as the onboard SDANC saw them."""
        raw = self.acc_raw.tolist()
        ok = self.healthy.tolist()
        return [
            CycleInput(int(s), (r[0], r[1]), (h[0], h[1]), p)
            for s, r, h, p in zip(self.clock_ms.tolist(), raw, ok, self.pulses, strict=True)
        ]




def _unwrap(raw: np.ndarray, bits: int) -> np.ndarray:
    """Unwrap a wrapping counter (int array) into a continuous count."""
    period = 1 << bits
    d = np.diff(raw.astype(np.int64))
    d = (d + period // 2) % period - period // 2
    return np.concatenate(([int(raw[0])], int(raw[0]) + np.cumsum(d)))


def _snapshots(words: list[SdancState]) -> tuple[tuple[tuple[int, tuple[float, ...]], ...], int]:
    """Complete snapshots by cycle from the state words (their ``sclk_ms`` replaced by the
    cycle, -1 where the clock is on no cycle), and the count of incomplete ones."""
    snaps = reassemble(words)
    complete = tuple(sorted((k, v) for k, v in snaps.complete.items() if k >= 0))
    return complete, len(snaps.incomplete) + (-1 in snaps.complete)


def assemble(frames: list[Frame], counter_bits: int, source: str = "input",
             settings: TimelineSettings | None = None) -> PassCycles:
    """Rebuild the control-cycle grid from decoded frames (in arrival order) on the pass
    timeline (``timeline.place_samples``): every frame kind is put on the continuous clock of
    the segment it arrived in; duplicates keep the first."""
    acc: list[AccSample] = []
    others: list[tuple[int, Frame]] = []  # (accelerometer samples before it, frame)
    for f in frames:
        if isinstance(f, AccSample):
            acc.append(f)
        else:
            others.append((len(acc), f))
    if len(acc) < 2:
        raise InputUnreadableError(
            f"{source}: fewer than two accelerometer samples decoded; nothing to replay"
        )
    contract = wire()
    sclk_modulus = contract.sclk_wrap_ms
    cycle_ms = infer_cycle_ms(acc, contract.seq_modulus, DEFAULT_CYCLE_MS)
    pl = place_samples(acc, cycle_ms, contract.seq_modulus, sclk_modulus,
                       settings or TimelineSettings())
    n = pl.n_cycles
    clock = pl.clock0_ms + np.arange(n, dtype=np.int64) * cycle_ms
    sclk = clock + pl.offsets()

    def cont_ms(before: int, value: int) -> int:
        """The continuous clock of an SCLK value read after ``before`` samples, ms."""
        j = max(before - 1, 0)
        return unwrap_near(value, int(pl.ref_after[j]), sclk_modulus) - int(pl.offset_after[j])

    def cycle_of(c: int) -> int | None:
        k, r = divmod(c - pl.clock0_ms, cycle_ms)
        return k if r == 0 and 0 <= k < n else None

    hk: dict[int, Housekeeping] = {}
    axial: dict[int, AxialCommand] = {}
    spin_changes: dict[int, bool] = {}
    pulses: dict[int, SunPulse] = {}
    corr: list[tuple[int, ClockCorrelation]] = []
    words: list[SdancState] = []
    for before, f in others:
        if isinstance(f, SunPulse):
            j = max(before - 1, 0)
            edge = unwrap_near(f.edge_us, int(pl.ref_after[j]) * 1000, sclk_modulus * 1000) \
                - int(pl.offset_after[j]) * 1000
            pulses.setdefault(edge, SunPulse(edge, f.width_us))
            continue
        c = cont_ms(before, f.sclk_ms)
        if isinstance(f, SpinThrusterState):
            spin_changes.setdefault(c, f.on)
        elif isinstance(f, ClockCorrelation):
            corr.append((c, f))
        else:
            k = cycle_of(c)
            if isinstance(f, SdancState):
                words.append(replace(f, sclk_ms=-1 if k is None else k))
            elif k is None:
                continue
            elif isinstance(f, Housekeeping):
                hk.setdefault(k, f)
            elif isinstance(f, AxialCommand):
                axial.setdefault(k, f)

    idx = pl.index
    present = pl.present
    raw = np.zeros((n, 2), dtype=np.int64)
    healthy = np.ones((n, 2), dtype=bool)
    samples = pl.samples
    period = 1 << counter_bits
    for col, name in enumerate(("acc1", "acc2")):
        values = np.array([getattr(s, name) for s in samples], dtype=np.int64)
        cont = _unwrap(values, counter_bits)
        filled_cont = np.interp(np.arange(n), idx, cont)
        raw[:, col] = np.rint(filled_cont).astype(np.int64) % period
        raw[idx, col] = values
    healthy[idx, 0] = [s.healthy1 for s in samples]
    healthy[idx, 1] = [s.healthy2 for s in samples]
    for j in np.flatnonzero(~present):  # a filled cycle keeps the last known health
        healthy[j] = healthy[j - 1]

    pulse_list = sorted(pulses.values(), key=lambda p: p.edge_us)
    edges = [SunPulseEdge(p.edge_us, p.width_us) for p in pulse_list]
    due: list[tuple[SunPulseEdge, ...]] = []
    start = 0
    for s in clock.tolist():
        stop = start
        while stop < len(edges) and pulse_due(edges[stop], s):
            stop += 1
        due.append(tuple(edges[start:stop]))
        start = stop

    hk_table = np.full((n, len(HK_FIELDS)), np.nan)
    if hk:
        rows = np.array(sorted(hk), dtype=np.int64)
        values = [[getattr(hk[int(k)], f) for f in HK_FIELDS] for k in rows]
        hk_table[rows] = np.array(values, dtype=float).reshape(-1, len(HK_FIELDS))
    onboard = OnboardTrack(*(hk_table[:, k].copy() for k in range(len(HK_FIELDS))))

    thruster = np.zeros(n, dtype=np.int64)
    on_ms = np.zeros(n, dtype=np.int64)
    for k, cmd in axial.items():
        thruster[k] = cmd.thruster
        on_ms[k] = cmd.on_ms
    spin_on = np.zeros(n, dtype=bool)
    # the state is sent on change only: before the first change frame of the recording, take
    # the housekeeping mode's "spin-down thrusters on" bit (2) of the first cycle that has one
    modes = onboard.mode
    first = np.flatnonzero(np.isfinite(modes))
    state = bool(int(modes[first[0]]) & MODE_SPIN_ON) if len(first) else False
    changes = sorted(spin_changes.items())
    # a change frame lost in a telemetry gap: after each gap, the mode bit of the first
    # housekeeping takes over again
    reseed = set()
    for _, j in runs(~present):
        after = first[np.searchsorted(first, j):]
        if len(after):
            reseed.add(int(after[0]))
    ci = 0
    for j, s in enumerate(clock.tolist()):
        if j in reseed:
            state = bool(int(modes[j]) & MODE_SPIN_ON)
        while ci < len(changes) and changes[ci][0] <= s:
            state = changes[ci][1]
            ci += 1
        spin_on[j] = state

    snapshots, incomplete = _snapshots(words)
    utc0 = None
    if corr:
        c, c0 = corr[0]
        utc0 = c0.utc_ns + (int(clock[0]) - c) * 1_000_000
    return PassCycles(
        sclk_ms=sclk,
        clock_ms=clock,
        t=(clock - clock[0]) / 1000.0,
        cycle_ms=cycle_ms,
        acc_raw=raw,
        healthy=healthy,
        filled=~present,
        pulses=tuple(due),
        sun_edges_us=np.array([p.edge_us for p in pulse_list], dtype=np.int64),
        sun_widths_us=np.array([p.width_us for p in pulse_list], dtype=np.int64),
        onboard=onboard,
        axial_thruster=thruster,
        axial_on_ms=on_ms,
        spin_on=spin_on,
        utc0_ns=utc0,
        events=pl.events,
        snapshots=snapshots,
        snapshots_incomplete=incomplete,
    )
