"""The true physical world: rigid spinner + energy sink, thrusters, accelerometers, sun sensor.

``Plant`` composes ``dynamics`` (right-hand side), ``integrator`` (RK4 with exact pulse edges),
``actuators`` (torques about the true centre of mass), ``accelerometers`` + ``faults`` (counts)
and ``sun_sensor`` (pulse edges). Only this package knows the true state (DESIGN.md principle 3);
``truth()`` hands it out for tests and the truth file. Units SI throughout: s, rad, rad/s, N*m,
J, W, m/s.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SdancError
from ..params import DEG, RPM, PlantParams
from ..scenario import Scenario
from . import dynamics as dyn
from . import kernel
from .accelerometers import AccelerometerGeometry, AccelerometerPair
from .actuators import ActuatorSet
from .faults import AccFault, normalise_faults, sun_dropouts, thruster_faults
from .initial import attitude_with_momentum_on_z, dissipation_lambda, initial_omega, sun_direction
from .integrator import StepPolicy, step_times
from .sun_sensor import SunSensor

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

COMPILE_FROM_S = 3600.0
"""Flight time from which ``plant_from_scenario`` runs the compiled kernel, s: numba's load (about
0.45 s a process) exceeds what it saves (about 0.35 s per 900 s of flight) on shorter runs."""


def _kernel(compiled: bool):
    """The kernel's entry points: ``kernel_jit`` (numba) or ``kernel`` (the Python source)."""
    if compiled:
        from . import kernel_jit

        return kernel_jit
    return kernel


@dataclass(frozen=True)
class TruthSample:
    """The true state at time t.

    t: s. omega: body rates, rad/s. q: body -> inertial quaternion, scalar first.
    nutation_rad: angle between H and body z. energy_j: rotational kinetic energy, J.
    momentum_nms: |H|, N*m*s. dissipation_w: -dT/dt of the energy sink, W (>= 0).
    """

    t: float
    omega: Vec3
    q: Quat
    nutation_rad: float
    energy_j: float
    momentum_nms: float
    dissipation_w: float


