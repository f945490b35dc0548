"""The ground's spin history: omega_z(t) fitted to every sun pulse and every zero crossing.

The spin rate is a continuous piecewise-linear function of time (knots at every spin-thruster
switch and at most ``knot_spacing_s`` apart), so a constant spin-down acceleration is represented
exactly between switches. Each observation says how far the body turned between two events:

* two consecutive sun-pulse leading edges: the sun's body azimuth turned by 2 pi (p = 1 of
  eq. 36; an interval of several revolutions is a dropout and is left out). With nutation the
  azimuth of a sun outside the nutation cone turns at psi' + phi' (precession plus relative spin),
  faster than omega_z by (|H| - H_z) / I_t: the paper's warning that nutation changes the pulse
  period. The caller passes that rate offset, and it is taken out of each interval;
* two consecutive zero crossings of omega_x: the transverse rate turns by pi, so the integral of
  omega_z is pi / sqrt(-A B) (p = 0.5 / sqrt(-A B) of eq. 36).

The fit is weighted linear least squares on the knot values, regularised by the physics (the
spin acceleration is the thrust's, constant between switches, plus the energy sink's, which
follows the nutation);
outliers (spurious or missing events) are rejected iteratively. The covariance of the knot values
gives the one-sigma uncertainty of the spin at every sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .estimator_settings import SpinFitSettings
from .knots import joined_spans, make_knots


@dataclass(frozen=True)
class SpinFit:
    """The fitted spin history on the cycle grid. spin, alpha, sigma in rad/s, rad/s^2, rad/s."""

    spin: np.ndarray
    alpha: np.ndarray
    sigma: np.ndarray
    n_sun: int
    n_crossings: int
    rejected: int


def _antiderivative_basis(t: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Matrix B with B[i, j] = integral from knots[0] to t[i] of the j-th hat function."""
    t = np.clip(t, knots[0], knots[-1])
    n = len(knots)
    out = np.zeros((len(t), n))
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, n - 2)
    h = np.diff(knots)
    # full segments before the one holding t: each contributes h/2 to both of its end hats
    cum = np.zeros((n - 1, n))
    for s in range(n - 1):
        if s:
            cum[s] = cum[s - 1]
            cum[s, s - 1] += h[s - 1] / 2.0
            cum[s, s] += h[s - 1] / 2.0
    out[:] = cum[seg]
    u = t - knots[seg]
    hs = h[seg]
    rows = np.arange(len(t))
    # partial segment: left hat falls from 1 to 1 - u/h, right hat rises from 0 to u/h
    out[rows, seg] += u - u * u / (2.0 * hs)
    out[rows, seg + 1] += u * u / (2.0 * hs)
    return out


def _hats(t: np.ndarray, knots: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two hat functions nonzero at each t: the segment ``seg`` holding it and the weights
    of knots seg and seg + 1 (linear interpolation; t clipped to the knots). The basis matrix
    has these two entries a row, so it is never built (a day-long pass has 10^6 rows)."""
    n = len(knots)
    t = np.clip(t, knots[0], knots[-1])
    seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, n - 2)
    w = (t - knots[seg]) / (knots[seg + 1] - knots[seg])
    return seg, 1.0 - w, w


def _cumulative(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Integral of f over t from t[0] on the grid (trapezoids)."""
    return np.concatenate(([0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))))


