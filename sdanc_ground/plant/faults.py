"""Failure modes, from the scenario's ``[[faults]]`` tables.

Accelerometer kinds (each from time ``t_s``, s, on accelerometer 1 or 2):

* ``acc_dead``: the accumulator freezes at its count at t_s.
* ``acc_bias``: a specific-force bias ``bias_mps2`` (m/s^2) is added from t_s and integrated with
  the rest, so the velocity gains bias * (t - t_s).
* ``acc_stuck_bits``: raw = (raw & ~mask) | (value & mask) from t_s.

``flagged`` true makes the sensor's own health bit read False from t_s; unflagged failures are
silent, as a real one may be.

Other kinds:

* ``axial_thruster``: from t_s, axial thruster ``thruster`` (+1, -1, or 0 for both) is ``dead``
  (commanded, it does not fire) or ``swapped`` (the command fires the opposite thruster: the
  torque has the wrong sign).
* ``sun_dropout``: no sun pulse with a leading edge in [t_s, t_end_s).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

KINDS = ("acc_dead", "acc_bias", "acc_stuck_bits")


@dataclass(frozen=True)
class AccFault:
    """One accelerometer fault. accelerometer: 1 or 2; t_s: onset, s; bias_mps2: m/s^2."""

    kind: str
    accelerometer: int
    t_s: float = 0.0
    flagged: bool = False
    bias_mps2: float = 0.0
    mask: int = 0
    value: int = 0

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"fault kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if self.accelerometer not in (1, 2):
            raise ValueError(f"fault accelerometer must be 1 or 2, got {self.accelerometer!r}")
        if not self.t_s >= 0.0:
            raise ValueError(f"fault t_s must be >= 0, got {self.t_s!r}")

    @property
    def index(self) -> int:
        """0-based accelerometer index."""
        return self.accelerometer - 1

    def active(self, t: float) -> bool:
        return t >= self.t_s


def fault_from_mapping(item: Mapping[str, Any]) -> AccFault:
    """One scenario ``[[faults]]`` table (already checked by ``scenario``) as an AccFault."""
    return AccFault(
        kind=str(item["kind"]),
        accelerometer=int(item.get("accelerometer", 2)),
        t_s=float(item.get("t_s", 0.0)),
        flagged=bool(item.get("flagged", False)),
        bias_mps2=float(item.get("bias_mps2", 0.0)),
        mask=int(item.get("mask", 0)),
        value=int(item.get("value", 0)),
    )


def normalise_faults(faults: Iterable[AccFault | Mapping[str, Any]]) -> tuple[AccFault, ...]:
    """Accept AccFault records or scenario dicts; returns the AccFaults in the given order (the
    other kinds are ``thruster_faults`` and ``sun_dropouts``)."""
    return tuple(f if isinstance(f, AccFault) else fault_from_mapping(f) for f in faults
                 if isinstance(f, AccFault) or f.get("kind") in KINDS)


@dataclass(frozen=True)
class ThrusterFault:
    """An axial thruster fault from t_s, s: thruster +1, -1 or 0 (both); mode dead or swapped."""

    thruster: int
    t_s: float
    mode: str

    def command(self, commanded: int, t: float) -> int:
        """The thruster that actually fires at time t for the commanded one (0: none)."""
        if t < self.t_s or commanded == 0 or self.thruster not in (0, commanded):
            return commanded
        return 0 if self.mode == "dead" else -commanded


def thruster_faults(faults: Iterable[Any]) -> tuple[ThrusterFault, ...]:
    """The axial-thruster faults among scenario ``[[faults]]`` dicts."""
    return tuple(ThrusterFault(int(f.get("thruster", 0)), float(f.get("t_s", 0.0)),
                               str(f.get("mode", "dead")))
                 for f in faults if isinstance(f, Mapping) and f.get("kind") == "axial_thruster")


def sun_dropouts(faults: Iterable[Any]) -> tuple[tuple[float, float], ...]:
    """The [t_s, t_end_s) windows of the sun-sensor dropouts among scenario ``[[faults]]``."""
    return tuple((float(f.get("t_s", 0.0)), float(f.get("t_end_s", math.inf)))
                 for f in faults if isinstance(f, Mapping) and f.get("kind") == "sun_dropout")


def bias_velocity(faults: Iterable[AccFault], index: int, t: float) -> float:
    """Integrated bias of accelerometer ``index`` (0-based) at time t, m/s."""
    return sum(
        f.bias_mps2 * (t - f.t_s)
        for f in faults
        if f.kind == "acc_bias" and f.index == index and t > f.t_s
    )


def apply_stuck_bits(faults: Iterable[AccFault], index: int, t: float, raw: int) -> int:
    """The raw count with every active stuck-bits fault of accelerometer ``index`` applied."""
    for f in faults:
        if f.kind == "acc_stuck_bits" and f.index == index and f.active(t):
            raw = (raw & ~f.mask) | (f.value & f.mask)
    return raw


def healthy(faults: Iterable[AccFault], index: int, t: float) -> bool:
    """The sensor's own health bit: False once a flagged fault of it is active."""
    return not any(f.flagged and f.index == index and f.active(t) for f in faults)
