"""The SRE's events: the sun-pulse chain, the zero-crossing chain, and which one feeds the SRE.

The SRE takes either the sun pulses (once they are consistent) or, after the TRE settle time, the
zero crossings -- never both.

* Sun chain: the last three leading edges; an interval is consistent when it is near
  2 pi / Omega_hat (``sun_expected_tolerance``) and agrees with the one before
  (``sun_consistency``). ``sun_pulses_to_enable`` consistent pulses hand the SRE to the sun.
* Zero-crossing chain: a ZCD event is the midpoint of two contiguous crossings (the omega_x_hat
  extremum between them, immune to an offset in omega_x_hat); midpoint intervals are checked
  against the one before (``zcd_consistency`` confirms, ``zcd_accept`` rejects), a lost crossing
  restarts the chain, and so does a large correction (``zcd_restart_jump``: the TRE's phase lag
  changes with its Omega error).
* Each SRE correction rescales the TRE's x4 so that the misalignment drift Omega^2 x4 it has
  learnt is kept (``Tre.rescale_drift``, bounded by ``x4_rescale_max``).
* Validity: the estimate is valid from the sun, or from the ZCD after ``spin_valid_crossings``
  consistent intervals with a small last correction; it goes stale after ``stale_intervals``
  expected event intervals (at least ``stale_min_s``) without an accepted event, and a stale sun
  estimate falls back to the zero crossings.

Times are s since the controller's first cycle. Scalar Python, nothing per cycle but
``SpinEvents.assess``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from .interfaces import COUNTER_MASK, Record
from .sre import Sre
from .tre import Tre
from .tunables import SdancTunables

SRE_NONE: Final = 0
SRE_ZCD: Final = 1
SRE_SUN: Final = 2


class SunChain:
    """The last three sun leading edges (s) and the count of consistent intervals in a row."""

    __slots__ = ("consistency", "tolerance", "times", "consistent")

    def __init__(self, tunables: SdancTunables):
        self.consistency = tunables.sun_consistency
        self.tolerance = tunables.sun_expected_tolerance
        self.times: list[float] = []
        self.consistent = 0

    def observe(self, t: float, omega: float) -> int:
        """A leading edge at t (s) with the spin estimate omega (rad/s) there; returns the count
        of consistent intervals in a row, this one included."""
        times = self.times
        consistent = False
        if times:
            d = t - times[-1]
            om = abs(omega)
            expected = 2.0 * math.pi / om if om > 0.0 else math.inf
            near = abs(d / expected - 1.0) < self.tolerance if d > 0.0 else False
            if len(times) >= 2:
                d_prev = times[-1] - times[-2]
                consistent = near and d_prev > 0.0 and abs(d / d_prev - 1.0) < self.consistency
            else:
                consistent = near
        times.append(t)
        if len(times) > 3:
            del times[0]
        self.consistent = self.consistent + 1 if consistent else 0
        return self.consistent

    def clear_consistency(self) -> None:
        """Start counting consistent intervals again (the edges are kept)."""
        self.consistent = 0


@dataclass(init=False, unsafe_hash=True)
class MidpointInterval(Record):
    """A new crossing midpoint and its interval: mid, prev_mid (s); last: the interval before it
    (0 when the chain restarted), s; ratio: interval / last - 1 (inf without a last); agree: the
    two intervals agree (``zcd_consistency``)."""

    mid: Final[float]
    prev_mid: Final[float]
    last: Final[float]
    ratio: Final[float]
    agree: Final[bool]

    def __init__(self, mid: float, prev_mid: float, last: float, ratio: float,
                 agree: bool) -> None:
        self.mid = mid
        self.prev_mid = prev_mid
        self.last = last
        self.ratio = ratio
        self.agree = agree


class ZcdChain:
    """Midpoints of contiguous zero crossings and the consistency of their intervals.

    An offset b in omega_x_hat (the TRE's while its Omega, and so its misalignment drift
    Omega^2 x4, is wrong) moves the up and down crossings in opposite directions and makes
    successive crossing intervals alternate long/short, by up to 2.5 : 1 at small nutation; the
    midpoints are unaffected (they are spaced by the mean of two successive intervals), still
    half a nutation period apart.
    """

    __slots__ = ("consistency", "prev_time", "prev_mid", "last_interval", "consistent",
                 "referenced")

    def __init__(self, tunables: SdancTunables):
        self.consistency = tunables.zcd_consistency
        self.prev_time: float | None = None
        self.prev_mid: float | None = None
        self.last_interval = 0.0
        self.consistent = 0
        self.referenced = False

    def push(self, tc: float, contiguous: bool) -> MidpointInterval | None:
        """A confirmed crossing at tc (s); ``contiguous``: nothing lost since the previous one.

        Returns the new midpoint interval, or None while the chain has none to judge (a broken
        chain, a chain restarted on purpose, or the first midpoint).
        """
        prev = self.prev_time
        self.prev_time = tc
        if not contiguous:
            self.break_chain()
            return None
        if prev is None:
            return None  # restarted on purpose (after a large correction): keeps its interval
        mid = 0.5 * (prev + tc)
        pm = self.prev_mid
        self.prev_mid = mid
        if pm is None:
            return None
        d = mid - pm
        last = self.last_interval
        self.last_interval = d
        ratio = d / last - 1.0 if last > 0.0 else math.inf
        agree = abs(ratio) < self.consistency
        self.consistent = self.consistent + 1 if agree else 0
        return MidpointInterval(mid, pm, last, ratio, agree)

    def take_reference(self) -> None:
        """The SRE is anchored on this chain: later midpoints correct it."""
        self.referenced = True

    def clear_consistency(self) -> None:
        """Start counting consistent intervals again."""
        self.consistent = 0

    def break_chain(self) -> None:
        """A lost crossing: restart the midpoint chain; the SRE keeps its estimate and re-anchors
        on the next midpoint pair."""
        self.prev_mid = None
        self.last_interval = 0.0
        self.consistent = 0
        self.referenced = False

    def restart(self) -> None:
        """Start from scratch: the next crossing pairs with nothing before it."""
        self.prev_time = None
        self.break_chain()

    def restart_after_correction(self) -> None:
        """Restart after a large correction, keeping the last interval: the first interval of the
        new chain is checked against it."""
        d = self.last_interval
        self.restart()
        self.last_interval = d


class SpinEvents:
    """Feeds the SRE from the sun or the zero crossings; corrects the TRE's x4 with it; validity.

    sre / tre: the controller's estimators (operated through their methods). ratio: sqrt(-A B).
    settle_s: the TRE settle time before which no ZCD event reaches the SRE, s.
    State read by the controller: ``source`` (SRE_NONE / SRE_ZCD / SRE_SUN), ``valid`` and
    ``sun_count`` (accepted sun corrections, 16-bit wrapping).
    """

    __slots__ = ("sre", "tre", "ratio", "p_zcd", "settle_s", "accept", "restart_jump",
                 "x4_max", "pulses_to_enable", "valid_crossings", "valid_error", "stale_intervals",
                 "stale_min_s", "sun", "zcd", "source", "last_accept", "valid", "sun_count")

    def __init__(self, sre: Sre, tre: Tre, ratio: float, settle_s: float,
                 tunables: SdancTunables):
        tun = tunables
        self.sre = sre
        self.tre = tre
        self.ratio = ratio
        self.p_zcd = 0.5 / ratio
        self.settle_s = settle_s
        self.accept = tun.zcd_accept
        self.restart_jump = tun.zcd_restart_jump
        self.x4_max = tun.x4_rescale_max
        self.pulses_to_enable = tun.sun_pulses_to_enable
        self.valid_crossings = tun.spin_valid_crossings
        self.valid_error = tun.spin_valid_error
        self.stale_intervals = tun.stale_intervals
        self.stale_min_s = tun.stale_min_s
        self.sun = SunChain(tun)
        self.zcd = ZcdChain(tun)
        self.source = SRE_NONE
        self.last_accept = 0.0
        self.valid = False
        self.sun_count = 0

    def _correct(self, t_ev: float, p: float, confirmed: bool, t_prev: float) -> bool:
        """SRE correction at event t_ev; a corrected rate carries the TRE's misalignment state.

        Between corrections the TRE's x3 drifts at Omega^2 x4, and x4 learns whatever drift the
        accelerometers show: with Omega wrong, x4 converges to x4_true (omega_z / Omega)^2, so
        the product (the drift actually observed) is what the TRE knows. A correction of Omega
        (a jump of the estimate, not a change of the spin) would turn that into a wrong drift and
        an offset in omega_x_hat for the time x4 takes to re-learn (tens of seconds; the offset
        can hide the zero crossings at small nutation). x4 is rescaled by (Omega_before /
        Omega_after)^2 so that the drift rate is unchanged by the correction. t_prev: the
        previous cycle boundary, s (the rates are compared at the later of it and t_ev).
        """
        sre = self.sre
        t = t_prev if t_prev > t_ev else t_ev
        w_before = sre.rate(t)
        if not sre.update(t_ev, p, confirmed):
            return False
        w_after = sre.rate(t)
        if w_before != 0.0 and w_after != 0.0:
            f = (w_before / w_after) ** 2
            if f > self.x4_max:
                f = self.x4_max
            elif f < 1.0 / self.x4_max:
                f = 1.0 / self.x4_max
            self.tre.rescale_drift(f)
        return True

    def resync(self, t: float, sun_source: bool, sun_count: int) -> None:
        """Restart at t (s) after events were missed: the source the housekeeping says (sun, or
        the zero crossings when it was the sun and no longer is), the ZCD chain broken, the
        telemetered sun counter; the estimate counts as just accepted."""
        if sun_source:
            self.source = SRE_SUN
        elif self.source == SRE_SUN:
            self.source = SRE_ZCD
        self.zcd.break_chain()
        self.sun.clear_consistency()
        self.sun_count = sun_count & COUNTER_MASK
        self.last_accept = t

    def sun_pulse(self, t: float, t_prev: float) -> None:
        """One sun leading edge at t (s); t_prev: the previous cycle boundary, s."""
        sre = self.sre
        consistent = self.sun.observe(t, sre.rate(t))
        if self.source != SRE_SUN:
            if consistent >= self.pulses_to_enable - 1:
                self.source = SRE_SUN
                sre.anchor(t)
                self.last_accept = t
            return
        if self._correct(t, 1.0, False, t_prev):
            self.sun_count = (self.sun_count + 1) & COUNTER_MASK
        self.last_accept = t

    def crossing(self, tc: float, contiguous: bool, t_prev: float) -> None:
        """A confirmed crossing at tc (s); ``contiguous``: nothing was lost since the previous
        one; t_prev: the previous cycle boundary, s.

        A broken chain (a lost crossing) drops the SRE reference: the next midpoint anchors.
        An interval that disagrees with the one before (``zcd_accept``) re-references the SRE
        without a correction.
        """
        if self.source == SRE_SUN:
            return
        iv = self.zcd.push(tc, contiguous)
        if iv is None or iv.mid < self.settle_s:
            return  # nothing to judge, or the TRE transient: bookkeeping only
        sre = self.sre
        if not self.zcd.referenced:
            # the SRE's first ZCD reference: the previous midpoint (possibly before the settle
            # time; it only anchors), so the first event after the settle time corrects
            if self.source == SRE_NONE:
                self.source = SRE_ZCD
            sre.anchor(iv.prev_mid)
            self.zcd.take_reference()
            self.last_accept = tc
        if iv.last > 0.0 and abs(iv.ratio) >= self.accept:
            sre.anchor(iv.mid)
            return
        w_before = sre.rate(tc)
        if self._correct(iv.mid, self.p_zcd, iv.agree, t_prev):
            self.last_accept = tc
            if abs(sre.rate(tc) - w_before) > self.restart_jump * abs(w_before):
                # the TRE's phase lag depends on its Omega error (eqs. 28-29): crossings after a
                # large correction are shifted against those before it, so no interval may
                # straddle it. The crossing at tc was seen before the correction.
                self.zcd.restart_after_correction()
        else:
            self.zcd.clear_consistency()

    def _expected_interval(self, omega: float) -> float:
        """Expected time between events of the current source at spin omega (rad/s), s."""
        om = abs(omega)
        if om <= 0.0:
            return math.inf
        if self.source == SRE_SUN:
            return 2.0 * math.pi / om
        return math.pi / (om * self.ratio)

    def assess(self, t: float, omega: float) -> bool:
        """Validity of the spin estimate at t (s), spin estimate omega (rad/s); a stale sun
        estimate falls back to the zero crossings (the next crossing anchors)."""
        stale = max(self.stale_intervals * self._expected_interval(omega), self.stale_min_s)
        if self.source == SRE_NONE or t - self.last_accept > stale:
            if self.source == SRE_SUN and t - self.last_accept > stale:
                self.source = SRE_ZCD
                self.sun.clear_consistency()
                self.zcd.restart()
                self.sre.restart_acquisition()
                self.sre.drop_reference()  # no sun-to-crossing update
            self.valid = False
            self.zcd.clear_consistency()
        elif self.source == SRE_SUN:
            self.valid = True
        else:
            self.valid = (self.zcd.consistent >= self.valid_crossings
                          and abs(self.sre.last_e) < self.valid_error * 2.0 * math.pi * self.p_zcd)
        return self.valid
