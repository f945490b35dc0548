"""What the onboard SDANC consumes and produces each control cycle.

Only what the telemetry carries goes in: the spacecraft clock, the two wrapping accelerometer
accumulators with their health bits, and the sun pulses completed since the previous cycle. The
simulator adapts sensor outputs to ``CycleInput``; the ground replay adapts decoded frames to it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Final, cast

COUNTER_MASK: Final = 0xFFFF
"""The zero-crossing and sun counters wrap at 16 bits, the width of their housekeeping signals
in the DBC (sdanc may not import telemetry; tests/sdanc checks this against the contract)."""


# The per-cycle records are dataclasses (repr, ==, ``dataclasses.replace``) with their own typed
# ``__init__`` and ``Final`` fields instead of ``frozen=True``: built by mypyc (setup.py) they are
# native classes, read-only from outside and built in tens of ns, where a frozen dataclass's
# generated ``__init__`` cost about 19k instructions a CycleOutput, twice a whole compiled cycle.


class Record:
    """Base of the per-cycle records (dataclasses): pickled and copied by rebuilding from their
    fields through their ``__init__``, as a compiled record must be (its ``Final`` fields cannot
    be set afterwards)."""

    __slots__ = ()

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return type(self), tuple(getattr(self, f.name) for f in fields(cast(Any, self)))


@dataclass(init=False, unsafe_hash=True)
class SunPulseEdge(Record):
    """One acquisition-sun-sensor pulse: leading edge on the spacecraft clock and width, in us."""

    edge_us: Final[int]
    width_us: Final[int]

    def __init__(self, edge_us: int, width_us: int) -> None:
        self.edge_us = edge_us
        self.width_us = width_us


@dataclass(init=False, unsafe_hash=True)
class CycleInput(Record):
    """Inputs of one control cycle.

    sclk_ms: spacecraft clock at this cycle boundary, ms ticks.
    acc_raw: the two accumulators as wrapping raw counts (0 .. 2**bits - 1).
    acc_healthy: the accelerometers' own health bits (False = the sensor flags itself failed).
    sun_pulses: pulses whose trailing edge fell in the previous cycle, oldest first.
    """

    sclk_ms: Final[int]
    acc_raw: Final[tuple[int, int]]
    acc_healthy: Final[tuple[bool, bool]]
    sun_pulses: Final[tuple[SunPulseEdge, ...]]

    def __init__(self, sclk_ms: int, acc_raw: tuple[int, int], acc_healthy: tuple[bool, bool],
                 sun_pulses: tuple[SunPulseEdge, ...] = ()) -> None:
        self.sclk_ms = sclk_ms
        self.acc_raw = acc_raw
        self.acc_healthy = acc_healthy
        self.sun_pulses = sun_pulses


@dataclass(init=False, unsafe_hash=True)
class CycleOutput(Record):
    """Commands and housekeeping of one control cycle.

    axial_thruster: +1 (torque about +y), -1 (about -y) or 0 (none this cycle).
    axial_on_ms: on-time of that thruster from this cycle boundary, ms (0, or >= the minimum).
    spin_thrusters_on: the spin-down thrusters' commanded state until the next cycle.
    The rest is housekeeping, SI: estimated omega_x, omega_y and spin rate (rad/s), spin
    acceleration (rad/s^2), accelerometer misalignment (rad), nutation deadband (rad), mode code,
    and the counters of detected zero crossings and of accepted sun pulses.
    """

    axial_thruster: Final[int]
    axial_on_ms: Final[int]
    spin_thrusters_on: Final[bool]
    omega_x_hat: Final[float]
    omega_y_hat: Final[float]
    spin_rate_hat: Final[float]
    alpha_z_hat: Final[float]
    misalignment_hat: Final[float]
    deadband_rad: Final[float]
    mode: Final[int]
    zcd_count: Final[int]
    sun_count: Final[int]

    def __init__(self, axial_thruster: int, axial_on_ms: int, spin_thrusters_on: bool,
                 omega_x_hat: float, omega_y_hat: float, spin_rate_hat: float,
                 alpha_z_hat: float, misalignment_hat: float, deadband_rad: float, mode: int,
                 zcd_count: int, sun_count: int) -> None:
        self.axial_thruster = axial_thruster
        self.axial_on_ms = axial_on_ms
        self.spin_thrusters_on = spin_thrusters_on
        self.omega_x_hat = omega_x_hat
        self.omega_y_hat = omega_y_hat
        self.spin_rate_hat = spin_rate_hat
        self.alpha_z_hat = alpha_z_hat
        self.misalignment_hat = misalignment_hat
        self.deadband_rad = deadband_rad
        self.mode = mode
        self.zcd_count = zcd_count
        self.sun_count = sun_count


def pulse_due(pulse: SunPulseEdge, sclk_ms: int) -> bool:
    """True when a sun pulse belongs to the cycle at ``sclk_ms``: its trailing edge has passed.

    The rule uses only the telemetered integers, so the simulator and the ground replay hand each
    pulse to the same cycle: the first whose clock is at or after the trailing edge.
    """
    return pulse.edge_us + pulse.width_us <= sclk_ms * 1000
