"""Spin-down logic: the two spin-down thrusters on or off for the next cycle.

* On only while spin-down is enabled and the spin estimate is valid (from the ZCD with enough
  nutation: several consistent crossings, or from the sun sensor); a lost estimate pauses it.
* Finished for good once the valid estimate reaches ``final_spin`` (1 rpm): the thrusters are
  then off until the end.
"""

from __future__ import annotations


class SpinDown:
    """Spin-down state. final_spin: rad/s at which spin-down ends."""

    __slots__ = ("final", "enabled", "on", "finished")

    def __init__(self, final_spin: float, enabled: bool):
        self.final = final_spin
        self.enabled = enabled
        self.on = False
        self.finished = False

    def resync(self, on: bool, finished: bool) -> None:
        """Restart from the telemetered thruster state and the spin-down-finished bit."""
        self.on = on and not finished
        self.finished = finished

    def step(self, valid: bool, omega_hat: float) -> bool:
        """Decide the spin thrusters' state for the coming cycle."""
        if self.finished or not self.enabled:
            self.on = False
            return False
        if valid and abs(omega_hat) <= self.final:
            self.finished = True
            self.on = False
            return False
        self.on = bool(valid)
        return self.on
