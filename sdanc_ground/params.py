"""Spacecraft and controller parameters, and the reference configuration.

All quantities are SI: kg, m, kg*m^2, N, N*m, s, rad, rad/s. The paper gives ratios and results
rather than every mass property; the reference values below are chosen so that the paper's
numbers come out together (see ``REFERENCE_RATIONALE``).

Two families live here and never mix:

* ``PlantParams``: the true spacecraft, known only to ``plant/`` (DESIGN.md principle 3).
* ``ControllerParams``: what the onboard SDANC believes (nominal inertias, accelerometer geometry,
  gains, thresholds). The ground replay reruns the SDANC with these, possibly overridden
  ("what-if": corrected inertia, other deadbands).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

RPM = 2.0 * math.pi / 60.0
"""rad/s per rpm."""

DEG = math.pi / 180.0
"""rad per degree."""


@dataclass(frozen=True)
class Inertia:
    """Principal moments of inertia, kg*m^2. The body is prolate: iz < ix, iy."""

    ix: float
    iy: float
    iz: float

    @property
    def a(self) -> float:
        """A of eq. 23, (Iy - Iz) / Ix (> 0 for a prolate body)."""
        return (self.iy - self.iz) / self.ix

    @property
    def b(self) -> float:
        """B of eq. 23, (Iz - Ix) / Iy (< 0 for a prolate body)."""
        return (self.iz - self.ix) / self.iy

    @property
    def transverse(self) -> float:
        """Mean transverse inertia It = (Ix + Iy) / 2, kg*m^2."""
        return 0.5 * (self.ix + self.iy)

    def km(self, radius_m: float) -> float:
        """k_m of eq. 9, m: accelerometer output per unit omega_x, (Ix + Iy - Iz)/(Iy - Iz) r_y."""
        return (self.ix + self.iy - self.iz) / (self.iy - self.iz) * radius_m

    def nutation_ratio(self) -> float:
        """sqrt(-A B): body nutation frequency over spin rate (lambda / omega_z)."""
        return math.sqrt(-self.a * self.b)


@dataclass(frozen=True)
class SpinThrusters:
    """The two spin-down thrusters: a couple about -z.

    Each sits at x = +-lever_arm_m on the x axis and pushes tangentially, so the pair makes a
    torque of -2 * thrust_n * lever_arm_m about z when both are nominal. ``thrust_error`` is the
    fractional thrust-level error of each thruster (paper: up to +-10%); unequal errors leave a
    net force, which with a centre-of-mass offset is a disturbance torque.
    """

    thrust_n: float = 9.0
    lever_arm_m: float = 1.5
    thrust_error: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class AxialThrusters:
    """The two axial thrusters: thrust along -z at x = +-lever_arm_m, height z_m.

    Thruster +1 (at +x) makes a +y torque thrust_n * lever_arm_m, thruster -1 (at -x) a -y torque.
    Their thrust also accelerates the centre of mass along -z (seen by the accelerometers).
    """

    thrust_n: float = 20.0
    lever_arm_m: float = 2.0
    z_m: float = 0.0
    thrust_error: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class AccelerometerGeometry:
    """Two integrating accelerometers at (0, +-radius_m, 0), sensing along z, misaligned by m.

    The sensing axis of both is (0, m, sqrt(1 - m^2)) (eq. 5 with l = 0). Output quantum
    ``resolution_mps`` per count (paper: 0.002 m/s/bit); the accumulators are ``counter_bits``
    wide and wrap.
    """

    radius_m: float = 1.0
    misalignment_rad: float = 0.012
    resolution_mps: float = 0.002
    counter_bits: int = 10


@dataclass(frozen=True)
class SunSensorGeometry:
    """The acquisition sun sensor on the rotor.

    Its field of view is a fan: ``clock_width_deg`` wide in azimuth about body z, starting at body
    azimuth ``mount_azimuth_deg``, and ``cone_deg`` wide in elevation (180 deg: every elevation).
    A pulse lasts while the sun's body azimuth is inside the fan.
    """

    clock_width_deg: float = 10.0
    cone_deg: float = 180.0
    mount_azimuth_deg: float = 0.0


@dataclass(frozen=True)
class PlantParams:
    """The true spacecraft. Only ``plant/`` reads this."""

    inertia: Inertia = field(default_factory=lambda: Inertia(4980.0, 5020.0, 3000.0))
    mass_kg: float = 3500.0
    cm_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    spin_thrusters: SpinThrusters = field(default_factory=SpinThrusters)
    axial_thrusters: AxialThrusters = field(default_factory=AxialThrusters)
    accelerometers: AccelerometerGeometry = field(default_factory=AccelerometerGeometry)
    sun_sensor: SunSensorGeometry = field(default_factory=SunSensorGeometry)


@dataclass(frozen=True)
class ControllerParams:
    """What the onboard SDANC knows and how it is tuned. Pure numbers, SI.

    cycle_s: the control cycle (the SDANC and the truth sampling both run on it).
    inertia / acc_radius_m / acc_resolution_mps / acc_counter_bits: the nominal values the
    onboard software was loaded with.
    misalignment_rad: the a-priori accelerometer misalignment that seeds x4 of the TRE.
    initial_spin_rpm: the onboard spin-rate estimate at start (Omega of the TRE, SRE state).
    initial_alpha_z: the onboard spin acceleration estimate at start, rad/s^2.
    gain_form: "onboard" (simple fitted functions of Omega and time) or "riccati" (steady state).
    k_s: the SRE proportional constant of eq. 39.
    alpha_bound: preset bound on |alpha_z estimate|, rad/s^2.
    zcd_threshold: the ZCD's threshold on the estimated transverse rate, rad/s.
    deadband_before_sun_rad / deadband_final_rad: the nutation deadband, rad of nutation angle,
    before the sun sensor is enabled and the lower bound reached after it.
    deadband_narrow_rate: how fast the deadband narrows after the sun sensor is enabled, rad/s.
    rate_floor: no axial firing while |omega_y estimate| is below this, rad/s.
    min_on_s: thruster minimum on-time, s.
    final_spin_rpm: spin-down stops at this estimated rate.
    spin_down_enabled: False holds the spin-down thrusters off (used by the dissipation cases).
    mass_kg / axial_lever_arm_m: nominal spacecraft mass and axial-thruster lever arm; the axial
    thrust is axial_torque_nm / axial_lever_arm_m, its centre-of-mass acceleration thrust / mass
    (subtracted from a single accelerometer's output, which no longer cancels it).
    k4_tau_s: time constant of the decaying exponential term of the onboard k4 (GAIN COMP), s.
    tre_settle_s: the SRE ignores the ZCD before this time (TRE transient), s.
    ncl_hold_s: no axial firing before this time (TRE transient), s.
    """

    cycle_s: float = 0.05
    inertia: Inertia = field(default_factory=lambda: Inertia(4980.0, 5020.0, 3000.0))
    acc_radius_m: float = 1.0
    acc_resolution_mps: float = 0.002
    acc_counter_bits: int = 10
    misalignment_rad: float = 0.012
    axial_torque_nm: float = 40.0
    spin_torque_nm: float = 27.0
    initial_spin_rpm: float = 70.0
    initial_alpha_z: float = 0.0
    gain_form: str = "onboard"
    k_s: float = 0.3
    alpha_bound: float = 1.0 * DEG
    zcd_threshold: float = 0.01
    deadband_before_sun_rad: float = 0.030
    deadband_final_rad: float = 0.002
    deadband_narrow_rate: float = 0.0005
    rate_floor: float = 0.002
    min_on_s: float = 0.025
    final_spin_rpm: float = 1.0
    spin_down_enabled: bool = True
    mass_kg: float = 3500.0
    axial_lever_arm_m: float = 2.0
    k4_tau_s: float = 30.0
    tre_settle_s: float = 10.0
    ncl_hold_s: float = 2.0


REFERENCE_RATIONALE = """\
Inertias 4980 / 5020 / 3000 kg*m^2: Iz/It = 0.6 makes A = -B = 0.40 (to 1%), which is what eq. 30
(1.069 at -7.5 deg for k1 = 4.69, k2 = 3.40, 50 rpm assumed, 60 rpm actual) pins; Ix != Iy by 0.8%
keeps the body near-symmetric but not degenerate.
Accelerometer radius 1.0 m: with k_m = 3.47 m, 1 rpm and 2 deg nutation change the output by about
5 counts of 0.002 m/s in 30 s, as the paper's conclusion says.
Spin thrusters 2 x 9 N at 1.5 m: 27 N*m, 0.52 deg/s^2 on Iz = 3000, under the paper's 1 deg/s^2;
70 -> 1 rpm in about 800 s.
Axial thrusters 20 N at 2 m (40 N*m): the thrust authority sets the 2.5 W / 2.8 W stability
boundary at 60 rpm and 3 deg (NOTES.md). Calibrated by simulation in closed loop: at 20 N*m even
2.5 W grows the nutation; at 40 N*m 2.5 W falls from 3.0 to about 2.5 deg in 120 s while 2.8 W
grows to about 4.5 deg (validate, row 7).
Control cycle 50 ms (20 Hz): a 10 rpm spin error is corrected well within the 10 s of Fig. 5, the
25 ms minimum on-time is half a cycle, and a one-hour pass is about 170k frames.
"""
