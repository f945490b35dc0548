"""The plant's hot loop, written once: right-hand side, RK4 segment and sun-fan scan.

Every function here is plain typed Python on floats and tuples of floats, in the subset numba
compiles. The same file is built three ways: as it is (the reference), by mypyc at install time
(setup.py: the module the plant imports, bit for bit the reference's results,
tests/sdanc/test_compiled.py) and by numba in ``kernel_jit`` (for long runs, equal within 1e-12).
Parameters and states travel as flat tuples whose slots are named below
(``dynamics.rhs_coefficients`` and ``SunSensor`` fill them); results are returned, never written
in place, except the edge buffer of ``rk4_scan``. Units: rad/s, rad, s, m, m/s^2, kg*m^2, W/rad^2.

Energy sink (see ``dynamics``): k = (dT/dt) / D multiplies wx and wy; it is evaluated as
-lambda (theta/H_t)^2 H_t^2 / D, with theta/H_t by a series below H_t/H_z = 1e-4 and H_t^2 / D on
scaled rates when H_t^2 would underflow.
"""

from __future__ import annotations

import math
from typing import Any, Final

Vec = tuple[float, ...]
"""A flat tuple of floats (the coefficient, sun-geometry and scan arrays below)."""
State = tuple[float, float, float, float, float, float, float, float, float]
"""(wx, wy, wz, q0, q1, q2, q3, u1, u2): rates rad/s, the attitude quaternion, the two
accelerometers' integrated velocities m/s."""

SERIES_BELOW: Final = 1e-4
"""Below this H_t / H_z, theta/H_t = (1 - u^2/3) / H_z (relative truncation error u^4/5)."""

HT2_SCALE_BELOW: Final = 1e-280
"""Below this H_t^2 (kg^2 m^4 / s^2), H_t^2 / D is evaluated on scaled rates (no underflow)."""

# slots of the right-hand-side coefficient array
# Euler terms (Iy - Iz)/Ix, (Iz - Ix)/Iy, (Ix - Iy)/Iz
EX: Final = 0
EY: Final = 1
EZ: Final = 2
# torque / inertia, rad/s^2
BX: Final = 3
BY: Final = 4
BZ: Final = 5
# accelerometer positions from the centre of mass (3 slots each), m
R1: Final = 6
R2: Final = 9
# common sensing axis (unit)
CX: Final = 12
CY: Final = 13
CZ: Final = 14
# r_i . c, m
RC1: Final = 15
RC2: Final = 16
# c . a0, m/s^2
CA1: Final = 17
CA2: Final = 18
LAM: Final = 19  # sink lambda, W/rad^2 (0: no sink)
# Ix - Ix^2/Iz, Iy - Iy^2/Iz, kg*m^2
DX: Final = 20
DY: Final = 21
# Ix^2, Iy^2 (kg^2 m^4), Iz (kg*m^2)
IX2: Final = 22
IY2: Final = 23
IZ: Final = 24
N_RHS: Final = 25

# slots of the sun-sensor geometry array and of its scan state
# inertial unit vector; rad, rad
SUN_X: Final = 0
SUN_Y: Final = 1
SUN_Z: Final = 2
FAN_START: Final = 3
FAN_WIDTH: Final = 4
N_SUN: Final = 5
# s, rad, rad, rad, 0/1
SCAN_T: Final = 0
SCAN_AZ: Final = 1
SCAN_FA: Final = 2
SCAN_FB: Final = 3
SCAN_INSIDE: Final = 4
N_SCAN: Final = 5

TWO_PI: Final = 2.0 * math.pi


def theta_over_ht(ht: float, hz: float) -> float:
    """theta / H_t with theta = atan2(H_t, H_z), 1/(N*m*s); the limit 1/H_z at H_t -> 0."""
    if ht < SERIES_BELOW * hz:
        u = ht / hz
        return (1.0 - u * u / 3.0) / hz
    return math.atan2(ht, hz) / ht


def sink_gain(c: Vec, wx: float, wy: float, wz: float) -> float:
    """k = (dT/dt) / D, 1/s: the multiplier of wx and wy in eqs. 41-42; 0 at wx = wy = 0."""
    lam = c[LAM]
    if lam == 0.0 or (wx == 0.0 and wy == 0.0):
        return 0.0
    wx2, wy2 = wx * wx, wy * wy
    ht2 = c[IX2] * wx2 + c[IY2] * wy2
    if ht2 > HT2_SCALE_BELOW:
        ratio = ht2 / (c[DX] * wx2 + c[DY] * wy2)
        ht = math.sqrt(ht2)
    else:
        m = max(abs(wx), abs(wy))
        ux, uy = wx / m, wy / m
        n2 = c[IX2] * ux * ux + c[IY2] * uy * uy
        ratio = n2 / (c[DX] * ux * ux + c[DY] * uy * uy)
        ht = m * math.sqrt(n2)
    toh = theta_over_ht(ht, c[IZ] * wz)
    return -lam * toh * toh * ratio