def _merge_spans(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Union of the intervals [a_i, b_i] (sorted by a) as disjoint spans."""
    if len(a) == 0:
        return a, b
    starts, ends = [a[0]], [b[0]]
    for lo, hi in zip(a[1:].tolist(), b[1:].tolist(), strict=True):
        if lo <= ends[-1]:
            ends[-1] = max(ends[-1], hi)
        else:
            starts.append(lo)
            ends.append(hi)
    return np.array(starts), np.array(ends)


_FREE_PHASE_SIGMA = 1e3
"""rad: the prior on a span's phase, so weak that only a span without events leans on it."""
_FREE_WOBBLE_SIGMA = 1e3
"""rad/rad: the prior on the sun pulses' wobble coefficients, so weak that only a pass without
sun pulses leans on it."""


class _PhaseObservations:
    """Events as spin phases: within a span of consecutive counted intervals, event k says that
    the integral of omega_z from the span's start is the sum of the expected turns of the
    intervals before it, plus the span's unknown phase. Each event's timing error then enters
    once (per event, independent), not twice with opposite signs in two intervals: the nutation
    wobble of the sun pulses, a few degrees per pulse, averages out over a span instead of
    being taken for scatter of the spin."""

    def __init__(self, knots: np.ndarray) -> None:
        self.knots = knots
        self.rows: list[np.ndarray] = []
        self.rhs: list[np.ndarray] = []
        self.sig: list[np.ndarray] = []
        self.kinds: list[np.ndarray] = []
        self.span_of: list[np.ndarray] = []
        self.firsts: list[float] = []
        self.event_times: list[np.ndarray] = []
        self.unused_sun = 0

    def add(self, times: np.ndarray, keep: np.ndarray, turn: np.ndarray, sigma: np.ndarray,
            kind: int) -> None:
        """times (m + 1,) events, s; keep (m,) the intervals counted; turn (m,) each interval's
        expected integral of omega_z, rad; sigma (m + 1,) each event's one-sigma, rad."""
        used = np.zeros(len(times), dtype=bool)
        i = 0
        while i < len(keep):
            if not keep[i]:
                i += 1
                continue
            j = i
            while j < len(keep) and keep[j]:
                j += 1
            ev = np.arange(i, j + 1)  # intervals i..j-1 join events i..j
            used[ev] = True
            self.rows.append(_antiderivative_basis(times[ev], self.knots))
            self.rhs.append(np.concatenate(([0.0], np.cumsum(turn[i:j]))))
            self.sig.append(sigma[ev])
            self.event_times.append(times[ev])
            self.kinds.append(np.full(len(ev), kind))
            self.span_of.append(np.full(len(ev), len(self.firsts)))
            self.firsts.append(float(times[i]))
            i = j
        if kind == 0:
            self.unused_sun += int((~used).sum())

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Design (events, knots + spans), observed phases, one-sigma, kind per event."""
        n, m = len(self.knots), len(self.firsts)
        if not self.rows:
            return np.zeros((0, n)), np.zeros(0), np.zeros(0), np.zeros(0)
        span = np.concatenate(self.span_of)
        phase = np.zeros((len(span), m))
        phase[np.arange(len(span)), span] = -1.0
        return (np.hstack([np.vstack(self.rows), phase]), np.concatenate(self.rhs),
                np.concatenate(self.sig), np.concatenate(self.kinds))

    def times(self) -> np.ndarray:
        """The time of every event, in the order of ``matrices``' rows, s."""
        return np.concatenate(self.event_times) if self.event_times else np.zeros(0)

    def first_times(self) -> np.ndarray:
        return np.asarray(self.firsts)

    def intervals(self, keep: np.ndarray, kind: int) -> int:
        """Intervals between kept events of one kind within their spans."""
        if not self.rows:
            return 0
        kinds, span = np.concatenate(self.kinds), np.concatenate(self.span_of)
        mine = keep & (kinds == kind)
        return int(mine.sum()) - len(np.unique(span[mine]))


def _firing_phase_rate(t: np.ndarray, firing_phase: np.ndarray, window_s: float) -> np.ndarray:
    """How fast the axial firings move the nutation phase, rad/s on the grid: its net rate over
    window_s about each sample. A share of that phase read wrong is a nutation rate, and so a
    spin, wrong by as much."""
    half = 0.5 * window_s
    return np.abs(np.interp(t + half, t, firing_phase)
                  - np.interp(t - half, t, firing_phase)) / window_s


def fit_spin(
    t: np.ndarray,
    prior_spin: np.ndarray,
    sun_edges_s: np.ndarray,
    crossings_s: np.ndarray,
    crossing_sigma_s: float,
    nutation_ratio: float,
    switches_s: np.ndarray,
    thrusting: np.ndarray,
    sun_rate_offset: np.ndarray | None = None,
    sun_jitter_rad: np.ndarray | None = None,
    firing_phase: np.ndarray | None = None,
    sink_alpha: np.ndarray | None = None,
    sink_sigma: np.ndarray | None = None,
    sun_wobble: np.ndarray | None = None,
    large_angle: np.ndarray | None = None,
    settings: SpinFitSettings = SpinFitSettings(),
) -> SpinFit:
    """Fit omega_z(t) on the grid ``t`` (s) to sun edges and omega_x zero crossings (s).

    prior_spin: a spin estimate on the grid (rad/s), used to count revolutions between pulses and
    as a weak prior where no event constrains the fit. nutation_ratio: sqrt(-A B).
    switches_s: spin-thruster switch times; thrusting: (n,) bool, spin thrusters on.
    sun_rate_offset: on the grid, how much faster than omega_z the sun's body azimuth turns
    (rad/s); sun_jitter_rad: on the grid, one-sigma wobble of a pulse's spin phase from
    nutation (rad). firing_phase: on the grid, the cumulative nutation phase that the axial
    firings added (rad): between two crossings the nutation phase turns by pi, less what the
    firings contributed, at lambda = omega_z sqrt(-A B). sink_alpha: on the grid, the spin
    acceleration the energy sink causes (it moves momentum from the spin axis to the transverse
    plane, at a rate that follows the nutation), rad/s^2, thrusting or not; None for zero.
    sink_sigma: on the grid, the one-sigma of sink_alpha, rad/s^2, added to the
    ``alpha_change_sigma`` of the rows that expect it; None for zero.
    sun_wobble: (n, 2) on the grid, the body's transverse momentum over its axial one (Ix
    omega_x / Iz omega_z, Iy omega_y / Iz omega_z), rad: the body axis tilts from H by these, and
    a sun off the spin plane then crosses the slit early or late by a fixed combination of the
    two (about tan(elevation) times the second), fitted as two unknowns of the pass; less the
    turn of H itself since the start (``best_estimate.axis_drift``), which moves the sun's
    azimuth about H by the same combination; None: the wobble is only weighted as noise
    (sun_jitter_rad). large_angle: (n,) bool on the grid, the nutation above the sink model's
    limit: the sink there bends the spin faster than 10 s knots follow (``make_knots``' bent
    spans, ``settings.large_angle_knot_spacing_s``); None: nowhere.
    settings: the weights, floors, knot spacing and outlier rejection.
    """
    bent = None
    if large_angle is not None and large_angle.any():
        bent = (*joined_spans(t, large_angle, settings.large_angle_join_s),
                settings.large_angle_knot_spacing_s, settings.large_angle_events_per_knot)
    knots = make_knots(float(t[0]), float(t[-1]), switches_s, settings.knot_spacing_s,
                       np.concatenate([sun_edges_s, crossings_s]),
                       max_spacing_s=settings.max_knot_spacing_s, bent=bent)
    prior_at = np.interp(knots, t, prior_spin)
    spans = _PhaseObservations(knots)
    edges = np.sort(sun_edges_s[(sun_edges_s >= t[0]) & (sun_edges_s <= t[-1])])
    keep_sun = np.zeros(max(len(edges) - 1, 0), dtype=bool)
    if len(edges) > 1:
        a, b = edges[:-1], edges[1:]
        mean_prior = np.interp(0.5 * (a + b), t, prior_spin)
        # several revolutions: a dropout; a fraction: a spurious pulse. Either ends a span.
        revs = np.abs(mean_prior) * (b - a) / (2.0 * math.pi)
        keep = np.abs(revs - 1.0) < settings.count_tolerance
        turn = np.full(len(a), 2.0 * math.pi)
        if sun_rate_offset is not None:
            area = _cumulative(t, sun_rate_offset)
            turn -= np.interp(b, t, area) - np.interp(a, t, area)
        timing = np.abs(np.interp(edges, t, prior_spin)) * settings.sun_timing_sigma_s
        jitter = np.interp(edges, t, sun_jitter_rad) if sun_jitter_rad is not None \
            else 0.0 * timing
        sun_sigma = np.hypot(timing, jitter)
        spans.add(edges, keep, turn, sun_sigma, 0)
        keep_sun = keep
    cross = np.sort(crossings_s[(crossings_s >= t[0]) & (crossings_s <= t[-1])])
    if len(cross) > 1:
        a, b = cross[:-1], cross[1:]
        covered = np.zeros(len(a), dtype=bool)
        if len(edges) > 1 and keep_sun.any():
            # where the sun sensor sees the sun, it alone measures the spin (as onboard: the SRE
            # takes the sun or the ZCD, never both); zero crossings fill eclipses and dropouts
            sa, sb = _merge_spans(edges[:-1][keep_sun], edges[1:][keep_sun])
            i = np.searchsorted(sa, a, side="right") - 1
            covered = (i >= 0) & (b <= sb[np.maximum(i, 0)])
        mean_prior = np.interp(0.5 * (a + b), t, prior_spin)
        half_turn = math.pi / nutation_ratio
        n_half = np.abs(mean_prior) * (b - a) / half_turn
        keep = (np.abs(n_half - 1.0) < settings.count_tolerance) & ~covered
        turn = np.full(len(a), math.pi)
        if firing_phase is not None:
            turn -= np.interp(b, t, firing_phase) - np.interp(a, t, firing_phase)
        spans.add(cross, keep, turn / nutation_ratio,
                  np.abs(np.interp(cross, t, prior_spin)) * crossing_sigma_s, 1)

    n = len(knots)
    # Regularisation from the physics: a weak prior (unconstrained stretches follow the onboard
    # estimate); between switches the thrust's share of the spin acceleration is constant, and
    # zero while coasting. The energy sink's share (sink_alpha) follows the nutation: it is the
    # expected slope while coasting and the expected change of slope from knot to knot.
    prior_sigma = np.maximum(np.abs(prior_at) * 0.05, 1e-3)
    h = np.diff(knots)
    mids = 0.5 * (knots[:-1] + knots[1:])
    sink = np.zeros(n - 1)
    if sink_alpha is not None:  # its mean over each knot interval
        sink = np.diff(np.interp(knots, t, _cumulative(t, sink_alpha))) / h
    sink_sd = np.zeros(n - 1)
    if sink_sigma is not None:
        sink_sd = np.diff(np.interp(knots, t, _cumulative(t, sink_sigma))) / h
    switch_set = set(np.round(switches_s, 9).tolist())
    reg_rows = [np.eye(n) / prior_sigma[:, None]]
    reg_y = [prior_at / prior_sigma]
    slope_rows = []
    slope_rhs = []
    for i in range(1, n - 1):
        if round(float(knots[i]), 9) in switch_set:
            continue
        r = np.zeros(n)
        r[i - 1], r[i], r[i + 1] = 1.0 / h[i - 1], -1.0 / h[i - 1] - 1.0 / h[i], 1.0 / h[i]
        sd = math.sqrt(settings.alpha_change_sigma**2 + sink_sd[i] ** 2 + sink_sd[i - 1] ** 2)
        slope_rows.append(r / sd)
        slope_rhs.append((sink[i] - sink[i - 1]) / sd)
    mid_on = np.interp(mids, t, thrusting.astype(float)) > 0.5
    for i in np.flatnonzero(~mid_on):
        r = np.zeros(n)
        r[i], r[i + 1] = -1.0 / h[i], 1.0 / h[i]
        sd = math.hypot(settings.alpha_change_sigma, sink_sd[i])
        slope_rows.append(r / sd)
        slope_rhs.append(sink[i] / sd)
    if slope_rows:
        reg_rows.append(np.array(slope_rows))
        reg_y.append(np.array(slope_rhs))
    reg = np.vstack(reg_rows)
    reg_rhs = np.concatenate(reg_y)
    a_obs, y_obs, s_obs, kind = spans.matrices()
    m = a_obs.shape[1] - n  # one unknown phase per span
    if sun_wobble is not None and m:
        # the pulses' wobble: two unknown coefficients of the tilt, the last columns
        at_events = np.column_stack([np.interp(spans.times(), t, w) for w in sun_wobble.T])
        a_obs = np.hstack([a_obs, at_events * (kind == 0)[:, None]])
    if m:
        # each span's phase is free: a weak prior (the prior spin's phase at its first event)
        # only keeps a span whose events were all rejected solvable
        first = _antiderivative_basis(spans.first_times(), knots) @ prior_at
        reg = np.vstack([np.hstack([reg, np.zeros((len(reg), m))]),
                         np.hstack([np.zeros((m, n)), np.eye(m) / _FREE_PHASE_SIGMA])])
        reg_rhs = np.concatenate([reg_rhs, first / _FREE_PHASE_SIGMA])
    extra = a_obs.shape[1] - n - m
    if extra:
        reg = np.vstack([np.hstack([reg, np.zeros((len(reg), extra))]),
                         np.hstack([np.zeros((extra, n + m)), np.eye(extra) / _FREE_WOBBLE_SIGMA])])
        reg_rhs = np.concatenate([reg_rhs, np.zeros(extra)])
    keep = np.ones(len(y_obs), dtype=bool)
    coef = np.concatenate([prior_at, np.zeros(m + extra)])
    cov = np.diag(np.concatenate([prior_sigma**2, np.full(m, _FREE_PHASE_SIGMA**2),
                                  np.full(extra, _FREE_WOBBLE_SIGMA**2)]))
    # Each kind of event is weighted by its own observed scatter (sun intervals are far more
    # precise than zero crossings, whose timing the axial firings and the quantization disturb),
    # and outliers beyond five sigma of their kind are dropped, until nothing changes.
    inflate = np.ones(len(y_obs))
    for _ in range(6):
        s_eff = s_obs * inflate
        w = 1.0 / s_eff[keep]
        a_all = np.vstack([a_obs[keep] * w[:, None], reg])
        y_all = np.concatenate([y_obs[keep] * w, reg_rhs])
        coef, *_ = np.linalg.lstsq(a_all, y_all, rcond=None)  # QR/SVD: no squared condition
        cov = np.linalg.inv(a_all.T @ a_all)  # one-sigma of the knot values
        resid = (a_obs @ coef - y_obs) / s_obs
        new_inflate = inflate.copy()
        for k in (0, 1):
            mine = (kind == k) & keep
            if mine.sum() >= settings.min_events_for_scatter:  # enough to measure the scatter
                new_inflate[kind == k] = max(settings.min_scatter,
                                             float(np.sqrt(np.mean(resid[mine] ** 2))))
            elif mine.any():  # too few: the a-priori sigma, less the wobble the fit took out
                least = settings.sun_wobble_residual if (k == 0 and extra) else 1.0
                new_inflate[kind == k] = max(least, float(np.sqrt(np.mean(resid[mine] ** 2))))
        new_keep = np.abs(resid / new_inflate) < settings.outlier_sigmas
        if np.array_equal(new_keep, keep) and np.allclose(new_inflate, inflate, rtol=0.05):
            break
        keep, inflate = new_keep, new_inflate
    coef, cov = coef[:n], cov[:n, :n]
    seg, w0, w1 = _hats(t, knots)
    spin = w0 * coef[seg] + w1 * coef[seg + 1]
    var = (w0 * w0 * cov[seg, seg] + 2 * w0 * w1 * cov[seg, seg + 1]
           + w1 * w1 * cov[seg + 1, seg + 1])
    # systematic floors: what the scatter cannot show, relative to the spin rate. Fitted to
    # zero crossings only: the firing phase residue and the energy sink's share of the spin
    # acceleration, which the fit takes from the smoothed states (sink_alpha); with sun pulses:
    # over a short span the pulses' own precision (the spin's ripple with the nutation, which a
    # floor here once covered, is estimated: ``spin_ripple``).
    floor = np.full(len(t), settings.crossing_systematic)
    if sink_alpha is not None:
        floor = np.hypot(floor, settings.sink_model_s * np.abs(sink_alpha)
                         / np.maximum(np.abs(prior_spin), 1e-3))
    in_sun = np.zeros(len(t), dtype=bool)
    if len(edges) > 1 and keep_sun.any():
        sa, sb = _merge_spans(edges[:-1][keep_sun], edges[1:][keep_sun])
        i = np.searchsorted(sa, t, side="right") - 1
        in_sun = (i >= 0) & (t <= sb[np.maximum(i, 0)])
        # a short sun span: the spin its pulses alone give (a line through N phases of one-sigma
        # s over T seconds: s sqrt(12 / N) / T), which the crossings before it, biased by what
        # the floors above cover, can pull through the fit's constant thrust acceleration. s is
        # the pulses' a-priori sigma times their observed scatter (the fitted wobble is out)
        scatter = float(inflate[kind == 0][0]) if np.any(kind == 0) else 1.0
        for lo, hi in zip(sa.tolist(), sb.tolist(), strict=True):
            here = (edges >= lo) & (edges <= hi)
            alone = (float(np.median(sun_sigma[here])) * scatter * math.sqrt(12.0 / here.sum())
                     / (hi - lo))
            mine = in_sun & (t >= lo) & (t <= hi)
            floor[mine] = alone / np.maximum(np.abs(prior_spin[mine]), 1e-3)
    if firing_phase is not None:
        floor[~in_sun] = np.hypot(floor[~in_sun], settings.firing_phase_rel
                                  * _firing_phase_rate(t, firing_phase,
                                                       settings.firing_phase_window_s)[~in_sun]
                                  / (nutation_ratio * np.maximum(np.abs(prior_spin[~in_sun]),
                                                                 1e-3)))
    sigma = np.hypot(np.sqrt(np.maximum(var, 0.0)), floor * np.abs(spin))
    slopes = np.diff(coef) / h
    alpha = slopes[seg]
    return SpinFit(
        spin=spin,
        alpha=alpha,
        sigma=sigma,
        n_sun=spans.intervals(keep, 0),
        n_crossings=spans.intervals(keep, 1),
        rejected=int((~keep).sum()) + spans.unused_sun,
    )
