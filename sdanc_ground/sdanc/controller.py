"""The SDANC: ACC READ -> TRE -> ZCD / AS READ -> SRE -> GAIN COMP, NCL -> TL, spin-down logic.

``Sdanc(params).step(CycleInput) -> CycleOutput``, one call per control cycle. Everything the
controller remembers is in explicit attributes of its parts; nothing depends on wall-clock,
randomness, dict order or numpy threading. Time is derived from the SCLK integers only
(t = (sclk_ms - first sclk_ms) / 1000 s; sun edges likewise from their us), so the ground replay
of the same inputs reproduces the commands and estimates bit for bit. The per-cycle code is
scalar Python (no numpy or scipy per cycle; the gain tables are built at construction), about
20-30 us per cycle.

Order inside one cycle (inputs at boundary t_k):

1. ACC READ turns the counts of the cycle just ended into V (and may drop a sensor);
2. the TRE integrates over [t_{k-1}, t_k] with y = V/k_m (first-order hold), the axial command of
   the previous boundary (alpha_y for its on-time), Omega = SRE estimate at mid-cycle and the
   GAIN COMP gains at that Omega and time;
3. the ZCD looks for a crossing of omega_x_hat; AS READ checks the sun pulses of the cycle;
4. the SRE takes either the sun pulses (once they are consistent) or, after the TRE settle time,
   the zero crossings -- never both. A ZCD event is the midpoint of two contiguous crossings
   (the omega_x_hat extremum between them, immune to an offset in omega_x_hat); intervals are
   checked against the one before (``ZCD_CONSISTENCY`` confirms, ``ZCD_ACCEPT`` rejects), a
   lost crossing restarts the chain, and so does a large correction (the TRE's phase lag changes
   with its Omega error). Each SRE correction rescales the TRE's x4 so that the misalignment
   drift Omega^2 x4 it has learnt is kept;
5. spin-down logic, then NCL and TL decide the commands from t_k for the coming cycle.

Mode code (``CycleOutput.mode``, 4 bits: the DBC's ``mode`` signal is 4 bits wide):

====  =====================================================================
bit   meaning
====  =====================================================================
1     SRE fed by the sun sensor (sun enabled: the deadband narrows)
2     spin-down thrusters on
4     spin-down finished (thrusters off for good)
8     accelerometers degraded (one alone, or none)
====  =====================================================================

The extended code (``Sdanc.last_debug.mode_ext``) keeps these four bits and adds
16 SRE fed by the ZCD, 32 accelerometer 1 alone, 64 accelerometer 2 alone, 128 no accelerometer
(TRE open loop), 256 spin estimate valid, 512 TRE settled (ZCD may feed the SRE),
1024 deadband at its final level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import RPM, ControllerParams
from . import acc_read as ar
from .acc_read import AccRead
from .gain_comp import GainSchedule, axial_acceleration
from .interfaces import CycleInput, CycleOutput
from .ncl import Ncl
from .spin_down import SpinDown
from .sre import Sre
from .tl import thruster_logic
from .tre import Tre
from .zcd import Zcd

MODE_SUN = 1
MODE_SPIN_ON = 2
MODE_SPIN_DONE = 4
MODE_ACC_DEGRADED = 8
MODE_ZCD = 16
MODE_ACC1_ONLY = 32
MODE_ACC2_ONLY = 64
MODE_NO_ACC = 128
MODE_SPIN_VALID = 256
MODE_TRE_SETTLED = 512
MODE_DEADBAND_FINAL = 1024

SRE_NONE = 0
SRE_ZCD = 1
SRE_SUN = 2

ZCD_CONSISTENCY = 0.10
"""Successive ZCD event intervals must agree to this fraction to count as consistent."""
ZCD_ACCEPT = 0.25
"""A ZCD event interval further than this fraction from the one before corrects nothing (a
crossing displaced by noise or a firing, or a half-lost one); the SRE is re-referenced."""
ZCD_RESTART_JUMP = 0.02
"""An SRE correction from the ZCD larger than this fraction of the rate restarts the crossing
chain (see ``Sdanc._zcd_event``)."""
X4_RESCALE_MAX = 2.0
"""Bound of the x4 rescale factor at an SRE correction (see ``Sdanc._correct``)."""
SUN_CONSISTENCY = 0.05
"""Successive sun intervals must agree to this fraction."""
SUN_PULSES_TO_ENABLE = 3
"""Consistent pulses (two consistent intervals) before the sun sensor feeds the SRE."""
SUN_EXPECTED_TOLERANCE = 0.40
"""A sun interval further than this fraction from 2 pi / Omega_hat is not consistent."""
SPIN_VALID_CROSSINGS = 3
"""Consistent crossing intervals in a row before a ZCD-fed spin estimate is valid."""
SPIN_VALID_ERROR = 0.02
"""... and the last SRE correction must be below this fraction of the event's 2 p pi."""
STALE_INTERVALS = 4.0
STALE_MIN_S = 10.0
"""The spin estimate goes stale after STALE_INTERVALS expected event intervals (at least
STALE_MIN_S) without an accepted event."""