class Plant:
    """The true spacecraft from time ``t0``; advance it cycle by cycle with the commands.

    params: the true spacecraft. omega0: body rates, rad/s. q0: body -> inertial attitude.
    dissipation_lambda: lambda of eq. 44, W/rad^2 (0: no sink). sun_direction: unit vector,
    inertial. eclipse_exit_s: no sun pulse with an earlier leading edge. faults: AccFault records
    or scenario ``[[faults]]`` dicts (accelerometer, axial-thruster and sun-dropout kinds).
    thrusters_enabled: False ignores every command.
    step_policy: the integrator's step (see ``integrator``).
    compiled: run the kernel compiled by numba (same results within 1e-12; pays off on long runs).
    """

    def __init__(
        self,
        params: PlantParams,
        omega0: Sequence[float],
        q0: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        dissipation_lambda: float = 0.0,
        sun_direction: Sequence[float] = (1.0, 0.0, 0.0),
        eclipse_exit_s: float = 0.0,
        faults: Iterable[AccFault | Mapping[str, Any]] = (),
        thrusters_enabled: bool = True,
        step_policy: StepPolicy | None = None,
        t0: float = 0.0,
        compiled: bool = False,
    ):
        if not dissipation_lambda >= 0.0:
            raise ValueError(f"dissipation lambda must be >= 0 W/rad^2, got {dissipation_lambda}")
        self.params = params
        self.inertia = params.inertia
        self.sink_lambda = float(dissipation_lambda)
        if self.sink_lambda > 0.0:
            dyn.check_sink_body(self.inertia)
        self.thrusters_enabled = bool(thrusters_enabled)
        self.step_policy = step_policy or StepPolicy()
        self.actuators = ActuatorSet.from_params(params)
        geo = AccelerometerGeometry.from_params(params)
        faults = tuple(faults)
        self.accelerometers = AccelerometerPair(geo, normalise_faults(faults))
        self._thruster_faults = thruster_faults(faults)
        self._sun_dropouts = sun_dropouts(faults)
        self._acc_geometry = geo

        wx, wy, wz = (float(v) for v in omega0)
        qn = math.sqrt(sum(float(v) ** 2 for v in q0))
        qa, qb, qc, qd = (float(v) / qn for v in q0)
        self._omega0: Vec3 = (wx, wy, wz)
        self._y = (wx, wy, wz, qa, qb, qc, qd, 0.0, 0.0)
        self._t = float(t0)
        self.sun_sensor = SunSensor(
            params.sun_sensor, tuple(sun_direction), eclipse_exit_s, self._t, self._y
        )
        self._kernel = _kernel(compiled)
        self._rhs_cache: dict[tuple[int, bool], tuple[float, ...]] = {}
        self._edges = np.empty((0, 2))  # rk4_scan's edge buffer, grown to 2 per step
        self._last_segments: list[tuple[float, float, int]] = []
        self.accelerometers.capture(self._t, self.accelerometer_velocities())
        self._awaiting_capture = self.accelerometers.awaiting_capture

    # --- time stepping ------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Current time, s."""
        return self._t

    def _rhs(self, axial: int, spin_on: bool) -> tuple[float, ...]:
        """The right-hand-side coefficients (``kernel.rhs``) under one actuator state."""
        key = (axial, spin_on)
        f = self._rhs_cache.get(key)
        if f is None:
            torque, a0 = self.actuators.wrench(axial, spin_on)
            c = self._acc_geometry.axis
            ca0 = c[0] * a0[0] + c[1] * a0[1] + c[2] * a0[2]
            terms = dyn.RhsTerms(
                self.inertia, self.sink_lambda, torque, self._acc_geometry.positions, c,
                (ca0, ca0),
            )
            f = self._rhs_cache[key] = dyn.rhs_coefficients(terms)
        return f

    def advance(
        self,
        duration_s: float,
        axial_thruster: int = 0,
        axial_on_s: float = 0.0,
        spin_on: bool = False,
    ) -> None:
        """Integrate over [t, t + duration_s] under the given commands.

        axial_thruster: +1 (torque +y), -1 (torque -y) or 0, on from t for ``axial_on_s`` seconds
        (0 <= axial_on_s <= duration_s; the step is split exactly at t + axial_on_s).
        spin_on: the spin-down pair's state over the whole interval.
        """
        if not duration_s >= 0.0:
            raise ValueError(f"duration must be >= 0 s, got {duration_s!r}")
        if axial_thruster not in (-1, 0, 1):
            raise ValueError(f"axial_thruster must be +1, -1 or 0, got {axial_thruster!r}")
        if not 0.0 <= axial_on_s <= duration_s:
            raise ValueError(
                f"axial on-time {axial_on_s!r} s must be within [0, duration {duration_s!r} s]"
            )
        self._last_segments = []
        if duration_s == 0.0:
            return
        if not self.thrusters_enabled:
            axial_thruster, axial_on_s, spin_on = 0, 0.0, False
        for fault in self._thruster_faults:
            axial_thruster = fault.command(axial_thruster, self._t)
        spin_on = bool(spin_on)
        t_a = self._t
        t_end = t_a + duration_s
        cuts = {t_end: None}
        if axial_thruster != 0 and axial_on_s > 0.0:
            t_off = t_a + axial_on_s if axial_on_s < duration_s else t_end
            cuts[t_off] = None
        else:
            t_off = t_a
        for ts in self.accelerometers.pending_captures(t_a, t_end):
            cuts[ts] = None
        for t_b in sorted(cuts):
            if t_b <= t_a:
                continue
            axial = axial_thruster if t_b <= t_off else 0
            self._segment(t_a, t_b, self._rhs(axial, spin_on))
            t_a = t_b

    def _segment(self, t_a: float, t_b: float, coefficients: tuple[float, ...]) -> None:
        wx, wy, wz = self._y[:3]
        rate = math.sqrt(wx * wx + wy * wy + wz * wz)
        if self.sink_lambda > 0.0:
            if not wz > 0.0:
                raise SdancError(
                    f"energy-sink model left its domain at t = {t_a:.6f} s: omega_z = {wz!r} "
                    "rad/s (eqs. 41-43 need H_z > 0, a nutation angle below 90 deg)"
                )
            rate = max(rate, abs(self._kernel.sink_gain(coefficients, wx, wy, wz)))
        n = self.step_policy.n_steps(t_b - t_a, rate)
        if len(self._edges) < 2 * n:
            self._edges = np.empty((2 * n, 2))
        sun = self.sun_sensor
        self._y, sun.scan, found = self._kernel.rk4_scan(
            coefficients, sun.geometry, self._y, t_a, t_b, n, sun.scan, self._edges
        )
        if found:
            sun.take_edges(self._edges[:found])
        self._t = t_b
        self._last_segments.append((t_a, t_b, n))
        if self._awaiting_capture:
            self.accelerometers.capture(t_b, self.accelerometer_velocities())
            self._awaiting_capture = self.accelerometers.awaiting_capture

    def last_step_times(self) -> list[float]:
        """Every step boundary of the last ``advance`` (its start first), s: a test hook."""
        if not self._last_segments:
            return []
        out = [self._last_segments[0][0]]
        for t_a, t_b, n in self._last_segments:
            out.extend(step_times(t_a, t_b, n))
        return out

    # --- outputs ------------------------------------------------------------------------------
    def truth(self) -> TruthSample:
        """The true state now."""
        y = self._y
        omega: Vec3 = (y[0], y[1], y[2])
        ine = self.inertia
        nutation = dyn.nutation_angle(ine, omega)
        return TruthSample(
            t=self._t,
            omega=omega,
            q=(y[3], y[4], y[5], y[6]),
            nutation_rad=nutation,
            energy_j=dyn.kinetic_energy(ine, omega),
            momentum_nms=dyn.momentum_magnitude(ine, omega),
            dissipation_w=dyn.dissipation_power(self.sink_lambda, nutation),
        )

    def inertial_momentum(self) -> Vec3:
        """True angular momentum in the inertial frame, N*m*s (truth, for tests)."""
        y = self._y
        return dyn.inertial_momentum(self.inertia, (y[0], y[1], y[2]), (y[3], y[4], y[5], y[6]))

    def accelerometer_velocities(self) -> tuple[float, float]:
        """True integrated velocities V_1, V_2 along the sensing axes, m/s (truth, no faults)."""
        y = self._y
        return self.accelerometers.velocities((y[7], y[8]), (y[0], y[1], y[2]), self._omega0)

    def accelerometer_counts(self) -> tuple[tuple[int, int], tuple[bool, bool]]:
        """(raw wrapping counts of accelerometers 1 and 2, their health bits) at ``t``."""
        return self.accelerometers.read(self._t, self.accelerometer_velocities())

    def pop_sun_pulses(self) -> list[tuple[float, float]]:
        """(leading-edge time s, width s) of pulses ended since the previous call, oldest first."""
        pulses = self.sun_sensor.pop()
        if self._sun_dropouts:
            pulses = [p for p in pulses
                      if not any(a <= p[0] < b for a, b in self._sun_dropouts)]
        return pulses


