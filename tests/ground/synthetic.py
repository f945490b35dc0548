"""Synthetic torque-free nutation of a symmetric body and its quantized accelerometer output."""

import math

import numpy as np

from sdanc_ground.params import Inertia


def nutating_pass(inertia: Inertia, spin0: float, alpha: float, wt: float, n: int, h: float,
                  misalignment: float = 0.012, radius: float = 1.0, quantum: float = 0.002):
    """t, spin, omega_x, omega_y and the TRE measurement y = floor(V/q) q / k_m."""
    t = np.arange(n) * h
    spin = spin0 + alpha * t
    lam = spin * inertia.nutation_ratio()
    phase = np.concatenate(([0.0], np.cumsum(lam[:-1]) * h))
    wx = wt * np.cos(phase)
    wy = -wt * np.sin(phase) * math.sqrt(-inertia.b / inertia.a)
    km = inertia.km(radius)
    drift = np.concatenate(([0.0], np.cumsum(-misalignment * spin[:-1] ** 2 * radius) * h))
    v = km * (wx - wx[0]) + drift
    y = np.floor(v / quantum) * quantum / km
    return t, spin, wx, wy, y
