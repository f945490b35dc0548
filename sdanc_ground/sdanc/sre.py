"""SRE: the spin rate estimator of eqs. 34-40 (with the errata: mu6 and k6 on the second line).

Events are the sun-sensor leading edges (p = 1) or the ZCD's zero crossings of omega_x_hat
(p = 0.5 / sqrt(-A B): successive crossings, in either direction, are half a nutation period
apart, and the spacecraft turns by pi / sqrt(-A B) = 2 pi p in that time; using every other
crossing would need p = 1 / sqrt(-A B)). At an event t_{k+1}:

    e  = 2 p pi - (predicted rotation since the last event)                       (eq. 38)
    D  = |w_k dt| + |alpha_k dt^2 / 2|                                             (eq. 40)
    k5 = k_s |w_k| / D,   k6 = k_s max(|alpha_k|, alpha_floor) / D                 (eq. 39)
    w_{k+1} = w_k + alpha_k dt + k5 e,   alpha_{k+1} = clamp(alpha_k + k6 e, +-bound)  (eq. 37)

Between events the estimate propagates with alpha: Omega(t) = w_k + alpha_k (t - t_k).

Choices made here (the paper leaves them open):

* The spin thrusters' state is known to the controller. While they are off alpha is held at 0
  and not learnt (k6 = 0); when they switch on, alpha starts from ``alpha_on``: the a-priori
  value (``initial_alpha_z`` if non-zero, else the nominal -spin_torque/Iz) the first time, the
  last learnt value after a pause.
  A switch between two events starts a new linear segment, and the predicted rotation is the
  sum over the segments, so eq. 38 still compares a whole 2 p pi with its prediction.
* The k6 floor: eq. 39 with alpha_hat = 0 could never learn alpha. While the spin thrusters are
  on, |alpha| in k6 is floored at half the nominal spin acceleration (``sre_alpha_floor``).
* An event whose predicted rotation is not within half a step of 2 p pi (``sre_event_gate``: a
  missed pulse or crossing, a gap) is not used: the reference is moved to it (re-anchor) with no
  correction.
* Before ``tre_settle_s`` (the TRE transient, the paper's first ~10 s) the controller passes no
  ZCD event: only the thruster on/off signal drives the estimate, as in the paper's Fig. 5.
* Acquisition: the a-priori spin estimate may be 20-25% off, and k_s = 0.3 alone needs about
  ten events (20 s at 40 rpm) to bring that below 1%. The first ``sre_acquisition_events``
  confirmed events (interval agreeing with the one before; the controller decides) correct the
  rate with max(k_s, 1 / (n + 1)), n the confirmed corrections so far: the first takes the
  measured rate, the next two average with it (a growing-memory start), then k_s. alpha's k6
  keeps k_s. ``restart_acquisition`` re-arms it when the estimate is lost; ``drop_reference``
  makes the next event an anchor.
* Events may be older than the last spin-thruster switch (a ZCD event is the midpoint of two
  crossings): ``anchor``/``update`` then work in the segment that holds the event.

Scalar Python; about 1 us per event, nothing per cycle but the propagation.
"""

from __future__ import annotations

import math

from .tunables import SdancTunables

TWO_PI = 2.0 * math.pi


