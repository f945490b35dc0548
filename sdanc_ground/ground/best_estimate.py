"""The ground best estimate of spin and nutation over a whole pass.

Loosely coupled, like the onboard estimators, but with the whole pass in view:

1. smooth the accelerometer measurement with the TRE model, Omega taken from a prior (the
   telemetered onboard estimate, else the rerun);
2. find the zero crossings of the smoothed omega_x (no filter lag, unlike the onboard ZCD);
3. fit the spin history to every sun pulse and every zero crossing (``spin_fit``);
4. smooth again with the fitted spin, find the crossings again, refit, and smooth a last time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..params import ControllerParams
from ..sdanc.gain_comp import axial_acceleration
from .cycles import PassCycles
from .estimator_settings import SmootherSettings, SpinFitSettings
from .gap_sigma import gap_rates_sigma, gap_spin_sigma
from .smoother import GainTable, SmootherModel, smooth, time_constants, transition
from .spin_fit import SpinFit, _cumulative, fit_spin
from .spin_ripple import spin_ripple


@dataclass(frozen=True)
class BestEstimate:
    """The ground best estimate per cycle (SI) with one-sigma uncertainties.

    omega_x, omega_y: rad/s; spin_rate: the body's spin, rad/s (the fitted nutation-period mean
    plus its ripple, ``spin_ripple``); alpha_z: the fit's, rad/s^2; misalignment: rad;
    nutation_rad: rad; sigma_*: the one-sigma of each; innovation: the smoother's forward
    residual, rad/s. sun_intervals, crossing_intervals, rejected_events: what the spin fit used.
    events_spin_rate: rad/s, the spin fitted to the same events with nothing assumed of the
    commanded firings (no firing phase, no sink share read off H_t^2 less their effect, the
    slope free while coasting): the evidence the firings are judged on, which the best spin,
    fitted on the assumption that they acted, cannot be (``detectors.firing``). rounds: the
    smooth / fit rounds run; converged: False where a large-angle pass stopped at
    ``SmootherSettings.large_angle_iterations`` with its spin still moving.
    """

    omega_x: np.ndarray
    omega_y: np.ndarray
    spin_rate: np.ndarray
    alpha_z: np.ndarray
    misalignment: np.ndarray
    nutation_rad: np.ndarray
    sigma_omega_x: np.ndarray
    sigma_omega_y: np.ndarray
    sigma_spin_rate: np.ndarray
    sigma_nutation_rad: np.ndarray
    sigma_misalignment: np.ndarray
    innovation: np.ndarray
    sun_intervals: int
    crossing_intervals: int
    rejected_events: int
    events_spin_rate: np.ndarray
    rounds: int = 0
    converged: bool = True


def measurement(cycles: PassCycles, params: ControllerParams, source: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """The TRE measurement y = V/k_m per cycle (rad/s) and the common mode (V1 + V2)/2 (m/s).

    V is half the difference of the two unwrapped accumulators. ``source`` (per cycle: 0 both,
    1 or 2 the one accelerometer to use) follows the rerun's choice after a failure.
    """
    bits = params.acc_counter_bits
    period = 1 << bits
    d = np.diff(cycles.acc_raw, axis=0, prepend=cycles.acc_raw[:1])
    d = np.mod(d + period // 2, period) - period // 2
    counts = np.cumsum(d, axis=0).astype(float) * params.acc_resolution_mps
    half = 0.5 * (counts[:, 0] - counts[:, 1])
    if source is not None and np.any(source != 0):
        # one accelerometer alone: V_i = C +- D, with the common mode C taken as the commanded
        # axial thrust's velocity change (as ACC READ does onboard): D = V1 - C or C - V2
        dc = -axial_acceleration(params) * np.concatenate(([0.0], cycles.axial_on_ms[:-1] / 1000.0))
        inc = np.diff(half, prepend=half[:1])
        inc = np.where(source == 1, np.diff(counts[:, 0], prepend=0.0) - dc, inc)
        inc = np.where(source == 2, dc - np.diff(counts[:, 1], prepend=0.0), inc)
        inc[0] = 0.0
        half = np.cumsum(inc)
    km = params.inertia.km(params.acc_radius_m)
    return half / km, 0.5 * (counts[:, 0] + counts[:, 1])


def crossings(t: np.ndarray, x: np.ndarray, gate: np.ndarray) -> np.ndarray:
    """Zero-crossing times of x (linear interpolation), where ``gate`` holds on both sides, s."""
    s = np.signbit(x)
    i = np.flatnonzero((s[1:] != s[:-1]) & gate[1:] & gate[:-1])
    return t[i] + (t[i + 1] - t[i]) * x[i] / (x[i] - x[i + 1])


def _start_responses(spin: np.ndarray, u: np.ndarray, inertia, h: float, n: int) -> np.ndarray:
    """omega_x over the first n cycles (n, 3), rad/s per unit: from omega_x = 1, from omega_y = 1
    (both free) and from the axial impulses u (rad/s per cycle) alone, by the smoother's own
    per-cycle transitions at the given spin (rad/s)."""
    out = np.empty((n, 3))
    s = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
    for i in range(n):
        if i:
            p11, p12, p21, p22, _ = transition(inertia.a, inertia.b, float(spin[i - 1]), h)
            s = [[p11 * x1 + p12 * x2, p21 * x1 + p22 * x2] for x1, x2 in s]
            s[2][1] += u[i - 1]
        out[i] = s[0][0], s[1][0], s[2][0]
    return out


def initial_state(t: np.ndarray, y: np.ndarray, u: np.ndarray, spin: np.ndarray,
                  params: ControllerParams) -> tuple[float, float, float, float]:
    """The TRE state at the first sample from a batch fit over the first nutation periods.

    The smoother's steady-state gains converge slowly on the bias state; starting it from a
    least-squares fit of y = a f1 + b f2 + f_u + c + d t over the first ~3 nutation periods (at
    least 10 s) removes that start-up transient. f1, f2 are omega_x's free responses to unit
    initial omega_x, omega_y and f_u its response to the axial firings u (rad/s per cycle): a
    pass that starts with a nutation control firing arc changes the amplitude within the fit
    (4.5 -> 2 deg in 12 s at 22 rpm), which a free-nutation fit read as a start 25 % off.
    """
    inertia = params.inertia
    km = inertia.km(params.acc_radius_m)
    x4 = -params.misalignment_rad * params.acc_radius_m / km
    lam = np.abs(spin) * inertia.nutation_ratio()
    h = float(t[1] - t[0]) if len(t) > 1 else 0.05
    span = max(10.0, 3.0 * 2.0 * math.pi / max(float(lam[0]), 1e-3))
    n = int(np.searchsorted(t, t[0] + span))
    if n < 8:
        return 0.0, 0.0, float(y[0]), x4
    resp = _start_responses(np.abs(spin), u, inertia, h, n)
    design = np.column_stack([resp[:, 0], resp[:, 1], np.ones(n), t[:n] - t[0]])
    (a, b, c, _), *_ = np.linalg.lstsq(design, y[:n] - resp[:, 2], rcond=None)
    return float(a), float(b), float(c), x4


def firing_phase(x: np.ndarray, u: np.ndarray, on_s: np.ndarray, lam: np.ndarray, h: float,
                 inertia) -> np.ndarray:
    """Cumulative nutation phase added by the axial firings, rad, on the cycle grid.

    In the scaled coordinates (omega_x, omega_y sqrt(A/-B)) the free nutation is a rotation at
    lambda; an impulse u on omega_y moves the second coordinate and so jumps the phase. The jump
    of the firing in cycle i is read off the smoothed state at sample i + 1. A firing starts
    with its cycle and lasts on_s (s), so its impulse acts at on_s / 2 and the free rotation
    after it, lam (h - on_s / 2), has turned the impulse's direction by sample i + 1: at
    nutation angles where one firing nearly cancels the next, that turn is most of the net jump.
    x: smoothed states (n, >= 2), rad/s; u: omega_y impulse per cycle, rad/s; on_s: on-time per
    cycle, s; lam: nutation rate per cycle, rad/s; h: cycle, s.
    """
    scale = math.sqrt(inertia.a / -inertia.b)
    z2 = x[:, 1] * scale
    du = np.concatenate(([0.0], u[:-1])) * scale  # the firing of cycle i-1 shows at sample i
    turn = np.concatenate(([0.0], (lam * (h - 0.5 * on_s))[:-1]))
    jump = np.arctan2(x[:, 0], z2) - np.arctan2(x[:, 0] - du * np.sin(turn),
                                                z2 - du * np.cos(turn))
    jump = np.mod(jump + math.pi, 2.0 * math.pi) - math.pi
    return np.cumsum(jump)


def sink_residual(wx: np.ndarray, wy: np.ndarray, impulse: np.ndarray, inertia) -> np.ndarray:
    """H_t^2 less what the axial firings did to it, (N m s)^2 per cycle: what the sink grew.

    A firing of impulse J (N m s) about y in cycle i adds 2 H_y J + J^2 to H_t^2 (H_y before
    it); its effect shows from sample i + 1 on.
    """
    ht2 = (inertia.ix * wx) ** 2 + (inertia.iy * wy) ** 2
    firing = impulse * (2.0 * inertia.iy * wy + impulse)
    return ht2 - np.concatenate(([0.0], np.cumsum(firing)[:-1]))


SINK_WINDOW_S = 10.0
"""The centred window of the sink's slope of H_t^2 (``_slope_10s``) and of its mean, s."""


