"""NCL: nutation control logic, a variable multilevel deadband on omega_y_hat.

Levels (nutation angle, rad):

* ``deadband_before_sun_rad`` (30 mrad) until the sun sensor feeds the SRE: some nutation is kept
  so that the ZCD can estimate the spin;
* after that the deadband narrows at ``deadband_narrow_rate`` (rad/s) down to
  ``deadband_final_rad`` (2 mrad), but only while the estimated nutation angle is already inside
  the current deadband (it narrows only as the nutation is actually reduced); if the sun is lost
  it returns to the pre-sun level;
* whatever the angle, no firing while |omega_y_hat| is below ``rate_floor`` (2 mrad/s, the
  accelerometer-resolution floor).

The angle deadband becomes a rate threshold, omega_y_th = tan(theta_db) Iz |Omega| / Iy, and
the nutation angle estimate is theta_hat = atan(It omega_t_hat / (Iz |Omega|)).

Firing: omega_y_hat > +threshold -> thruster -1 (torque about -y); < -threshold -> thruster +1.
The on-time requested is the whole cycle, but never more than the impulse that would bring the
transverse rate along y to zero: t <= Iy |omega_y_hat| / M_y (no overcorrection). TL then applies
the minimum on-time and the integer ms.
Scalar Python, about 1 us per cycle.
"""

from __future__ import annotations

import math


class Ncl:
    """Deadband state and the firing decision."""

    __slots__ = ("before", "final", "rate", "floor", "iz_over_iy", "it_over_iz", "alpha_y",
                 "cycle_s", "db", "sun")

    def __init__(self, before_sun_rad: float, final_rad: float, narrow_rate: float,
                 rate_floor: float, ix: float, iy: float, iz: float, alpha_y: float,
                 cycle_s: float):
        self.before = before_sun_rad
        self.final = final_rad
        self.rate = narrow_rate
        self.floor = rate_floor
        self.iz_over_iy = iz / iy
        self.it_over_iz = 0.5 * (ix + iy) / iz
        self.alpha_y = alpha_y
        self.cycle_s = cycle_s
        self.db = before_sun_rad
        self.sun = False

    def threshold(self, omega: float) -> float:
        """Rate threshold on |omega_y_hat| for the current deadband at spin omega, rad/s."""
        th = math.tan(self.db) * self.iz_over_iy * abs(omega)
        return th if th > self.floor else self.floor

    def step(self, dt: float, wx: float, wy: float, omega: float, sun_enabled: bool,
             allowed: bool = True):
        """Update the deadband and decide: returns (thruster -1/0/+1, requested on-time s)."""
        if sun_enabled:
            if not self.sun:
                self.sun = True
            om = abs(omega)
            if self.db > self.final and om > 0.0:
                theta = math.atan(self.it_over_iz * math.sqrt(wx * wx + wy * wy) / om)
                if theta <= self.db:
                    self.db -= self.rate * dt
                    if self.db < self.final:
                        self.db = self.final
        elif self.sun:
            self.sun = False
            self.db = self.before
        if not allowed:
            return 0, 0.0
        th = self.threshold(omega)
        if wy > th:
            thruster = -1
        elif wy < -th:
            thruster = 1
        else:
            return 0, 0.0
        on = abs(wy) / self.alpha_y if self.alpha_y > 0.0 else self.cycle_s
        if on > self.cycle_s:
            on = self.cycle_s
        return thruster, on
