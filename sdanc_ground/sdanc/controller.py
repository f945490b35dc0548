"""The SDANC: ACC READ -> TRE -> ZCD / AS READ -> SRE -> GAIN COMP, NCL -> TL, spin-down logic.

``Sdanc(params, tunables).step(CycleInput) -> (CycleOutput, SdancDebug)``, one call per control
cycle. Everything the controller remembers is in explicit attributes of its parts; nothing
depends on wall-clock, randomness, dict order or numpy threading. Time is derived from the SCLK
integers only (t = (sclk_ms - first sclk_ms) / 1000 s; sun edges likewise from their us), so the
ground replay of the same inputs reproduces the commands and estimates bit for bit. The
per-cycle code is scalar typed Python (no numpy or scipy per cycle; the gain tables are built at
construction): about 15 us per cycle as Python, 2-3 us as the mypyc build of the same files that
the install makes (setup.py; equal bit for bit, tests/sdanc/test_compiled.py).

Order inside one cycle (inputs at boundary t_k):

1. ACC READ turns the counts of the cycle just ended into V (and may drop a sensor);
2. the TRE integrates over [t_{k-1}, t_k] with y = V/k_m (first-order hold), the axial command of
   the previous boundary (alpha_y for its on-time), Omega = SRE estimate at mid-cycle and the
   GAIN COMP gains at that Omega and time;
3. the ZCD looks for a crossing of omega_x_hat; AS READ checks the sun pulses of the cycle;
4. the SRE takes either the sun pulses (once they are consistent) or, after the TRE settle time,
   the midpoints of contiguous zero crossings -- never both (``event_chain.SpinEvents``), which
   also decides whether the spin estimate is valid;
5. spin-down logic, then NCL and TL decide the commands from t_k for the coming cycle.

The gates and thresholds are the fields of ``SdancTunables``; the onboard parameter load is
``ControllerParams``.

Mode code (``CycleOutput.mode``, 4 bits: the DBC's ``mode`` signal is 4 bits wide):

====  =====================================================================
bit   meaning
====  =====================================================================
1     SRE fed by the sun sensor (sun enabled: the deadband narrows)
2     spin-down thrusters on
4     spin-down finished (thrusters off for good)
8     accelerometers degraded (one alone, or none)
====  =====================================================================

The extended code (``SdancDebug.mode_ext``) keeps these four bits and adds
16 SRE fed by the ZCD, 32 accelerometer 1 alone, 64 accelerometer 2 alone, 128 no accelerometer
(TRE open loop), 256 spin estimate valid, 512 TRE settled (ZCD may feed the SRE),
1024 deadband at its final level.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

from ..params import RPM, ControllerParams
from . import snapshot as _snap
from .acc_read import SOURCE_BOTH, SOURCE_NONE, AccRead
from .event_chain import SRE_SUN, SRE_ZCD, SpinEvents
from .gain_comp import GainSchedule, axial_acceleration
from .interfaces import COUNTER_MASK, CycleInput, CycleOutput, Record
from .ncl import Ncl
from .spin_down import SpinDown
from .sre import Sre
from .tl import thruster_logic
from .tre import Gains, Tre
from .tunables import SdancTunables
from .zcd import Zcd

# mode bits: the low four are the DBC's 4-bit ``mode`` signal (the wire contract, not tunables)
MODE_SUN: Final = 1
MODE_SPIN_ON: Final = 2
MODE_SPIN_DONE: Final = 4
MODE_ACC_DEGRADED: Final = 8
MODE_ZCD: Final = 16
MODE_ACC1_ONLY: Final = 32
MODE_ACC2_ONLY: Final = 64
MODE_NO_ACC: Final = 128
MODE_SPIN_VALID: Final = 256
MODE_TRE_SETTLED: Final = 512
MODE_DEADBAND_FINAL: Final = 1024
MODE_WIRE_MASK: Final = 0xF
"""The bits of the extended mode code that the housekeeping ``mode`` signal carries."""


@dataclass(init=False, unsafe_hash=True)
class SdancDebug(Record):
    """Internal state after one cycle (for the ground: innovations, Omega used, gains).

    t_s / dt_s: time since the first cycle and the cycle length, s. v_mps / y: the ACC READ
    output and y = V/k_m. residual: y - H x_hat after the update (the TRE innovation). x: TRE
    state (x1..x4). omega_used: Omega in F and the gains (mid-cycle SRE estimate), rad/s.
    gains: (k1..k4). acc_source: 0 both, 1 acc 1 alone, 2 acc 2 alone, 3 none. sre_source:
    0 none, 1 ZCD, 2 sun. zcd_time_s / sun_times_s: events of this cycle. threshold: NCL rate
    threshold, rad/s. spin_valid: spin estimate valid. mode_ext: extended mode code.
    """

    t_s: Final[float]
    dt_s: Final[float]
    v_mps: Final[float]
    y: Final[float]
    residual: Final[float]
    x: Final[tuple[float, float, float, float]]
    omega_used: Final[float]
    gains: Final[Gains]
    acc_source: Final[int]
    sre_source: Final[int]
    zcd_time_s: Final[float | None]
    sun_times_s: Final[tuple[float, ...]]
    threshold: Final[float]
    spin_valid: Final[bool]
    mode_ext: Final[int]

    def __init__(self, t_s: float, dt_s: float, v_mps: float, y: float, residual: float,
                 x: tuple[float, float, float, float], omega_used: float, gains: Gains,
                 acc_source: int, sre_source: int, zcd_time_s: float | None,
                 sun_times_s: tuple[float, ...], threshold: float, spin_valid: bool,
                 mode_ext: int) -> None:
        self.t_s = t_s
        self.dt_s = dt_s
        self.v_mps = v_mps
        self.y = y
        self.residual = residual
        self.x = x
        self.omega_used = omega_used
        self.gains = gains
        self.acc_source = acc_source
        self.sre_source = sre_source
        self.zcd_time_s = zcd_time_s
        self.sun_times_s = sun_times_s
        self.threshold = threshold
        self.spin_valid = spin_valid
        self.mode_ext = mode_ext


class _RateStep:
    """What ACC READ and the TRE made of one cycle: V (m/s), y = V/k_m, the TRE residual,
    the gains used and the accelerometer source code."""

    __slots__ = ("v", "y", "residual", "gains", "source")

    def __init__(self, v: float, y: float, residual: float, gains: Gains, source: int) -> None:
        self.v: Final = v
        self.y: Final = y
        self.residual: Final = residual
        self.gains: Final = gains
        self.source: Final = source


Row = tuple[float, float, float, float, float, float, int, int, int, bool, int, int, float, int]
"""``output_row``: one cycle as a recorder of the whole pass keeps it."""


def output_row(out: CycleOutput, residual: float, source: int) -> Row:
    """(omega_x_hat, omega_y_hat, spin_rate_hat, alpha_z_hat, misalignment_hat, deadband_rad,
    mode, axial_thruster, axial_on_ms, spin_thrusters_on, zcd_count, sun_count) of ``out``, then
    the TRE residual (rad/s) and the accelerometer source code of the same cycle."""
    return (out.omega_x_hat, out.omega_y_hat, out.spin_rate_hat, out.alpha_z_hat,
            out.misalignment_hat, out.deadband_rad, out.mode, out.axial_thruster,
            out.axial_on_ms, out.spin_thrusters_on, out.zcd_count, out.sun_count,
            residual, source)


class Sdanc:
    """The onboard controller. ``step`` once per control cycle, in SCLK order.

    params: the onboard parameter load. tunables: gates and thresholds (default: flight values).
    """

    def __init__(self, params: ControllerParams, tunables: SdancTunables | None = None):
        self.params = p = params
        self.tunables = tun = tunables or SdancTunables()
        it = p.inertia
        self.km = it.km(p.acc_radius_m)
        self.ratio = it.nutation_ratio()
        # the parameters read every cycle, as attributes of this class (compiled: native reads)
        self.settle_s: float = p.tre_settle_s
        self.deadband_final_rad: float = p.deadband_final_rad
        self.ncl_hold_s: float = p.ncl_hold_s
        self.acc_radius_m: float = p.acc_radius_m
        self.cycle_ms = int(round(p.cycle_s * 1000.0))
        self.min_on_ms = int(round(p.min_on_s * 1000.0))
        self.alpha_y = p.axial_torque_nm / it.iy
        self.schedule = GainSchedule(p, tunables=tun)
        dv_ms = axial_acceleration(p) * 1e-3
        self.acc = AccRead(p.acc_counter_bits, p.acc_resolution_mps, dv_ms, self.km,
                           -p.misalignment_rad * p.acc_radius_m, tun)
        x4_0 = -p.misalignment_rad * p.acc_radius_m / self.km
        self.tre = Tre(it.a, it.b, x4_0, max_step_s=p.cycle_s)
        self.zcd = Zcd(self.ratio, p.zcd_threshold, tun)
        self.sre = Sre(p.initial_spin_rpm * RPM, p.initial_alpha_z, p.k_s, p.alpha_bound,
                       p.spin_torque_nm / it.iz, tun)
        self.events = SpinEvents(self.sre, self.tre, self.ratio, p.tre_settle_s, tun)
        self.ncl = Ncl(p.deadband_before_sun_rad, p.deadband_final_rad, p.deadband_narrow_rate,
                       p.rate_floor, it.ix, it.iy, it.iz, self.alpha_y, p.cycle_s)
        self.spin = SpinDown(p.final_spin_rpm * RPM, p.spin_down_enabled)
        # explicit cycle state
        self.t0_ms: int | None = None
        self.last_sclk_ms = 0
        self.t_prev = 0.0
        self.y_prev = 0.0
        self.cmd_thruster = 0
        self.cmd_on_ms = 0
        self.zcd_count = 0

    def _rates(self, inp: CycleInput, first: bool, dt: float, om_mid: float) -> _RateStep:
        """Steps 1-2: ACC READ on the counts of the cycle just ended, then the TRE over it."""
        tre = self.tre
        # the previous command fired during the cycle just ended
        fired_ms = self.cmd_on_ms if self.cmd_thruster != 0 else 0
        v = self.acc.step(inp.acc_raw, inp.acc_healthy, fired_ms, tre.x1, om_mid * om_mid * dt)
        source = self.acc.source
        y = v / self.km
        if first:
            tre.reset(y)
            k = self.schedule.gains(om_mid, 0.0, source != SOURCE_BOTH)
            residual = 0.0
        else:
            if source == SOURCE_NONE:
                # open loop: the measurement is the estimate's own (y0 = y1 = x1 + x3)
                k = (0.0, 0.0, 0.0, 0.0)
                y = tre.x1 + tre.x3
                self.y_prev = y
            else:
                k = self.schedule.gains(om_mid, self.t_prev + 0.5 * dt,
                                        source != SOURCE_BOTH)
            u = self.cmd_thruster * self.alpha_y
            residual = tre.step(dt, om_mid, k, self.y_prev, y, u, self.cmd_on_ms / 1000.0)
        self.y_prev = y
        return _RateStep(v, y, residual, k, source)

    def _spin_events(self, inp: CycleInput, first: bool, t: float) -> tuple[float | None,
                                                                             tuple[float, ...]]:
        """Step 3-4: ZCD and AS READ feed the SRE; returns (crossing time or None, sun edge
        times), s since the first cycle."""
        tc = None if first else self.zcd.step(t, self.tre.x1, self.tre.x2, self.sre.rate(t))
        if tc is not None:
            self.zcd_count = (self.zcd_count + 1) & COUNTER_MASK
        sun_times: tuple[float, ...] = ()
        if inp.sun_pulses:
            assert self.t0_ms is not None  # set by the first step
            base_us = self.t0_ms * 1000
            sun_times = tuple((sp.edge_us - base_us) / 1e6 for sp in inp.sun_pulses)
            for ts in sun_times:
                self.events.sun_pulse(ts, self.t_prev)
        if tc is not None:
            self.events.crossing(tc, self.zcd.contiguous, self.t_prev)
        return tc, sun_times

    def _mode(self, t: float, spin_on: bool, source: int) -> int:
        """The extended mode code (see the module notes)."""
        mode = 0
        if self.events.source == SRE_SUN:
            mode |= MODE_SUN
        elif self.events.source == SRE_ZCD:
            mode |= MODE_ZCD
        if spin_on:
            mode |= MODE_SPIN_ON
        if self.spin.finished:
            mode |= MODE_SPIN_DONE
        if source != SOURCE_BOTH:
            mode |= MODE_ACC_DEGRADED
            mode |= (MODE_ACC1_ONLY, MODE_ACC2_ONLY, MODE_NO_ACC)[source - 1]
        if self.events.valid:
            mode |= MODE_SPIN_VALID
        if t >= self.settle_s:
            mode |= MODE_TRE_SETTLED
        if self.ncl.db <= self.deadband_final_rad:
            mode |= MODE_DEADBAND_FINAL
        return mode

    # -- resynchronisation -------------------------------------------------------------------

    def resync(self, state: CycleOutput) -> None:
        """Restart from a telemetered onboard state, after the cycle it was telemetered for was
        stepped (the ground, after cycles it could not feed).

        ``state`` is what the housekeeping and the command frames of that cycle say: the
        estimates (TRE rates and drift, SRE rate and acceleration), the deadband, the mode bits
        (sun source, spin thrusters, spin-down finished), the event counters and the commands.
        What the wire does not carry (the ZCD chain, the SRE's reference event, the learned
        acceleration while coasting) restarts: the chain is broken and the next event anchors.
        """
        if self.t0_ms is None:
            raise ValueError("resync needs a stepped cycle (the time origin)")
        p = self.params
        t = self.t_prev
        x4 = -state.misalignment_hat * p.acc_radius_m / self.km
        self.tre.resync(self.y_prev, state.omega_x_hat, state.omega_y_hat, x4)
        self.sre.resync(t, state.spin_rate_hat, state.alpha_z_hat, state.spin_thrusters_on)
        self.zcd.resync(t, state.omega_x_hat)
        self.events.resync(t, bool(state.mode & MODE_SUN), state.sun_count)
        self.spin.resync(state.spin_thrusters_on, bool(state.mode & MODE_SPIN_DONE))
        self.ncl.db = state.deadband_rad
        self.zcd_count = state.zcd_count & COUNTER_MASK
        self.cmd_thruster = state.axial_thruster
        self.cmd_on_ms = state.axial_on_ms

    # -- snapshot / restore (exact resynchronisation) -----------------------------------------

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickled (and copied) as its parameters and, once stepped, its snapshot, from which
        ``restore`` continues bit for bit (the compiled class has no instance dict to copy)."""
        if self.t0_ms is None:
            return Sdanc, (self.params, self.tunables)
        return restored, (self.params, self.tunables, self.snapshot(), self.last_sclk_ms)

    def snapshot(self) -> tuple[float, ...]:
        """The whole internal state after the last stepped cycle, as doubles
        (``snapshot.snapshot``): restoring it gives a bit-identical continuation."""
        return _snap.snapshot(self, self.last_sclk_ms)

    def restore(self, values, sclk_ms: int) -> None:
        """Continue from a ``snapshot``; ``sclk_ms``: the snapshot's cycle on the clock this
        controller is stepped with (ms; it may differ from the one the snapshot was taken on).
        Raises ValueError for a snapshot of another layout or a damaged one."""
        _snap.restore(self, values, sclk_ms)
        self.last_sclk_ms = int(sclk_ms)

    def output(self) -> CycleOutput:
        """The commands and housekeeping of the last stepped (or restored) cycle, from the
        state (what ``step`` returned for it)."""
        p = self.params
        t = self.t_prev
        return CycleOutput(
            axial_thruster=self.cmd_thruster, axial_on_ms=self.cmd_on_ms,
            spin_thrusters_on=self.spin.on, omega_x_hat=self.tre.x1, omega_y_hat=self.tre.x2,
            spin_rate_hat=self.sre.rate(t), alpha_z_hat=self.sre.alpha,
            misalignment_hat=-self.tre.x4 * self.km / p.acc_radius_m, deadband_rad=self.ncl.db,
            mode=self._mode(t, self.spin.on, self.acc.source) & MODE_WIRE_MASK,
            zcd_count=self.zcd_count, sun_count=self.events.sun_count,
        )

    # -- the cycle --------------------------------------------------------------------------

    def step_row(self, inp: CycleInput) -> Row:
        """``step`` without the debug record, returned as ``output_row`` of its output and of
        the state after it: one call a cycle for a caller that keeps every cycle (the ground
        rerun), where reading the output's fields one by one from Python cost as much as the
        compiled cycle."""
        out, _ = self.step(inp, debug=False)
        return output_row(out, self.tre.residual, self.acc.source)

    def step(self, inp: CycleInput, *, debug: bool = True
             ) -> tuple[CycleOutput, SdancDebug | None]:
        """Run one control cycle on ``inp``: the commands for the coming cycle and the debug
        record of this one (None when ``debug`` is False: the simulator has no use for it, and
        building it is a tenth of the cycle's cost)."""
        t0_ms = self.t0_ms
        first = t0_ms is None
        if t0_ms is None:
            t0_ms = self.t0_ms = inp.sclk_ms
        t = (inp.sclk_ms - t0_ms) / 1000.0
        self.last_sclk_ms = inp.sclk_ms
        dt = t - self.t_prev
        sre = self.sre
        tre = self.tre

        om_mid = sre.rate(self.t_prev + 0.5 * dt)
        rs = self._rates(inp, first, dt, om_mid)
        wx, wy = tre.x1, tre.x2
        tc, sun_times = self._spin_events(inp, first, t)
        om_now = sre.rate(t)
        valid = self.events.assess(t, om_now)

        # 5. spin-down, NCL, TL
        spin_on = self.spin.step(valid, om_now)
        sre.set_thrusting(t, spin_on)
        sun_enabled = self.events.source == SRE_SUN
        allowed = t >= self.ncl_hold_s and rs.source != SOURCE_NONE
        thr, on_s = self.ncl.step(dt, wx, wy, om_now, sun_enabled, allowed)
        thr, on_ms = thruster_logic(thr, on_s, self.cycle_ms, self.min_on_ms)
        self.cmd_thruster = thr
        self.cmd_on_ms = on_ms
        self.t_prev = t

        mode = self._mode(t, spin_on, rs.source)
        record = SdancDebug(
            t, dt, rs.v, rs.y, rs.residual, (tre.x1, tre.x2, tre.x3, tre.x4), om_mid, rs.gains,
            rs.source, self.events.source, tc, sun_times, self.ncl.threshold(om_now), valid,
            mode,
        ) if debug else None
        out = CycleOutput(
            axial_thruster=thr,
            axial_on_ms=on_ms,
            spin_thrusters_on=spin_on,
            omega_x_hat=wx,
            omega_y_hat=wy,
            spin_rate_hat=om_now,
            alpha_z_hat=sre.alpha,
            misalignment_hat=-tre.x4 * self.km / self.acc_radius_m,
            deadband_rad=self.ncl.db,
            mode=mode & MODE_WIRE_MASK,
            zcd_count=self.zcd_count,
            sun_count=self.events.sun_count,
        )
        return out, record


def restored(params: ControllerParams, tunables: SdancTunables, state: tuple[float, ...],
             sclk_ms: int) -> Sdanc:
    """A controller continuing from ``state`` (``Sdanc.snapshot``) taken after cycle ``sclk_ms``."""
    controller = Sdanc(params, tunables)
    controller.restore(state, sclk_ms)
    return controller