def _slope_10s(t: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The least-squares slope of g over a centred ``SINK_WINDOW_S`` window at each sample (g's
    unit / s)."""
    h = float(t[1] - t[0]) if len(t) > 1 else 1.0
    n = max(3, int(round(SINK_WINDOW_S / h)))
    ts, gs = pd.Series(t), pd.Series(g)
    slope = (gs.rolling(n, center=True, min_periods=3).cov(ts)
             / ts.rolling(n, center=True, min_periods=3).var()).to_numpy()
    return np.nan_to_num(slope)


def sink_growth_rate(t: np.ndarray, x: np.ndarray, u: np.ndarray, inertia) -> np.ndarray:
    """The relative growth rate the energy sink gives omega_t, d(H_t^2)/dt / (2 H_t^2), 1/s per
    cycle: the 10 s slope of H_t^2 less the firings' share (``sink_residual``) over twice the
    mean H_t^2 of the same window. The TRE model has no such growth.
    x: smoothed states (n, >= 2), rad/s; u: omega_y impulse per cycle, rad/s."""
    g = sink_residual(x[:, 0], x[:, 1], u * inertia.iy, inertia)
    ht2 = (inertia.ix * x[:, 0]) ** 2 + (inertia.iy * x[:, 1]) ** 2
    h = float(t[1] - t[0]) if len(t) > 1 else 1.0
    mean = pd.Series(ht2).rolling(max(3, int(round(SINK_WINDOW_S / h))), center=True,
                                  min_periods=1).mean().to_numpy()
    return _slope_10s(t, g) / np.maximum(2.0 * mean, 1e-300)


def sink_spin_rate(t: np.ndarray, x: np.ndarray, u: np.ndarray, spin: np.ndarray,
                   inertia, max_nutation_rad: float) -> np.ndarray:
    """The spin acceleration the energy sink causes, rad/s^2, on the cycle grid.

    The sink keeps |H| and grows H_t^2, so H_z = sqrt(|H|^2 - H_t^2) falls: omega_z' =
    -d(H_t^2)/dt / (2 Iz^2 omega_z). The axial firings' own change of H_t^2 (2 H_y J + J^2)
    is taken out first. The derivative is a least-squares slope over 10 s. Above
    ``max_nutation_rad`` (rad) the firing terms no longer hold and no change is expected.
    """
    g = sink_residual(x[:, 0], x[:, 1], u * inertia.iy, inertia)
    ht2 = (inertia.ix * x[:, 0]) ** 2 + (inertia.iy * x[:, 1]) ** 2
    slope = _slope_10s(t, g)
    alpha = -slope / (2.0 * inertia.iz**2 * np.maximum(np.abs(spin), 1e-3))
    # far from small nutation the firing terms above no longer hold: expect no change there
    nutation = np.arctan2(np.sqrt(ht2), inertia.iz * np.abs(spin))
    return np.where(nutation < max_nutation_rad, alpha, 0.0)


def sink_end_sigma(t: np.ndarray, sink_alpha: np.ndarray, tau_s: np.ndarray,
                   settings: SmootherSettings = SmootherSettings()) -> np.ndarray:
    """The one-sigma of the sink's share of the spin acceleration ``sink_alpha`` (rad/s^2 per
    cycle) that the pass's two ends add (the caller adds it in quadrature to the large-angle
    term). The smoothed H_t^2 there carries the smoother's end transients (``start_rel``,
    ``end_rel``), which decay at the filter's time constant ``tau_s`` (s per cycle) as in
    ``transverse_model_rel``: until they have decayed by ``sink_end_taus`` time constants, and
    for half the slope's window (``SINK_WINDOW_S``) beyond, the sink read is trusted only to
    ``sink_end_rel`` of itself, so the events overrule it. The zone is a few seconds at high spin
    (7 s at 57 rpm) and minutes at 1-2 rpm, where one time constant lasts 90-240 s."""
    out = np.zeros(len(t))
    if not len(t):
        return out
    h = float(t[1] - t[0]) if len(t) > 1 else 1.0
    decay = time_constants(tau_s, h)
    half = 0.5 * SINK_WINDOW_S
    start_end = t[np.flatnonzero(decay - decay[0] < settings.sink_end_taus)[-1]] + half
    end_start = t[np.flatnonzero(decay[-1] - decay < settings.sink_end_taus)[0]] - half
    zone = (t <= start_end) | (t >= end_start)
    out[zone] = settings.sink_end_rel * np.abs(sink_alpha[zone])
    return out


def axis_drift(t: np.ndarray, x: np.ndarray, impulse: np.ndarray, spin_torque: np.ndarray,
               spin: np.ndarray, sun_rate_offset: np.ndarray, inertia) -> np.ndarray:
    """How far the torques turned the momentum's direction since the pass start, rad, (n, 2) on
    the cycle grid in body axes at each sample.

    A torque off H turns it by tau_perp dt / |H|: the spin thrusters' (spin_torque, N m along
    body z, signed) by its share along the body's tilt from H, -tau_z (Ix wx, Iy wy) / |H|, the
    axial firings (impulse, N m s about body y per cycle) wholly. Summed in inertial axes (the
    body turns about H by the integral of omega_z plus the sun rate offset) and turned back to
    body axes at each sample. At low spin |H| is small and the drift large: a sun off the spin
    plane then sees its azimuth about H move, which the pulses would read as spin.
    x: smoothed states (n, >= 2), rad/s; spin: rad/s; sun_rate_offset: rad/s.
    """
    hb = np.column_stack([inertia.ix * x[:, 0], inertia.iy * x[:, 1], inertia.iz * spin])
    hn = np.linalg.norm(hb, axis=1)
    h = float(t[1] - t[0]) if len(t) > 1 else 1.0
    perp = (-spin_torque * h * (hb[:, 0] + 1j * hb[:, 1]) / hn + 1j * impulse) / hn
    phase = np.exp(1j * _cumulative(t, spin + sun_rate_offset))
    drift = np.concatenate(([0.0], np.cumsum(perp * phase)[:-1])) / phase
    return np.column_stack([drift.real, drift.imag])


def smoother_model(params: ControllerParams,
                   settings: SmootherSettings = SmootherSettings()) -> SmootherModel:
    """Noise model of the ground smoother, from the sensor and the controller parameters."""
    km = params.inertia.km(params.acc_radius_m)
    # Tuned on the nominal spin-down against the simulator's truth (nutation RMS error 0.002 deg
    # from 70 to 1 rpm): the bias state needs room to absorb the slow unmodelled drift (spin and
    # misalignment errors feeding x3' = Omega^2 x4), which otherwise leaks into omega_x at low
    # spin rates where one nutation period lasts minutes.
    return SmootherModel(
        rate_psd=settings.rate_psd,
        bias_psd=settings.bias_psd,
        misalign_psd=settings.misalign_psd,
        quantum=params.acc_resolution_mps / km,
    )


def transverse_model_rel(spin: np.ndarray, growth: np.ndarray, tau_s: np.ndarray, h: float,
                         settings: SmootherSettings = SmootherSettings()
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The relative one-sigma of omega_x, omega_y the TRE model's omissions leave, beyond the
    floors (``omega_x_model_rel``, ``omega_y_model_rel``, ``nutation_model_rel``), in two parts.

    sink: the energy sink's growth (at ``growth``, 1/s), which the smoother follows
    ``sink_lag_rad`` of spin phase late; it errs in the rates' phase more than in their
    amplitude (the nutation angle takes ``sink_amplitude_share`` of it). shared: at low spin
    ``low_spin_model_rad2_s2`` / Omega^2, and the pass's two ends, where the smoother sees the
    data on one side only: ``start_rel`` and ``end_rel`` decaying at the filter's time constant
    ``tau_s`` (s per cycle; h the cycle, s). spin in rad/s per cycle.
    """
    om = np.maximum(np.abs(spin), 1e-3)
    decay = time_constants(tau_s, h)
    ends = np.hypot(settings.start_rel * np.exp(-(decay - decay[0])),
                    settings.end_rel * np.exp(-(decay[-1] - decay)))
    return (settings.sink_lag_rad * np.abs(growth) / om,
            np.hypot(settings.low_spin_model_rad2_s2 / (om * om), ends))


