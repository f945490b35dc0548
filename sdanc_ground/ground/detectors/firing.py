"""The measured effect of the axial firings, window by window, and what it says of the thrusters.

Shared by the thruster detector (which reports broken thrusters) and the dissipation estimate
(which must not read a dead or swapped thruster's missing impulse as dissipation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...params import ControllerParams
from ..cycles import PassCycles
from ..smoother import transition
from .config import ThrustersConfig


@dataclass(frozen=True)
class FiringEffect:
    """Per fit window (m windows): its span t_start / t_end (s), the fitted effect ratio ``gain``
    (measured over commanded; 1 nominal, 0 a thruster that does not fire, -1 one that pushes the
    wrong way) with its one-sigma ``sigma``, ``response_scale`` (rad/s, the spread of the
    commanded response), ``firings`` (count) and ``duty`` (firings per cycle)."""

    t_start: np.ndarray
    t_end: np.ndarray
    gain: np.ndarray
    sigma: np.ndarray
    response_scale: np.ndarray
    firings: np.ndarray
    duty: np.ndarray


def firing_effect(cycles: PassCycles, spin: np.ndarray, y: np.ndarray, params: ControllerParams,
                  cfg: ThrustersConfig) -> FiringEffect:
    """Measured over commanded effect of the axial firings, per window of several firings.

    ``spin`` (rad/s) sets the nutation rate; it must come from the events alone
    (``BestEstimate.events_spin_rate``), not from a fit that assumed the firings acted: the
    firings lock to the nutation phase, so their response differs from the free nutation only by
    the steps at each firing, and a 0.3 % spin error bent to them moves g by 0.2 (a torque-free
    pass read 0.30 +- 0.07 where nothing fired). ``y`` is the TRE measurement V/k_m (rad/s). The
    TRE model is linear, so the measurement is the free response (nutation oscillation, bias,
    misalignment drift) plus g times the response to the commanded impulses. Per window a least
    squares fit of y on the free-response terms and the commanded response gives g.
    """
    a, b = params.inertia.a, params.inertia.b
    t = cycles.t
    h = cycles.cycle_ms / 1000.0
    du = cycles.axial_impulse(params.axial_torque_nm) / params.inertia.iy
    lam_all = spin * math.sqrt(-a * b)
    resp = impulse_response(a, b, spin, du, h)
    rows = []
    win = max(int(cfg.window_s / h), cfg.min_window_cycles)
    phase = np.cumsum(lam_all) * h
    fired = cycles.axial_on_ms > 0
    for start in range(0, len(t) - win + 1, win):
        sl = slice(start, start + win)
        if fired[sl].sum() < cfg.min_firings:
            continue
        tt = t[sl] - t[sl].mean()
        c, s = np.cos(phase[sl]), np.sin(phase[sl])
        # free response: the nutation with a slowly changing amplitude (dissipation grows it),
        # the bias and its drift; then the commanded response, last column
        design = np.column_stack([c, s, tt * c, tt * s, np.ones(win), tt, tt * tt,
                                  resp[sl] - resp[start]])
        coef, *_ = np.linalg.lstsq(design, y[sl], rcond=None)
        res = y[sl] - design @ coef
        cov = np.linalg.pinv(design.T @ design) * float(res @ res) / max(win - design.shape[1], 1)
        firings = int(fired[sl].sum())
        rows.append((t[start], t[start + win - 1], float(coef[-1]),
                     math.sqrt(max(cov[-1, -1], 0)), float(np.std(resp[sl])), firings,
                     firings / win))
    cols = np.array(rows, dtype=float).reshape(-1, 7).T
    return FiringEffect(cols[0], cols[1], cols[2], cols[3], cols[4], cols[5].astype(int), cols[6])


def impulse_response(a: float, b: float, spin: np.ndarray, du: np.ndarray,
                     h: float) -> np.ndarray:
    """omega_x's response (rad/s) to the impulses ``du`` alone (rad/s on omega_y after each
    cycle, from rest), through the smoother's per-cycle transitions at ``spin`` (rad/s) and the
    cycle ``h`` (s).

    Each transition turns (omega_x, q) by theta = lambda h, q = omega_y a / sqrt(-ab) (an
    ellipse made a circle), so with z = omega_x + i q and the phase Phi_k = sum of the thetas
    before cycle k, z_k e^{i Phi_k} is the running sum of the impulses' i a / sqrt(-ab) du
    e^{i Phi}: one cumulative sum instead of a loop over the cycles (the same values to
    rounding: within 1e-11 of the response's size at 20k cycles, 1e-9 at 432k, as the phase
    grows). Where a transition is too small to be a turn (theta < 1e-9 rad: no spin), the
    loop steps ``transition`` itself."""
    root = math.sqrt(-a * b)
    theta = spin * root * h
    n = len(spin)
    if n and np.all(theta >= 1e-9):
        phi = np.concatenate(([0.0], np.cumsum(theta[:-1])))
        kick = np.zeros(n, dtype=complex)
        kick[1:] = 1j * (a / root) * du[:-1] * np.exp(1j * phi[1:])
        return (np.cumsum(kick) * np.exp(-1j * phi)).real
    resp = np.zeros(n)
    x1 = x2 = 0.0
    spin_l, du_l = spin.tolist(), du.tolist()
    for i in range(1, n):  # sequential propagation: plain scalars
        p11, p12, p21, p22, _ = transition(a, b, spin_l[i - 1], h)
        x1, x2 = p11 * x1 + p12 * x2, p21 * x1 + p22 * x2 + du_l[i - 1]
        resp[i] = x1
    return resp


def _measurable(eff: FiringEffect, cfg: ThrustersConfig) -> np.ndarray:
    """Windows whose ratio can be told from the nutation's own change: duty low, sigma small."""
    return (eff.duty <= cfg.max_duty) & (eff.sigma < cfg.max_sigma)


def broken_windows(eff: FiringEffect, cfg: ThrustersConfig) -> np.ndarray:
    """Windows whose firings clearly fall short of (or oppose) their command, two in a row."""
    one = (eff.gain + cfg.sigmas * eff.sigma < cfg.healthy_ratio) & _measurable(eff, cfg)
    two = one & (np.roll(one, 1) | np.roll(one, -1))
    if len(two):
        two[0] = one[0] and len(one) > 1 and one[1]
        two[-1] = one[-1] and len(one) > 1 and one[-2]
    return two


def effect_ratio_per_cycle(t: np.ndarray, eff: FiringEffect, broken: np.ndarray,
                           cfg: ThrustersConfig) -> np.ndarray:
    """The measured effect ratio per cycle where the thrusters are broken (the ``broken``
    windows, and the unmeasurable ones after them), 1 elsewhere."""
    ratio = np.ones(len(t))
    current = 1.0
    measurable = _measurable(eff, cfg)
    for k in range(len(eff.gain)):
        if measurable[k]:
            if broken[k]:
                current = float(np.clip(eff.gain[k], -cfg.max_abs_ratio, cfg.max_abs_ratio))
            elif eff.gain[k] - cfg.sigmas * eff.sigma[k] > cfg.healthy_ratio:
                current = 1.0  # back to health only when clearly so
        # a window that cannot be measured keeps the verdict of the last one that could
        ratio[(t >= eff.t_start[k]) & (t <= eff.t_end[k])] = current
    return ratio
