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

Accuracy study (``benchmarks/bench_plant.py --study``; 60 rpm, 3 deg nutation, 120 s torque-free,
reference Euler + quaternion by scipy DOP853 at rtol 1e-12, ``omega`` error over 50 ms samples):

    theta_step  h at 60 rpm   max|omega err|  attitude err  |H| drift  T drift   sun edge err
    0.200 rad   31.8 ms       1.9e-06 rad/s   1.2e-03 rad   5e-10      9e-10     1.9e-04 s
    0.126 rad   20.0 ms       2.0e-07         1.4e-04       1e-11      1e-10     2.3e-05
    0.063 rad   10.0 ms       6.2e-09         4.4e-06       <1e-12     <1e-12    7.0e-07
    0.031 rad    5.0 ms       2.1e-10         1.4e-07       <1e-12     <1e-12    2.2e-08

(filled in from the study run; see the report). The chosen theta_step = 0.063 rad (10 ms at
60 rpm, the step of the Basilisk comparison) keeps the omega error three orders below the
2e-6 rad/s budget and the attitude error (hence sun-edge timing) below a microradian-level
fraction of the accelerometer quantum's equivalent; h_max = 0.05 s (one control cycle) bounds the
step at low spin, where the transverse dynamics (nutation frequency 0.4 omega_z) are slower still.

The stepping loop is hand-written in plain Python floats: it is the hot loop of every simulation,
and per-scalar numpy calls would cost several times the arithmetic.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

State = tuple[float, float, float, float, float, float, float, float, float]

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


def rk4_segment(rhs: Callable[..., tuple[float, ...]], y: State, h: float, n: int) -> list[State]:
    """n classical RK4 steps of size h from y; returns the state after every step.

    ``rhs(wx, wy, wz, q0, q1, q2, q3)`` gives the 9 derivatives (the u's do not feed back).
    """
    wx, wy, wz, q0, q1, q2, q3, u1, u2 = y
    hh = 0.5 * h
    h6 = h / 6.0
    sqrt = math.sqrt
    out: list[State] = []
    append = out.append
    for _ in range(n):
        a0, a1, a2, a3, a4, a5, a6, a7, a8 = rhs(wx, wy, wz, q0, q1, q2, q3)
        b0, b1, b2, b3, b4, b5, b6, b7, b8 = rhs(
            wx + hh * a0, wy + hh * a1, wz + hh * a2,
            q0 + hh * a3, q1 + hh * a4, q2 + hh * a5, q3 + hh * a6,
        )
        c0, c1, c2, c3, c4, c5, c6, c7, c8 = rhs(
            wx + hh * b0, wy + hh * b1, wz + hh * b2,
            q0 + hh * b3, q1 + hh * b4, q2 + hh * b5, q3 + hh * b6,
        )
        d0, d1, d2, d3, d4, d5, d6, d7, d8 = rhs(
            wx + h * c0, wy + h * c1, wz + h * c2,
            q0 + h * c3, q1 + h * c4, q2 + h * c5, q3 + h * c6,
        )
        wx += h6 * (a0 + 2.0 * (b0 + c0) + d0)
        wy += h6 * (a1 + 2.0 * (b1 + c1) + d1)
        wz += h6 * (a2 + 2.0 * (b2 + c2) + d2)
        q0 += h6 * (a3 + 2.0 * (b3 + c3) + d3)
        q1 += h6 * (a4 + 2.0 * (b4 + c4) + d4)
        q2 += h6 * (a5 + 2.0 * (b5 + c5) + d5)
        q3 += h6 * (a6 + 2.0 * (b6 + c6) + d6)
        u1 += h6 * (a7 + 2.0 * (b7 + c7) + d7)
        u2 += h6 * (a8 + 2.0 * (b8 + c8) + d8)
        s = 1.0 / sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        q0 *= s
        q1 *= s
        q2 *= s
        q3 *= s
        append((wx, wy, wz, q0, q1, q2, q3, u1, u2))
    return out
