"""TL: thruster logic. On-times are whole ms, at least the minimum on-time, at most one cycle."""

from __future__ import annotations

import math


def thruster_logic(thruster: int, on_s: float, cycle_ms: int, min_on_ms: int) -> tuple[int, int]:
    """Turn an NCL request into a command (thruster, on_ms).

    The request is floored to whole ms (never more impulse than asked for) and capped at one
    cycle; below ``min_on_ms`` (25 ms: the thrusters' effective minimum) nothing fires.
    """
    if thruster == 0 or not on_s > 0.0:
        return 0, 0
    on_ms = math.floor(on_s * 1000.0 + 1e-9)
    if on_ms > cycle_ms:
        on_ms = cycle_ms
    if on_ms < min_on_ms:
        return 0, 0
    return (1 if thruster > 0 else -1), int(on_ms)
