"""acc_failure: an accelerometer dead, stuck or biased, from causal tests of the pair.

Every test at time t reads only the recording up to t (trailing fits, running counters), so a
verdict never changes with later data. Healthy, the common mode (V1 + V2)/2 carries only the
centre-of-mass acceleration (the axial thrust, known from the commands to +-10 %) and the terms
of a centre-of-mass offset d: a constant part at most d (|m| Omega^2 + omega_t^2) and a ripple
at the nutation frequency. A bias b on one accelerometer adds b/2 to the common-mode rate, a
frozen counter leaves the other's motion unmatched, stuck bits make the counts jump. A wrong
misalignment only tilts the difference of the pair, never the common mode: it is estimated and
reported by ``acc_misalignment`` instead.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from ...sdanc.gain_comp import axial_acceleration
from ..events import Anomaly, events_from_state
from .acc_fit import (
    FitSpan,
    PairSignals,
    frozen_state,
    pair_signals,
    trailing_slope,
    trailing_slopes,
)
from .acc_misalignment import detect_misalignment
from .registry import severity
from .view import DetectionView


def detect(view: DetectionView) -> list[Anomaly]:
    """acc_failure events, and the misalignment info from before the first failure."""
    cfg, p, dt = view.configs.accelerometer, view.params, view.cycles.cycle_ms / 1000.0
    w = max(2, int(round(cfg.window_s / dt)))
    if len(view.t) // w < cfg.min_windows:
        return []
    pair = pair_signals(
        view.t, dt, view.analysis.acc_steps.astype(float),
        np.concatenate(([0.0], view.cycles.axial_on_ms[:-1] / 1000.0)), p.acc_resolution_mps,
        axial_acceleration(p), np.abs(view.rerun.spin_rate),
        np.hypot(view.rerun.omega_x, view.rerun.omega_y), p.inertia.nutation_ratio(),
        view.analysis.after_gap, w)
    failures = _failures(view, pair)
    onset = min((a.t_start for a in failures), default=float("inf"))
    return failures + detect_misalignment(view, pair, onset)


def _failures(view: DetectionView, pair: PairSignals) -> list[Anomaly]:
    """Per window end: the trailing common-mode rate against the healthy bound, common-mode
    jumps, frozen counters and health bits; the blame from the event's first seconds only."""
    t, cyc, p, cfg = view.t, view.cycles, view.params, view.configs.accelerometer
    dt = cyc.cycle_ms / 1000.0
    q = p.acc_resolution_mps
    d = pair.steps
    gap = view.analysis.after_gap
    spin, wt, lam, phase, on_s = pair.spin, pair.wt, pair.lam, pair.phase, pair.on_s
    v, seg_start, ends, w = pair.v, pair.seg_start, pair.ends, pair.w
    nw = len(ends)
    ratio = p.inertia.nutation_ratio()
    a_thrust = axial_acceleration(p)
    cm = v.mean(axis=1)
    m_max = abs(p.misalignment_rad) + cfg.misalignment_tolerance_rad
    span = FitSpan(cfg.fit_s, cfg.fit_periods, cfg.max_fit_s, cfg.min_fit_s)
    rate = np.zeros(nw)
    bound = np.full(nw, np.inf)
    fits = trailing_slopes(t, cm, phase, lam, seg_start[ends], ends, span)
    for k in np.flatnonzero(fits.valid).tolist():
        e, s, a, sigma = int(ends[k]), int(fits.start[k]), float(fits.slope[k]), \
            float(fits.sigma[k])
        ripple_fitted = bool(fits.ripple[k])
        # unfitted (at low spin: under one nutation period), the ripple leaks into the slope
        leak = 0.0 if ripple_fitted else 2.0 * cfg.cm_offset_max_m * (1.0 + 1.0 / ratio) * float(
            np.max(wt[s: e + 1])) / (t[e] - t[s])
        duty = float(on_s[s: e + 1].sum()) / max(t[e] - t[s], dt)
        rate[k] = a
        bound[k] = (cfg.cm_offset_max_m * (m_max * spin[e] ** 2 + float(np.max(wt[s: e + 1])) ** 2)
                    + cfg.thrust_tolerance * a_thrust * duty + leak
                    + cfg.quantization_sigmas * max(sigma, q / (t[e] - t[s])))
    biased = np.abs(rate) > bound
    step = np.abs(np.diff(cm, prepend=cm[:1])) > cfg.jump_counts * q
    frozen, since = frozen_state(d, pair.thrust_dv / q, gap, cfg.frozen_other_counts)

    def per_w(x: np.ndarray) -> np.ndarray:
        """Any cycle of each window."""
        return x[: nw * w].reshape(nw, w, *x.shape[1:]).any(axis=1)

    jumps, fz, flagged = per_w(step & ~gap), per_w(frozen), per_w(~cyc.healthy)
    gapw = per_w(gap)  # interpolated counts across a gap (and the settle) prove nothing
    state = (biased | jumps | fz.any(axis=1) | flagged.any(axis=1)) & ~gapw
    tw = t[ends - w + 1]  # each window's start; its state is known at its end
    first = max(1, int(math.ceil(cfg.persistence_s / cfg.window_s)))

    @cache
    def verdict(i: int, j: int) -> tuple[int, str, dict]:
        """Which accelerometer failed in the event of windows [i, j), from its first windows."""
        j = min(j, i + first)
        fl = flagged[i:j].any(axis=0)
        a, b = ends[i] - w + 1, ends[j - 1] + 1
        hit = frozen[a:b].any(axis=0)
        # frozen from its first frozen cycle on (a bias on the other one only flickers it)
        fr = np.array([frozen[a + int(np.argmax(frozen[a:b, k])): b, k].mean() if hit[k] else 0.0
                       for k in (0, 1)])
        evidence: dict = {"common_mode_rate_mps2": round(float(np.median(rate[i:j])), 6),
                          "bound_mps2": round(float(np.median(bound[i:j])), 6)}
        if fl.any():
            acc, how = int(np.argmax(fl)), "flagged by its health bit"
        elif fr.max() > cfg.frozen_majority:
            acc = int(np.argmax(fr))
            slack = (cfg.frozen_other_counts + 1) * q
            if _other_too_fast(v, since, a, b - 1, acc, t, spin, lam, wt, m_max, p.acc_radius_m,
                               slack):
                acc, how = 1 - acc, "biased: it runs faster than the dynamics allow"
            else:
                how = "frozen"
                evidence.update(_frozen_evidence(t, d, since, a, b - 1, acc, spin, q))
        elif jumps[i:j].any():
            acc, how = _jumper(d, ends, i, j, w), "jumping counts (stuck bits)"
        else:
            acc, dev = _biased_one(view, v, phase, lam, seg_start, ends[j - 1], cfg)
            how = "biased: the common-mode rate is beyond what a healthy pair allows"
            evidence["drift_departure_mps2"] = [round(x, 6) for x in dev]
        evidence.update({"accelerometer": acc + 1, "health_bit_flagged": bool(fl[acc])})
        return acc, how, evidence

    return events_from_state(
        tw, state, kind="acc_failure", severity=severity("acc_failure"),
        persistence_s=cfg.persistence_s, merge_gap_s=cfg.merge_gap_s, sample_s=cfg.window_s,
        summary=lambda i, j: f"accelerometer {verdict(i, j)[0] + 1} {verdict(i, j)[1]}",
        evidence=lambda i, j: verdict(i, j)[2],
        span=lambda i, j: (float(tw[i]), float(tw[j - 1] + cfg.window_s)),
    )


