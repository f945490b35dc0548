"""The acquisition sun sensor on the rotor: pulse edges timed from the true attitude.

The field of view is a fan ``clock_width_deg`` wide in body azimuth about z, from
``mount_azimuth_deg`` to mount + width, and 180 deg in cone (every elevation). A pulse lasts while
the sun's body azimuth atan2(s_y, s_x) is inside the fan. Edges are located within each
integrator step by cubic Hermite interpolation of the azimuth (its values and exact rates at the
two step ends; the rate is d/dt atan2(s_y, s_x) with ds/dt = s x omega), solved by safeguarded
Newton: the timing error is far below 1 us at the plant's step (see ``integrator``). Both fan
boundaries are tested independently, so a pulse shorter than one step is still seen.

A pulse whose leading edge came before the eclipse exit time (or before the start, when the sun
is already in the fan) is not reported. Units: s, rad; the sun direction is a unit vector in the
inertial frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from ..params import SunSensorGeometry

Vec3 = tuple[float, float, float]
TWO_PI = 2.0 * math.pi


def _body_sun(state: Sequence[float], s: Vec3) -> Vec3:
    """R(q)^T s: inertial s in body axes; state = (wx, wy, wz, q0, q1, q2, q3, ...)."""
    w, x, y, z = state[3], state[4], state[5], state[6]
    sx, sy, sz = s
    return (
        (1.0 - 2.0 * (y * y + z * z)) * sx + 2.0 * (x * y + w * z) * sy
        + 2.0 * (x * z - w * y) * sz,
        2.0 * (x * y - w * z) * sx + (1.0 - 2.0 * (x * x + z * z)) * sy
        + 2.0 * (y * z + w * x) * sz,
        2.0 * (x * z + w * y) * sx + 2.0 * (y * z - w * x) * sy
        + (1.0 - 2.0 * (x * x + y * y)) * sz,
    )


def azimuth_rate(state: Sequence[float], s: Vec3) -> float:
    """d/dt of the sun's body azimuth, rad/s, for a plant state (wx, wy, wz, q0..q3, ...)."""
    bx, by, bz = _body_sun(state, s)
    wx, wy, wz = state[0], state[1], state[2]
    dx = by * wz - bz * wy
    dy = bz * wx - bx * wz
    rho2 = bx * bx + by * by
    return (bx * dy - by * dx) / rho2 if rho2 > 0.0 else 0.0


