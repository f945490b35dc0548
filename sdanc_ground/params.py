"""Spacecraft and controller parameters, and the reference configuration.

All quantities are SI: kg, m, kg*m^2, N, N*m, s, rad, rad/s. The paper gives ratios and results
rather than every mass property; the reference values below are chosen so that the paper's
numbers come out together (see ``REFERENCE_RATIONALE``).

Two families live here and never mix:

* ``PlantParams``: the true spacecraft, known only to ``plant/`` (DESIGN.md principle 3).
* ``ControllerParams``: what the onboard SDANC believes (nominal inertias, accelerometer geometry,
  gains, thresholds). The ground replay reruns the SDANC with these, possibly overridden
  ("what-if": corrected inertia, other deadbands).

The field defaults are the reference configuration and the ONLY defaults: the scenario schema
(``scenario.py``) takes its defaults, ranges and choices from the :func:`~.settings.setting`
metadata here, converting to people's units (rpm, deg, mrad, ms) where its keys say so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .settings import setting

RPM = 2.0 * math.pi / 60.0
"""rad/s per rpm."""

DEG = math.pi / 180.0
"""rad per degree."""


@dataclass(frozen=True)
class Inertia:
    """Principal moments of inertia, kg*m^2. The body is prolate: iz < ix, iy."""

    ix: float = setting(4980.0, "reference: A = -B = 0.40 with iy", unit="kg*m^2", lo=1.0, hi=1e6)
    iy: float = setting(5020.0, "reference: Ix != Iy by 0.8%", unit="kg*m^2", lo=1.0, hi=1e6)
    iz: float = setting(3000.0, "reference: Iz/It = 0.6", unit="kg*m^2", lo=1.0, hi=1e6)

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

    thrust_n: float = setting(9.0, "27 N*m with the lever: 70 -> 1 rpm in about 800 s", unit="N",
                              lo=0.0, hi=1000.0)
    lever_arm_m: float = setting(1.5, "reference geometry", unit="m", lo=0.0, hi=20.0)
    thrust_error: tuple[float, float] = setting(
        (0.0, 0.0), "per-thruster level error (paper: up to +-10%)", lo=-0.2, hi=0.2)


@dataclass(frozen=True)
class AxialThrusters:
    """The two axial thrusters: thrust along -z at x = +-lever_arm_m, height z_m.

    Thruster +1 (at +x) makes a +y torque thrust_n * lever_arm_m, thruster -1 (at -x) a -y torque.
    Their thrust also accelerates the centre of mass along -z (seen by the accelerometers).
    """

    thrust_n: float = setting(20.0, "40 N*m with the lever sets the 2.5 W / 2.8 W boundary",
                              unit="N", lo=0.0, hi=1000.0)
    lever_arm_m: float = setting(2.0, "reference geometry", unit="m", lo=0.0, hi=20.0)
    z_m: float = setting(0.0, "height of the thrusters above the centre of mass", unit="m",
                         lo=-20.0, hi=20.0)
    thrust_error: tuple[float, float] = setting(
        (0.0, 0.0), "per-thruster level error (paper: up to +-10%)", lo=-0.2, hi=0.2)


@dataclass(frozen=True)
class AccelerometerGeometry:
    """Two integrating accelerometers at (0, +-radius_m, 0), sensing along z, misaligned by m.

    The sensing axis of both is (0, m, sqrt(1 - m^2)) (eq. 5 with l = 0). Output quantum
    ``resolution_mps`` per count (paper: 0.002 m/s/bit); the accumulators are ``counter_bits``
    wide and wrap.
    """

    radius_m: float = setting(1.0, "5 counts per 30 s at 1 rpm and 2 deg (paper's conclusion)",
                              unit="m", lo=0.01, hi=20.0)
    misalignment_rad: float = setting(0.012, "the paper's a-priori misalignment", unit="rad",
                                      lo=-0.05, hi=0.05)
    resolution_mps: float = setting(0.002, "the paper's 0.002 m/s per bit", unit="m/s",
                                    lo=1e-6, hi=1.0)
    counter_bits: int = setting(10, "accumulator width (the wire carries at most its DBC width)",
                                lo=6, hi=16)


@dataclass(frozen=True)
class SunSensorGeometry:
    """The acquisition sun sensor on the rotor.

    Its field of view is a fan: ``clock_width_deg`` wide in azimuth about body z, starting at body
    azimuth ``mount_azimuth_deg``, and ``cone_deg`` wide in elevation (180 deg: every elevation).
    A pulse lasts while the sun's body azimuth is inside the fan.
    """

    clock_width_deg: float = setting(10.0, "fan width in azimuth", unit="deg", lo=0.1, hi=90.0)
    cone_deg: float = setting(180.0, "every elevation", unit="deg", lo=0.0, hi=180.0)
    mount_azimuth_deg: float = setting(0.0, "fan start from body x", unit="deg",
                                       lo=-360.0, hi=360.0)


@dataclass(frozen=True)
class PlantParams:
    """The true spacecraft. Only ``plant/`` reads this."""

    inertia: Inertia = field(default_factory=Inertia)
    mass_kg: float = setting(3500.0, "reference spacecraft mass", unit="kg", lo=1.0, hi=1e6)
    cm_offset_m: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0), "centre-of-mass offset from the body origin", unit="m", lo=-0.1, hi=0.1)
    spin_thrusters: SpinThrusters = field(default_factory=SpinThrusters)
    axial_thrusters: AxialThrusters = field(default_factory=AxialThrusters)
    accelerometers: AccelerometerGeometry = field(default_factory=AccelerometerGeometry)
    sun_sensor: SunSensorGeometry = field(default_factory=SunSensorGeometry)


_REFERENCE = PlantParams()
"""The reference spacecraft: the onboard load's defaults are its nominal values."""