def firing_error(u: np.ndarray, tau_s: np.ndarray, h: float,
                 settings: SmootherSettings = SmootherSettings()) -> np.ndarray:
    """The one-sigma error the axial thrust's level error leaves in omega_x, omega_y, rad/s per
    cycle: ``firing_rel`` of the impulses u (rad/s per cycle) within one filter time constant
    (tau_s, s per cycle; h the cycle, s) either side. The thrust error is one number per pass
    and a nutation control arc fires at one phase, so the impulses add; the smoother has no
    state for it and takes the misfit as process noise, corrected within its time constant."""
    c = np.concatenate(([0.0], np.cumsum(np.abs(u))))
    i = np.arange(len(u))
    half = np.rint(tau_s / h).astype(np.int64)
    return settings.firing_rel * (c[np.minimum(i + half + 1, len(u))] - c[np.maximum(i - half, 0)])


_TINY_SIGMA = 1e-12
"""rad/s: a floor of divisors (a spin sigma, a rate amplitude) against division by zero."""


@dataclass(frozen=True)
class _Round:
    """One smooth / fit round: the fit, what the events-only fit reuses (crossings s and their
    timing sigma s, the sun rate offset rad/s, the pulses' jitter rad and wobble rad), whether
    any settled sample's nutation was above the sink model's limit, and the settled samples."""

    fit: SpinFit
    cross: np.ndarray
    sig_cross: float
    offset: np.ndarray
    jitter: np.ndarray
    wobble: np.ndarray
    large: bool
    settled: np.ndarray


