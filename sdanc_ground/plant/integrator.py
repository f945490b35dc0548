"""Fixed-step RK4 for the plant state, split exactly at every actuator on/off instant.

State (9 plain floats): wx, wy, wz (rad/s), q0..q3 (body -> inertial, scalar first), u1, u2 (m/s,
the accelerometer velocity integrals less their omega-dot part, see ``dynamics.make_rhs``). The
accelerometer integrals are stages of the same RK4, so they are integrated to the same order.

Step policy. An interval is cut at the commanded thruster on/off instants (and at fault onsets
that need a snapshot) into segments of constant actuator state; each segment of length L is split
into n = ceil(L / h) equal steps with h = min(h_max, theta_step / max(|omega|, |k|)), taken at the
segment start (k: the energy sink's transverse growth rate, 1/s). So a control cycle becomes an
integer number of equal steps, pulse edges fall on step boundaries exactly, and the body turns by
at most theta_step per step: the attitude (quaternion) is normally the fastest state, and RK4's
error per step scales with (|omega| h)^5; at low spin with a strong sink, k takes over.
The quaternion is renormalised once per step.

Accuracy study (``benchmarks/bench_plant.py --study``): 60 rpm, 3 deg nutation, 120 s
torque-free, against Euler + quaternion by scipy DOP853 (rtol 1e-12, atol 1e-14), sampled every
50 ms control cycle; attitude error = angle of q_ref* q; sun edges against root-finding on the
reference's dense output (sun at 20 deg elevation, 120 pulses):

    theta_step  h at 60 rpm  max|omega err|  attitude   |H| drift  T drift  sun edge err
    0.2000 rad  31.8 ms      7.7e-06 rad/s   2.4e-04    5.6e-09    6.7e-09  3.8e-05 s
    0.1260 rad  20.1 ms      1.5e-06         4.8e-05    7.4e-10    8.8e-10  7.5e-06
    0.0630 rad  10.0 ms      2.0e-07         6.2e-06    5.7e-11    6.9e-11  9.8e-07
    0.0315 rad   5.0 ms      1.2e-08         3.8e-07    1.8e-12    2.2e-12  6.1e-08
    0.0157 rad   2.5 ms      6.4e-10         2.0e-08    4.3e-14    5.3e-14  3.1e-09

The errors fall as h^4 (h^4.2 for the attitude). The chosen theta_step = 0.063 rad (10 ms at
60 rpm, Basilisk's step in the benchmark comparison) keeps the rate error ten times under the
2e-6 rad/s test budget and some 3000 times under what one accelerometer count means in rate
(0.002 m/s / k_m ~ 6e-4 rad/s), and the sun edges within 1 us. The invariants' drift grows with
the nutation amplitude, about like tan^2(theta): an uncontrolled 2.5 W sink taking 3 deg to 33 deg
in 120 s drifts |H| by 1.6e-9 (2e-10 over the first 60 s, to 10 deg); 0.0315 rad cuts that
20-fold at twice the cost. h_max = 0.05 s (one control cycle) bounds the step at low spin, where the
transverse dynamics (nutation frequency 0.4 omega_z) are slower still; h_min = 0.1 ms is a floor.

The stepping loop itself is ``kernel.rk4_scan`` (compiled, with the sun-fan scan fused in): it is
the hot loop of every simulation. This module keeps the step policy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

THETA_STEP_RAD = 0.063
"""Default largest body rotation per step, rad (10 ms at 60 rpm)."""

H_MAX_S = 0.05
"""Default largest step, s."""


H_MIN_S = 1e-4
"""Default smallest step, s (reached only if the sink rate explodes, e.g. H_z -> 0)."""


@dataclass(frozen=True)
class StepPolicy:
    """h = clip(theta_step_rad / rate, h_min_s, h_max_s); a segment gets ceil(L / h) equal steps.

    ``rate`` (1/s) is the fastest rate of the state at the segment start: max(|omega|, |k|) with
    k the energy sink's transverse growth rate (dynamics.sink_gain), which at a constant lambda
    grows like 1/omega_z^2 and dominates at low spin (2.8 /s at 5 rpm for 2.5 W at 3 deg).
    """

    theta_step_rad: float = THETA_STEP_RAD
    h_max_s: float = H_MAX_S
    h_min_s: float = H_MIN_S

    def __post_init__(self) -> None:
        if not (self.theta_step_rad > 0.0 and self.h_max_s >= self.h_min_s > 0.0):
            raise ValueError("step policy needs theta_step_rad > 0 and h_max_s >= h_min_s > 0")

    def target_step(self, rate: float) -> float:
        """The largest allowed step at rate ``rate`` (rad/s or 1/s), s."""
        if not rate * self.h_max_s > self.theta_step_rad:  # (also catches a NaN rate)
            return self.h_max_s if rate == rate else self.h_min_s
        return max(self.h_min_s, self.theta_step_rad / rate)

    def n_steps(self, length_s: float, rate: float) -> int:
        """Number of equal steps for a segment of ``length_s`` seconds."""
        ratio = length_s / self.target_step(rate)
        return max(1, math.ceil(ratio * (1.0 - 1e-12)))


def step_times(t_a: float, t_b: float, n: int) -> list[float]:
    """The n step-end times of a segment [t_a, t_b] cut into n equal steps; the last is t_b."""
    h = (t_b - t_a) / n
    out = [t_a + k * h for k in range(1, n)]
    out.append(t_b)
    return out
