"""An independent reference model for the plant tests: numpy vectors, scipy DOP853.

Written straight from the paper (eq. 1 for the accelerometers, eqs. 41-44 for the sink), not from
the plant's reduced forms, so the tests compare two implementations.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

RTOL = 1e-12
ATOL = 1e-13


def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product, scalar first."""
    pw, pv = p[0], p[1:]
    qw, qv = q[0], q[1:]
    return np.concatenate([[pw * qw - pv @ qv], pw * qv + qw * pv + np.cross(pv, qv)])


def rot(q: np.ndarray) -> np.ndarray:
    """Body -> inertial rotation matrix of a unit quaternion (scalar first)."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class Reference:
    """State y = [omega(3), q(4), V1, V2, int R(q) M dt (3)].

    inertia: (Ix, Iy, Iz); lam: W/rad^2; acc_r: accelerometer positions from the cm (2 x 3);
    acc_c: sensing axis.
    """

    def __init__(self, inertia, lam=0.0, acc_r=((0, 1, 0), (0, -1, 0)), acc_c=(0, 0, 1)):
        self.I = np.array(inertia, dtype=float)
        self.lam = float(lam)
        self.r = np.array(acc_r, dtype=float)
        self.c = np.array(acc_c, dtype=float)

    def omega_dot(self, w: np.ndarray, torque: np.ndarray) -> np.ndarray:
        ix, iy, iz = self.I
        wx, wy, wz = w
        wd = np.array([
            (iy - iz) / ix * wy * wz + torque[0] / ix,
            (iz - ix) / iy * wz * wx + torque[1] / iy,
            (ix - iy) / iz * wx * wy + torque[2] / iz,
        ])
        if self.lam and (wx != 0.0 or wy != 0.0):
            theta = math.atan2(math.hypot(ix * wx, iy * wy), iz * wz)
            tdot = -self.lam * theta**2  # eq. 44
            den = (ix - ix**2 / iz) * wx**2 + (iy - iy**2 / iz) * wy**2
            wd[0] += tdot * wx / den  # eq. 41
            wd[1] += tdot * wy / den  # eq. 42
            wd[2] -= tdot * (ix**2 * wx**2 + iy**2 * wy**2) / (  # eq. 43
                wz * iz * ((ix * iz - ix**2) * wx**2 + (iy * iz - iy**2) * wy**2)
            )
        return wd

    def rhs(self, torque, a0):
        torque = np.asarray(torque, dtype=float)
        a0 = np.asarray(a0, dtype=float)

        def f(t, y):
            w, q = y[:3], y[3:7]
            wd = self.omega_dot(w, torque)
            qd = 0.5 * quat_mul(q, np.concatenate([[0.0], w]))
            vd = []
            for r in self.r:
                a = np.cross(wd, r) + np.cross(w, np.cross(w, r)) + a0  # eq. 1
                vd.append(self.c @ a)
            hd = rot(q) @ torque
            return np.concatenate([wd, qd, vd, hd])

        return f

    def run(self, y0, t0, t1, torque=(0, 0, 0), a0=(0, 0, 0), t_eval=None, dense=False):
        sol = solve_ivp(self.rhs(torque, a0), (t0, t1), np.asarray(y0, dtype=float),
                        method="DOP853", rtol=RTOL, atol=ATOL, t_eval=t_eval,
                        dense_output=dense)
        assert sol.success, sol.message
        return sol


def initial_y(omega, q) -> np.ndarray:
    return np.concatenate([omega, q, [0.0, 0.0], [0.0, 0.0, 0.0]])