def best_estimate(cycles: PassCycles, prior_spin: np.ndarray, params: ControllerParams,
                  y: np.ndarray, smoother: SmootherSettings = SmootherSettings(),
                  spin_fit: SpinFitSettings = SpinFitSettings()) -> BestEstimate:
    """The best estimate from ``prior_spin`` (rad/s per cycle, to start from) and the TRE
    measurement ``y`` (rad/s per cycle)."""
    t = cycles.t
    h = cycles.cycle_ms / 1000.0
    inertia = params.inertia
    km = inertia.km(params.acc_radius_m)
    u = cycles.axial_impulse(params.axial_torque_nm) / inertia.iy
    model = smoother_model(params, smoother)
    spin = np.abs(prior_spin).clip(1e-3)
    sun_s = (cycles.sun_edges_us - cycles.sclk_ms[0] * 1000) / 1e6
    # knots where the spin acceleration may change: the spin-thruster switches, and both edges
    # of every telemetry gap (the thrusters may have switched unseen inside it)
    edges = np.diff(cycles.spin_on.astype(np.int8)) | np.diff(cycles.filled.astype(np.int8))
    switches = t[np.flatnonzero(edges) + 1]
    # one gain table for every pass: the spin fit moves the rate by far less than this margin
    table = GainTable.build(inertia, model, h, 0.8 * float(spin.min()), 1.25 * float(spin.max()))
    # the spin thrusters only spin down: their torque opposes the spin, N m along body z
    spin_torque = -params.spin_torque_nm * cycles.spin_on.astype(float)
    sink_limit = math.radians(smoother.sink_model_max_nutation_deg)

    def spin_round(spin: np.ndarray, first: bool) -> _Round:
        """One round: smooth on ``spin``, fit the spin to the events. Returns the fit and what
        the events-only fit reuses; the round's per-cycle temporaries (the smoothed states
        among them) are gone before the next round smooths again."""
        # the first round smooths on the prior spin (at large nutation the onboard estimate can
        # be far off): the H_t^2 growth it reads there would only echo that error back. Later
        # rounds read the sink at any angle, above the limit with a relative sigma, so the
        # crossings overrule a growth that a spin error made
        sm = smooth(y, u, spin, inertia, h, table, initial_state(t, y, u, spin, params))
        sink_alpha = sink_spin_rate(t, sm.x, u, spin, inertia,
                                    sink_limit if first else math.pi / 2.0)
        above = (np.arctan2(np.hypot(inertia.ix * sm.x[:, 0], inertia.iy * sm.x[:, 1]),
                            inertia.iz * spin) >= sink_limit) & ~cycles.filled
        # where the smoothed state is settled: past its end transients, outside gaps
        decay = time_constants(sm.tau_s, h)
        settled = ((decay - decay[0] >= smoother.sink_end_taus)
                   & (decay[-1] - decay >= smoother.sink_end_taus) & ~cycles.filled)
        sink_sigma = np.hypot(np.where(above, smoother.sink_large_angle_rel
                                       * np.abs(sink_alpha), 0.0),
                              sink_end_sigma(t, sink_alpha, sm.tau_s, smoother))
        wt = np.hypot(sm.x[:, 0], sm.x[:, 1])
        gate = wt > 6.0 * model.quantum
        cross = crossings(t, sm.x[:, 0], gate)
        # timing error of a crossing: the state's sigma over the slope of omega_x there
        slope = np.maximum(wt * spin * inertia.nutation_ratio(), 1e-9)
        sig_cross = max(float(np.median(sm.sigma[:, 0] / slope)) if len(t) else h, 1e-4)
        ht2 = (inertia.ix * sm.x[:, 0]) ** 2 + (inertia.iy * sm.x[:, 1]) ** 2
        hz = inertia.iz * spin
        offset = (np.sqrt(ht2 + hz * hz) - hz) / inertia.transverse
        jitter = smoother.sun_jitter_per_rad * np.arctan2(np.sqrt(ht2), hz)
        # the body axis' tilt from H, and from where H was at the start: the torques turn H,
        # and the sun's azimuth about it with it (at low spin, |H| small, by mrad a pulse)
        wobble = (np.column_stack([inertia.ix * sm.x[:, 0], inertia.iy * sm.x[:, 1]])
                  / hz[:, None] - axis_drift(t, sm.x, u * inertia.iy, spin_torque, spin, offset,
                                             inertia))
        fit = fit_spin(t, spin, sun_s, cross, sig_cross, inertia.nutation_ratio(),
                       switches, cycles.spin_on, sun_rate_offset=offset, sun_jitter_rad=jitter,
                       firing_phase=firing_phase(sm.x, u, cycles.axial_on_ms / 1000.0,
                                                 spin * inertia.nutation_ratio(), h, inertia),
                       sink_alpha=sink_alpha, sink_sigma=sink_sigma,
                       sun_wobble=wobble, large_angle=above, settings=spin_fit)
        return _Round(fit, cross, sig_cross, offset, jitter, wobble, bool(above.any()),
                      settled if settled.any() else ~cycles.filled)

    # at least ``iterations`` rounds; where the nutation passes the sink model's limit, until
    # the spin has converged where the state is settled (the first round expected no sink
    # there) or large_angle_iterations
    large, rounds, converged = False, 0, True
    while True:
        r = spin_round(spin, rounds == 0)
        fit, new = r.fit, np.abs(r.fit.spin).clip(1e-3)
        moved = np.abs(new - spin)[r.settled] / np.maximum(fit.sigma[r.settled], _TINY_SIGMA)
        spin, rounds, large = new, rounds + 1, large or r.large
        converged = not large or (float(moved.max()) if len(moved) else 0.0) \
            < smoother.converged_sigmas
        if rounds >= smoother.iterations and (converged
                                              or rounds >= smoother.large_angle_iterations):
            break
    cross, sig_cross, offset, jitter, wobble = r.cross, r.sig_cross, r.offset, r.jitter, r.wobble
    # the same events, nothing assumed of the firings: where they did not act as commanded, the
    # sink share above (H_t^2 less their commanded effect) bends the best spin to them
    events_only = fit_spin(t, spin, sun_s, cross, sig_cross, inertia.nutation_ratio(),
                           switches, np.ones(len(t), dtype=bool), sun_rate_offset=offset,
                           sun_jitter_rad=jitter, sun_wobble=wobble, settings=spin_fit)
    sm = smooth(y, u, spin, inertia, h, table, initial_state(t, y, u, spin, params))
    wx, wy = sm.x[:, 0], sm.x[:, 1]
    # the body's own spin: the fitted one is its mean over a nutation period (``spin_ripple``)
    ripple = spin_ripple(wx, wy, spin, inertia)
    body_spin = (spin + ripple).clip(1e-3)
    ht = np.hypot(inertia.ix * wx, inertia.iy * wy)
    hz = inertia.iz * body_spin
    nut = np.arctan2(ht, hz)
    # the smoother's error from the quantization (its gains' own noise model assumes process
    # noise the plant does not have: 5-18x the errors at 10-25 rpm) and the model errors it
    # cannot see, relative to omega_t (``transverse_model_rel``)
    wt = np.hypot(wx, wy)
    sink, shared = transverse_model_rel(spin, sink_growth_rate(t, sm.x, u, inertia), sm.tau_s,
                                        h, smoother)
    rel = np.hypot(sink, shared)
    fire = firing_error(u, sm.tau_s, h, smoother)
    noise_x, noise_y = np.hypot(sm.sigma_noise[:, 0], fire), np.hypot(sm.sigma_noise[:, 1], fire)
    sig_wx = np.hypot(noise_x, np.hypot(smoother.omega_x_model_rel, rel) * wt)
    sig_wy = np.hypot(noise_y, np.hypot(smoother.omega_y_model_rel, rel) * wt)
    gap = gap_rates_sigma(wt, cycles.filled, sm.tau_s, h, smoother)
    sig_wx, sig_wy = np.hypot(sig_wx, gap), np.hypot(sig_wy, gap)
    # the ripple is quadratic in the rates: twice their relative error (at most all of it)
    rates_rel = np.minimum(np.hypot(sig_wx, sig_wy) / np.maximum(wt, _TINY_SIGMA), 1.0)
    sig_spin = np.hypot(gap_spin_sigma(spin, fit.sigma, cycles.filled),
                        2.0 * rates_rel * np.abs(ripple))
    # the nutation angle: the rates' noise and firing errors and their amplitude errors (of the
    # sink's lag only its amplitude share), a gap's, and the spin error in Iz * omega_z
    noise_ht = np.hypot(inertia.ix * noise_x, inertia.iy * noise_y) / math.sqrt(2.0)
    amplitude = np.hypot(np.hypot(smoother.nutation_model_rel, shared),
                         smoother.sink_amplitude_share * sink)
    sig_nut = np.hypot(np.hypot(np.hypot(noise_ht, inertia.transverse * gap) / np.hypot(ht, hz),
                                amplitude * nut), nut * sig_spin / spin)
    return BestEstimate(
        omega_x=wx, omega_y=wy, spin_rate=body_spin, alpha_z=fit.alpha,
        misalignment=-sm.x[:, 3] * km / params.acc_radius_m, nutation_rad=nut,
        sigma_omega_x=sig_wx, sigma_omega_y=sig_wy,
        sigma_spin_rate=sig_spin, sigma_nutation_rad=sig_nut,
        sigma_misalignment=sm.sigma[:, 3] * km / params.acc_radius_m,
        innovation=sm.innovation, sun_intervals=fit.n_sun, crossing_intervals=fit.n_crossings,
        rejected_events=fit.rejected, events_spin_rate=np.abs(events_only.spin).clip(1e-3),
        rounds=rounds, converged=converged,
    )
