"""The anomaly detectors. Each computes a per-sample state and raises ``Anomaly`` events from it.

All detectors read one ``PassView`` (the decoded cycles, the rerun, the ground best estimate and
the decode report) and return ``Anomaly`` records of the one shape in ``events.py``. Thresholds
live in ``DetectorConfig``; every event carries the numbers it was raised on in ``evidence``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd

from ..params import RPM, ControllerParams
from ..sdanc.gain_comp import axial_acceleration
from ..telemetry.report import DecodeReport
from .best_estimate import BestEstimate, sink_residual
from .cycles import PassCycles
from .events import Anomaly, events_from_state, runs
from .rerun import RerunTrack
from .resync import ResyncWindow
from .smoother import transition


@dataclass(frozen=True)
class DetectorConfig:
    """Thresholds of the detectors (SI unless the name says otherwise).

    dissipation_limit_w: the stability limit on the dissipated power at the reference nutation.
    dissipation_reference_deg: the nutation at which the limit is stated (the paper: 3 deg).
    target_spin_rpm / termination_tolerance: where the spin-down must end, and the allowed
    relative error of the final spin rate (the mission's, not the onboard parameter's).
    nutation_grace_s / nutation_trend_s: how long the nutation may stay above the deadband at
    all, and how long without coming down (the controller removes about 1 mrad/s of nutation at
    60 rpm: 2 deg take about 40 s).
    zcd_late_factor: a zero crossing is missed when none came within this many expected
    half-periods.
    innovation_factor: TRE innovations whose windowed RMS exceeds this many times the expected
    spread (the quantization spread times 8, for the TRE's own modelling error), and rising,
    are an estimator divergence; innovation_window_s the window.
    """

    target_spin_rpm: float = 1.0
    dissipation_limit_w: float = 2.5
    dissipation_reference_deg: float = 3.0
    termination_tolerance: float = 0.02
    nutation_grace_s: float = 300.0
    nutation_trend_s: float = 30.0
    zcd_late_factor: float = 1.6
    innovation_factor: float = 5.0
    innovation_window_s: float = 10.0
    coast_window_s: float = 10.0
    thruster_window_s: float = 10.0


@dataclass(frozen=True)
class PassView:
    """Everything the detectors read. ``best`` holds the ground best estimate per cycle (SI):
    omega_x, omega_y, spin_rate, nutation_rad, sigma_omega_x, sigma_omega_y, sigma_spin_rate;
    ``y`` the TRE measurement V/k_m (rad/s); ``common_mode`` (V1 + V2)/2 (m/s)."""

    cycles: PassCycles
    rerun: RerunTrack
    best: BestEstimate
    params: ControllerParams
    decode: DecodeReport
    y: np.ndarray
    common_mode: np.ndarray
    config: DetectorConfig
    resettling: np.ndarray | None = None
    resyncs: tuple[ResyncWindow, ...] = ()

    @property
    def suspended(self) -> np.ndarray:
        """Per cycle: the rerun lost the onboard state and has not matched it again."""
        if self.resettling is None:
            return self.cycles.filled.copy()
        return self.resettling | self.cycles.filled

    @property
    def t(self) -> np.ndarray:
        return self.cycles.t

    @cached_property
    def firing_effect(self) -> pd.DataFrame:
        """``thruster_effect`` of this pass, computed once (two detectors read it)."""
        return thruster_effect(self)


Detector = Callable[[PassView], list[Anomaly]]


def _counter_steps(counts: np.ndarray, bits: int = 8) -> np.ndarray:
    """Increments of a wrapping counter (NaN-safe: NaN steps count 0)."""
    c = np.nan_to_num(np.asarray(counts, dtype=float), nan=0.0)
    period = float(1 << bits)
    d = np.diff(c, prepend=c[:1])
    return np.mod(d + period / 2, period) - period / 2


# --- telemetry integrity ------------------------------------------------------------------------


TIMELINE_ANOMALY = {
    "telemetry_gap": ("telemetry_gap", "warning"),
    "clock_jump": ("clock_jump", "warning"),
    "sequence_jump": ("sequence_jump", "warning"),
    "duplicate": ("sequence_jump", "info"),
    "out_of_order": ("sequence_jump", "info"),
}
"""Anomaly kind and severity of each timeline discontinuity (frames recovered are info)."""


def detect_decode_damage(view: PassView) -> list[Anomaly]:
    """One anomaly per discontinuity of the pass timeline (telemetry_gap, clock_jump,
    sequence_jump; a repaired corrupt field and recovered frames at info), and a warning for
    every discontinuity after which the rerun could not be resynchronised."""
    t, cyc = view.t, view.cycles
    out = []
    last = len(t) - 1
    for ev in cyc.events:
        if ev.kind == "corrupt_field":
            kind = "clock_jump" if ": SCLK" in ev.detail else "sequence_jump"
            kind, sev = (kind, "info")
        else:
            kind, sev = TIMELINE_ANOMALY[ev.kind]
        k = min(ev.cycle, last)
        start = max(ev.cycle - ev.cycles_missing - 1, 0)
        out.append(Anomaly(
            kind, sev, float(t[start] if ev.cycles_missing else t[k]), float(t[k]),
            ev.detail, {"timeline_kind": ev.kind, "cycles_missing": ev.cycles_missing,
                        "clock_step_ms": ev.clock_step_ms, "seq_step": ev.seq_step,
                        "sclk_ms": ev.sclk_ms},
        ))
    for w in view.resyncs:
        if w.resync is None:
            k = min(w.cause.cycle, last)
            out.append(Anomaly(
                "onboard_ground_mismatch", "warning", float(t[k]), float(t[last]),
                f"the rerun could not be resynchronised after the {w.cause.kind} (no "
                "housekeeping to restart from): it may stay diverged",
                {"cause": w.cause.kind, "sclk_ms": w.cause.sclk_ms},
            ))
    lost = view.decode.frames_lost
    if lost and not out:
        out.append(Anomaly("telemetry_gap", "warning", 0.0, float(t[-1]),
                           f"{lost} frames could not be decoded", {"frames_lost": lost}))
    return out


# --- zero crossings -----------------------------------------------------------------------------


GAP_SETTLE_S = 10.0
"""After a telemetry gap the rerun needs this long to settle again, s (the TRE's settle time)."""


def _after_gap(view: PassView) -> np.ndarray:
    """Per cycle: inside a telemetry gap or within GAP_SETTLE_S after one."""
    t, filled = view.t, view.cycles.filled
    mask = view.suspended
    for i, j in runs(filled):
        mask[i: int(np.searchsorted(t, t[j - 1] + GAP_SETTLE_S))] = True
    return mask


def detect_missed_zero_crossing(view: PassView) -> list[Anomaly]:
    """No crossing of omega_x where one was due, or the onboard counter not following the rerun.

    Due: the spin estimate gives the half nutation period; a crossing is missed when none came
    within ``zcd_late_factor`` of them while the rerun's transverse rate was above the ZCD
    threshold. Inside a telemetry gap and while the rerun settles after it, the rerun has no
    data to see crossings in: such events are info, attributed to the gap. The onboard counter
    is compared with the rerun's only where the two estimators agree (in sync).
    """
    t, rr, p, cfg = view.t, view.rerun, view.params, view.config
    ratio = p.inertia.nutation_ratio()
    spin = np.abs(view.best.spin_rate)
    half_period = math.pi / np.maximum(spin * ratio, 1e-6)
    crossed = _counter_steps(rr.zcd_count, 16) > 0
    omega_t = np.hypot(rr.omega_x, rr.omega_y)
    gated = omega_t > p.zcd_threshold
    last = -np.inf
    late = np.zeros(len(t), dtype=bool)
    tl, hl, gl, cl = t.tolist(), half_period.tolist(), gated.tolist(), crossed.tolist()
    for i in range(len(tl)):  # sequential: the time since the last crossing
        if cl[i] or not gl[i]:
            last = tl[i]
        elif tl[i] - last > cfg.zcd_late_factor * hl[i] and last > -np.inf:
            late[i] = True
    gap = _after_gap(view)
    out = []
    for sev, mask in (("warning", late & ~gap), ("info", late & gap)):
        out += events_from_state(
            t, mask, kind="missed_zero_crossing", severity=sev, persistence_s=0.0,
            summary=lambda i, j: "no zero crossing of omega_x for "
            f"{t[j - 1] - t[i] + cfg.zcd_late_factor * half_period[i]:.1f} s while the transverse "
            "rate was above the ZCD threshold" + (" (in or after a telemetry gap)" if gap[i]
                                                 else ""),
            evidence=lambda i, j: {"expected_half_period_s": round(float(half_period[i]), 3),
                                   "omega_t_mrad_s": round(float(omega_t[i:j].mean() * 1e3), 3)},
            merge_gap_s=1.0,
        )
    onboard = view.cycles.onboard.zcd_count
    ob_wx = view.cycles.onboard.omega_x_hat
    in_sync = np.isfinite(ob_wx) & (np.abs(ob_wx - rr.omega_x) < SYNC_TOLERANCE) \
        & ~gap
    if in_sync.sum() > 1:
        ob_step = _counter_steps(onboard, 16) > 0
        near = ob_step | np.roll(ob_step, 1) | np.roll(ob_step, -1)
        silent = crossed & ~near & in_sync
        out += events_from_state(
            t, silent, kind="missed_zero_crossing", severity="warning", persistence_s=0.0,
            summary=lambda i, j: "the onboard ZCD counter did not advance where the rerun saw a "
            "zero crossing",
            evidence=lambda i, j: {"sclk_ms": int(view.cycles.sclk_ms[i]), "cycles": int(j - i)},
        )
    return out


SYNC_TOLERANCE = 1e-3
"""The rerun and the onboard estimate are in sync while their omega_x agree to this, rad/s."""


# --- dissipation --------------------------------------------------------------------------------


def dissipation_windows(view: PassView) -> pd.DataFrame:
    """Dissipated power from the growth of the transverse momentum, window by window.

    The energy sink keeps |H| and moves momentum from the spin axis to the transverse plane: for
    a near-symmetric body d(H_t^2)/dt = 2 P It Iz / (It - Iz), whatever the spin-down torque about
    z does. Between firings that is the whole change; a firing of impulse J about y adds
    2 H_y J + J^2, which is known from the command (scaled by the measured effect ratio of
    ``thruster_effect``) and the smoothed omega_y, and taken out. A
    straight-line fit of what remains over each window gives P and its uncertainty; P at the
    reference nutation scales with theta^2 (eq. 44).
    """
    cfg, p, t = view.config, view.params, view.t
    inertia = p.inertia
    it, iz = inertia.transverse, inertia.iz
    gain = (it - iz) / (2.0 * it * iz)
    wx = view.best.omega_x
    wy = view.best.omega_y
    ht2 = (inertia.ix * wx) ** 2 + (inertia.iy * wy) ** 2
    hz = iz * view.best.spin_rate
    cyc = view.cycles
    # the impulse the firings actually delivered: the commanded one times the measured effect
    # ratio (a dead or swapped thruster must not read as dissipation)
    impulse = cyc.axial_impulse(p.axial_torque_nm)
    residual = sink_residual(wx, wy, impulse * effect_ratio_per_cycle(view), inertia)
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    rows = []
    ref = math.radians(cfg.dissipation_reference_deg)
    n_win = max(int(round(cfg.coast_window_s / dt)), 8)
    for a in range(0, len(t) - n_win + 1, n_win):
        b = a + n_win
        if cyc.filled[a:b].any():
            continue
        tt = t[a:b] - t[a:b].mean()
        slope, icpt = np.polyfit(tt, residual[a:b], 1)
        resid = residual[a:b] - (slope * tt + icpt)
        # residuals are correlated (nutation ripple, the estimate's own noise): inflate by the
        # samples per second to count roughly one independent sample a second
        s_slope = math.sqrt(float(resid @ resid) / max(len(tt) - 2, 1) / float(tt @ tt)) \
            * math.sqrt(max(1.0, 1.0 / dt))
        theta = math.atan2(math.sqrt(max(float(np.mean(ht2[a:b])), 0.0)),
                           float(np.mean(np.abs(hz[a:b]))))
        power = gain * slope
        scale = (ref / theta) ** 2 if theta > 1e-4 else float("nan")
        rows.append((t[a], t[b - 1], power, gain * s_slope, math.degrees(theta),
                     power * scale, gain * s_slope * scale))
    return pd.DataFrame(rows, columns=["t_start", "t_end", "power_w", "sigma_w", "nutation_deg",
                                       "power_at_reference_w", "sigma_at_reference_w"])


def detect_dissipation(view: PassView) -> list[Anomaly]:
    """dissipation_over_limit: the power at the reference nutation above the stability limit."""
    cfg = view.config
    win = dissipation_windows(view)
    if win.empty:
        return []
    over = (win["power_at_reference_w"] - win["sigma_at_reference_w"]).to_numpy() > \
        cfg.dissipation_limit_w
    over &= win["nutation_deg"].to_numpy() > 0.2  # below that, H_t^2 is quantization noise
    out = []
    for i, j in runs(over):
        sel = win.iloc[i:j]
        w = 1.0 / np.maximum(sel["sigma_w"].to_numpy(), 1e-6) ** 2
        pw = float(np.sum(w * sel["power_w"]) / np.sum(w))
        spw = float(1.0 / math.sqrt(np.sum(w)))
        wr = 1.0 / np.maximum(sel["sigma_at_reference_w"].to_numpy(), 1e-6) ** 2
        pr = float(np.sum(wr * sel["power_at_reference_w"]) / np.sum(wr))
        spr = float(1.0 / math.sqrt(np.sum(wr)))
        out.append(Anomaly(
            "dissipation_over_limit", "critical", float(sel["t_start"].iloc[0]),
            float(sel["t_end"].iloc[-1]),
            f"energy dissipation {pr:.2f} +- {spr:.2f} W at {cfg.dissipation_reference_deg:g} deg "
            f"nutation, above the {cfg.dissipation_limit_w:g} W stability limit",
            {"power_w": round(pw, 4), "power_sigma_w": round(spw, 4),
             "power_at_reference_w": round(pr, 4), "power_at_reference_sigma_w": round(spr, 4),
             "reference_nutation_deg": cfg.dissipation_reference_deg,
             "limit_w": cfg.dissipation_limit_w, "windows": int(j - i)},
        ))
    return out


# --- accelerometers -----------------------------------------------------------------------------


CM_OFFSET_MAX_M = 0.02
"""The largest centre-of-mass offset the design allows (the paper: 2 cm), m."""

ACC_MERGE_GAP_S = 15.0
"""Accelerometer-fault windows closer than this are one event, s."""


def _drift_slope(t: np.ndarray, v: np.ndarray, lam: float) -> float:
    """Slope of v (m/s per s) under the nutation oscillation at lam (a growing one too)."""
    tt = t - t.mean()
    c, s = np.cos(lam * t), np.sin(lam * t)
    design = np.column_stack([np.ones_like(tt), tt, c, s, tt * c, tt * s])
    coef, *_ = np.linalg.lstsq(design, v, rcond=None)
    return float(coef[1])


def detect_acc_failure(view: PassView) -> list[Anomaly]:
    """acc_failure: an accelerometer dead, stuck or biased.

    Healthy, the two accelerometers' common mode (V1 + V2)/2 carries only the centre-of-mass
    acceleration (the axial thrust, known from the commands) and the terms of a centre-of-mass
    offset d (at most m omega_z^2 d + 2 omega_z omega_t d). A frozen, stuck or biased
    accelerometer pushes half of the other's signal, or half its bias, into it. Per 1 s window
    the common-mode rate is tested against that bound, and against a robust fit over the pass
    (a constant plus a term in spin rate squared) for smaller faults; a frozen counter and a
    flagged health bit are their own evidence. Which accelerometer failed: the frozen or flagged
    one; otherwise the one whose own signal, read alone, shows a misalignment drift that departs
    from the pass's (a bias on accelerometer i tilts V_i, not the other).
    """
    t, cyc, p = view.t, view.cycles, view.params
    dt = cyc.cycle_ms / 1000.0
    q = p.acc_resolution_mps
    period = 1 << p.acc_counter_bits
    d = np.diff(cyc.acc_raw, axis=0, prepend=cyc.acc_raw[:1])
    d = np.mod(d + period // 2, period) - period // 2
    w = max(2, int(round(1.0 / dt)))
    n = (len(t) // w) * w
    out: list[Anomaly] = []
    if n < 4 * w:
        return out
    span = dt * (w - 1)
    moving = np.abs(d[:n]).reshape(-1, w, 2).sum(axis=1)  # counts moved per window
    flagged = (~cyc.healthy[:n]).reshape(-1, w, 2).any(axis=1)
    # the common mode less the known thrust acceleration (axial thrust along -z, nominal)
    thrust_dv = np.cumsum(cyc.axial_on_ms / 1000.0) * axial_acceleration(p)
    cm_v = (view.common_mode + np.concatenate(([0.0], thrust_dv[:-1])))[:n].reshape(-1, w)
    cm = (cm_v[:, -1] - cm_v[:, 0]) / span
    spin = np.abs(view.best.spin_rate[:n]).reshape(-1, w).mean(axis=1)
    wt = np.hypot(view.best.omega_x, view.best.omega_y)[:n]
    wt = wt.reshape(-1, w).max(axis=1)
    quant = 2.0 * q / span
    bound = 3.0 * quant + CM_OFFSET_MAX_M * (abs(p.misalignment_rad) * spin**2 + 2.0 * spin * wt)
    # interpolated counts across a telemetry gap (and the settle after it) prove nothing
    gapw = _after_gap(view)[:n].reshape(-1, w).any(axis=1)
    basis = np.column_stack([np.ones_like(spin), spin**2])
    keep = (np.abs(cm) <= bound) & ~gapw
    coef = np.zeros(2)
    for _ in range(5):  # robust: iteratively drop outliers (the failed stretch itself)
        if keep.sum() < 3:
            break
        coef, *_ = np.linalg.lstsq(basis[keep], cm[keep], rcond=None)
        resid = cm - basis @ coef
        mad = float(np.median(np.abs(resid[keep] - np.median(resid[keep])))) + 1e-12
        keep = np.abs(resid) < max(6.0 * 1.4826 * mad, quant)
    resid = cm - basis @ coef
    noise = max(quant, 6.0 * 1.4826 * float(np.median(np.abs(resid[keep])))) if keep.any() \
        else quant
    frozen = (moving == 0) & (moving[:, ::-1] >= 2)
    bad = (np.abs(cm) > bound) | (np.abs(resid) > noise)
    tw = t[:n].reshape(-1, w)[:, 0]
    state = (bad | frozen.any(axis=1) | flagged.any(axis=1)) & ~gapw
    counts = np.cumsum(d.astype(float), axis=0) * q
    lam_ratio = p.inertia.nutation_ratio()
    spans: list[list[int]] = []
    for i, j in runs(state):  # a fault that comes and goes (stuck bits) is one event
        if spans and tw[i] - tw[spans[-1][1] - 1] <= ACC_MERGE_GAP_S:
            spans[-1][1] = j
        else:
            spans.append([i, j])
    for i, j in spans:
        if tw[j - 1] - tw[i] + 1.0 < 3.0:  # persistence: 3 s
            continue
        fz = frozen[i:j].mean(axis=0)
        fl = flagged[i:j].any(axis=0)
        evidence: dict = {"common_mode_residual_mps2": round(float(np.median(cm[i:j])), 6),
                          "bound_mps2": round(float(np.median(bound[i:j])), 6)}
        if fl.any() or fz.max() > 0.5:
            acc = int(np.argmax(fl * 2.0 + fz))
            how = "flagged by its health bit" if fl[acc] else "frozen"
        else:
            a, b = i * w, j * w
            lam = float(np.median(spin[i:j])) * lam_ratio
            rates = [_drift_slope(t[a:b], counts[a:b, 0], lam),
                     _drift_slope(t[a:b], -counts[a:b, 1], lam)]
            spin2 = float(np.mean(spin[i:j] ** 2))
            before = view.best.misalignment[: max(a - w, 0)]
            m_ok = float(np.median(before)) if len(before) > 10 * w else p.misalignment_rad
            expected = -m_ok * spin2 * p.acc_radius_m
            dev = [abs(r - expected) for r in rates]
            acc = int(np.argmax(dev))
            how = "inconsistent with the other and the dynamics (bias or stuck bits)"
            evidence.update({"drift_departure_mps2": [round(x, 6) for x in dev]})
        evidence.update({"accelerometer": acc + 1, "frozen_fraction": round(float(fz[acc]), 3),
                         "health_bit_flagged": bool(fl[acc])})
        out.append(Anomaly("acc_failure", "critical", float(tw[i]), float(tw[j - 1] + span),
                           f"accelerometer {acc + 1} {how}", evidence))
    return out


# --- sun sensor ---------------------------------------------------------------------------------


def detect_sun_pulses(view: PassView) -> list[Anomaly]:
    """sun_sensor_dropout and spurious_sun_pulse: pulses against the local pulse period.

    The expected period is the median of the neighbouring intervals (robust to a dropout or an
    extra pulse among them), checked against the best spin estimate. An interval of about n
    periods has n - 1 pulses missing; a pulse that splits one period into two short intervals is
    spurious. Pulses stop at eclipse entry and at the end of the pass: a last gap longer than
    three periods is reported as a dropout too.
    """
    cyc, t = view.cycles, view.t
    edges = (cyc.sun_edges_us - cyc.sclk_ms[0] * 1000) / 1e6
    edges = np.sort(edges[(edges >= t[0]) & (edges <= t[-1])])
    out: list[Anomaly] = []
    if len(edges) < 4:
        return out
    best_spin = np.abs(view.best.spin_rate)
    intervals = np.diff(edges)
    # revolutions between consecutive pulses from the best spin (exact while it changes), or,
    # where the spin estimate disagrees with the pulses' own local period (a poor fit across a
    # telemetry gap), from the median of the neighbouring intervals
    phase = np.concatenate(([0.0], np.cumsum(0.5 * (best_spin[1:] + best_spin[:-1]) * np.diff(t))))
    revs = np.diff(np.interp(edges, t, phase)) / (2.0 * math.pi)
    local = np.array([np.median(intervals[max(0, k - 5): k + 6]) for k in range(len(intervals))])
    # the spin estimate is trusted where it puts the neighbouring pulses a whole number of
    # revolutions apart
    off = np.abs(revs - np.rint(revs))
    trusted = np.array([np.median(off[max(0, k - 5): k + 6]) for k in range(len(off))]) < 0.1
    ratio = np.where(trusted, revs, intervals / local)
    period = intervals / np.maximum(ratio, 1e-9)
    k = 0
    spurious = np.zeros(len(edges), dtype=bool)
    while k < len(ratio) - 1:
        # a pulse between two short intervals that add up to a whole number of periods
        if ratio[k] < 0.8 and ratio[k + 1] < 0.8 or ratio[k] < 0.8 and \
                abs(ratio[k] + ratio[k + 1] - round(ratio[k] + ratio[k + 1])) < 0.2:
            spurious[k + 1] = True
            k += 2
            continue
        k += 1
    for j in np.flatnonzero(spurious):
        out.append(Anomaly(
            "spurious_sun_pulse", "warning", float(edges[j]), float(edges[j]),
            f"sun pulse {intervals[j - 1]:.3f} s after the previous one where the period is "
            f"{period[j - 1]:.3f} s",
            {"edge_s": round(float(edges[j]), 6), "interval_before_s": round(float(
                intervals[j - 1]), 6), "expected_period_s": round(float(period[j - 1]), 6)},
        ))
    good = edges[~spurious]
    g_int = np.diff(good)
    g_per = np.interp(good[:-1], edges[:-1], period)
    g_revs = np.diff(np.interp(good, t, phase)) / (2.0 * math.pi)
    g_trusted = np.interp(good[:-1], edges[:-1], trusted.astype(float)) > 0.5
    missing = np.rint(np.where(g_trusted, g_revs, g_int / g_per)).astype(int) - 1
    gap = view.cycles.filled
    for i, j in runs(missing >= 1):
        n_missing = int(missing[i:j].sum())
        a, b = np.searchsorted(t, [good[i], good[j]])
        lost = bool(gap[a:b + 1].any())  # the pulses may have been lost with the telemetry
        out.append(Anomaly(
            "sun_sensor_dropout", "info" if lost else "warning", float(good[i]), float(good[j]),
            f"{n_missing} sun pulse(s) missing over {good[j] - good[i]:.2f} s"
            + (" (during a telemetry gap)" if lost else ""),
            {"pulses_missing": n_missing, "expected_period_s": round(float(g_per[i]), 6),
             "gap_s": round(float(good[j] - good[i]), 6)},
        ))
    last = t[-1] - good[-1]
    if last > 3.0 * g_per[-1]:
        out.append(Anomaly(
            "sun_sensor_dropout", "warning", float(good[-1]), float(t[-1]),
            f"no sun pulse in the last {last:.1f} s of the pass",
            {"pulses_missing": int(last // g_per[-1]),
             "expected_period_s": round(float(g_per[-1]), 6)}))
    return out


# --- thrusters ----------------------------------------------------------------------------------


def detect_min_on_time(view: PassView) -> list[Anomaly]:
    """thruster_min_on_time: an onboard axial command shorter than the minimum on-time."""
    cyc, t = view.cycles, view.t
    limit_ms = view.params.min_on_s * 1000.0
    short = (cyc.axial_on_ms > 0) & (cyc.axial_on_ms < limit_ms - 1e-9)
    return events_from_state(
        t, short, kind="thruster_min_on_time", severity="warning", persistence_s=0.0,
        summary=lambda i, j: f"{int(short[i:j].sum())} axial command(s) below the "
        f"{limit_ms:g} ms minimum on-time",
        evidence=lambda i, j: {"commands": int(short[i:j].sum()),
                               "shortest_ms": int(cyc.axial_on_ms[i:j][short[i:j]].min()),
                               "minimum_ms": limit_ms},
        merge_gap_s=1.0,
    )


def thruster_effect(view: PassView) -> pd.DataFrame:
    """Measured over commanded effect of the axial firings, per window of several firings.

    The TRE model is linear, so the measurement is the free response (nutation oscillation, bias,
    misalignment drift) plus g times the response to the commanded impulses. Per window a least
    squares fit of y on the free-response terms and the commanded response gives g; 1 is nominal,
    0 a thruster that does not fire, -1 one that pushes the wrong way.
    """
    cfg, p, cyc, t = view.config, view.params, view.cycles, view.t
    a, b = p.inertia.a, p.inertia.b
    h = cyc.cycle_ms / 1000.0
    spin = view.best.spin_rate
    du = cyc.axial_impulse(p.axial_torque_nm) / p.inertia.iy
    # response of x1 (omega_x) to the commanded impulses alone, from zero
    resp = np.zeros(len(t))
    x1 = x2 = 0.0
    lam_all = spin * math.sqrt(-a * b)
    spin_l, du_l = spin.tolist(), du.tolist()
    for i in range(1, len(t)):  # sequential propagation: plain scalars
        p11, p12, p21, p22, _ = transition(a, b, spin_l[i - 1], h)
        x1, x2 = p11 * x1 + p12 * x2, p21 * x1 + p22 * x2 + du_l[i - 1]
        resp[i] = x1
    rows = []
    win = max(int(cfg.thruster_window_s / h), 10)
    phase = np.cumsum(lam_all) * h
    for start in range(0, len(t) - win + 1, win):
        sl = slice(start, start + win)
        if (cyc.axial_on_ms[sl] > 0).sum() < 5:
            continue
        tt = t[sl] - t[sl].mean()
        c, s = np.cos(phase[sl]), np.sin(phase[sl])
        # free response: the nutation with a slowly changing amplitude (dissipation grows it),
        # the bias and its drift; then the commanded response, last column
        design = np.column_stack([c, s, tt * c, tt * s, np.ones(win), tt, tt * tt,
                                  resp[sl] - resp[start]])
        coef, *_ = np.linalg.lstsq(design, view.y[sl], rcond=None)
        res = view.y[sl] - design @ coef
        cov = np.linalg.pinv(design.T @ design) * float(res @ res) / max(win - design.shape[1], 1)
        scale = float(np.std(resp[sl]))
        firings = int((cyc.axial_on_ms[sl] > 0).sum())
        rows.append((t[start], t[start + win - 1], float(coef[-1]),
                     math.sqrt(max(cov[-1, -1], 0)), scale, firings, firings / win))
    return pd.DataFrame(rows, columns=["t_start", "t_end", "gain", "sigma", "response_scale",
                                       "firings", "duty"])


MAX_DUTY_FOR_EFFECT = 0.6
"""Above this firing duty the firings are phase-locked to the nutation and their effect cannot
be told from a change of the nutation's own amplitude (dissipation): such windows are not used."""


def _broken(eff: pd.DataFrame) -> np.ndarray:
    """Windows whose firings clearly fall short of (or oppose) their command, two in a row."""
    one = ((eff["gain"] + 3.0 * eff["sigma"] < 0.5) & (eff["sigma"] < 0.25)
           & (eff["duty"] <= MAX_DUTY_FOR_EFFECT)).to_numpy()
    two = one & (np.roll(one, 1) | np.roll(one, -1))
    if len(two):
        two[0] = one[0] and len(one) > 1 and one[1]
        two[-1] = one[-1] and len(one) > 1 and one[-2]
    return two


def effect_ratio_per_cycle(view: PassView) -> np.ndarray:
    """The measured effect ratio of the firings per cycle where the thrusters are broken (the
    windows ``detect_thruster_anomaly`` reports, and the unmeasurable ones after them), 1
    elsewhere."""
    ratio = np.ones(len(view.t))
    eff = view.firing_effect
    current = 1.0
    for row, bad in zip(eff.itertuples(), _broken(eff), strict=True):
        if row.duty <= MAX_DUTY_FOR_EFFECT and row.sigma < 0.25:
            if bad:
                current = float(np.clip(row.gain, -1.5, 1.5))
            elif row.gain - 3.0 * row.sigma > 0.5:  # back to health only when clearly so
                current = 1.0
        # a window that cannot be measured keeps the verdict of the last one that could
        sel = (view.t >= row.t_start) & (view.t <= row.t_end)
        ratio[sel] = current
    return ratio


def detect_thruster_anomaly(view: PassView) -> list[Anomaly]:
    """thruster_anomaly: commanded firings whose effect is missing or has the wrong sign."""
    eff = view.firing_effect
    if eff.empty:
        return []
    bad = (eff["response_scale"].to_numpy() > 0) & _broken(eff)
    out = []
    for i, j in runs(bad):
        sel = eff.iloc[i:j]
        g = float(sel["gain"].mean())
        out.append(Anomaly(
            "thruster_anomaly", "critical", float(sel["t_start"].iloc[0]),
            float(sel["t_end"].iloc[-1]),
            f"axial firings had {g:+.2f} times their commanded effect on the transverse rate "
            + ("(wrong sign)" if g < -0.3 else "(missing)"),
            {"effect_ratio": round(g, 3), "sigma": round(float(sel["sigma"].mean()), 3),
             "firings": int(sel["firings"].sum())},
        ))
    return out


# --- spin-down, nutation, estimator, onboard/ground ---------------------------------------------


def detect_spin_down_termination(view: PassView) -> list[Anomaly]:
    """spin_down_termination: the spin-down stopped off the target by more than the tolerance."""
    cyc, t, cfg = view.cycles, view.t, view.config
    on = cyc.spin_on
    if not on.any() or on[-1]:
        return []
    stop = int(np.flatnonzero(on)[-1]) + 1
    # the final rate: best estimate averaged over a few seconds after the thrusters stop
    n = max(1, int(5.0 / (cyc.cycle_ms / 1000.0)))
    final = float(np.mean(view.best.spin_rate[stop:stop + n])) / RPM
    target = cfg.target_spin_rpm
    err = (final - target) / target if target else 0.0
    if abs(err) <= cfg.termination_tolerance:
        return []
    return [Anomaly(
        "spin_down_termination", "warning", float(t[stop - 1]), float(t[min(stop + n, len(t) - 1)]),
        f"spin-down ended at {final:.4f} rpm, {err * 100:+.1f}% off the {target:g} rpm target",
        {"final_spin_rpm": round(final, 5), "target_rpm": target,
         "relative_error": round(err, 5), "tolerance": cfg.termination_tolerance},
    )]


def detect_nutation_not_converging(view: PassView) -> list[Anomaly]:
    """nutation_not_converging: the nutation above the deadband and not coming down.

    Per sample: above the deadband (or the angle the 2 mrad/s rate floor allows) and either not
    decreasing over the last ``nutation_trend_s`` (least-squares slope >= 0), or above it for
    longer than ``nutation_grace_s`` whatever the trend. Events need ``nutation_trend_s`` of
    persistence.
    """
    t, cfg = view.t, view.config
    nut = view.best.nutation_rad
    db = view.rerun.deadband_rad
    rate_floor_angle = np.arctan2(view.params.rate_floor * view.params.inertia.transverse,
                                  view.params.inertia.iz * np.abs(view.best.spin_rate))
    limit = np.maximum(db, rate_floor_angle) * 1.25 + math.radians(0.05)
    above = nut > limit
    h = float(t[1] - t[0]) if len(t) > 1 else 1.0
    n = max(2, int(round(cfg.nutation_trend_s / h)))
    ts, ns = pd.Series(t), pd.Series(nut)
    slope = (ns.rolling(n).cov(ts) / ts.rolling(n).var()).to_numpy()
    not_falling = np.nan_to_num(slope, nan=-1.0) >= 0.0
    since = np.zeros(len(t))
    for i, j in runs(above):
        since[i:j] = t[i:j] - t[i]
    state = above & (not_falling | (since > cfg.nutation_grace_s))
    return events_from_state(
        t, state, kind="nutation_not_converging", severity="critical",
        persistence_s=cfg.nutation_trend_s,
        summary=lambda i, j: f"nutation above the deadband and not coming down for "
        f"{t[j - 1] - t[i]:.0f} s (from {math.degrees(nut[i]):.2f} to "
        f"{math.degrees(nut[j - 1]):.2f} deg)",
        evidence=lambda i, j: {"duration_s": round(float(t[j - 1] - t[i]), 2),
                               "nutation_start_deg": round(math.degrees(nut[i]), 4),
                               "nutation_end_deg": round(math.degrees(nut[j - 1]), 4),
                               "nutation_max_deg": round(math.degrees(nut[i:j].max()), 4),
                               "trend_deg_per_min": round(math.degrees(float(np.nanmean(
                                   slope[i:j]))) * 60.0, 4)},
        merge_gap_s=10.0,
    )


def detect_estimator_divergence(view: PassView) -> list[Anomaly]:
    """estimator_divergence: TRE innovations beyond their expected spread (windowed RMS), and
    rising: more than three times what they had settled to over the previous 30 s."""
    t, rr, p, cfg = view.t, view.rerun, view.params, view.config
    nu = rr.innovation
    km = p.inertia.km(p.acc_radius_m)
    # quantization of the half-difference of two floor-quantized counters, in y units:
    # 2 (q^2 / 12) / 4 = q^2 / 24
    expected = p.acc_resolution_mps / km / math.sqrt(24.0)
    h = view.cycles.cycle_ms / 1000.0
    w = max(2, int(cfg.innovation_window_s / h))
    if len(t) < 3 * w:  # too short to tell a settled level from a rise
        return []
    power = np.convolve(nu * nu, np.ones(w) / w, mode="same")
    rms = np.sqrt(power)
    # The TRE's own transient after the start or a gap decays: that is convergence. Divergence
    # is innovations that rise well above the level they had settled to in the last 30 s.
    settle = np.ones(len(t), dtype=bool)
    settle[: 2 * w] = False
    for i, j in runs(view.suspended):
        settle[i: j + 2 * w] = False
    back = max(1, int(30.0 / h))
    past_min = pd.Series(rms).rolling(back, min_periods=1).min().shift(1).bfill().to_numpy()
    rising = rms > 3.0 * np.maximum(past_min, expected)
    # the TRE's own modelling error keeps its innovations well above pure quantization: the
    # threshold is innovation_factor x 8 x the quantization spread (40 x by default)
    state = settle & rising & (rms > cfg.innovation_factor * expected * 8.0)
    return events_from_state(
        t, state, kind="estimator_divergence", severity="warning", persistence_s=5.0,
        summary=lambda i, j: f"TRE innovations {rms[i:j].max() / expected:.0f} times their "
        "expected spread",
        evidence=lambda i, j: {"innovation_rms_rad_s": float(rms[i:j].max()),
                               "expected_rad_s": expected,
                               "window_s": cfg.innovation_window_s},
        merge_gap_s=5.0,
    )


RESYNC_GRID_STEPS = 50
"""After a resync from schema-1.0.0 housekeeping (values on the DBC grid), the rerun's estimates
agree with the onboard ones to this many grid steps (its commands exactly)."""

MISMATCH_COLUMNS = (
    ("omega_x_hat", "omega_x", 1.0), ("omega_y_hat", "omega_y", 1.0),
    ("spin_rate_hat", "spin_rate", 1.0), ("alpha_z_hat", "alpha_z", 1.0),
    ("deadband_mrad", "deadband_rad", 1000.0),
)


def detect_onboard_ground_mismatch(view: PassView, grid: Callable[[str, np.ndarray], np.ndarray]
                                   ) -> list[Anomaly]:
    """onboard_ground_mismatch: the rerun's commands or estimates differ from the telemetered ones.

    ``grid(field, values)`` puts rerun values on the housekeeping grid of the wire contract, so
    that an exact rerun compares equal. Cycles filled over a gap, and those after it until the
    two agree again, are reported at info severity (a gap makes the rerun lose sync).
    """
    cyc, rr, t = view.cycles, view.rerun, view.t
    ob = cyc.onboard
    have = np.isfinite(ob.spin_rate_hat) & ~cyc.filled
    diff = np.zeros(len(t), dtype=bool)
    worst: dict[str, float] = {}
    # after a resync from the quantized housekeeping, estimates agree to a few grid steps only
    resync_close = np.ones(len(t), dtype=bool)
    for ob_col, rr_col, scale in MISMATCH_COLUMNS:
        mine = grid(ob_col, getattr(rr, rr_col) * scale)
        theirs = getattr(ob, ob_col)
        levels = np.unique(theirs[np.isfinite(theirs)])
        step = float(np.min(np.diff(levels))) if len(levels) > 1 else 0.0
        resync_close &= ~have | (np.abs(mine - theirs) <= RESYNC_GRID_STEPS * step)
        d = have & (mine != theirs)
        if d.any():
            worst[ob_col] = float(f"{np.nanmax(np.abs(mine - theirs)[d]):.3g}")
        diff |= d
    cmd = (rr.axial_on_ms != cyc.axial_on_ms) | \
        ((rr.axial_thruster != cyc.axial_thruster) & (cyc.axial_on_ms > 0))
    cmd &= ~cyc.filled
    spin_cmd = rr.spin_thrusters_on != cyc.spin_on
    cmd |= spin_cmd & ~cyc.filled
    diff |= cmd
    after_gap = view.suspended
    out = []
    for w in view.resyncs:
        if w.resync is not None and w.end is not None:
            i = max(w.start, 0)
            out.append(Anomaly(
                "onboard_ground_mismatch", "info", float(t[i]), float(t[min(w.end, len(t) - 1)]),
                f"onboard/ground comparisons suspended while the rerun resettles after the "
                f"{w.cause.kind} (restarted from the telemetered state at "
                f"{t[w.resync]:.2f} s)", {"cause": w.cause.kind, "resync_sclk_ms":
                                          int(cyc.sclk_ms[w.resync])},
            ))
        diff[max(w.start, 0):] &= ~resync_close[max(w.start, 0):] | cmd[max(w.start, 0):]
    diff &= ~after_gap
    for sev, mask in (("warning", diff & ~after_gap),):
        out += events_from_state(
            t, mask, kind="onboard_ground_mismatch", severity=sev, persistence_s=0.0,
            summary=lambda i, j, m=mask: f"rerun differs from the onboard SDANC on "
            f"{int(m[i:j].sum())} cycles ({int(cmd[i:j].sum())} with different commands)"
            + (" after a telemetry gap" if after_gap[i] else ""),
            evidence=lambda i, j, m=mask: {"cycles": int(m[i:j].sum()),
                                           "command_cycles": int(cmd[i:j].sum()),
                                           "first_sclk_ms": int(cyc.sclk_ms[i]),
                                           "max_abs_difference": worst},
            merge_gap_s=30.0,
        )
    return out


DETECTORS: tuple[Detector, ...] = (
    detect_decode_damage,
    detect_missed_zero_crossing,
    detect_dissipation,
    detect_acc_failure,
    detect_sun_pulses,
    detect_min_on_time,
    detect_thruster_anomaly,
    detect_spin_down_termination,
    detect_nutation_not_converging,
    detect_estimator_divergence,
)


def run_detectors(view: PassView, grid: Callable[[str, np.ndarray], np.ndarray]
                  ) -> list[Anomaly]:
    """Every detector on one pass, events ordered by start time."""
    found: list[Anomaly] = []
    for detector in DETECTORS:
        found.extend(detector(view))
    found.extend(detect_onboard_ground_mismatch(view, grid))
    return sorted(found, key=lambda a: (a.t_start, a.kind))
