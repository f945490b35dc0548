"""GAIN COMP: the TRE gains k(Omega) (eqs. 19-21) and the eq. 28-30 steady-state response.

Steady state (eq. 21)
---------------------
Eq. 21 is the steady-state Kalman-Bucy equation with measurement weight 1 and process-noise
weight W = Q^-1. With ``F`` of eq. 14 and ``H = [1 0 1 0]``,
``scipy.linalg.solve_continuous_are(F.T, H.T, W, [[1]])`` gives P and ``k = P H^T``.

Q(Omega) from the paper's reasoning
-----------------------------------
"Each component of the modelling error mu carries the same weight as the observation error":
q_i mu_i^2 ~ (y - H x)^2, so ``w_i = 1/q_i ~ (mu_i / dy)^2`` with ``dy = resolution / k_m`` the
quantization step of y = V/k_m (the observation error is quantization-limited). The mu_i, at the
nominal operating points of Table 1 (nutation 0.05 deg per rpm, so omega_t = tan(theta) Iz Omega /
It, floored at the 2 mrad/s rate floor the NCL holds the transverse rate to):

* mu1 (error in d(omega_x)/dt = A Omega omega_y): 3% inertia error (dA, RSS of the three moments
  through A = (Iy - Iz)/Ix) and a 10 mrad/s spin error, both acting on omega_t:
  ``mu1 = omega_t * hypot(dA Omega, A dOmega)``.
* mu2 (error in d(omega_y)/dt = B Omega omega_x + alpha_y): the same with B, plus a 5% thrust
  variation at a 40% duty cycle, ``0.05 * 0.4 * alpha_y``. (Energy dissipation of a few W adds
  far less than these at the nominal points and is left out.)
* mu3 (error in d(x3)/dt = Omega^2 x4): the spin error times the 12 mrad misalignment,
  ``2 Omega dOmega m r_y / k_m``; with a single accelerometer the residual of the subtracted
  axial-thrust acceleration (5% of it at 40% duty, over k_m) is added in quadrature.
* mu4 = 1e-6 (the paper's value, used as w4 directly).

These give the shape of W(Omega). The nominal operating point is Table 1 (0.05 deg of nutation
per rpm) but never less nutation than the 30 mrad the NCL deliberately keeps before the sun sensor
is enabled (binding below ~34 rpm), and never less transverse rate than the 2 mrad/s rate floor.
The absolute scale of the "same weight" rule depends on the time scale used to compare a rate
error with a measurement error, which the paper does not state, so two constants are calibrated
once on the reference configuration: ``C_TRANSVERSE`` scales w1 and w2 together (they come from
the same error sources, and the reasoning makes them nearly equal) and ``C_BIAS`` scales w3,
chosen so that 50 rpm gives the paper's k1 = 4.69 and k2 = 3.40. The result at 50 rpm is
W = [16.97, 16.45, 0.842, 1e-6] (NOTES.md's [21.4, 12.2, 1.95, 1e-6] is another member of the
same one-parameter family; ours has w1 ~ w2 as the reasoning wants). The raw reasoning alone
would give w1 ~ 2150 and w3 ~ 0.39 at 50 rpm: the calibration multiplies the transverse weights
by 0.0079 and the bias weight by 2.13.

The onboard form
----------------
The paper flies simple functions of Omega and time (its Fig. 3). Here k1, k2, k3 are quadratics
in Omega (rad/s), one below and one above the knee of the operating-point curve (34.4 rpm),
fitted with relative weighting to the Riccati gains on 1-90 rpm (one set for two
accelerometers, one for a single accelerometer; within 6% of the Riccati gains on 1-70 rpm,
within 0.4% at 50 rpm); k4 is its steady value sqrt(w4) = 1e-3 (the ARE gives exactly this at
every Omega) plus the exponential term that speeds up the misalignment estimate at the start and
then decays:

    k4(Omega, t) = k4_ss + k4_boost * k3(Omega)^2 / (4 Omega^2) * exp(-t / k4_tau_s)

k3^2 / (4 Omega^2) is the k4 that critically damps the x3-x4 pair (s^2 + k3 s + Omega^2 k4), so
the boosted pair stays well damped at every spin rate; with k4_boost = 0.5 the misalignment mode
at 50 rpm is at 0.21 /s instead of 0.03 /s. The fitted coefficients and the Riccati table are
rounded to 6 and 10 significant digits, as a flight table would be, which also makes the hot loop
independent of the last bits LAPACK returns on a given machine.

The "riccati" form tabulates the ARE on the same grid (0.5 rpm steps) and interpolates linearly;
it is the pure steady state (no time term). Omega is clamped to the grid, 0.5-90 rpm.

Everything here that calls numpy/scipy runs once per parameter set (cached); the per-cycle call
``GainSchedule.gains`` is scalar Python.

Constants, not tunables: the Q-weighting assumptions are the paper's own list of modelling errors
and the calibration (C_TRANSVERSE, C_BIAS) is solved against them and the paper's k1, k2, so
they move together or not at all; the grid and the polynomial degree are the flight table's
format. The one design choice, ``k4_boost``, is a field of ``SdancTunables``.
"""

