"""ACC READ: unwrap the accumulators, form V, and fall back to one accelerometer on a fault.

Geometry and signs (the contract with the plant): accelerometer 1 (index 0) sits at +r_y,
accelerometer 2 (index 1) at -r_y, both sensing along +z (misaligned by m towards +y), counts
increasing with velocity gained along the sensing axis. Then, with both accumulators unwrapped
from zero at the first read,

* V1 =  eq.8 + A0,  V2 = -eq.8 + A0, where A0 = integral of the axial centre-of-mass acceleration
  (axial thrusters push along -z: A0 = -(thrust / mass) * total firing time);
* two accelerometers: V = (V1 - V2) / 2 = eq. 8 (A0 and the r_x, r_z terms cancel);
* accelerometer 1 alone: V = V1 - A0_nominal; accelerometer 2 alone: V = -(V2 - A0_nominal).
  The controller knows its own firing times, so the nominal axial acceleration is subtracted; the
  thrust error and the r_x, r_z terms remain (the paper's degradation; GAIN COMP raises w3 for it).

All three forms share the same zero, so switching form does not step V.

Fault detection (a fault is latched: a sensor once dropped is not taken back):

* health bit False -> dropped at once;
* frozen: the sensor has not moved while the other has moved by ``acc_frozen_counts`` counts
  (healthy sensors move by equal and opposite amounts, plus a small common mode);
* disagreement: the common mode (V1 + V2 - 2 A0) changes over a 1 s window by more than the
  dynamics allow (``acc_disagree_counts`` plus ``acc_disagree_fraction`` of the differential
  motion in the window: a centre-of-mass offset r_x gives a common mode of about r_x / r_y of the
  differential motion, 2% for 2 cm) on ``acc_disagree_persist`` consecutive cycles. The sensor
  blamed is the one whose own window motion departs more from the motion the TRE predicts
  (k_m * change of omega_x_hat plus the a-priori misalignment drift).

Source codes: 0 both, 1 accelerometer 1 alone, 2 accelerometer 2 alone, 3 none (TRE open loop).
The thresholds are fields of ``SdancTunables`` (``acc_*``).
Scalar Python, integer counts, no numpy: about 2 us per cycle.
"""

from __future__ import annotations

from typing import Final

from .tunables import SdancTunables

SOURCE_BOTH: Final = 0
SOURCE_ACC1: Final = 1
SOURCE_ACC2: Final = 2
SOURCE_NONE: Final = 3

WindowEntry = tuple[float, int, float, float, float, int, int, int]
"""One cycle of the disagreement window: common mode (counts), differential (counts),
omega_x_hat (rad/s), differential path (counts), expected drift (m/s), the two unwrapped counts
and the total axial firing time (ms); ``snapshot.HIST_TYPES`` is the same list."""