def _frozen_evidence(t, d, since, a, b, acc, spin, q) -> dict:
    """When the frozen counter last moved, how long until the other proved it dead (first
    frozen cycle in [a, b]), and why it took that long."""
    k = a + int(np.argmax(since[a: b + 1, acc] >= 0))
    last = int(since[k, acc])
    waited = float(t[k] - t[last])
    moved = int(np.abs(d[last + 1: k + 1, 1 - acc]).sum())
    rpm = float(spin[k]) * 60.0 / (2.0 * math.pi)
    return {"last_change_s": round(float(t[last]), 3), "detected_after_s": round(waited, 3),
            "other_moved_counts": moved, "spin_rpm_at_detection": round(rpm, 3),
            "why": f"the other accelerometer needed {waited:.1f} s to move {moved} counts "
                   f"({q * 1000:.0f} mm/s each) at {rpm:.1f} rpm: only then must a healthy "
                   "one have moved too"}


def _other_too_fast(v, since, a, b, acc, t, spin, lam, wt, m_max, radius, slack) -> bool:
    """The other accelerometer moved (less the thrust) further than the difference signal can
    (r (Omega + lambda) omega_t + |m| r Omega^2, plus ``slack`` m/s of quantization) since the
    still one last changed: it is biased, the still one healthy."""
    k = a + int(np.argmax(since[a: b + 1, acc] >= 0))
    last = int(since[k, acc])
    if b <= last:
        return False
    moved = abs(float(v[b, 1 - acc] - v[last, 1 - acc]))
    allowed = radius * float(np.max((spin + lam)[last: b + 1] * wt[last: b + 1])
                             + m_max * np.max(spin[last: b + 1]) ** 2)
    return moved > allowed * float(t[b] - t[last]) + slack


def _jumper(d, ends, i, j, w) -> int:
    """The accelerometer whose counts jump: the larger change of its step from cycle to cycle."""
    a, b = max(ends[i] - w + 1, 1), ends[j - 1] + 1
    jerk = np.abs(np.diff(d[a - 1: b], axis=0)).max(axis=0)
    return int(np.argmax(jerk))


def _biased_one(view, v, phase, lam, seg_start, e, cfg) -> tuple[int, list[float]]:
    """The biased accelerometer: the one whose own drift departs from the misalignment drift
    the rerun had estimated before the fault (a bias on accelerometer i tilts V_i only)."""
    t, p = view.t, view.params
    own = (v[:, 0], -v[:, 1])  # both drift by -m r Omega^2 when healthy
    span = FitSpan(cfg.fit_s, cfg.fit_periods, cfg.max_fit_s, cfg.min_fit_s)
    fits = [trailing_slope(t, x, phase, lam, seg_start[e], e, span) for x in own]
    s = fits[0][2] if fits[0] is not None else 0
    before = int(np.searchsorted(t, t[s] - cfg.history_s))
    settled = t[before] - t[seg_start[before]] >= cfg.misalignment_settle_s
    m_ok = float(view.rerun.misalignment[before]) if settled else p.misalignment_rad
    spin2 = float(np.mean(view.rerun.spin_rate[s: e + 1] ** 2))
    expected = -m_ok * spin2 * p.acc_radius_m
    dev = [abs(f[0] - expected) if f is not None else 0.0 for f in fits]
    return int(np.argmax(dev)), dev