from __future__ import annotations

import cmath
import math
from functools import lru_cache

from ..params import DEG, RPM, ControllerParams, Inertia
from .tre import Gains
from .tunables import SdancTunables

Quadratic = tuple[float, float, float]
"""c0 + c1 Omega + c2 Omega^2 (Omega in rad/s): one gain's onboard function on one side."""
Piece = tuple[Quadratic, Quadratic, Quadratic]
"""k1, k2, k3 on one side of the knee."""
OnboardFit = tuple[float, Piece, Piece, float]
"""(knee Omega (rad/s), the low piece, the high piece, k4_ss): ``onboard_fit``."""

# --- assumptions of the Q weighting (the paper's list) --------------------------------------------
INERTIA_ERROR = 0.03
"""Fractional error of each moment of inertia."""
SPIN_ERROR = 0.010
"""Spin-rate estimation error, rad/s."""
THRUST_VARIATION = 0.05
"""Fractional thrust-level variation."""
DUTY_CYCLE = 0.40
"""Axial thruster duty cycle at which the thrust variation acts."""
NUTATION_PER_RPM_DEG = 0.05
"""Table 1: nominal nutation angle, deg per rpm of spin."""
W4 = 1.0e-6
"""The paper's mu4 weight."""

# --- calibration (reference configuration, 50 rpm -> k1 = 4.69, k2 = 3.40) --------------------
C_TRANSVERSE = 0.00788295
C_BIAS = 2.13363
REFERENCE_K1 = 4.69
REFERENCE_K2 = 3.40
REFERENCE_RPM = 50.0

GRID_MIN_RPM = 0.5
GRID_MAX_RPM = 90.0
GRID_STEP_RPM = 0.5
FIT_DEGREE = 2
FIT_MIN_RPM = 1.0


def nominal_transverse_rate(params: ControllerParams, omega: float) -> float:
    """omega_t at the nominal operating point for spin ``omega`` (rad/s), rad/s.

    The nutation of Table 1 (0.05 deg per rpm), but not less than the pre-sun deadband that the
    NCL deliberately keeps (30 mrad, binding below ~34 rpm), and a transverse rate not less than
    the rate floor (2 mrad/s) below which the NCL does not fire.
    """
    it = params.inertia
    theta = NUTATION_PER_RPM_DEG * abs(omega) / RPM * DEG
    theta = max(theta, params.deadband_before_sun_rad)
    return max(math.tan(theta) * it.iz * abs(omega) / it.transverse, params.rate_floor)


def _inertia_errors(it: Inertia) -> tuple[float, float]:
    e = INERTIA_ERROR
    da = e * math.sqrt(it.iy**2 + it.iz**2 + (it.a * it.ix) ** 2) / it.ix
    db = e * math.sqrt(it.iz**2 + it.ix**2 + (it.b * it.iy) ** 2) / it.iy
    return da, db


