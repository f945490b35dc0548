"""The ground best estimate: a fixed-interval smoother over the TRE model.

The model is the onboard one (eqs. 12-16): state x = (omega_x, omega_y, beta/k_m, -m r_y/k_m),
measurement y = V/k_m = x1 + x3, input alpha_y from the axial commands, with the spin rate Omega
taken from the ground's spin fit instead of the onboard estimate. The ground sees the whole pass,
so it runs a Kalman filter forward and a Rauch-Tung-Striebel pass backward.

Speed: the gains are the steady-state ones for the local Omega (tabulated on a log-spaced Omega
grid from ``scipy.linalg.solve_discrete_are``, the nearest point taken), so the two passes only
move four states per cycle. Omega changes slowly against the filter's time constants (less than
1 deg/s^2 against seconds), which is what makes the steady-state gains the right ones. The
per-cycle passes are hand-written scalar loops (``smoother_kernel``: a numpy call per cycle would
cost more than the arithmetic), built by mypyc, and compiled by numba on long passes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import Inertia
from . import smoother_kernel

KERNEL_BUILT = not smoother_kernel.__file__.endswith(".py")
"""The passes' module is the mypyc extension module built from ``smoother_kernel.py`` (the
default install, setup.py), not the plain source (a ``SDANC_PURE_PYTHON=1`` install)."""
COMPILE_FROM_CYCLES = 160_000 if KERNEL_BUILT else 50_000
"""Cycles from which ``smooth`` runs the passes compiled by numba (160k: 2.2 h at 20 Hz), below
it on lists, built by mypyc (or as plain Python: then from 50k cycles, 42 min). numba's cost is
nearly all fixed: its load and the first call's dispatch from the cache, 0.64 s a process
(2026-12-25, a 10-million-step loop at 0.59 s), then 14 ns a cycle; on lists a pass costs 1.36 us
a cycle built by mypyc, 3.2 us as plain Python (the lists made and read back included). A replay
smooths three times: the built passes and numba meet near 160k cycles, the plain ones near 43k
(measured 2026-12-20). Below that numba is never loaded, and its 95 MB with it."""


@dataclass(frozen=True)
class SmootherModel:
    """Noise model of the smoother, in the TRE's units.

    rate_psd: process noise on omega_x, omega_y per unit spin rate, (rad/s)^2/s per (rad/s):
    unmodelled torques and inertia error grow with the spin rate.
    bias_psd: process noise on beta/k_m, (rad/s)^2/s; misalign_psd on x4, (1/s)^2/s.
    quantum: the measurement quantum in y units, rad/s (resolution / k_m of the half-difference).
    """

    rate_psd: float
    bias_psd: float
    misalign_psd: float
    quantum: float


def transition(a: float, b: float, omega: float, h: float) -> tuple[float, ...]:
    """Entries (p11, p12, p21, p22, p34) of exp(F h) for F of eq. 14; the rest is identity."""
    lam = omega * math.sqrt(-a * b)
    if lam * h < 1e-9:
        return 1.0, a * omega * h, b * omega * h, 1.0, omega * omega * h
    c, s = math.cos(lam * h), math.sin(lam * h)
    return c, a * omega * s / lam, b * omega * s / lam, c, omega * omega * h


def _phi(a: float, b: float, omega: float, h: float) -> np.ndarray:
    p11, p12, p21, p22, p34 = transition(a, b, omega, h)
    return np.array([[p11, p12, 0, 0], [p21, p22, 0, 0], [0, 0, 1, p34], [0, 0, 0, 1.0]])


def noise_covariance(phi: np.ndarray, k: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Covariance (4, 4) of the steady-state smoother's error from the measurement noise alone
    (variance r per sample), with no process noise: what the fixed gains K (filter) and C (RTS)
    make of the quantization when the model is exact.

    With w = 0 the filter's error is e' = A e - K v (A = (I - K H) Phi), of covariance P_f
    (P_f = A P_f A^T + r K K^T), and the smoothed error d = (I - C Phi) e + C d' =
    sum_m C^m B e_{+m} (B = I - C Phi). Its covariance is X + X^T - Y with G = B + C G A,
    X = C X C^T + G P_f B^T and Y = C Y C^T + B P_f B^T (the lag-0 terms counted once).
    """
    from scipy.linalg import solve_discrete_lyapunov  # where the smoother runs (a worker)

    hm = np.array([1.0, 0.0, 1.0, 0.0])
    a = (np.eye(4) - np.outer(k, hm)) @ phi
    p_f = solve_discrete_lyapunov(a, r * np.outer(k, k))
    b = np.eye(4) - c @ phi
    # vec(G) = vec(B) + (A^T kron C) vec(G), column-major vec
    g = np.linalg.solve(np.eye(16) - np.kron(a.T, c), b.flatten(order="F")).reshape(
        (4, 4), order="F")
    x = solve_discrete_lyapunov(c, g @ p_f @ b.T)
    y = solve_discrete_lyapunov(c, b @ p_f @ b.T)
    return x + x.T - y


