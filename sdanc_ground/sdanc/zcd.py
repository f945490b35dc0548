"""ZCD: zero crossings of the estimated omega_x.

A crossing is looked for only while omega_t_hat = sqrt(wx^2 + wy^2) exceeds the threshold (the
estimate is trusted only with enough nutation). Two protections against noise:

* hysteresis: after a crossing, the next one is armed only once omega_x_hat has gone beyond
  ``zcd_hysteresis * omega_t_hat`` on the new side, and it is confirmed only when omega_x_hat
  reaches the same level on the opposite side. Chatter around zero in between does not count;
  the time reported is that of the last sign change before confirmation, linearly interpolated
  between the two cycle samples that straddle it (s on the SCLK time base).
* minimum spacing: a confirmed crossing closer than ``zcd_min_spacing`` of the expected half
  nutation period pi / (Omega sqrt(-A B)) to the previous one is discarded (0.5 tolerates a spin
  estimate 33% low).

Every crossing (both directions) is reported: successive crossings are half a nutation period
apart, which is the p = 0.5 / sqrt(-A B) of eq. 36 used by the SRE.

Continuity: after each reported crossing ``contiguous`` says whether it follows the previously
reported one with nothing lost in between (the detector stayed armed, the hysteresis kept the
directions alternating, no crossing was discarded by the minimum spacing). The controller
pairs only contiguous crossings (their midpoints are the omega_x_hat extrema; see controller.py).
Scalar Python, about 1 us per cycle.
"""

from __future__ import annotations

import math

from .tunables import SdancTunables


class Zcd:
    """Zero-crossing detector state. ratio: sqrt(-A B). threshold: on omega_t_hat, rad/s.

    tunables: ``zcd_hysteresis`` and ``zcd_min_spacing``.
    """

    __slots__ = ("ratio", "threshold", "hysteresis", "min_spacing", "sign", "prev_t", "prev_x",
                 "candidate", "last", "count", "broken", "contiguous")

    def __init__(self, ratio: float, threshold: float, tunables: SdancTunables | None = None):
        tun = tunables or SdancTunables()
        self.ratio = ratio
        self.threshold = threshold
        self.hysteresis = tun.zcd_hysteresis
        self.min_spacing = tun.zcd_min_spacing
        self.sign = 0
        self.prev_t = 0.0
        self.prev_x: float | None = None
        self.candidate: float | None = None
        self.last: float | None = None
        self.count = 0
        self.broken = True
        self.contiguous = False

    def resync(self, t: float, wx: float) -> None:
        """Restart at t (s) from a telemetered omega_x (rad/s): the chain is broken (crossings
        were not seen) and the sign is taken afresh."""
        self.prev_x = wx
        self.prev_t = t
        self.sign = 0
        self.candidate = None
        self.broken = True

    def step(self, t: float, wx: float, wy: float, omega: float):
        """Feed one sample; return the time (s) of a newly confirmed crossing or None."""
        px = self.prev_x
        pt = self.prev_t
        self.prev_x = wx
        self.prev_t = t
        wt = math.sqrt(wx * wx + wy * wy)
        if wt <= self.threshold:
            self.broken = True
            self.sign = 0
            self.candidate = None
            self.prev_x = None
            return None
        h = self.hysteresis * wt
        if self.sign == 0:
            if wx > h:
                self.sign = 1
            elif wx < -h:
                self.sign = -1
            self.candidate = None
            return None
        if px is not None and ((px > 0.0 >= wx) or (px < 0.0 <= wx) or px == 0.0):
            if px == wx:
                self.candidate = pt
            else:
                self.candidate = pt + (t - pt) * px / (px - wx)
        if (self.sign > 0 and wx < -h) or (self.sign < 0 and wx > h):
            self.sign = -self.sign
            tc = self.candidate if self.candidate is not None else t
            self.candidate = None
            om = abs(omega)
            if self.last is not None and om > 0.0:
                half = math.pi / (om * self.ratio)
                if tc - self.last < self.min_spacing * half:
                    self.broken = True
                    return None
            self.last = tc
            self.count += 1
            self.contiguous = not self.broken
            self.broken = False
            return tc
        return None