def model_errors(params: ControllerParams, omega: float, single: bool = False):
    """(mu1, mu2, mu3) of the Q weighting at spin ``omega``: rad/s^2, rad/s^2, rad/s."""
    it = params.inertia
    km = it.km(params.acc_radius_m)
    w = nominal_transverse_rate(params, omega)
    om = abs(omega)
    da, db = _inertia_errors(it)
    alpha_y = params.axial_torque_nm / it.iy
    mu1 = w * math.hypot(da * om, it.a * SPIN_ERROR)
    mu2 = math.sqrt((db * om * w) ** 2 + (abs(it.b) * SPIN_ERROR * w) ** 2
                    + (THRUST_VARIATION * DUTY_CYCLE * alpha_y) ** 2)
    mu3 = 2.0 * om * SPIN_ERROR * abs(params.misalignment_rad) * params.acc_radius_m / km
    if single:
        a0 = axial_acceleration(params)
        mu3 = math.hypot(mu3, THRUST_VARIATION * DUTY_CYCLE * a0 / km)
    return mu1, mu2, mu3


def axial_acceleration(params: ControllerParams) -> float:
    """Nominal centre-of-mass acceleration of one axial thruster, m/s^2 (magnitude)."""
    return params.axial_torque_nm / params.axial_lever_arm_m / params.mass_kg


def process_weights(params: ControllerParams, omega: float, single: bool = False,
                    c_transverse: float = C_TRANSVERSE, c_bias: float = C_BIAS):
    """W = Q^-1 = (w1, w2, w3, w4) at spin ``omega`` (rad/s)."""
    km = params.inertia.km(params.acc_radius_m)
    dy = params.acc_resolution_mps / km
    mu1, mu2, mu3 = model_errors(params, omega, single)
    return (c_transverse * (mu1 / dy) ** 2, c_transverse * (mu2 / dy) ** 2,
            c_bias * (mu3 / dy) ** 2, W4)


def riccati_gains_w(inertia: Inertia, omega: float, w) -> tuple[float, float, float, float]:
    """Steady-state k = P H^T of eq. 21 for weights ``w`` (numpy/scipy: not for the hot loop)."""
    import numpy as np
    from scipy.linalg import solve_continuous_are

    a, b = inertia.a, inertia.b
    f = np.array([[0.0, a * omega, 0.0, 0.0], [b * omega, 0.0, 0.0, 0.0],
                  [0.0, 0.0, 0.0, omega * omega], [0.0, 0.0, 0.0, 0.0]])
    h = np.array([[1.0, 0.0, 1.0, 0.0]])
    p = solve_continuous_are(f.T, h.T, np.diag(np.asarray(w, dtype=float)), np.array([[1.0]]))
    k = p @ h.T
    return float(k[0, 0]), float(k[1, 0]), float(k[2, 0]), float(k[3, 0])


def riccati_gains(params: ControllerParams, omega: float, single: bool = False):
    """Steady-state Riccati gains (k1, k2, k3, k4) at spin ``omega`` (rad/s), computed directly."""
    return riccati_gains_w(params.inertia, omega, process_weights(params, omega, single))


def calibrate(params: ControllerParams | None = None) -> tuple[float, float]:
    """Solve for (C_TRANSVERSE, C_BIAS) so that 50 rpm gives k1 = 4.69, k2 = 3.40 (offline)."""
    from scipy.optimize import fsolve

    params = params or ControllerParams()
    om = REFERENCE_RPM * RPM

    def residual(logc):
        w = process_weights(params, om, False, math.exp(logc[0]), math.exp(logc[1]))
        k = riccati_gains_w(params.inertia, om, w)
        return [k[0] - REFERENCE_K1, k[1] - REFERENCE_K2]

    sol = fsolve(residual, [math.log(C_TRANSVERSE), math.log(C_BIAS)])
    return math.exp(sol[0]), math.exp(sol[1])


def _round(x: float, digits: int) -> float:
    return float(f"{x:.{digits}g}")