_WRAP16 = 0xFFFF


@dataclass(frozen=True, slots=True)
class SdancDebug:
    """Internal state after one cycle (for the ground: innovations, Omega used, gains).

    t_s / dt_s: time since the first cycle and the cycle length, s. v_mps / y: the ACC READ
    output and y = V/k_m. residual: y - H x_hat after the update (the TRE innovation). x: TRE
    state (x1..x4). omega_used: Omega in F and the gains (mid-cycle SRE estimate), rad/s.
    gains: (k1..k4). acc_source: 0 both, 1 acc 1 alone, 2 acc 2 alone, 3 none. sre_source:
    0 none, 1 ZCD, 2 sun. zcd_time_s / sun_times_s: events of this cycle. threshold: NCL rate
    threshold, rad/s. spin_valid: spin estimate valid. mode_ext: extended mode code.
    """

    t_s: float
    dt_s: float
    v_mps: float
    y: float
    residual: float
    x: tuple[float, float, float, float]
    omega_used: float
    gains: tuple[float, float, float, float]
    acc_source: int
    sre_source: int
    zcd_time_s: float | None
    sun_times_s: tuple[float, ...]
    threshold: float
    spin_valid: bool
    mode_ext: int


class Sdanc:
    """The onboard controller. ``step`` once per control cycle, in SCLK order."""

    def __init__(self, params: ControllerParams):
        self.params = p = params
        it = p.inertia
        self.km = it.km(p.acc_radius_m)
        self.iy = it.iy
        self.ratio = it.nutation_ratio()
        self.p_zcd = 0.5 / self.ratio
        self.cycle_ms = int(round(p.cycle_s * 1000.0))
        self.min_on_ms = int(round(p.min_on_s * 1000.0))
        self.alpha_y = p.axial_torque_nm / it.iy
        self.alpha_spin = p.spin_torque_nm / it.iz
        self.schedule = GainSchedule(p)
        dv_ms = axial_acceleration(p) * 1e-3
        self.acc = AccRead(p.acc_counter_bits, p.acc_resolution_mps, dv_ms, self.km,
                           -p.misalignment_rad * p.acc_radius_m)
        x4_0 = -p.misalignment_rad * p.acc_radius_m / self.km
        self.tre = Tre(it.a, it.b, x4_0, max_step_s=p.cycle_s)
        self.zcd = Zcd(self.ratio, p.zcd_threshold)
        self.sre = Sre(p.initial_spin_rpm * RPM, p.initial_alpha_z, p.k_s, p.alpha_bound,
                       self.alpha_spin)
        self.ncl = Ncl(p.deadband_before_sun_rad, p.deadband_final_rad, p.deadband_narrow_rate,
                       p.rate_floor, it.ix, it.iy, it.iz, self.alpha_y, p.cycle_s)
        self.spin = SpinDown(p.final_spin_rpm * RPM, p.spin_down_enabled)
        # explicit cycle state
        self.t0_ms: int | None = None
        self.t_prev = 0.0
        self.y_prev = 0.0
        self.cmd_thruster = 0
        self.cmd_on_ms = 0
        self.sre_source = SRE_NONE
        self.zcd_consistent = 0
        self.zcd_last_interval = 0.0
        self.zcd_prev_time: float | None = None
        self.zcd_prev_mid: float | None = None
        self.zcd_ref = False
        self.sun_times: list[float] = []
        self.sun_consistent = 0
        self.last_accept = 0.0
        self.valid = False
        self.zcd_count = 0
        self.sun_count = 0
        self.last_debug: SdancDebug | None = None

    # -- helpers ----------------------------------------------------------------------------

    def _expected_interval(self, omega: float) -> float:
        om = abs(omega)
        if om <= 0.0:
            return math.inf
        if self.sre_source == SRE_SUN:
            return 2.0 * math.pi / om
        return math.pi / (om * self.ratio)

    def _correct(self, t_ev: float, p: float, confirmed: bool) -> bool:
        """SRE correction at event t_ev; a corrected rate carries the TRE's misalignment state.

        Between corrections the TRE's x3 drifts at Omega^2 x4, and x4 learns whatever drift the
        accelerometers show: with Omega wrong, x4 converges to x4_true (omega_z / Omega)^2, so
        the product (the drift actually observed) is what the TRE knows. A correction of Omega
        (a jump of the estimate, not a change of the spin) would turn that into a wrong drift and
        an offset in omega_x_hat for the time x4 takes to re-learn (tens of seconds; the offset
        can hide the zero crossings at small nutation). x4 is rescaled by (Omega_before /
        Omega_after)^2 so that the drift rate is unchanged by the correction.
        """
        sre = self.sre
        t = self.t_prev if self.t_prev > t_ev else t_ev
        w_before = sre.rate(t)
        if not sre.update(t_ev, p, confirmed):
            return False
        w_after = sre.rate(t)
        if w_before != 0.0 and w_after != 0.0:
            f = (w_before / w_after) ** 2
            if f > X4_RESCALE_MAX:
                f = X4_RESCALE_MAX
            elif f < 1.0 / X4_RESCALE_MAX:
                f = 1.0 / X4_RESCALE_MAX
            self.tre.x4 *= f
        return True

    def _sun_event(self, t: float, omega: float) -> bool:
        """Handle one sun leading edge at t (s). Returns True if it corrected the SRE."""
        times = self.sun_times
        consistent = False
        if times:
            d = t - times[-1]
            om = abs(omega)
            expected = 2.0 * math.pi / om if om > 0.0 else math.inf
            near = abs(d / expected - 1.0) < SUN_EXPECTED_TOLERANCE if d > 0.0 else False
            if len(times) >= 2:
                d_prev = times[-1] - times[-2]
                consistent = near and d_prev > 0.0 and abs(d / d_prev - 1.0) < SUN_CONSISTENCY
            else:
                consistent = near
        times.append(t)
        if len(times) > 3:
            del times[0]
        self.sun_consistent = self.sun_consistent + 1 if consistent else 0
        if self.sre_source != SRE_SUN:
            if self.sun_consistent >= SUN_PULSES_TO_ENABLE - 1:
                self.sre_source = SRE_SUN
                self.sre.anchor(t)
                self.last_accept = t
            return False
        if self._correct(t, 1.0, False):
            self.sun_count = (self.sun_count + 1) & _WRAP16
            self.last_accept = t
            return True
        self.last_accept = t
        return False

    def _zcd_event(self, tc: float, contiguous: bool) -> None:
        """A confirmed crossing at tc; ``contiguous``: nothing was lost since the previous one.

        The SRE event is the midpoint of two contiguous crossings, i.e. the time of the
        omega_x_hat extremum between them. An offset b in omega_x_hat (the TRE's while its
        Omega, and so its misalignment drift Omega^2 x4, is wrong) moves the up and down
        crossings in opposite directions and makes successive crossing intervals alternate
        long/short, by up to 2.5 : 1 at small nutation; the midpoints are unaffected (they are
        spaced by the mean of two successive intervals), still half a nutation period apart.
        A broken chain (a lost crossing) drops the SRE reference: the next midpoint anchors.
        An interval that disagrees with the one before (``ZCD_ACCEPT``) re-references the SRE
        without a correction.
        """
        if self.sre_source == SRE_SUN:
            return
        prev = self.zcd_prev_time
        self.zcd_prev_time = tc
        if not contiguous:
            self._zcd_break()
            return
        if prev is None:
            return  # a chain restarted on purpose (after a large correction): keeps its interval
        mid = 0.5 * (prev + tc)
        pm = self.zcd_prev_mid
        self.zcd_prev_mid = mid
        if pm is None:
            return
        d = mid - pm
        last = self.zcd_last_interval
        self.zcd_last_interval = d
        ratio = d / last - 1.0 if last > 0.0 else math.inf
        agree = abs(ratio) < ZCD_CONSISTENCY
        self.zcd_consistent = self.zcd_consistent + 1 if agree else 0
        if mid < self.params.tre_settle_s:
            return  # the TRE transient: bookkeeping only, nothing reaches the SRE
        sre = self.sre
        if not self.zcd_ref:
            # the SRE's first ZCD reference: the previous midpoint (possibly before the settle
            # time; it only anchors), so the first event after the settle time corrects
            if self.sre_source == SRE_NONE:
                self.sre_source = SRE_ZCD
            sre.anchor(pm)
            self.zcd_ref = True
            self.last_accept = tc
        if last > 0.0 and abs(ratio) >= ZCD_ACCEPT:
            sre.anchor(mid)
            return
        w_before = sre.rate(tc)
        if self._correct(mid, self.p_zcd, agree):
            self.last_accept = tc
            if abs(sre.rate(tc) - w_before) > ZCD_RESTART_JUMP * abs(w_before):
                # the TRE's phase lag depends on its Omega error (eqs. 28-29): crossings after a
                # large correction are shifted against those before it, so no interval may
                # straddle it. The crossing at tc was seen before the correction. The last
                # interval stays valid: the first one of the new chain is checked against it.
                self.zcd_prev_time = None
                d = self.zcd_last_interval
                self._zcd_break()
                self.zcd_last_interval = d
        else:
            self.zcd_consistent = 0

    def _zcd_break(self) -> None:
        """A lost crossing: restart the midpoint chain; the SRE keeps its estimate and re-anchors
        on the next midpoint pair."""
        self.zcd_prev_mid = None
        self.zcd_last_interval = 0.0
        self.zcd_consistent = 0
        self.zcd_ref = False

    # -- the cycle --------------------------------------------------------------------------

    def step(self, inp: CycleInput) -> CycleOutput:
        """Run one control cycle on ``inp`` and return the commands for the coming cycle."""
        p = self.params
        first = self.t0_ms is None
        if first:
            self.t0_ms = inp.sclk_ms
        t = (inp.sclk_ms - self.t0_ms) / 1000.0
        dt = t - self.t_prev
        sre = self.sre
        tre = self.tre

        # 1. ACC READ (the previous command fired during the cycle just ended)
        fired_ms = self.cmd_on_ms if self.cmd_thruster != 0 else 0
        om_mid = sre.rate(self.t_prev + 0.5 * dt)
        v = self.acc.step(inp.acc_raw, inp.acc_healthy, fired_ms, tre.x1, om_mid * om_mid * dt)
        source = self.acc.source
        y = v / self.km

        # 2. TRE
        if first:
            tre.reset(y)
            k = self.schedule.gains(om_mid, 0.0, source != ar.SOURCE_BOTH)
            residual = 0.0
        else:
            if source == ar.SOURCE_NONE:
                k = (0.0, 0.0, 0.0, 0.0)
                y = tre.x1 + tre.x3
                self.y_prev = y
            else:
                k = self.schedule.gains(om_mid, self.t_prev + 0.5 * dt,
                                        source != ar.SOURCE_BOTH)
            u = self.cmd_thruster * self.alpha_y
            residual = tre.step(dt, om_mid, k, self.y_prev, y, u, self.cmd_on_ms / 1000.0)
        self.y_prev = y
        wx, wy = tre.x1, tre.x2

        # 3-4. ZCD, AS READ, SRE
        om_now = sre.rate(t)
        tc = None if first else self.zcd.step(t, wx, wy, om_now)
        if tc is not None:
            self.zcd_count = (self.zcd_count + 1) & _WRAP16
        sun_times: tuple[float, ...] = ()
        if inp.sun_pulses:
            base_us = self.t0_ms * 1000
            sun_times = tuple((sp.edge_us - base_us) / 1e6 for sp in inp.sun_pulses)
            for ts in sun_times:
                self._sun_event(ts, sre.rate(ts))
        if tc is not None:
            self._zcd_event(tc, self.zcd.contiguous)

        # validity of the spin estimate
        om_now = sre.rate(t)
        stale = max(STALE_INTERVALS * self._expected_interval(om_now), STALE_MIN_S)
        if self.sre_source == SRE_NONE or t - self.last_accept > stale:
            if self.sre_source == SRE_SUN and t - self.last_accept > stale:
                self.sre_source = SRE_ZCD
                self.sun_consistent = 0
                self.zcd_prev_time = None
                self._zcd_break()
                sre.restart_acquisition()
                sre.has_ref = False  # the next crossing anchors; no sun-to-crossing update
            self.valid = False
            self.zcd_consistent = 0
        elif self.sre_source == SRE_SUN:
            self.valid = True
        else:
            self.valid = (self.zcd_consistent >= SPIN_VALID_CROSSINGS
                          and abs(sre.last_e) < SPIN_VALID_ERROR * 2.0 * math.pi * self.p_zcd)

        # 5. spin-down, NCL, TL
        spin_on = self.spin.step(self.valid, om_now)
        sre.set_thrusting(t, spin_on)
        sun_enabled = self.sre_source == SRE_SUN
        allowed = t >= p.ncl_hold_s and source != ar.SOURCE_NONE
        thr, on_s = self.ncl.step(dt, wx, wy, om_now, sun_enabled, allowed)
        thr, on_ms = thruster_logic(thr, on_s, self.cycle_ms, self.min_on_ms)
        self.cmd_thruster = thr
        self.cmd_on_ms = on_ms
        self.t_prev = t

        mode = 0
        if sun_enabled:
            mode |= MODE_SUN
        elif self.sre_source == SRE_ZCD:
            mode |= MODE_ZCD
        if spin_on:
            mode |= MODE_SPIN_ON
        if self.spin.finished:
            mode |= MODE_SPIN_DONE
        if source != ar.SOURCE_BOTH:
            mode |= MODE_ACC_DEGRADED
            mode |= (MODE_ACC1_ONLY, MODE_ACC2_ONLY, MODE_NO_ACC)[source - 1]
        if self.valid:
            mode |= MODE_SPIN_VALID
        if t >= p.tre_settle_s:
            mode |= MODE_TRE_SETTLED
        if self.ncl.db <= p.deadband_final_rad:
            mode |= MODE_DEADBAND_FINAL

        self.last_debug = SdancDebug(
            t, dt, v, y, residual, (tre.x1, tre.x2, tre.x3, tre.x4), om_mid, tuple(k), source,
            self.sre_source, tc, sun_times, self.ncl.threshold(om_now), self.valid, mode,
        )
        return CycleOutput(
            axial_thruster=thr,
            axial_on_ms=on_ms,
            spin_thrusters_on=spin_on,
            omega_x_hat=wx,
            omega_y_hat=wy,
            spin_rate_hat=om_now,
            alpha_z_hat=sre.alpha,
            misalignment_hat=-tre.x4 * self.km / p.acc_radius_m,
            deadband_rad=self.ncl.db,
            mode=mode & 0xF,
            zcd_count=self.zcd_count,
            sun_count=self.sun_count,
        )

