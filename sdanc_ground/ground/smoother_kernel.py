"""The smoother's two per-cycle passes: one source, run three ways.

``passes`` only indexes flat sequences and assigns into flat outputs, so it runs on Python lists
(the fastest form outside numba: a numpy scalar access costs more than the arithmetic), and the
same file is compiled twice over: by mypyc at install time (setup.py; this module is then an
extension module built from this file, 2-3x the plain Python's speed on the lists), and by numba
from the source file (``smoother_kernel_jit``, on numpy arrays: 14 ns a cycle, but loading numba
and its cached code costs 0.6 s a process and 95 MB). Every form performs the same IEEE
operations in the same order: their results are equal bit for bit (tests/ground/test_smoother.py,
tests/sdanc/test_compiled.py). ``smoother.COMPILE_FROM_CYCLES`` makes the choice.
"""

from __future__ import annotations


def passes(ys: list[float], us: list[float], p11: list[float], p12: list[float],
           p21: list[float], p34: list[float], idx: list[int], ks: list[float],
           cs: list[float], x0: list[float], prior: list[float], post: list[float],
           out: list[float], innov: list[float]) -> None:
    """Forward steady-state Kalman filter, then backward RTS pass, over n cycles.

    Inputs (flat, length n unless stated): ys measurements (rad/s); us alpha_y impulse over the
    cycle from each sample (rad/s); p11, p12, p21, p34 the transition entries of each cycle
    (p22 = p11); idx each cycle's gain-table row; ks the filter gains, 4 per row; cs the smoother
    gains, 16 per row (row-major 4 x 4); x0 the prior state (4).
    Outputs (flat, 4 per cycle, written in place): prior and post the filter's predicted and
    updated states, out the smoothed states; innov (n) the innovations.
    """
    n = len(ys)
    x1, x2, x3, x4 = x0[0], x0[1], x0[2], x0[3]
    for i in range(n):
        if i:
            j = i - 1
            x1, x2, x3 = (p11[j] * x1 + p12[j] * x2, p21[j] * x1 + p11[j] * x2 + us[j],
                          x3 + p34[j] * x4)
        o = 4 * i
        prior[o], prior[o + 1], prior[o + 2], prior[o + 3] = x1, x2, x3, x4
        nu = ys[i] - x1 - x3
        r = 4 * idx[i]
        x1 += ks[r] * nu
        x2 += ks[r + 1] * nu
        x3 += ks[r + 2] * nu
        x4 += ks[r + 3] * nu
        post[o], post[o + 1], post[o + 2], post[o + 3] = x1, x2, x3, x4
        innov[i] = nu
    if n == 0:
        return
    s1, s2, s3, s4 = x1, x2, x3, x4
    o = 4 * (n - 1)
    out[o], out[o + 1], out[o + 2], out[o + 3] = s1, s2, s3, s4
    for i in range(n - 2, -1, -1):
        r = 16 * idx[i]
        o = 4 * i
        d1, d2 = s1 - prior[o + 4], s2 - prior[o + 5]
        d3, d4 = s3 - prior[o + 6], s4 - prior[o + 7]
        s1 = post[o] + cs[r] * d1 + cs[r + 1] * d2 + cs[r + 2] * d3 + cs[r + 3] * d4
        s2 = post[o + 1] + cs[r + 4] * d1 + cs[r + 5] * d2 + cs[r + 6] * d3 + cs[r + 7] * d4
        s3 = post[o + 2] + cs[r + 8] * d1 + cs[r + 9] * d2 + cs[r + 10] * d3 + cs[r + 11] * d4
        s4 = post[o + 3] + cs[r + 12] * d1 + cs[r + 13] * d2 + cs[r + 14] * d3 + cs[r + 15] * d4
        out[o], out[o + 1], out[o + 2], out[o + 3] = s1, s2, s3, s4