def _wrap(a: float) -> float:
    """a into [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


def _hermite_root(f0: float, f1: float, m0: float, m1: float) -> float:
    """tau in [0, 1] where the cubic Hermite through (0, f0, m0), (1, f1, m1) vanishes.

    f0 and f1 have opposite signs (or f1 == 0); m0, m1 are slopes per unit tau.
    """
    lo, hi = 0.0, 1.0
    flo = f0
    tau = f0 / (f0 - f1) if f0 != f1 else 0.5
    for _ in range(60):
        t2 = tau * tau
        t3 = t2 * tau
        p = (2 * t3 - 3 * t2 + 1) * f0 + (t3 - 2 * t2 + tau) * m0 + (3 * t2 - 2 * t3) * f1 \
            + (t3 - t2) * m1
        if p == 0.0:
            return tau
        if (p > 0.0) == (flo > 0.0):
            lo, flo = tau, p
        else:
            hi = tau
        dp = (6 * t2 - 6 * tau) * (f0 - f1) + (3 * t2 - 4 * tau + 1) * m0 + (3 * t2 - 2 * tau) * m1
        nxt = tau - p / dp if dp != 0.0 else 0.5 * (lo + hi)
        if not lo < nxt < hi:
            nxt = 0.5 * (lo + hi)
        if abs(nxt - tau) < 1e-14:
            return nxt
        tau = nxt
    return tau


class SunSensor:
    """Scans the plant's step-end states for fan crossings and collects completed pulses."""

    def __init__(
        self,
        geometry: SunSensorGeometry,
        sun_inertial: Vec3,
        eclipse_exit_s: float,
        t0: float,
        state0: Sequence[float],
    ):
        n = math.sqrt(sum(c * c for c in sun_inertial))
        if not n > 0.0:
            raise ValueError("sun direction must be a nonzero vector")
        self.sun: Vec3 = (sun_inertial[0] / n, sun_inertial[1] / n, sun_inertial[2] / n)
        self.start = math.radians(geometry.mount_azimuth_deg)
        self.width = math.radians(geometry.clock_width_deg)
        if not 0.0 < self.width < math.pi:
            raise ValueError("sun sensor clock width must be in (0, 180) deg")
        self.eclipse_exit_s = float(eclipse_exit_s)
        self._t = t0
        self._state = tuple(state0)
        self._az = self._azimuth(self._state)
        self._fa, self._fb = self._rel(self._az)
        self._inside = self._fa >= 0.0 > self._fb
        self._lead: float | None = None  # a pulse already under way at start has no leading edge
        self._pulses: list[tuple[float, float]] = []

    def _azimuth(self, state: Sequence[float]) -> float:
        bx, by, _ = _body_sun(state, self.sun)
        return math.atan2(by, bx)

    def _rel(self, az: float) -> tuple[float, float]:
        d = az - self.start
        return _wrap(d), _wrap(d - self.width)

    @property
    def inside(self) -> bool:
        """Whether the sun is in the fan at the last observed instant."""
        return self._inside

    def observe(self, times: Sequence[float], states: Sequence[Sequence[float]]) -> None:
        """Take the step-end states ``states`` at ``times`` (increasing, after the last seen)."""
        sun = self.sun
        atan2 = math.atan2
        pi, two_pi = math.pi, TWO_PI
        start, width = self.start, self.width
        t_prev, st_prev, az_prev, fa_prev, fb_prev = (
            self._t, self._state, self._az, self._fa, self._fb
        )
        for t, st in zip(times, states, strict=True):
            w, x, y, z = st[3], st[4], st[5], st[6]
            sx, sy, sz = sun
            bx = (1.0 - 2.0 * (y * y + z * z)) * sx + 2.0 * (x * y + w * z) * sy \
                + 2.0 * (x * z - w * y) * sz
            by = 2.0 * (x * y - w * z) * sx + (1.0 - 2.0 * (x * x + z * z)) * sy \
                + 2.0 * (y * z + w * x) * sz
            az = atan2(by, bx)
            d = az - start + pi
            fa = d % two_pi - pi  # _wrap(az - start), inlined
            fb = (d - width) % two_pi - pi
            cross_a = (fa >= 0.0) != (fa_prev >= 0.0) and abs(fa - fa_prev) < pi
            cross_b = (fb >= 0.0) != (fb_prev >= 0.0) and abs(fb - fb_prev) < pi
            if cross_a or cross_b:
                self._crossings(t_prev, st_prev, az_prev, fa_prev, fb_prev, t, st, az,
                                cross_a, cross_b)
                self._inside = fa >= 0.0 > fb
            t_prev, st_prev, az_prev, fa_prev, fb_prev = t, st, az, fa, fb
        self._t, self._state, self._az, self._fa, self._fb = (
            t_prev, st_prev, az_prev, fa_prev, fb_prev
        )

    def _crossings(self, t0, st0, az0, fa0, fb0, t1, st1, az1, cross_a, cross_b) -> None:
        h = t1 - t0
        daz = _wrap(az1 - az0)
        m0 = azimuth_rate(st0, self.sun) * h
        m1 = azimuth_rate(st1, self.sun) * h
        events = []
        for crossed, f0, is_start in ((cross_a, fa0, True), (cross_b, fb0, False)):
            if not crossed:
                continue
            f1 = f0 + daz
            tau = _hermite_root(f0, f1, m0, m1)
            rising = f1 > f0
            entering = rising if is_start else not rising
            events.append((t0 + tau * h, entering))
        events.sort()
        for t_edge, entering in events:
            if entering:
                self._lead = t_edge
            else:
                lead = self._lead
                if lead is not None and lead >= self.eclipse_exit_s:
                    self._pulses.append((lead, t_edge - lead))
                self._lead = None

    def pop(self) -> list[tuple[float, float]]:
        """(leading-edge time s, width s) of pulses completed since the last pop, oldest first."""
        out, self._pulses = self._pulses, []
        return out
