"""Rotational dynamics of the true spacecraft: Euler's equations, the energy sink, attitude.

Body axes are the principal axes. Units: omega rad/s, inertia kg*m^2, torque N*m, power W,
energy J, momentum N*m*s, angles rad, time s. The quaternion is scalar first and rotates body
vectors into the inertial frame (v_i = q v_b q*), so dq/dt = q (x) (0, omega) / 2.

Energy sink (paper eqs. 41-44, DESIGN errata): with dT/dt = -lambda theta^2, theta the nutation
angle atan2(|H_t|, H_z), and D = (Ix - Ix^2/Iz) wx^2 + (Iy - Iy^2/Iz) wy^2,

    wx' += (dT/dt / D) wx,   wy' += (dT/dt / D) wy,   wz' -= (dT/dt / D) H_t^2 / (Iz H_z),

which change T at exactly dT/dt and leave |H| unchanged. The ratio dT/dt / D is 0/0 at zero
nutation; it is evaluated as -lambda (theta/H_t)^2 (H_t^2 / D): theta/H_t by a series below
H_t/H_z = 1e-4 (tending to 1/H_z), and H_t^2/D, homogeneous of degree 0 in (wx, wy), after
scaling (wx, wy) when their squares would underflow. At wx = wy = 0 exactly the added terms are 0.
The model needs H_z > 0 (eq. 43 divides by wz) and D != 0 (a prolate or an oblate body).

The derivative functions made here are the hot loop's right-hand side: plain Python floats on
purpose (a numpy call per scalar costs more than the arithmetic).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..params import Inertia

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

_SERIES_BELOW = 1e-4
"""Below this H_t / H_z, theta/H_t = (1 - u^2/3) / H_z (relative truncation error u^4/5)."""

_HT2_SCALE_BELOW = 1e-280
"""Below this H_t^2 (kg^2 m^4 / s^2), H_t^2 / D is evaluated on scaled rates (no underflow)."""


@dataclass(frozen=True)
class RhsTerms:
    """Everything the right-hand side needs over one segment of constant actuator state.

    inertia: principal moments, kg*m^2. sink_lambda: lambda of eq. 44, W/rad^2 (0: no sink).
    torque: body torque about the centre of mass, N*m. acc_r: the two accelerometer positions
    relative to the centre of mass, body, m. acc_c: their common sensing axis (unit). acc_ca0:
    c . a0 for each, m/s^2 (a0 the centre-of-mass acceleration from thrust, body).
    """

    inertia: Inertia
    sink_lambda: float
    torque: Vec3
    acc_r: tuple[Vec3, Vec3]
    acc_c: Vec3
    acc_ca0: tuple[float, float]


def sink_coefficients(inertia: Inertia) -> tuple[float, float]:
    """(Ix - Ix^2/Iz, Iy - Iy^2/Iz), kg*m^2: D = dx wx^2 + dy wy^2."""
    ix, iy, iz = inertia.ix, inertia.iy, inertia.iz
    return ix - ix * ix / iz, iy - iy * iy / iz


def check_sink_body(inertia: Inertia) -> None:
    """Refuse a body whose D can vanish at nonzero transverse rate (Iz between Ix and Iy)."""
    dx, dy = sink_coefficients(inertia)
    if dx * dy <= 0.0:
        raise ValueError(
            "energy sink needs Iz below both or above both of Ix, Iy "
            f"(got Ix={inertia.ix}, Iy={inertia.iy}, Iz={inertia.iz}): D of eqs. 41-43 would vanish"
        )


def sink_gain(inertia: Inertia, lam: float, wx: float, wy: float, wz: float) -> float:
    """k = (dT/dt) / D, 1/s: the multiplier of wx and wy in eqs. 41-42.

    Finite at every transverse rate and 0 when lam == 0 or wx == wy == 0. A reference helper: the
    hot loop inlines the same arithmetic and calls this only when H_t^2 would underflow.
    """
    if lam == 0.0 or (wx == 0.0 and wy == 0.0):
        return 0.0
    ix, iy, iz = inertia.ix, inertia.iy, inertia.iz
    dx, dy = sink_coefficients(inertia)
    wx2, wy2 = wx * wx, wy * wy
    ht2 = ix * ix * wx2 + iy * iy * wy2
    if ht2 > _HT2_SCALE_BELOW:
        ratio = ht2 / (dx * wx2 + dy * wy2)
        ht = math.sqrt(ht2)
    else:
        m = max(abs(wx), abs(wy))
        ux, uy = wx / m, wy / m
        n2 = ix * ix * ux * ux + iy * iy * uy * uy
        ratio = n2 / (dx * ux * ux + dy * uy * uy)
        ht = m * math.sqrt(n2)
    toh = _theta_over_ht(ht, iz * wz)
    return -lam * toh * toh * ratio


def _theta_over_ht(ht: float, hz: float) -> float:
    """theta / H_t with theta = atan2(H_t, H_z), 1/(N*m*s); the limit 1/H_z at H_t -> 0."""
    if ht < _SERIES_BELOW * hz:
        u = ht / hz
        return (1.0 - u * u / 3.0) / hz
    return math.atan2(ht, hz) / ht


def make_rhs(terms: RhsTerms) -> Callable[..., tuple[float, ...]]:
    """The right-hand side f(wx, wy, wz, q0, q1, q2, q3) -> 9 derivatives for one segment.

    Returns (wx', wy', wz', q0', q1', q2', q3', u1', u2') with u_i' the part of the accelerometer
    specific force c . a_i (eq. 1) that is not linear in omega-dot:
    u_i' = (omega . r_i)(omega . c) - |omega|^2 (r_i . c) + c . a0. The omega-dot part
    c . (omega' x r_i) = omega' . (r_i x c) integrates exactly to (r_i x c) . delta omega under
    the same RK4 (its stages are the omega stages), so V_i = u_i + (r_i x c) . (omega - omega_0)
    is the RK4 integral of the full c . a_i.
    """
    ine = terms.inertia
    ix, iy, iz = ine.ix, ine.iy, ine.iz
    ex, ey, ez = (iy - iz) / ix, (iz - ix) / iy, (ix - iy) / iz
    mx, my, mz = terms.torque
    bx, by, bz = mx / ix, my / iy, mz / iz
    (r1x, r1y, r1z), (r2x, r2y, r2z) = terms.acc_r
    cx, cy, cz = terms.acc_c
    rc1 = r1x * cx + r1y * cy + r1z * cz
    rc2 = r2x * cx + r2y * cy + r2z * cz
    ca1, ca2 = terms.acc_ca0
    lam = terms.sink_lambda

    # Two closures on purpose: this is the integrator's innermost call (four per RK4 step), and
    # without an energy sink the sink terms and their branch are left out altogether.
    if lam == 0.0:

        def rhs(wx, wy, wz, q0, q1, q2, q3):
            hx, hy, hz = 0.5 * wx, 0.5 * wy, 0.5 * wz
            wc = cx * wx + cy * wy + cz * wz
            w2 = wx * wx + wy * wy + wz * wz
            return (
                ex * wy * wz + bx,
                ey * wz * wx + by,
                ez * wx * wy + bz,
                -(q1 * hx + q2 * hy + q3 * hz),
                q0 * hx + q2 * hz - q3 * hy,
                q0 * hy + q3 * hx - q1 * hz,
                q0 * hz + q1 * hy - q2 * hx,
                (r1x * wx + r1y * wy + r1z * wz) * wc - rc1 * w2 + ca1,
                (r2x * wx + r2y * wy + r2z * wz) * wc - rc2 * w2 + ca2,
            )

        return rhs

    check_sink_body(ine)
    dx, dy = sink_coefficients(ine)
    ix2, iy2 = ix * ix, iy * iy
    sqrt, atan2 = math.sqrt, math.atan2
    series_below, scale_below = _SERIES_BELOW, _HT2_SCALE_BELOW

    def rhs_sink(wx, wy, wz, q0, q1, q2, q3):
        wx2, wy2 = wx * wx, wy * wy
        ht2 = ix2 * wx2 + iy2 * wy2
        hzm = iz * wz
        if ht2 > scale_below:
            ht = sqrt(ht2)
            if ht < series_below * hzm:
                u = ht / hzm
                toh = (1.0 - u * u / 3.0) / hzm
            else:
                toh = atan2(ht, hzm) / ht
            k = -lam * toh * toh * ht2 / (dx * wx2 + dy * wy2)
            kz = k * ht2 / (iz * hzm)
        elif wx == 0.0 and wy == 0.0:
            k = kz = 0.0
        else:
            k = sink_gain(ine, lam, wx, wy, wz)
            kz = 0.0  # k * H_t^2 / (Iz H_z) < 1e-280 k: below the last bit of wz'
        hx, hy, hz = 0.5 * wx, 0.5 * wy, 0.5 * wz
        wc = cx * wx + cy * wy + cz * wz
        w2 = wx2 + wy2 + wz * wz
        return (
            ex * wy * wz + bx + k * wx,
            ey * wz * wx + by + k * wy,
            ez * wx * wy + bz - kz,
            -(q1 * hx + q2 * hy + q3 * hz),
            q0 * hx + q2 * hz - q3 * hy,
            q0 * hy + q3 * hx - q1 * hz,
            q0 * hz + q1 * hy - q2 * hx,
            (r1x * wx + r1y * wy + r1z * wz) * wc - rc1 * w2 + ca1,
            (r2x * wx + r2y * wy + r2z * wz) * wc - rc2 * w2 + ca2,
        )

    return rhs_sink


# --- truth quantities (not in the hot loop) ----------------------------------------------------


def angular_momentum_body(inertia: Inertia, omega: Vec3) -> Vec3:
    """H = I omega in body axes, N*m*s."""
    return inertia.ix * omega[0], inertia.iy * omega[1], inertia.iz * omega[2]


def nutation_angle(inertia: Inertia, omega: Vec3) -> float:
    """theta_n = atan2(|H_t|, H_z), rad: the angle between H and body z."""
    hx, hy, hz = angular_momentum_body(inertia, omega)
    return math.atan2(math.hypot(hx, hy), hz)


def kinetic_energy(inertia: Inertia, omega: Vec3) -> float:
    """T = (Ix wx^2 + Iy wy^2 + Iz wz^2) / 2, J."""
    wx, wy, wz = omega
    return 0.5 * (inertia.ix * wx * wx + inertia.iy * wy * wy + inertia.iz * wz * wz)


def momentum_magnitude(inertia: Inertia, omega: Vec3) -> float:
    """|H|, N*m*s."""
    hx, hy, hz = angular_momentum_body(inertia, omega)
    return math.sqrt(hx * hx + hy * hy + hz * hz)


def dissipation_power(inertia: Inertia, lam: float, omega: Vec3) -> float:
    """-dT/dt = lambda theta_n^2, W (>= 0 when dissipating)."""
    th = nutation_angle(inertia, omega)
    return lam * th * th


def rotate(q: Quat, v: Vec3) -> Vec3:
    """q v q*: a body vector into the inertial frame (q scalar first)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 (q_v x v); v' = v + w t + q_v x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def rotate_inverse(q: Quat, v: Vec3) -> Vec3:
    """q* v q: an inertial vector into body axes."""
    return rotate((q[0], -q[1], -q[2], -q[3]), v)


def inertial_momentum(inertia: Inertia, omega: Vec3, q: Quat) -> Vec3:
    """Angular momentum in the inertial frame, N*m*s."""
    return rotate(q, angular_momentum_body(inertia, omega))
