"""Accelerometer failure modes, from the scenario's ``[[faults]]`` tables.

Kinds (each from time ``t_s``, s, on accelerometer 1 or 2):

* ``acc_dead``: the accumulator freezes at its count at t_s.
* ``acc_bias``: a specific-force bias ``bias_mps2`` (m/s^2) is added from t_s and integrated with
  the rest, so the velocity gains bias * (t - t_s).
* ``acc_stuck_bits``: raw = (raw & ~mask) | (value & mask) from t_s.

``flagged`` true makes the sensor's own health bit read False from t_s; unflagged failures are
silent, as a real one may be.
"""

from __future__ import annotations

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
    """Accept AccFault records or scenario dicts; returns AccFaults in the given order."""
    return tuple(f if isinstance(f, AccFault) else fault_from_mapping(f) for f in faults)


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