@dataclass(frozen=True)
class ControllerParams:
    """What the onboard SDANC knows and how it is tuned (the onboard parameter load). SI.

    Its own copies of the spacecraft's nominal properties (inertia, mass, torques and lever arm,
    accelerometer geometry, resolution and counter width) default to the reference spacecraft but
    may differ from the truth: the onboard belief is loaded, not measured. The axial thrust is
    axial_torque_nm / axial_lever_arm_m, its centre-of-mass acceleration thrust / mass_kg
    (subtracted from a single accelerometer's output, which no longer cancels it).
    """

    cycle_s: float = setting(0.05, "20 Hz: 25 ms minimum on-time is half a cycle", unit="s",
                             lo=0.01, hi=1.0)
    inertia: Inertia = field(default_factory=Inertia)
    acc_radius_m: float = setting(_REFERENCE.accelerometers.radius_m,
                                  "accelerometer radius the onboard software assumes", unit="m",
                                  lo=0.01, hi=20.0)
    acc_resolution_mps: float = setting(_REFERENCE.accelerometers.resolution_mps,
                                        "count quantum the onboard software assumes", unit="m/s",
                                        lo=1e-6, hi=1.0)
    acc_counter_bits: int = setting(_REFERENCE.accelerometers.counter_bits,
                                    "accumulator width the onboard software unwraps", lo=6, hi=16)
    misalignment_rad: float = setting(_REFERENCE.accelerometers.misalignment_rad,
                                      "a-priori misalignment that seeds x4 of the TRE",
                                      unit="rad", lo=-0.05, hi=0.05)
    axial_torque_nm: float = setting(
        _REFERENCE.axial_thrusters.thrust_n * _REFERENCE.axial_thrusters.lever_arm_m,
        "nominal torque of one axial thruster", unit="N*m", lo=0.0, hi=20000.0)
    spin_torque_nm: float = setting(
        2.0 * _REFERENCE.spin_thrusters.thrust_n * _REFERENCE.spin_thrusters.lever_arm_m,
        "nominal torque of the spin-thruster pair", unit="N*m", lo=0.0, hi=40000.0)
    initial_spin_rpm: float = setting(70.0, "onboard spin estimate at start (TRE Omega, SRE)",
                                      unit="rpm", lo=0.1, hi=120.0)
    initial_alpha_z: float = setting(0.0, "onboard spin acceleration estimate at start",
                                     unit="rad/s^2", lo=-5.0 * DEG, hi=5.0 * DEG)
    gain_form: str = setting("onboard", "simple fitted functions of Omega and time, or the "
                             "steady-state Riccati gains", choices=("onboard", "riccati"))
    k_s: float = setting(0.3, "the SRE proportional constant of eq. 39", lo=0.0, hi=10.0)
    alpha_bound: float = setting(1.0 * DEG, "preset bound on |alpha_z estimate|: the paper's "
                                 "1 deg/s^2", unit="rad/s^2", lo=0.0, hi=10.0 * DEG)
    zcd_threshold: float = setting(0.01, "the ZCD's threshold on the estimated transverse rate",
                                   unit="rad/s", lo=0.0, hi=1.0)
    deadband_before_sun_rad: float = setting(0.030, "nutation deadband before the sun sensor is "
                                             "enabled", unit="rad", lo=1e-4, hi=0.5)
    deadband_final_rad: float = setting(0.002, "lower bound reached after the sun sensor",
                                        unit="rad", lo=1e-4, hi=0.5)
    deadband_narrow_rate: float = setting(0.0005, "how fast the deadband narrows after the sun "
                                          "sensor is enabled", unit="rad/s", lo=0.0, hi=1.0)
    rate_floor: float = setting(0.002, "no axial firing while |omega_y estimate| is below this",
                                unit="rad/s", lo=0.0, hi=1.0)
    min_on_s: float = setting(0.025, "thruster minimum on-time", unit="s", lo=0.0, hi=1.0)
    final_spin_rpm: float = setting(1.0, "spin-down stops at this estimated rate", unit="rpm",
                                    lo=0.0, hi=120.0)
    spin_down_enabled: bool = setting(True, "False holds the spin-down thrusters off (the "
                                      "dissipation cases)")
    mass_kg: float = setting(_REFERENCE.mass_kg, "spacecraft mass the onboard software assumes",
                             unit="kg", lo=1.0, hi=1e6)
    axial_lever_arm_m: float = setting(_REFERENCE.axial_thrusters.lever_arm_m,
                                       "axial-thruster lever arm the onboard software assumes",
                                       unit="m", lo=0.01, hi=20.0)
    k4_tau_s: float = setting(30.0, "time constant of the decaying term of the onboard k4 "
                              "(GAIN COMP)", unit="s", lo=0.1, hi=1e4)
    tre_settle_s: float = setting(10.0, "the SRE ignores the ZCD before this time (TRE "
                                  "transient)", unit="s", lo=0.0, hi=1e4)
    ncl_hold_s: float = setting(2.0, "no axial firing before this time (TRE transient)",
                                unit="s", lo=0.0, hi=1e4)


@dataclass(frozen=True)
class StateTelemetry:
    """How often the onboard software telemeters its whole SDANC state (``sdanc_state``, wire
    contract 1.1.0), and how fast: the ground restarts an exact rerun from the first complete
    snapshot after a gap."""

    state_period_s: float = setting(
        30.0, "the rerun is exact again within 30 s of the end of any gap (issue 9's bound); a "
        "snapshot (669 words) every 600 cycles adds about 1.1 CAN messages a cycle on average "
        "(the regular telemetry is about 5)", unit="s", lo=0.05, hi=3600.0)
    words_per_cycle: int = setting(
        48, "a snapshot's words are spread over the cycles after it (each word carries the "
        "snapshot's clock): classic CAN at 1 Mbit/s carries about 400 frames in a 50 ms cycle, "
        "so 48 words plus the regular ~5 keep the bus under 15 % (669 words in 14 cycles)",
        lo=1, hi=4096)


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