def rhs(c: Vec, wx: float, wy: float, wz: float, q0: float, q1: float, q2: float,
        q3: float) -> State:
    """(wx', wy', wz', q0'..q3', u1', u2') for coefficients ``c`` (see ``dynamics.make_rhs``)."""
    wx2, wy2 = wx * wx, wy * wy
    k = 0.0
    kz = 0.0
    lam = c[LAM]
    if lam != 0.0:
        ht2 = c[IX2] * wx2 + c[IY2] * wy2
        hzm = c[IZ] * wz
        if ht2 > HT2_SCALE_BELOW:
            ht = math.sqrt(ht2)
            if ht < SERIES_BELOW * hzm:
                u = ht / hzm
                toh = (1.0 - u * u / 3.0) / hzm
            else:
                toh = math.atan2(ht, hzm) / ht
            k = -lam * toh * toh * ht2 / (c[DX] * wx2 + c[DY] * wy2)
            kz = k * ht2 / (c[IZ] * hzm)
        elif wx != 0.0 or wy != 0.0:
            k = sink_gain(c, wx, wy, wz)  # kz = k H_t^2 / (Iz H_z) < 1e-280 k: below wz's last bit
    hx, hy, hz = 0.5 * wx, 0.5 * wy, 0.5 * wz
    cx, cy, cz = c[CX], c[CY], c[CZ]
    wc = cx * wx + cy * wy + cz * wz
    w2 = wx2 + wy2 + wz * wz
    return (
        c[EX] * wy * wz + c[BX] + k * wx,
        c[EY] * wz * wx + c[BY] + k * wy,
        c[EZ] * wx * wy + c[BZ] - kz,
        -(q1 * hx + q2 * hy + q3 * hz),
        q0 * hx + q2 * hz - q3 * hy,
        q0 * hy + q3 * hx - q1 * hz,
        q0 * hz + q1 * hy - q2 * hx,
        (c[R1] * wx + c[R1 + 1] * wy + c[R1 + 2] * wz) * wc - c[RC1] * w2 + c[CA1],
        (c[R2] * wx + c[R2 + 1] * wy + c[R2 + 2] * wz) * wc - c[RC2] * w2 + c[CA2],
    )


def body_sun_xy(sun: Vec, q0: float, q1: float, q2: float, q3: float) -> tuple[float, float]:
    """The x and y body components of the inertial sun direction, R(q)^T s (q body->inertial)."""
    sx, sy, sz = sun[SUN_X], sun[SUN_Y], sun[SUN_Z]
    bx = (1.0 - 2.0 * (q2 * q2 + q3 * q3)) * sx + 2.0 * (q1 * q2 + q0 * q3) * sy \
        + 2.0 * (q1 * q3 - q0 * q2) * sz
    by = 2.0 * (q1 * q2 - q0 * q3) * sx + (1.0 - 2.0 * (q1 * q1 + q3 * q3)) * sy \
        + 2.0 * (q2 * q3 + q0 * q1) * sz
    return bx, by


def azimuth_rate(sun: Vec, wx: float, wy: float, wz: float, q0: float, q1: float, q2: float,
                 q3: float) -> float:
    """d/dt of the sun's body azimuth atan2(s_y, s_x), rad/s (ds/dt = s x omega in body)."""
    bx, by = body_sun_xy(sun, q0, q1, q2, q3)
    sx, sy, sz = sun[SUN_X], sun[SUN_Y], sun[SUN_Z]
    bz = 2.0 * (q1 * q3 + q0 * q2) * sx + 2.0 * (q2 * q3 - q0 * q1) * sy \
        + (1.0 - 2.0 * (q1 * q1 + q2 * q2)) * sz
    dx = by * wz - bz * wy
    dy = bz * wx - bx * wz
    rho2 = bx * bx + by * by
    return (bx * dy - by * dx) / rho2 if rho2 > 0.0 else 0.0


def wrap(a: float) -> float:
    """a into [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


def hermite_root(f0: float, f1: float, m0: float, m1: float) -> float:
    """tau in [0, 1] where the cubic Hermite through (0, f0, m0), (1, f1, m1) vanishes.

    f0 and f1 have opposite signs (or f1 == 0); m0, m1 are slopes per unit tau. Safeguarded
    Newton: a step leaving the bracket bisects instead.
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