@dataclass(frozen=True)
class GainTable:
    """Steady-state filter gain K, smoother gain C and smoothed covariance on an Omega grid:
    p_smooth_diag the smoother's own (its noise model's process noise included), p_noise_diag
    the part the measurement's quantization alone leaves (``noise_covariance``); tau_s the
    filter's time constant (s): how fast an error of omega_x, omega_y, bias decays, the slowest
    mode of (I - K H) Phi over those three states (the misalignment state's is hours)."""

    log_omega: np.ndarray
    k: np.ndarray  # (m, 4)
    c: np.ndarray  # (m, 4, 4)
    p_smooth_diag: np.ndarray  # (m, 4)
    p_noise_diag: np.ndarray  # (m, 4)
    tau_s: np.ndarray  # (m,)

    @classmethod
    def build(cls, inertia: Inertia, model: SmootherModel, h: float, omega_min: float,
              omega_max: float, points: int = 96) -> GainTable:
        """The gains on ``points`` log-spaced Omega from omega_min to omega_max (rad/s); the
        smoother takes each cycle's gains from the nearest point (neighbours differ by a few
        per cent, far less than the gains' sensitivity matters)."""
        # scipy.linalg (15 MB resident) is loaded where the smoother runs: the replay's own
        # process, which only waits for that worker, never holds it
        from scipy.linalg import solve_discrete_are, solve_discrete_lyapunov

        a, b = inertia.a, inertia.b
        grid = np.geomspace(max(omega_min, 1e-3), max(omega_max, omega_min * 1.01), points)
        hm = np.array([[1.0, 0.0, 1.0, 0.0]])
        # y is half the difference of two floor-quantised counters: 2 (q^2/12) / 4 = q^2/24
        r = np.array([[model.quantum**2 / 24.0]])
        ks, cs, ps, pn, taus = [], [], [], [], []
        for om in grid:
            phi = _phi(a, b, float(om), h)
            q = np.diag([model.rate_psd * om * h, model.rate_psd * om * h, model.bias_psd * h,
                         model.misalign_psd * h])
            p_prior = solve_discrete_are(phi.T, hm.T, q, r)
            s = float((hm @ p_prior @ hm.T)[0, 0] + r[0, 0])
            k = (p_prior @ hm.T)[:, 0] / s
            p_post = p_prior - np.outer(k, k) * s
            p_next = phi @ p_post @ phi.T + q
            c = p_post @ phi.T @ np.linalg.inv(p_next)
            p_s = solve_discrete_lyapunov(c, p_post - c @ p_next @ c.T)
            ks.append(k)
            cs.append(c)
            ps.append(np.clip(np.diag(p_s), 0.0, None))
            pn.append(np.clip(np.diag(noise_covariance(phi, k, c, float(r[0, 0]))), 0.0, None))
            decay = ((np.eye(4) - np.outer(k, hm[0])) @ phi)[:3, :3]
            taus.append(-h / math.log(min(float(np.abs(np.linalg.eigvals(decay)).max()),
                                          1.0 - 1e-12)))
        return cls(np.log(grid), np.array(ks), np.array(cs), np.array(ps), np.array(pn),
                   np.array(taus))

    def nearest(self, omega: np.ndarray) -> np.ndarray:
        """Index of the grid point nearest (in log) to each Omega."""
        x = np.log(np.clip(np.abs(omega), 1e-3, None))
        pos = np.interp(x, self.log_omega, np.arange(len(self.log_omega)))
        return np.rint(pos).astype(np.int64)


