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

The hot loop's arithmetic (right-hand side, sink gain) lives in ``kernel``, compiled; this module
builds its coefficients and keeps the truth quantities.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..params import Inertia
from . import kernel

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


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
    """k = (dT/dt) / D, 1/s: the multiplier of wx and wy in eqs. 41-42 (``kernel.sink_gain``).

    Finite at every transverse rate and 0 when lam == 0 or wx == wy == 0.
    """
    zero = (0.0, 0.0, 0.0)
    c = rhs_coefficients(RhsTerms(inertia, lam, zero, (zero, zero), (0.0, 0.0, 1.0), (0.0, 0.0)))
    return kernel.sink_gain(c, float(wx), float(wy), float(wz))


def rhs_coefficients(terms: RhsTerms) -> tuple[float, ...]:
    """The flat coefficient tuple of ``kernel.rhs`` for one segment (slots named there)."""
    ine = terms.inertia
    ix, iy, iz = ine.ix, ine.iy, ine.iz
    c = [0.0] * kernel.N_RHS
    c[kernel.EX], c[kernel.EY], c[kernel.EZ] = (iy - iz) / ix, (iz - ix) / iy, (ix - iy) / iz
    mx, my, mz = terms.torque
    c[kernel.BX], c[kernel.BY], c[kernel.BZ] = mx / ix, my / iy, mz / iz
    r1, r2 = terms.acc_r
    cx, cy, cz = terms.acc_c
    c[kernel.R1:kernel.R1 + 3] = r1
    c[kernel.R2:kernel.R2 + 3] = r2
    c[kernel.CX], c[kernel.CY], c[kernel.CZ] = cx, cy, cz
    c[kernel.RC1] = r1[0] * cx + r1[1] * cy + r1[2] * cz
    c[kernel.RC2] = r2[0] * cx + r2[1] * cy + r2[2] * cz
    c[kernel.CA1], c[kernel.CA2] = terms.acc_ca0
    c[kernel.LAM] = terms.sink_lambda
    c[kernel.DX], c[kernel.DY] = sink_coefficients(ine)
    c[kernel.IX2], c[kernel.IY2], c[kernel.IZ] = ix * ix, iy * iy, iz
    return tuple(float(v) for v in c)


def make_rhs(terms: RhsTerms) -> Callable[..., tuple[float, ...]]:
    """The right-hand side f(wx, wy, wz, q0, q1, q2, q3) -> 9 derivatives for one segment.

    Returns (wx', wy', wz', q0', q1', q2', q3', u1', u2') with u_i' the part of the accelerometer
    specific force c . a_i (eq. 1) that is not linear in omega-dot:
    u_i' = (omega . r_i)(omega . c) - |omega|^2 (r_i . c) + c . a0. The omega-dot part
    c . (omega' x r_i) = omega' . (r_i x c) integrates exactly to (r_i x c) . delta omega under
    the same RK4 (its stages are the omega stages), so V_i = u_i + (r_i x c) . (omega - omega_0)
    is the RK4 integral of the full c . a_i. The arithmetic is ``kernel.rhs`` (the integrator
    calls that directly).
    """
    if terms.sink_lambda != 0.0:
        check_sink_body(terms.inertia)
    c = rhs_coefficients(terms)

    def rhs(wx, wy, wz, q0, q1, q2, q3):
        return kernel.rhs(c, wx, wy, wz, q0, q1, q2, q3)

    return rhs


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


def dissipation_power(lam: float, nutation_rad: float) -> float:
    """-dT/dt = lambda theta_n^2, W (>= 0 when dissipating); theta_n from ``nutation_angle``."""
    return lam * nutation_rad * nutation_rad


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