class AccRead:
    """Accumulator unwrapping, V, and the accelerometer fault logic.

    counter_bits / resolution_mps: accumulator width and quantum. axial_dv_per_ms: magnitude of
    the centre-of-mass velocity change per ms of axial firing, m/s. km: k_m of eq. 9, m.
    drift_per_omega2: expected V drift per unit Omega^2 from the a-priori misalignment
    (-m r_y), m. tunables: the fault-detection thresholds (``acc_*``).
    """

    __slots__ = ("mask", "half", "res", "dv_ms", "km", "drift", "frozen_counts", "window",
                 "disagree_counts", "disagree_fraction", "persist", "prev", "count", "fired_ms",
                 "good", "frozen_path", "hist", "hist_i", "over", "source", "reason",
                 "_init")

    def __init__(self, counter_bits: int, resolution_mps: float, axial_dv_per_ms: float,
                 km: float, drift_per_omega2: float, tunables: SdancTunables | None = None):
        tun = tunables or SdancTunables()
        self.mask = (1 << counter_bits) - 1
        self.half = 1 << (counter_bits - 1)
        self.res = resolution_mps
        self.dv_ms = axial_dv_per_ms
        self.km = km
        self.drift = drift_per_omega2
        self.frozen_counts = tun.acc_frozen_counts
        self.window = tun.acc_disagree_window
        self.disagree_counts = tun.acc_disagree_counts
        self.disagree_fraction = tun.acc_disagree_fraction
        self.persist = tun.acc_disagree_persist
        self.prev = [0, 0]
        self.count = [0, 0]
        self.fired_ms = 0
        self.good = [True, True]
        self.frozen_path = [0, 0]
        self.hist: list[WindowEntry | None] = [None] * self.window
        self.hist_i = 0
        self.over = 0
        self.source = SOURCE_BOTH
        self.reason = ""
        self._init = False

    def _drop(self, i: int, why: str) -> None:
        if self.good[i]:
            self.good[i] = False
            self.reason = f"accelerometer {i + 1}: {why}"

    def axial_integral(self) -> float:
        """A0: nominal integral of the axial centre-of-mass acceleration so far, m/s."""
        return -self.dv_ms * self.fired_ms

    def step(self, raw: tuple[int, int], healthy: tuple[bool, bool], fired_ms: int,
             omega_x_hat: float, omega_sq_dt: float) -> float:
        """Read one cycle; return V (m/s) in the current source (``self.source``).

        raw / healthy: the two wrapping raw counts and health bits. fired_ms: axial on-time of
        the cycle just ended (either thruster). omega_x_hat: the TRE's current omega_x estimate
        (previous cycle). omega_sq_dt: Omega^2 * dt of the cycle just ended (for the expected
        misalignment drift).
        """
        if not self._init:
            self._init = True
            self.prev = [int(raw[0]) & self.mask, int(raw[1]) & self.mask]
            for i in (0, 1):
                if not healthy[i]:
                    self._drop(i, "health bit")
            self._select()
            return 0.0
        mask, half = self.mask, self.half
        r0 = int(raw[0]) & mask
        r1 = int(raw[1]) & mask
        d0 = ((r0 - self.prev[0] + half) & mask) - half
        d1 = ((r1 - self.prev[1] + half) & mask) - half
        self.prev[0] = r0
        self.prev[1] = r1
        c = self.count
        c[0] += d0
        c[1] += d1
        self.fired_ms += fired_ms
        good = self.good
        if good[0] or good[1]:
            if not healthy[0]:
                self._drop(0, "health bit")
            if not healthy[1]:
                self._drop(1, "health bit")
        if good[0] and good[1]:
            self._check_frozen(d0, d1)
        if good[0] and good[1]:
            self._check_disagree(omega_x_hat, omega_sq_dt)
        self._select()
        a0 = -self.dv_ms * self.fired_ms
        res = self.res
        s = self.source
        if s == SOURCE_BOTH:
            return 0.5 * (c[0] - c[1]) * res
        if s == SOURCE_ACC1:
            return c[0] * res - a0
        if s == SOURCE_ACC2:
            return -(c[1] * res - a0)
        return 0.0

    def _select(self) -> None:
        g0, g1 = self.good
        if g0 and g1:
            self.source = SOURCE_BOTH
        elif g0:
            self.source = SOURCE_ACC1
        elif g1:
            self.source = SOURCE_ACC2
        else:
            self.source = SOURCE_NONE

    def _check_frozen(self, d0: int, d1: int) -> None:
        fp = self.frozen_path
        if d0 != 0:
            fp[0] = 0
        else:
            fp[0] += abs(d1)
        if d1 != 0:
            fp[1] = 0
        else:
            fp[1] += abs(d0)
        if fp[0] >= self.frozen_counts:
            self._drop(0, "frozen while the other moves")
        elif fp[1] >= self.frozen_counts:
            self._drop(1, "frozen while the other moves")

    def _check_disagree(self, omega_x_hat: float, omega_sq_dt: float) -> None:
        c = self.count
        # common mode and differential in counts; the expected motion in m/s
        cm = c[0] + c[1] - 2.0 * self.axial_integral() / self.res
        i = self.hist_i
        old = self.hist[i]
        before = self.hist[i - 1]
        diff = c[0] - c[1]
        if before is not None:
            prev_diff, prev_path, prev_drift = before[1], before[3], before[4]
        else:
            prev_diff, prev_path, prev_drift = diff, 0.0, 0.0
        path = prev_path + abs(diff - prev_diff) * 0.5
        drift = prev_drift + self.drift * omega_sq_dt
        self.hist[i] = (cm, diff, omega_x_hat, path, drift, c[0], c[1], self.fired_ms)
        self.hist_i = (i + 1) % self.window
        if old is None:
            return
        dcm = abs(cm - old[0])
        tol = self.disagree_counts + self.disagree_fraction * (path - old[3])
        if dcm > tol:
            self.over += 1
        else:
            self.over = 0
        if self.over >= self.persist:
            res = self.res
            expected = self.km * (omega_x_hat - old[2]) + (drift - old[4])
            da0 = -self.dv_ms * (self.fired_ms - old[7])
            v1 = (c[0] - old[5]) * res - da0
            v2 = -((c[1] - old[6]) * res - da0)
            if abs(v1 - expected) >= abs(v2 - expected):
                self._drop(0, "disagrees with accelerometer 2 and with the TRE")
            else:
                self._drop(1, "disagrees with accelerometer 1 and with the TRE")