class Sre:
    """Spin rate estimator state.

    w0: initial spin estimate (rad/s). alpha0: a-priori alpha while thrusting (rad/s^2; 0 means
    the nominal). The spin thrusters are off at the start, so alpha starts at 0. k_s: eq. 39.
    alpha_bound: preset bound on |alpha| (rad/s^2). alpha_nominal: nominal spin-down
    acceleration magnitude, spin_torque / Iz (rad/s^2). tunables: ``sre_*``.
    """

    __slots__ = ("k_s", "bound", "alpha_floor", "acq_events", "gate_lo", "gate_hi", "t_ev",
                 "w_ev", "t_a", "w_a", "alpha", "theta_a", "learn", "last_e", "n_updates",
                 "has_ref", "alpha_on", "alpha_prev", "n_acq")

    def __init__(self, w0: float, alpha0: float, k_s: float, alpha_bound: float,
                 alpha_nominal: float, tunables: SdancTunables | None = None):
        tun = tunables or SdancTunables()
        self.k_s = k_s
        self.bound = alpha_bound
        self.alpha_floor = tun.sre_alpha_floor * abs(alpha_nominal)
        self.acq_events = tun.sre_acquisition_events
        self.gate_lo = 1.0 - tun.sre_event_gate
        self.gate_hi = 1.0 + tun.sre_event_gate
        self.t_ev = 0.0
        self.w_ev = w0
        self.t_a = 0.0
        self.w_a = w0
        a_on = alpha0 if alpha0 != 0.0 else -abs(alpha_nominal)
        self.alpha_on = max(-alpha_bound, min(alpha_bound, a_on))
        self.alpha = 0.0
        self.alpha_prev = 0.0
        self.theta_a = 0.0
        self.learn = False
        self.last_e = 0.0
        self.n_updates = 0
        self.has_ref = False
        self.n_acq = 0

    def rate(self, t: float) -> float:
        """Omega(t) = w_a + alpha (t - t_a), rad/s."""
        return self.w_a + self.alpha * (t - self.t_a)

    def set_thrusting(self, t: float, on: bool) -> None:
        """Spin thrusters switched at time t: start a new segment with the new alpha."""
        if on == self.learn:
            return
        tau = t - self.t_a
        self.theta_a += self.w_a * tau + 0.5 * self.alpha * tau * tau
        self.w_a = self.w_a + self.alpha * tau
        self.t_a = t
        self.learn = on
        self.alpha_prev = self.alpha
        if on:
            self.alpha = self.alpha_on
        else:
            self.alpha_on = self.alpha
            self.alpha = 0.0

    def _rate_at(self, t: float) -> float:
        """Omega at t, in the segment that holds t (the previous one if t precedes t_a)."""
        if t >= self.t_a:
            return self.w_a + self.alpha * (t - self.t_a)
        return self.w_a - self.alpha_prev * (self.t_a - t)

    def anchor(self, t: float) -> None:
        """Make t the reference event without a correction.

        t may precede the start t_a of the current segment (a ZCD event is the midpoint of two
        crossings, up to half a nutation period old, and the spin thrusters may have switched
        since): the segment is kept and theta_a becomes the rotation from t to t_a.
        """
        if t >= self.t_a:
            self.w_a = self.rate(t)
            self.t_a = t
            self.theta_a = 0.0
            self.w_ev = self.w_a
        else:
            s = self.t_a - t
            w_t = self._rate_at(t)
            self.theta_a = w_t * s + 0.5 * self.alpha_prev * s * s
            self.w_ev = w_t
        self.t_ev = t
        self.has_ref = True

    def predicted_rotation(self, t: float) -> float:
        """Rotation predicted since the last event, rad."""
        tau = t - self.t_a
        if tau >= 0.0:
            return self.theta_a + self.w_a * tau + 0.5 * self.alpha * tau * tau
        s = -tau
        return self.theta_a - (self.w_a * s - 0.5 * self.alpha_prev * s * s)

    def restart_acquisition(self) -> None:
        """The estimate is lost (stale): the next confirmed events use the acquisition gains."""
        self.n_acq = 0

    def resync(self, t: float, w: float, alpha: float, thrusting: bool) -> None:
        """Restart at t (s) from a telemetered spin estimate w (rad/s) and acceleration alpha
        (rad/s^2; the learned one while thrusting, 0 while coasting); the next event anchors."""
        self.w_a = w
        self.t_a = t
        self.w_ev = w
        self.t_ev = t
        self.theta_a = 0.0
        self.alpha = alpha
        self.alpha_prev = alpha
        if thrusting:
            self.alpha_on = alpha
        self.learn = thrusting
        self.has_ref = False

    def drop_reference(self) -> None:
        """Forget the reference event: the next event anchors (no correction across a change of
        event source)."""
        self.has_ref = False

    def rate_gain(self, confirmed: bool) -> float:
        """k_s of the rate correction for the next event (see the module notes: acquisition)."""
        if confirmed and self.n_acq < self.acq_events:
            g = 1.0 / (self.n_acq + 1)
            return g if g > self.k_s else self.k_s
        return self.k_s

    def update(self, t: float, p: float, confirmed: bool = False) -> bool:
        """Event at time t (s) worth 2 p pi of rotation. Returns True if it corrected the state.

        confirmed: the event interval agrees with the one before (the controller's check); only
        confirmed events use the acquisition gain.

        t may precede the current segment's start (see ``anchor``); the rate is then corrected
        (the correction is carried into the current segment) but alpha is not learnt from it.
        """
        if not self.has_ref:
            self.anchor(t)
            return False
        if t <= self.t_ev:
            return False
        target = TWO_PI * p
        theta = self.predicted_rotation(t)
        if not (self.gate_lo * target < theta < self.gate_hi * target):
            self.anchor(t)
            return False
        dt = t - self.t_ev
        e = target - theta
        d = abs(self.w_ev * dt) + abs(0.5 * self.alpha * dt * dt)
        if d <= 0.0:
            self.anchor(t)
            return False
        ks = self.rate_gain(confirmed)
        if confirmed and self.n_acq < self.acq_events:
            self.n_acq += 1
        k5 = ks * abs(self.w_ev) / d
        if t < self.t_a:
            dw = k5 * e
            s = self.t_a - t
            w_t = self._rate_at(t) + dw
            self.w_a += dw
            self.theta_a = w_t * s + 0.5 * self.alpha_prev * s * s
            self.t_ev = t
            self.w_ev = w_t
            self.last_e = e
            self.n_updates += 1
            return True
        w_new = self.w_a + self.alpha * (t - self.t_a) + k5 * e
        a_new = self.alpha
        if self.learn:
            amag = abs(self.alpha)
            floor = self.alpha_floor
            if amag < floor:
                amag = floor
            a_new = self.alpha + self.k_s * amag / d * e
            if a_new > self.bound:
                a_new = self.bound
            elif a_new < -self.bound:
                a_new = -self.bound
        self.alpha = a_new
        self.w_a = w_new
        self.t_a = t
        self.t_ev = t
        self.w_ev = w_new
        self.theta_a = 0.0
        self.last_e = e
        self.n_updates += 1
        return True