def time_constants(tau_s: np.ndarray, h: float) -> np.ndarray:
    """The filter time constants elapsed from the first cycle to each, on a grid of cycle h (s)
    with the filter's time constant ``tau_s`` (s) per cycle: an error the filter is left with at
    one cycle has decayed by exp(-(difference)) at another."""
    return np.cumsum(h / np.maximum(tau_s, h))


@dataclass(frozen=True)
class Smoothed:
    """Smoothed TRE states per cycle (n, 4), their one-sigma by the smoother's noise model
    (n, 4) and by the measurement noise alone ``sigma_noise`` (n, 4); innovations (n,); the
    filter's time constant at each cycle's spin ``tau_s`` (n,), s."""

    x: np.ndarray
    sigma: np.ndarray
    innovation: np.ndarray
    sigma_noise: np.ndarray
    tau_s: np.ndarray


def smooth(
    y: np.ndarray,
    u: np.ndarray,
    omega: np.ndarray,
    inertia: Inertia,
    h: float,
    table: GainTable,
    x0: tuple[float, float, float, float],
    compile_from_cycles: int = COMPILE_FROM_CYCLES,
) -> Smoothed:
    """Forward steady-state Kalman filter and backward RTS pass.

    y: measurements V/k_m per cycle (rad/s); u: alpha_y impulse over the cycle that starts at
    each sample (rad/s, i.e. the change of omega_y the axial firing makes); omega: spin rate per
    cycle (rad/s); h: cycle (s); table: the steady-state gains (``GainTable.build``) over the
    range of omega; x0: prior state at the first sample; compile_from_cycles: from this many
    cycles the passes run compiled by numba (``smoother_kernel_jit``), below it on lists
    (``smoother_kernel``: built by mypyc, or plain Python).
    """
    n = len(y)
    a, b = inertia.a, inertia.b
    idx = table.nearest(omega)
    # the transition of every cycle at once (exp(F h) in closed form, as ``transition``)
    om = np.abs(omega)
    lam = np.maximum(om * math.sqrt(-a * b), 1e-12)
    cos, sin = np.cos(lam * h), np.sin(lam * h)
    inputs = (np.asarray(y, dtype=float), np.asarray(u, dtype=float), cos, a * om * sin / lam,
              b * om * sin / lam, om * om * h, idx, table.k.ravel(), table.c.ravel(),
              np.asarray(x0, dtype=float))
    if n >= compile_from_cycles:
        from . import smoother_kernel_jit

        prior, post, out, innov = np.empty(4 * n), np.empty(4 * n), np.empty(4 * n), np.empty(n)
        smoother_kernel_jit.passes(*inputs, prior, post, out, innov)
    else:
        prior, post, out, innov = [0.0] * (4 * n), [0.0] * (4 * n), [0.0] * (4 * n), [0.0] * n
        smoother_kernel.passes(*(v.tolist() for v in inputs), prior, post, out, innov)
    del prior, post  # the filter's states: only the backward pass needs them
    # the square roots taken on the table's rows, not on every cycle's copy of them; asarray
    # keeps the compiled passes' arrays as they are (the Python passes' lists become arrays)
    return Smoothed(np.asarray(out, dtype=float).reshape(n, 4),
                    np.sqrt(table.p_smooth_diag)[idx], np.asarray(innov, dtype=float),
                    np.sqrt(table.p_noise_diag)[idx], table.tau_s[idx])
