"""TRE: the four-state transverse rate estimator of eqs. 12-21.

State x = (omega_x, omega_y, beta/k_m, -m r_y/k_m) (eq. 12), measurement y = V/k_m (eq. 15) with
V the accelerometer output of ACC READ, input u = alpha_y = M_y/I_y from the controller's own
axial commands. The estimator is the continuous one of eq. 19 (with the erratum's hat):

    x_hat' = F(Omega) x_hat + G u + k (y - H x_hat)

Discretisation. Over each control cycle [t0, t1] the continuous filter is integrated with one
classical RK4 step, with

* y(t) the first-order hold between the two samples y(t0), y(t1) (V is an integral of
  acceleration, so it is continuous and a straight line between samples is its natural
  reconstruction);
* u(t) piecewise constant exactly as commanded: alpha_y for the first on_ms of the cycle, 0 after
  (the step is split at the switch-off instant, so a partial firing is integrated exactly);
* Omega and k held at their mid-cycle values.

RK4 on this linear system is its 4th-order Taylor expansion of exp((F - kH) h): with
|eigenvalue| h <= 0.6 at 70 rpm (k1 ~ 12.5, h = 50 ms) the per-step error is below 1e-3 of the
state change, so the discrete filter realises the continuous design (the tests compare it with
the matrix-exponential solution and with the eq. 28 transient). Longer intervals (telemetry
gaps on the ground) are split into sub-steps no longer than ``max_step_s``.

The hot loop is scalar Python (no numpy per cycle): about 5 us per step.
"""

from __future__ import annotations

import math

Gains = tuple[float, float, float, float]
"""(k1, k2, k3, k4), the TRE's gains (GAIN COMP)."""


class Tre:
    """Transverse rate estimator state and its per-cycle propagation.

    a, b: A and B of eq. 23. x4_0: the a-priori x4 = -m r_y / k_m. max_step_s: longest RK4 step.
    """

    __slots__ = ("a", "b", "x1", "x2", "x3", "x4", "max_step_s", "residual")

    def __init__(self, a: float, b: float, x4_0: float, max_step_s: float = 0.05):
        self.a = a
        self.b = b
        self.x1 = 0.0
        self.x2 = 0.0
        self.x3 = 0.0
        self.x4 = x4_0
        self.max_step_s = max_step_s
        self.residual = 0.0

    def reset(self, y0: float, x1: float = 0.0, x2: float = 0.0, x4: float | None = None):
        """Start from (x1, x2) with x3 chosen so that H x_hat = y0 (zero initial innovation)."""
        self.x1 = x1
        self.x2 = x2
        self.x3 = y0 - x1
        if x4 is not None:
            self.x4 = x4
        self.residual = 0.0

    def resync(self, y: float, x1: float, x2: float, x4: float) -> None:
        """Restart from telemetered transverse rates x1, x2 (rad/s) and drift x4 at the
        measurement y (rad/s): x3 takes the rest of y, so the residual is zero."""
        self.reset(y, x1, x2, x4)

    def state(self) -> tuple[float, float, float, float]:
        return self.x1, self.x2, self.x3, self.x4

    def rescale_drift(self, factor: float) -> None:
        """Multiply x4 by ``factor`` (dimensionless): at a correction of Omega, the SRE's caller
        passes (Omega_before / Omega_after)^2 so that the learnt drift Omega^2 x4 is kept."""
        self.x4 *= factor

    def _rk4(self, h: float, omega: float, k: Gains, ya: float, yb: float,
             u: float) -> None:
        """One RK4 step of length h; y goes linearly from ya to yb, u is constant."""
        k1, k2, k3, k4 = k
        ao = self.a * omega
        bo = self.b * omega
        o2 = omega * omega
        x1, x2, x3, x4 = self.x1, self.x2, self.x3, self.x4
        ym = 0.5 * (ya + yb)
        # stage 1 (t0, y = ya)
        e = ya - x1 - x3
        d1a = ao * x2 + k1 * e
        d2a = bo * x1 + u + k2 * e
        d3a = o2 * x4 + k3 * e
        d4a = k4 * e
        hh = 0.5 * h
        # stage 2 (t0 + h/2, y = ym)
        s1 = x1 + hh * d1a
        s2 = x2 + hh * d2a
        s3 = x3 + hh * d3a
        s4 = x4 + hh * d4a
        e = ym - s1 - s3
        d1b = ao * s2 + k1 * e
        d2b = bo * s1 + u + k2 * e
        d3b = o2 * s4 + k3 * e
        d4b = k4 * e
        # stage 3 (t0 + h/2, y = ym)
        s1 = x1 + hh * d1b
        s2 = x2 + hh * d2b
        s3 = x3 + hh * d3b
        s4 = x4 + hh * d4b
        e = ym - s1 - s3
        d1c = ao * s2 + k1 * e
        d2c = bo * s1 + u + k2 * e
        d3c = o2 * s4 + k3 * e
        d4c = k4 * e
        # stage 4 (t0 + h, y = yb)
        s1 = x1 + h * d1c
        s2 = x2 + h * d2c
        s3 = x3 + h * d3c
        s4 = x4 + h * d4c
        e = yb - s1 - s3
        d1d = ao * s2 + k1 * e
        d2d = bo * s1 + u + k2 * e
        d3d = o2 * s4 + k3 * e
        d4d = k4 * e
        h6 = h / 6.0
        self.x1 = x1 + h6 * (d1a + 2.0 * (d1b + d1c) + d1d)
        self.x2 = x2 + h6 * (d2a + 2.0 * (d2b + d2c) + d2d)
        self.x3 = x3 + h6 * (d3a + 2.0 * (d3b + d3c) + d3d)
        self.x4 = x4 + h6 * (d4a + 2.0 * (d4b + d4c) + d4d)

    def step(self, dt: float, omega: float, k: Gains, y0: float, y1: float,
             u: float = 0.0, u_on_s: float = 0.0) -> float:
        """Propagate over [t0, t0 + dt] and return the residual y1 - H x_hat(t0 + dt).

        dt: interval, s. omega: spin estimate used in F (rad/s). k: (k1, k2, k3, k4).
        y0, y1: y = V/k_m at the two ends (rad). u: alpha_y while firing (rad/s^2), applied for
        the first ``u_on_s`` seconds of the interval.
        """
        if dt <= 0.0:
            self.residual = y1 - self.x1 - self.x3
            return self.residual
        n = 1
        if dt > self.max_step_s * 1.0000001:
            n = int(math.ceil(dt / self.max_step_s - 1e-9))
        h = dt / n
        dy = (y1 - y0) / dt
        t = 0.0
        for i in range(n):
            ta = t
            tb = dt if i == n - 1 else (i + 1) * h
            ya = y0 + dy * ta
            yb = y0 + dy * tb if i < n - 1 else y1
            if u != 0.0 and ta < u_on_s < tb:
                # split at switch-off: exact piecewise-constant input
                ys = y0 + dy * u_on_s
                self._rk4(u_on_s - ta, omega, k, ya, ys, u)
                self._rk4(tb - u_on_s, omega, k, ys, yb, 0.0)
            else:
                uu = u if (u != 0.0 and u_on_s >= tb) else 0.0
                self._rk4(tb - ta, omega, k, ya, yb, uu)
            t = tb
        self.residual = y1 - self.x1 - self.x3
        return self.residual
