"""The acquisition sun sensor on the rotor: pulse edges timed from the true attitude.

The field of view is a fan ``clock_width_deg`` wide in body azimuth about z, from
``mount_azimuth_deg`` to mount + width, and 180 deg in cone (every elevation). A pulse lasts while
the sun's body azimuth atan2(s_y, s_x) is inside the fan. Edges are located within each
integrator step by cubic Hermite interpolation of the azimuth (its values and exact rates at the
two step ends; the rate is d/dt atan2(s_y, s_x) with ds/dt = s x omega), solved by safeguarded
Newton: the timing error is far below 1 us at the plant's step (see ``integrator``). Both fan
boundaries are tested independently, so a pulse shorter than one step is still seen. The scan
runs inside the integrator's compiled loop (``kernel.rk4_scan``); this class holds its geometry and
state and turns the edges it finds into pulses.

A pulse whose leading edge came before the eclipse exit time (or before the start, when the sun
is already in the fan) is not reported. Units: s, rad; the sun direction is a unit vector in the
inertial frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..params import SunSensorGeometry
from . import kernel

Vec3 = tuple[float, float, float]


class SunSensor:
    """The fan's geometry and scan state for ``kernel.rk4_scan``; collects completed pulses."""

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
        self.geometry = (*self.sun, self.start, self.width)
        bx, by = kernel.body_sun_xy(self.geometry, *(float(v) for v in state0[3:7]))
        az = math.atan2(by, bx)
        fa, fb = kernel.wrap(az - self.start), kernel.wrap(az - self.start - self.width)
        self.scan = (float(t0), az, fa, fb, 1.0 if fa >= 0.0 > fb else 0.0)  # rk4_scan's state
        self._lead: float | None = None  # a pulse already under way at start has no leading edge
        self._pulses: list[tuple[float, float]] = []

    @property
    def inside(self) -> bool:
        """Whether the sun is in the fan at the last observed instant."""
        return bool(self.scan[kernel.SCAN_INSIDE])

    def take_edges(self, edges: np.ndarray) -> None:
        """Take the (time s, entering 1/0) edges ``kernel.rk4_scan`` found, in time order."""
        for t_edge, entering in edges.tolist():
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