def plant_from_scenario(scenario: Scenario, compiled: bool | None = None) -> Plant:
    """The true spacecraft of ``scenario`` at t = 0 (inertial +Z along the initial H).

    compiled: the kernel choice (see ``Plant``); None: compiled from ``COMPILE_FROM_S`` of flight.
    """
    if compiled is None:
        compiled = scenario.duration_s >= COMPILE_FROM_S
    params = scenario.plant_params()
    ini = scenario.section("initial")
    omega0 = initial_omega(
        params.inertia, ini["spin_rpm"] * RPM, ini["nutation_deg"] * DEG,
        ini["nutation_phase_deg"] * DEG,
    )
    q0 = attitude_with_momentum_on_z(params.inertia, omega0)
    dis = scenario.section("dissipation")
    lam = dissipation_lambda(dis["power_w"], dis["reference_nutation_deg"] * DEG)
    sun = scenario.section("sun")
    return Plant(
        params,
        omega0,
        q0,
        dissipation_lambda=lam,
        sun_direction=sun_direction(sun["elevation_deg"] * DEG, sun["azimuth_deg"] * DEG),
        eclipse_exit_s=sun["eclipse_exit_s"],
        faults=scenario.data.get("faults", ()),
        thrusters_enabled=scenario.section("actuators")["thrusters_enabled"],
        compiled=compiled,
    )
