"""Frame records: the telemetry as the spacecraft sends it, one dataclass per frame kind.

Fields are the payload only, in the units of the wire contract (``telemetry_schemas/``): integer
clock ticks and raw counts where the wire carries integers, SI floats on the DBC's scale grid where
it carries scaled values. Ground receive times (CAN log timestamps, MCAP ``log_time``) are not part
of a frame: they are advisory and several log formats alter them.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class AccSample:
    """Accelerometer sample, every control cycle.

    seq: wrapping sequence counter (8 bits). sclk_ms: spacecraft clock, ms.
    acc1, acc2: wrapping accumulator counts (raw, 0.002 m/s per count nominal).
    healthy1, healthy2: the accelerometers' own health bits.
    """

    KIND = "acc_sample"
    seq: int
    sclk_ms: int
    acc1: int
    acc2: int
    healthy1: bool
    healthy2: bool


@dataclass(frozen=True, slots=True)
class SunPulse:
    """Acquisition sun sensor pulse: leading edge on the spacecraft clock and width, us."""

    KIND = "sun_pulse"
    edge_us: int
    width_us: int


@dataclass(frozen=True, slots=True)
class AxialCommand:
    """Axial thruster command: thruster +1 / -1 fires from sclk_ms for on_ms milliseconds."""

    KIND = "axial_command"
    sclk_ms: int
    thruster: int
    on_ms: int


@dataclass(frozen=True, slots=True)
class SpinThrusterState:
    """Spin-down thruster state from sclk_ms on (sent when it changes)."""

    KIND = "spin_thrusters"
    sclk_ms: int
    on: bool


@dataclass(frozen=True, slots=True)
class Housekeeping:
    """SDANC housekeeping, every control cycle (SI, on the DBC's scale grid).

    spin_rate_hat rad/s, alpha_z_hat rad/s^2, omega_x_hat and omega_y_hat rad/s, misalignment_hat
    rad, deadband_mrad mrad of nutation, mode code, zcd_count and sun_count wrapping counters.
    """

    KIND = "housekeeping"
    sclk_ms: int
    spin_rate_hat: float
    alpha_z_hat: float
    omega_x_hat: float
    omega_y_hat: float
    misalignment_hat: float
    deadband_mrad: float
    mode: int
    zcd_count: int
    sun_count: int


@dataclass(frozen=True, slots=True)
class ClockCorrelation:
    """Spacecraft clock to UTC: sclk_ms corresponds to utc_ns (ns since the Unix epoch)."""

    KIND = "clock_correlation"
    sclk_ms: int
    utc_ns: int


@dataclass(frozen=True, slots=True)
class SdancState:
    """One word of a snapshot of the onboard SDANC's whole state (schema 1.1.0 and later).

    sclk_ms: the control cycle the snapshot was taken after, ms. index: the word's place in the
    snapshot. word: its bits (``state_words`` says how doubles become words).
    """

    KIND = "sdanc_state"
    sclk_ms: int
    index: int
    word: int


Frame = (AccSample | SunPulse | AxialCommand | SpinThrusterState | Housekeeping
         | ClockCorrelation | SdancState)
FRAME_TYPES: tuple[type, ...] = (
    AccSample, SunPulse, AxialCommand, SpinThrusterState, Housekeeping, ClockCorrelation,
    SdancState,
)
FRAME_BY_KIND: dict[str, type] = {cls.KIND: cls for cls in FRAME_TYPES}
"""Frame class of each frame kind name."""


SLOT_FIELD: dict[str, str] = {SdancState.KIND: "index"}
"""The field that tells apart the frames of a kind that share one clock (the many words of one
``SdancState`` snapshot); the other kinds have one frame a clock."""


def frame_sclk_ms(frame: Frame) -> int:
    """The spacecraft-clock ms a frame belongs to (a sun pulse's leading edge, floored to ms)."""
    if isinstance(frame, SunPulse):
        return frame.edge_us // 1000
    return frame.sclk_ms
