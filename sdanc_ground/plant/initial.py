"""Initial state, dissipation constant and sun direction from people's units.

The inertial frame has +Z along the initial angular momentum H. Units: rad/s, rad, W/rad^2.
"""

from __future__ import annotations

import math

from ..params import Inertia

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def initial_omega(inertia: Inertia, spin: float, nutation: float, phase: float) -> Vec3:
    """Body rates for spin rate ``spin`` (rad/s, = wz), nutation angle and transverse phase (rad).

    |H_t| = tan(nutation) Iz wz, with the transverse rate (wx, wy) along angle ``phase`` from
    body x; then atan2(|H_t|, H_z) is the nutation angle exactly.
    """
    if not 0.0 <= nutation < 0.5 * math.pi:
        raise ValueError(f"nutation angle must be in [0, pi/2), got {nutation!r} rad")
    c, s = math.cos(phase), math.sin(phase)
    ht = math.tan(nutation) * inertia.iz * spin
    wt = ht / math.hypot(inertia.ix * c, inertia.iy * s)
    return wt * c, wt * s, spin


def attitude_with_momentum_on_z(inertia: Inertia, omega: Vec3) -> Quat:
    """Body -> inertial quaternion (scalar first) putting H along inertial +Z.

    The smallest rotation taking the body direction of H onto +Z (the rotation about Z is free;
    this choice puts the body x axis as near inertial X as that allows).
    """
    hx, hy, hz = inertia.ix * omega[0], inertia.iy * omega[1], inertia.iz * omega[2]
    n = math.sqrt(hx * hx + hy * hy + hz * hz)
    if n == 0.0:
        return 1.0, 0.0, 0.0, 0.0
    ux, uy, uz = hx / n, hy / n, hz / n
    if uz < -1.0 + 1e-12:  # H along -z: half turn about x
        return 0.0, 1.0, 0.0, 0.0
    # q = (1 + u.z, u x z) normalised, u x z = (uy, -ux, 0)
    w, x, y = 1.0 + uz, uy, -ux
    m = math.sqrt(w * w + x * x + y * y)
    return w / m, x / m, y / m, 0.0


def dissipation_lambda(power_w: float, reference_nutation: float) -> float:
    """lambda of eq. 44, W/rad^2: power_w dissipated at ``reference_nutation`` rad."""
    if not reference_nutation > 0.0:
        raise ValueError("reference nutation angle must be positive")
    return power_w / (reference_nutation * reference_nutation)


def sun_direction(elevation: float, azimuth: float) -> Vec3:
    """Unit sun vector, inertial: (cos el cos az, cos el sin az, sin el); angles in rad."""
    ce = math.cos(elevation)
    return ce * math.cos(azimuth), ce * math.sin(azimuth), math.sin(elevation)