def rk4_scan(c: Vec, sun: Vec, y: State, t_a: float, t_b: float, n: int, scan: Vec,
             edges: Any) -> tuple[State, tuple[float, float, float, float, float], int]:
    """n classical RK4 steps of (t_b - t_a) / n from ``y``, watching the sun fan.

    c: right-hand-side coefficients (N_RHS). sun: sun geometry (N_SUN). y: the 9-float state
    (omega, q, u1, u2) at t_a; the quaternion is renormalised once per step. scan: the sun scan
    state at t_a (N_SCAN). edges: a float64 (>= 2n, 2) array receiving (edge time s, 1.0 entering
    / 0.0 leaving) in time order. Returns (state at t_b, scan state at t_b, number of edges).
    Step k ends at t_a + k h (the last exactly at t_b). An edge lies between two step ends where
    a fan boundary's relative azimuth changes sign by less than pi; it is placed by the cubic
    Hermite of the azimuth (values and exact rates at both ends).
    """
    h = (t_b - t_a) / n
    hh = 0.5 * h
    h6 = h / 6.0
    wx, wy, wz, q0, q1, q2, q3, u1, u2 = y
    start, width = sun[FAN_START], sun[FAN_WIDTH]
    pi = math.pi
    t_prev, az_prev, fa_prev, fb_prev, inside = scan
    ne = 0
    for step in range(1, n + 1):
        pw = (wx, wy, wz, q0, q1, q2, q3)
        a0, a1, a2, a3, a4, a5, a6, a7, a8 = rhs(c, wx, wy, wz, q0, q1, q2, q3)
        b0, b1, b2, b3, b4, b5, b6, b7, b8 = rhs(
            c, wx + hh * a0, wy + hh * a1, wz + hh * a2,
            q0 + hh * a3, q1 + hh * a4, q2 + hh * a5, q3 + hh * a6,
        )
        c0, c1, c2, c3, c4, c5, c6, c7, c8 = rhs(
            c, wx + hh * b0, wy + hh * b1, wz + hh * b2,
            q0 + hh * b3, q1 + hh * b4, q2 + hh * b5, q3 + hh * b6,
        )
        d0, d1, d2, d3, d4, d5, d6, d7, d8 = rhs(
            c, wx + h * c0, wy + h * c1, wz + h * c2,
            q0 + h * c3, q1 + h * c4, q2 + h * c5, q3 + h * c6,
        )
        wx += h6 * (a0 + 2.0 * (b0 + c0) + d0)
        wy += h6 * (a1 + 2.0 * (b1 + c1) + d1)
        wz += h6 * (a2 + 2.0 * (b2 + c2) + d2)
        q0 += h6 * (a3 + 2.0 * (b3 + c3) + d3)
        q1 += h6 * (a4 + 2.0 * (b4 + c4) + d4)
        q2 += h6 * (a5 + 2.0 * (b5 + c5) + d5)
        q3 += h6 * (a6 + 2.0 * (b6 + c6) + d6)
        u1 += h6 * (a7 + 2.0 * (b7 + c7) + d7)
        u2 += h6 * (a8 + 2.0 * (b8 + c8) + d8)
        s = 1.0 / math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        q0 *= s
        q1 *= s
        q2 *= s
        q3 *= s
        t = t_b if step == n else t_a + step * h
        bx, by = body_sun_xy(sun, q0, q1, q2, q3)
        az = math.atan2(by, bx)
        d = az - start + pi
        fa = d % TWO_PI - pi  # wrap(az - start), inlined
        fb = (d - width) % TWO_PI - pi
        cross_a = (fa >= 0.0) != (fa_prev >= 0.0) and abs(fa - fa_prev) < pi
        cross_b = (fb >= 0.0) != (fb_prev >= 0.0) and abs(fb - fb_prev) < pi
        if cross_a or cross_b:
            dt = t - t_prev
            daz = wrap(az - az_prev)
            m0 = azimuth_rate(sun, pw[0], pw[1], pw[2], pw[3], pw[4], pw[5], pw[6]) * dt
            m1 = azimuth_rate(sun, wx, wy, wz, q0, q1, q2, q3) * dt
            first = ne
            for boundary in range(2):
                crossed = cross_a if boundary == 0 else cross_b
                if not crossed:
                    continue
                f0 = fa_prev if boundary == 0 else fb_prev
                f1 = f0 + daz
                tau = hermite_root(f0, f1, m0, m1)
                rising = f1 > f0
                entering = rising if boundary == 0 else not rising
                edges[ne, 0] = t_prev + tau * dt
                edges[ne, 1] = 1.0 if entering else 0.0
                ne += 1
            if ne - first == 2:  # both boundaries in one step: the two edges in time order
                t0: float = edges[first, 0]
                k0: float = edges[first, 1]
                t1: float = edges[ne - 1, 0]
                k1: float = edges[ne - 1, 1]
                if (t0, k0) > (t1, k1):
                    edges[first, 0], edges[first, 1] = t1, k1
                    edges[ne - 1, 0], edges[ne - 1, 1] = t0, k0
            inside = 1.0 if fa >= 0.0 > fb else 0.0
        t_prev, az_prev, fa_prev, fb_prev = t, az, fa, fb
    return (wx, wy, wz, q0, q1, q2, q3, u1, u2), (t_prev, az_prev, fa_prev, fb_prev, inside), ne