def _grid(step_rpm: float) -> list[float]:
    n = round((GRID_MAX_RPM - GRID_MIN_RPM) / step_rpm)
    return [(GRID_MIN_RPM + i * step_rpm) * RPM for i in range(n + 1)]


def _table_key(p: ControllerParams) -> tuple:
    """The parameters the gains depend on (the cache key)."""
    return (p.inertia, p.acc_radius_m, p.acc_resolution_mps, p.misalignment_rad,
            p.axial_torque_nm, p.axial_lever_arm_m, p.mass_kg, p.rate_floor,
            p.deadband_before_sun_rad)


def _params_of(key: tuple) -> ControllerParams:
    inertia, radius, res, mis, torque, lever, mass, floor, db = key
    return ControllerParams(inertia=inertia, acc_radius_m=radius, acc_resolution_mps=res,
                            misalignment_rad=mis, axial_torque_nm=torque, axial_lever_arm_m=lever,
                            mass_kg=mass, rate_floor=floor, deadband_before_sun_rad=db)


@lru_cache(maxsize=32)
def riccati_table(key: tuple, single: bool) -> tuple[Gains, ...]:
    """Riccati gains on the 0.5 rpm grid, rounded to 10 significant digits (cached)."""
    p = _params_of(key)
    rows: list[Gains] = []
    for om in _grid(GRID_STEP_RPM):
        k1, k2, k3, k4 = riccati_gains(p, om, single)
        rows.append((_round(k1, 10), _round(k2, 10), _round(k3, 10), _round(k4, 10)))
    return tuple(rows)


def knee_omega(params: ControllerParams) -> float:
    """Spin (rad/s) where Table 1's nutation equals the pre-sun deadband (34.4 rpm for 30 mrad)."""
    return params.deadband_before_sun_rad / (NUTATION_PER_RPM_DEG * DEG) * RPM


@lru_cache(maxsize=32)
def onboard_fit(key: tuple, single: bool) -> OnboardFit:
    """The onboard functions: (knee, low-spin coefficients, high-spin coefficients, k4_ss).

    k1, k2, k3 are quadratics in Omega (rad/s), one below and one above the knee of the
    operating-point curve (``knee_omega``), fitted on the grid (1 .. 90 rpm; each piece on its
    side plus 2 rpm of overlap) with weights 1/k (relative error), rounded to 6
    significant digits. k4_ss is the steady k4 (sqrt(w4) at every Omega).
    """
    import numpy as np

    p = _params_of(key)
    knee = knee_omega(p)
    grid = _grid(1.0)
    rows = [riccati_gains(p, om, single) for om in grid]
    g = np.asarray(grid)
    pieces: list[Piece] = []
    # the low piece from 1 rpm up: the spin-down ends there, and the flat tail of the gains
    # below it would cost the quadratic its accuracy where it flies (within 6% from 1 rpm on)
    for sel in ((g >= FIT_MIN_RPM * RPM) & (g <= knee + 2.0 * RPM), g >= knee - 2.0 * RPM):
        coeffs: list[Quadratic] = []
        for i in range(3):
            k = np.asarray([row[i] for row in rows])[sel]
            c0, c1, c2 = np.polynomial.polynomial.polyfit(g[sel], k, FIT_DEGREE, w=1.0 / k)
            coeffs.append((_round(float(c0), 6), _round(float(c1), 6), _round(float(c2), 6)))
        pieces.append((coeffs[0], coeffs[1], coeffs[2]))
    k4 = _round(float(np.median([row[3] for row in rows])), 6)
    return knee, pieces[0], pieces[1], k4


