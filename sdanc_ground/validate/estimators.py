"""Validation rows 1-3: the transverse rate estimator against eqs. 28-30 and the gains of Fig. 3.

Row 1 measures the eq. 30 ratio twice: from the analytic transfer function and from a simulated
run (the true plant spinning at 60 rpm, its accelerometer counts fed to the TRE that assumes
50 rpm). Row 2 asks GAIN COMP for the 50 rpm gains in both forms. Row 3 measures the TRE
transient at 50 rpm from an initial error.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from ..params import RPM, ControllerParams
from ..plant import plant_from_scenario
from ..scenario import load_scenario
from ..sdanc.gain_comp import gains_at, two_state_response
from ..sdanc.tre import Tre
from .rows import Row

K1, K2 = 4.69, 3.40
"""The paper's gains at the nominal initial spin rate of 50 rpm."""


def _complex_ratio(t: np.ndarray, est: np.ndarray, true: np.ndarray, lam: float) -> complex:
    """Complex amplitude of ``est`` over that of ``true`` at frequency lam (least squares)."""
    basis = np.column_stack([np.cos(lam * t), np.sin(lam * t), np.ones_like(t)])
    (ca, sa, _), *_ = np.linalg.lstsq(basis, est, rcond=None)
    (cb, sb, _), *_ = np.linalg.lstsq(basis, true, rcond=None)
    # x(t) = c cos + s sin = Re[(c - j s) e^{j lam t}]
    return complex(ca, -sa) / complex(cb, -sb)


def simulated_eq30(params: ControllerParams, assumed_rpm: float = 50.0,
                   actual_rpm: float = 60.0, duration_s: float = 40.0) -> complex:
    """omega_x_hat / omega_x measured from a torque-free plant run and the two-state TRE."""
    sc = load_scenario("torque-free", [f"initial.spin_rpm={actual_rpm}", "initial.nutation_deg=3",
                                       "sensors.acc_misalignment_mrad=0",
                                       f"duration_s={duration_s}"])
    plant = plant_from_scenario(sc)
    inertia = params.inertia
    km = inertia.km(params.acc_radius_m)
    q = params.acc_resolution_mps
    bits = params.acc_counter_bits
    h = params.cycle_s
    tre = Tre(inertia.a, inertia.b, 0.0, max_step_s=h)
    omega = assumed_rpm * RPM
    gains = (K1, K2, 0.0, 0.0)
    period = 1 << bits
    counts = [0, 0]
    last = plant.accelerometer_counts()[0]
    y_prev = 0.0
    tre.reset(0.0)
    ts, est, true = [], [], []
    n = int(round(duration_s / h))
    for _ in range(n):
        plant.advance(h)
        raw = plant.accelerometer_counts()[0]
        for i in (0, 1):
            counts[i] += (raw[i] - last[i] + period // 2) % period - period // 2
        last = raw
        y = 0.5 * (counts[0] - counts[1]) * q / km
        tre.step(h, omega, gains, y_prev, y)
        y_prev = y
        truth = plant.truth()
        ts.append(truth.t)
        est.append(tre.x1)
        true.append(truth.omega[0])
    t = np.array(ts)
    keep = t > 10.0  # past the transient
    lam = actual_rpm * RPM * inertia.nutation_ratio()
    return _complex_ratio(t[keep], np.array(est)[keep], np.array(true)[keep], lam)


def tre_transient(params: ControllerParams, spin_rpm: float = 50.0) -> float:
    """The TRE transient envelope after 2 s, relative to its start (two-state, Omega exact).

    The estimation error of eq. 28 decays as exp(-k1 t / 2) times an oscillation at omega_n.
    The simulated omega_x error from an initial error is fitted to that form; the returned
    number is the envelope at 2 s over the envelope at 0 s.
    """
    from scipy.optimize import curve_fit

    inertia = params.inertia
    omega = spin_rpm * RPM
    lam = omega * inertia.nutation_ratio()
    h = params.cycle_s / 10.0  # fine steps: the claim is about the estimator, not the cycle
    tre = Tre(inertia.a, inertia.b, 0.0, max_step_s=h)
    wt = 0.1
    # the two-state estimator of eq. 22 sees omega_x itself (no bias): y = wt cos(lam t), with
    # the estimate starting from zero, an initial error of wt
    tre.reset(0.0, x1=0.0, x2=0.0)
    y_prev = wt
    ts, errs = [0.0], [-wt]
    for i in range(1, int(4.0 / h) + 1):
        t = i * h
        y = wt * math.cos(lam * t)
        tre.step(h, omega, (K1, K2, 0.0, 0.0), y_prev, y)
        y_prev = y
        ts.append(t)
        errs.append(tre.x1 - y)

    def model(t, sigma, wn, c, s):
        return np.exp(-sigma * t) * (c * np.cos(wn * t) + s * np.sin(wn * t))

    wn0 = math.sqrt(max(inertia.a * omega * (K2 - inertia.b * omega) - K1 * K1 / 4.0, 1e-6))
    (sigma, *_), _ = curve_fit(model, np.array(ts), np.array(errs), p0=(K1 / 2, wn0, -wt, 0.0))
    return math.exp(-2.0 * sigma)


def estimator_rows(params: ControllerParams) -> list[Row]:
    """Rows 1-3 of the validation table."""
    a, b = params.inertia.a, params.inertia.b
    analytic = two_state_response(K1, K2, 50.0 * RPM, 60.0 * RPM, a, b)
    simulated = simulated_eq30(params)
    rows = []
    ok = all(abs(abs(r) - 1.069) <= 0.01 and abs(math.degrees(cmath.phase(r)) + 7.5) <= 0.5
             for r in (analytic, simulated))
    rows.append(Row(
        1, "Eq. 30: k1 = 4.69, k2 = 3.40, Omega = 50 rpm, actual 60 rpm: omega_x_hat = "
           "1.069 at -7.5 deg times omega_x", "1.069 at -7.5 deg (+-0.01, +-0.5 deg)",
        f"analytic {abs(analytic):.4f} at {math.degrees(cmath.phase(analytic)):.2f} deg; "
        f"simulated {abs(simulated):.4f} at {math.degrees(cmath.phase(simulated)):.2f} deg", ok))
    forms = {form: gains_at(params, 50.0 * RPM, form=form) for form in ("onboard", "riccati")}
    ok = all(abs(k[0] / K1 - 1) <= 0.02 and abs(k[1] / K2 - 1) <= 0.02 for k in forms.values())
    rows.append(Row(
        2, "GAIN COMP at 50 rpm gives k1 = 4.69 and k2 = 3.40", "4.69, 3.40 (+-2%)",
        "; ".join(f"{form}: k1 = {k[0]:.3f}, k2 = {k[1]:.3f}" for form, k in forms.items()), ok))
    transient = tre_transient(params)
    rows.append(Row(
        3, "The TRE transient is below 1% within 2 s at 50 rpm", "< 1% after 2 s",
        f"transient envelope at 2 s: {transient * 100:.2f}% of its start (fitted to eq. 28)",
        transient < 0.01))
    return rows
