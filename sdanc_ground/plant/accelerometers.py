"""The two digital integrating accelerometers: specific force to wrapping accumulator counts.

Accelerometer 1 sits at (0, +r_y, 0) and accelerometer 2 at (0, -r_y, 0) from the geometric
origin, so at r_i = p_i - r_cm from the centre of mass (m); both sense along
c = (0, m, sqrt(1 - m^2)), m the misalignment (rad, eq. 5 with l = 0).

The specific force is the full kinematics of eq. 1, a_i = omega' x r_i + omega x (omega x r_i) + a0
(not the small-angle eq. 7), with omega' the full derivative (torques and sink terms) and a0 the
centre-of-mass acceleration from thrust. The integrated velocity V_i(t) = int_0^t c . a_i dt (m/s)
is carried by the integrator as u_i (the part not linear in omega'), and
V_i = u_i + (r_i x c) . (omega - omega_0) exactly (see ``dynamics.make_rhs``).

Output: the accumulator count floor(V_i / resolution) (true quantization: the remainder carries
over), reported modulo 2**counter_bits, after the faults of ``faults.py``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from ..params import PlantParams
from . import faults as flt
from .actuators import cross

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class AccelerometerGeometry:
    """Positions relative to the centre of mass (m, body), sensing axis (unit), quantum (m/s)."""

    positions: tuple[Vec3, Vec3]
    axis: Vec3
    resolution_mps: float
    counter_bits: int

    @classmethod
    def from_params(cls, params: PlantParams) -> AccelerometerGeometry:
        g = params.accelerometers
        cx, cy, cz = params.cm_offset_m
        m = g.misalignment_rad
        axis = (0.0, m, math.sqrt(1.0 - m * m))
        pos = ((-cx, g.radius_m - cy, -cz), (-cx, -g.radius_m - cy, -cz))
        return cls(pos, axis, g.resolution_mps, g.counter_bits)

    def lever(self, index: int) -> Vec3:
        """r_i x c, m: V_i gains (r_i x c) . delta omega from the omega' x r term."""
        return cross(self.positions[index], self.axis)

    def specific_force(self, index: int, omega: Vec3, omega_dot: Vec3, a0: Vec3) -> float:
        """c . a_i of eq. 1, m/s^2 (a reference helper; the integrator has its own copy)."""
        r = self.positions[index]
        wr = omega[0] * r[0] + omega[1] * r[1] + omega[2] * r[2]
        ww = omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2
        a = cross(omega_dot, r)
        acc = tuple(a[k] + wr * omega[k] - ww * r[k] + a0[k] for k in range(3))
        c = self.axis
        return acc[0] * c[0] + acc[1] * c[1] + acc[2] * c[2]


class AccelerometerPair:
    """The two sensors' outputs: true velocity -> counts, with faults and their frozen counts."""

    def __init__(self, geometry: AccelerometerGeometry, faults: Iterable[flt.AccFault] = ()):
        self.geometry = geometry
        self.faults = tuple(sorted(faults, key=lambda f: f.t_s))  # stable: onset order
        self._levers = (geometry.lever(0), geometry.lever(1))
        self._frozen: dict[int, int] = {}  # fault number -> count frozen at its t_s
        self._modulus = 1 << geometry.counter_bits

    def velocities(self, u: tuple[float, float], omega: Vec3, omega0: Vec3) -> tuple[float, float]:
        """True integrated velocities V_1, V_2 along the sensing axis, m/s (no faults)."""
        dw = (omega[0] - omega0[0], omega[1] - omega0[1], omega[2] - omega0[2])
        out = []
        for i in (0, 1):
            lv = self._levers[i]
            out.append(u[i] + lv[0] * dw[0] + lv[1] * dw[1] + lv[2] * dw[2])
        return out[0], out[1]

    def _count(self, index: int, t: float, v: float) -> int:
        """floor((V + integrated bias) / resolution): the unwrapped accumulator."""
        vb = v + flt.bias_velocity(self.faults, index, t)
        return math.floor(vb / self.geometry.resolution_mps)

    @property
    def awaiting_capture(self) -> bool:
        """Whether some dead fault has not been frozen yet."""
        return any(f.kind == "acc_dead" and n not in self._frozen
                   for n, f in enumerate(self.faults))

    def pending_captures(self, t_from: float, t_to: float) -> list[float]:
        """Onsets of dead faults not yet frozen with t_from < t_s < t_to (step split points)."""
        if not self.faults:
            return []
        return sorted(
            f.t_s for n, f in enumerate(self.faults)
            if f.kind == "acc_dead" and n not in self._frozen and t_from < f.t_s < t_to
        )

    def capture(self, t: float, v: tuple[float, float]) -> None:
        """Freeze every dead fault with t_s <= t not yet frozen at the count of V at t.

        Call at t = t_s (the plant splits its steps there), or at start for t_s <= t0.
        """
        for n, f in enumerate(self.faults):
            if f.kind == "acc_dead" and n not in self._frozen and f.t_s <= t:
                self._frozen[n] = self._count(f.index, t, v[f.index])

    def read(self, t: float, v: tuple[float, float]) -> tuple[tuple[int, int], tuple[bool, bool]]:
        """(raw wrapping counts, health bits) at time t for true velocities v (m/s)."""
        if not self.faults:  # every simulated cycle reads: the fault-free case skips the scans
            res, mod = self.geometry.resolution_mps, self._modulus
            return (math.floor(v[0] / res) % mod, math.floor(v[1] / res) % mod), (True, True)
        raws = []
        for i in (0, 1):
            count = self._count(i, t, v[i])
            for n, f in enumerate(self.faults):
                if f.kind == "acc_dead" and f.index == i and n in self._frozen:
                    count = self._frozen[n]
                    break
            raw = count % self._modulus
            raw = flt.apply_stuck_bits(self.faults, i, t, raw) % self._modulus
            raws.append(raw)
        health = (flt.healthy(self.faults, 0, t), flt.healthy(self.faults, 1, t))
        return (raws[0], raws[1]), health