class GainSchedule:
    """k(Omega, t) in the configured form. Build once; ``gains`` is the per-cycle scalar call.

    The single-accelerometer set is computed the first time it is asked for (a one-off ~50 ms).
    tunables: ``k4_boost``. The tables are typed (``Gains``, ``OnboardFit``) so that the compiled
    build reads them as native tuples.
    """

    __slots__ = ("form", "_key", "_tables", "_fits", "_om0", "_dom", "_omin", "_omax", "_tau",
                 "_boost")

    def __init__(self, params: ControllerParams, form: str | None = None,
                 tunables: SdancTunables | None = None):
        self.form = form or params.gain_form
        if self.form not in ("onboard", "riccati"):
            raise ValueError(f"gain_form must be 'onboard' or 'riccati', not {self.form!r}")
        self._key = _table_key(params)
        # one of the two lists is used (by form); index 1 is the single-accelerometer set
        self._tables: list[tuple[Gains, ...] | None] = [None, None]
        self._fits: list[OnboardFit | None] = [None, None]
        self._om0 = GRID_MIN_RPM * RPM
        self._dom = GRID_STEP_RPM * RPM
        self._omin = GRID_MIN_RPM * RPM
        self._omax = GRID_MAX_RPM * RPM
        self._tau: float = params.k4_tau_s
        self._boost: float = (tunables or SdancTunables()).k4_boost
        if self.form == "riccati":
            self._table(0)
        else:
            self._fit(0)

    def _table(self, s: int) -> tuple[Gains, ...]:
        table = self._tables[s]
        if table is None:
            table = self._tables[s] = riccati_table(self._key, bool(s))
        return table

    def _fit(self, s: int) -> OnboardFit:
        fit = self._fits[s]
        if fit is None:
            fit = self._fits[s] = onboard_fit(self._key, bool(s))
        return fit

    def gains(self, omega: float, t: float, single: bool = False) -> Gains:
        """(k1, k2, k3, k4) at spin estimate ``omega`` (rad/s) and time ``t`` (s) since start."""
        om = abs(omega)
        if om < self._omin:
            om = self._omin
        elif om > self._omax:
            om = self._omax
        s = 1 if single else 0
        if self.form == "riccati":
            data = self._table(s)
            u = (om - self._om0) / self._dom
            i = int(u)
            if i >= len(data) - 1:
                i = len(data) - 2
            f = u - i
            r0 = data[i]
            r1 = data[i + 1]
            g = 1.0 - f
            return (g * r0[0] + f * r1[0], g * r0[1] + f * r1[1],
                    g * r0[2] + f * r1[2], g * r0[3] + f * r1[3])
        knee, lo, hi, k4ss = self._fit(s)
        c1, c2, c3 = lo if om < knee else hi
        k1 = c1[0] + om * (c1[1] + om * c1[2])
        k2 = c2[0] + om * (c2[1] + om * c2[2])
        k3 = c3[0] + om * (c3[1] + om * c3[2])
        k4 = k4ss + self._boost * k3 * k3 / (4.0 * om * om) * math.exp(-t / self._tau)
        return k1, k2, k3, k4


def gains_at(params: ControllerParams, omega: float, t: float = math.inf,
             form: str | None = None, single: bool = False):
    """(k1, k2, k3, k4) at spin ``omega`` (rad/s), time ``t`` (s; inf = steady) in ``form``."""
    return GainSchedule(params, form).gains(omega, t, single)


def two_state_response(k1: float, k2: float, omega_assumed: float, omega_z: float,
                       a: float, b: float) -> complex:
    """Eqs. 28-30: complex steady-state ratio omega_x_hat / omega_x of the eq. 22 estimator.

    H(s) = (k1 s + A Omega k2) / (s^2 + k1 s + A Omega (k2 - B Omega)) at the true nutation
    frequency s = j omega_z sqrt(-A B). ``abs()`` is the amplitude ratio, ``cmath.phase()`` the
    phase (rad). Exactly 1 when omega_assumed == omega_z.
    """
    s = 1j * omega_z * math.sqrt(-a * b)
    aw = a * omega_assumed
    return (k1 * s + aw * k2) / (s * s + k1 * s + aw * (k2 - b * omega_assumed))


def two_state_ratio(k1: float, k2: float, omega_assumed: float, omega_z: float,
                    a: float, b: float) -> tuple[float, float]:
    """(amplitude ratio, phase in deg) of ``two_state_response``."""
    h = two_state_response(k1, k2, omega_assumed, omega_z, a, b)
    return abs(h), math.degrees(cmath.phase(h))
