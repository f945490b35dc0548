"""Thruster forces and torques about the true centre of mass, body axes.

Units: N, N*m, m, kg, m/s^2. Every torque is (r_thruster - r_cm) x F with r measured from the
geometric origin, so a centre-of-mass offset (paper: up to 2 cm) adds its disturbance torque
without a separate model.

Geometry (``params.SpinThrusters``, ``params.AxialThrusters``):

* spin-down pair: thruster 1 at (+L, 0, 0) pushing along -y, thruster 2 at (-L, 0, 0) pushing
  along +y: a couple about -z. Their levels are thrust_n * (1 + thrust_error[i]); unequal errors
  leave a net force along y.
* axial thrusters: thrust along -z at (+-L, 0, z_m). Thruster id +1 is at +x (torque +y) and
  uses thrust_error[0]; id -1 is at -x (torque -y) and uses thrust_error[1].

Thrust is on at its full level while commanded (no rise time): the integrator splits its steps at
every on/off instant.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import PlantParams

Vec3 = tuple[float, float, float]


def cross(a: Vec3, b: Vec3) -> Vec3:
    """a x b."""
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def _add(a: Vec3, b: Vec3) -> Vec3:
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


@dataclass(frozen=True)
class Thruster:
    """One thruster: position from the geometric origin (m) and force vector (N), body axes."""

    position: Vec3
    force: Vec3

    def torque_about(self, cm: Vec3) -> Vec3:
        """(r - r_cm) x F, N*m."""
        return cross(_sub(self.position, cm), self.force)


@dataclass(frozen=True)
class ActuatorSet:
    """The four thrusters of the true spacecraft and the point torques are taken about."""

    spin: tuple[Thruster, Thruster]
    axial_plus: Thruster
    axial_minus: Thruster
    cm_offset: Vec3
    mass_kg: float

    @classmethod
    def from_params(cls, params: PlantParams) -> ActuatorSet:
        st, at = params.spin_thrusters, params.axial_thrusters
        f1 = st.thrust_n * (1.0 + st.thrust_error[0])
        f2 = st.thrust_n * (1.0 + st.thrust_error[1])
        spin = (
            Thruster((st.lever_arm_m, 0.0, 0.0), (0.0, -f1, 0.0)),
            Thruster((-st.lever_arm_m, 0.0, 0.0), (0.0, f2, 0.0)),
        )
        fp = at.thrust_n * (1.0 + at.thrust_error[0])
        fm = at.thrust_n * (1.0 + at.thrust_error[1])
        plus = Thruster((at.lever_arm_m, 0.0, at.z_m), (0.0, 0.0, -fp))
        minus = Thruster((-at.lever_arm_m, 0.0, at.z_m), (0.0, 0.0, -fm))
        cm = tuple(float(x) for x in params.cm_offset_m)
        return cls(spin, plus, minus, cm, params.mass_kg)  # type: ignore[arg-type]

    def active(self, axial_thruster: int, spin_on: bool) -> list[Thruster]:
        """The thrusters firing for a command (axial id +1 / -1 / 0, spin pair on or off)."""
        if axial_thruster not in (-1, 0, 1):
            raise ValueError(f"axial_thruster must be +1, -1 or 0, got {axial_thruster!r}")
        out = list(self.spin) if spin_on else []
        if axial_thruster == 1:
            out.append(self.axial_plus)
        elif axial_thruster == -1:
            out.append(self.axial_minus)
        return out

    def wrench(self, axial_thruster: int, spin_on: bool) -> tuple[Vec3, Vec3]:
        """(torque about the centre of mass N*m, centre-of-mass acceleration m/s^2), body axes."""
        torque: Vec3 = (0.0, 0.0, 0.0)
        force: Vec3 = (0.0, 0.0, 0.0)
        for th in self.active(axial_thruster, spin_on):
            torque = _add(torque, th.torque_about(self.cm_offset))
            force = _add(force, th.force)
        m = self.mass_kg
        return torque, (force[0] / m, force[1] / m, force[2] / m)
