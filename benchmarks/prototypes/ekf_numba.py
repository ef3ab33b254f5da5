"""Prototype (second pass): the FastSLAM 1.0 landmark EKF update as one numba kernel.

Not used by the library and numba is not a project dependency (``pip install numba`` to run
it). It answers three questions for issue 13 (``python
benchmarks/prototypes/ekf_numba.py``): what a cold compile with ``cache=True`` costs, whether
the kernel reproduces :func:`hybridslam.landmarks.ekf_update` bit for bit, and how fast it is
at M = 100 against the numpy version. The kernel follows ``ekf_update`` operation by operation
(same association of every sum and product) so that any difference comes from the elementary
functions (``sqrt``, ``arctan2``, ``cos``, ``sin``, ``log``) or from numpy's matmul (OpenBLAS
uses fused multiply-adds), not from reordered arithmetic. ``ekf_update_split`` keeps numpy's
arctan2, log and the ``G R G^T`` matmul and is bit-identical to the library.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from hybridslam.models.observation import inverse_observation_jacobian

TWO_PI = 2.0 * np.pi
INV_TWO_PI = 1.0 / TWO_PI
LOG_2PI = float(np.log(2.0 * np.pi))


@numba.njit(cache=True)
def _wrap(a):
    out = a - TWO_PI * math.floor((a + np.pi) * INV_TWO_PI)
    if out < -np.pi:
        out += TWO_PI
    if out >= np.pi:
        out = -np.pi
    return out


@numba.njit(cache=True)
def ekf_update_kernel(poses, z, mu, S, known, R, loglik, mu_new, S_new, ext, ext_atan,
                      ext_log, out_dx, out_dy, out_det):
    """In place: loglik (M,), mu_new (M, J, 2), S_new (M, J, 2, 2); see landmarks.ekf_update."""
    m_count, j_count = known.shape
    for m in range(m_count):
        x0, x1, x2 = poses[m, 0], poses[m, 1], poses[m, 2]
        acc = 0.0
        for j in range(j_count):
            rng, brg = z[j, 0], z[j, 1]
            phi = x2 + brg
            c, s = math.cos(phi), math.sin(phi)
            if known[m, j]:
                m0, m1 = mu[m, j, 0], mu[m, j, 1]
                s00, s01, s11 = S[m, j, 0, 0], S[m, j, 0, 1], S[m, j, 1, 1]
            else:
                m0, m1 = x0 + rng * c, x1 + rng * s
                # G R G^T with G = [[c, -r s], [s, r c]], as (G @ R) @ G^T in numpy
                g00, g01, g10, g11 = c, -rng * s, s, rng * c
                a00 = g00 * R[0, 0] + g01 * R[1, 0]
                a01 = g00 * R[0, 1] + g01 * R[1, 1]
                a10 = g10 * R[0, 0] + g11 * R[1, 0]
                a11 = g10 * R[0, 1] + g11 * R[1, 1]
                s00 = a00 * g00 + a01 * g01
                s01 = a00 * g10 + a01 * g11
                s11 = a10 * g10 + a11 * g11
                mu_new[m, j, 0], mu_new[m, j, 1] = m0, m1
                S_new[m, j, 0, 0], S_new[m, j, 0, 1] = s00, s01
                S_new[m, j, 1, 0], S_new[m, j, 1, 1] = a10 * g00 + a11 * g01, s11
                continue
            dx, dy = m0 - x0, m1 - x1
            q = dx * dx + dy * dy
            r = math.sqrt(q)
            h00, h01, h10, h11 = dx / r, dy / r, -dy / q, dx / q
            p00 = h00 * s00 + h01 * s01
            p01 = h00 * s01 + h01 * s11
            p10 = h10 * s00 + h11 * s01
            p11 = h10 * s01 + h11 * s11
            a = p00 * h00 + p01 * h01 + R[0, 0]
            b = p00 * h10 + p01 * h11 + R[0, 1]
            cc = p10 * h10 + p11 * h11 + R[1, 1]
            nu0 = rng - r
            det = a * cc - b * b
            if ext == 1:  # first pass: hand dx, dy, det to numpy's arctan2 and log
                out_dx[m, j], out_dy[m, j], out_det[m, j] = dx, dy, det
                continue
            at = ext_atan[m, j] if ext == 2 else math.atan2(dy, dx)
            lg = ext_log[m, j] if ext == 2 else math.log(det)
            nu1 = _wrap(brg - (at - x2))
            maha = (cc * nu0 * nu0 - 2.0 * b * nu0 * nu1 + a * nu1 * nu1) / det
            acc += -0.5 * (maha + lg) - LOG_2PI
            i00, i01, i11 = cc / det, -b / det, a / det
            k00 = p00 * i00 + p10 * i01
            k01 = p00 * i01 + p10 * i11
            k10 = p01 * i00 + p11 * i01
            k11 = p01 * i01 + p11 * i11
            mu_new[m, j, 0] = m0 + k00 * nu0 + k01 * nu1
            mu_new[m, j, 1] = m1 + k10 * nu0 + k11 * nu1
            S_new[m, j, 0, 0] = s00 - (k00 * p00 + k01 * p10)
            S_new[m, j, 0, 1] = S_new[m, j, 1, 0] = S[m, j, 0, 1] - (k00 * p01 + k01 * p11)
            S_new[m, j, 1, 1] = s11 - (k10 * p01 + k11 * p11)
        loglik[m] = acc


def ekf_update_numba(poses, z, mu, S, known, R):
    """All arithmetic in the kernel, numba's (libm's) arctan2 and log."""
    m, j = known.shape
    loglik, mu_new, S_new = np.empty(m), np.empty((m, j, 2)), np.empty((m, j, 2, 2))
    e = np.empty((0, 0))
    ekf_update_kernel(poses, z, mu, S, known, R, loglik, mu_new, S_new, 0, e, e, e, e, e)
    return loglik, mu_new, S_new


def ekf_update_split(poses, z, mu, S, known, R):
    """Two kernel passes around numpy's own arctan2 and log (numpy's SIMD loops), so that every
    elementary function is numpy's: the candidate for a bit-identical compiled update."""
    m, j = known.shape
    loglik, mu_new, S_new = np.empty(m), np.empty((m, j, 2)), np.empty((m, j, 2, 2))
    dx, dy, det = np.ones((m, j)), np.ones((m, j)), np.ones((m, j))
    e = np.empty((0, 0))
    ekf_update_kernel(poses, z, mu, S, known, R, loglik, mu_new, S_new, 1, e, e, dx, dy, det)
    at, lg = np.arctan2(dy, dx), np.log(det)
    ekf_update_kernel(poses, z, mu, S, known, R, loglik, mu_new, S_new, 2, at, lg, e, e, e)
    # new landmarks: numpy's matmul (OpenBLAS, fused multiply-adds) for G R G^T, as the library
    new = ~known
    if new.any():
        G = inverse_observation_jacobian(poses[:, None, :], z)
        S_new[new] = (G @ R @ np.swapaxes(G, -1, -2))[new]
    return loglik, mu_new, S_new


def _case(rng, m, j, frac_known=0.8):
    poses = np.column_stack([rng.normal(0, 50, m), rng.normal(0, 50, m), rng.uniform(-4, 4, m)])
    mu = poses[:, None, :2] + rng.normal(0, 15, (m, j, 2))
    A = rng.normal(0, 0.3, (m, j, 2, 2))
    S = A @ np.swapaxes(A, -1, -2) + 0.01 * np.eye(2)
    z = np.column_stack([rng.uniform(1, 30, j), rng.uniform(-np.pi, np.pi, j)])
    known = rng.random((m, j)) < frac_known
    R = np.array([[0.01, 0.0], [0.0, (np.pi / 180) ** 2]])
    return poses, z, mu, S, known, R


def main():
    import time

    from hybridslam.landmarks import ekf_update

    t0 = time.perf_counter()
    ekf_update_numba(*_case(np.random.default_rng(0), 2, 1))
    print(f"first call (compile, or load from the cache): {time.perf_counter() - t0:.2f} s")
    for fn in (ekf_update_numba, ekf_update_split):
        rng = np.random.default_rng(1)
        n_cases, n_diff, n_vals, worst = 200, 0, 0, 0.0
        for _ in range(n_cases):
            args = _case(rng, 100, int(rng.integers(1, 6)))
            for a, b in zip(ekf_update(*args), fn(*args), strict=True):
                n_vals += a.size
                diff = a != b
                n_diff += int(diff.sum())
                if diff.any():
                    sp = np.spacing(np.maximum(np.abs(a[diff]), np.abs(b[diff])))
                    worst = max(worst, float(np.max(np.abs(a[diff] - b[diff]) / sp)))
        print(f"{fn.__name__}: bit-identical values {n_vals - n_diff} of {n_vals} "
              f"({n_diff} differ, worst {worst:.0f} ulp) over {n_cases} random epochs, M = 100")
    # which elementary functions differ between numpy and numba on this machine
    x = np.random.default_rng(2).uniform(-10, 10, 100_000)
    y = np.random.default_rng(3).uniform(-10, 10, 100_000)

    @numba.njit
    def elem(x, y, out):
        for i in range(x.size):
            out[0, i] = math.sin(x[i])
            out[1, i] = math.cos(x[i])
            out[2, i] = math.atan2(y[i], x[i])
            out[3, i] = math.log(abs(x[i]))
            out[4, i] = math.sqrt(abs(x[i]))
            out[5, i] = math.exp(x[i])

    out = np.empty((6, x.size))
    elem(x, y, out)
    ref = [np.sin(x), np.cos(x), np.arctan2(y, x), np.log(np.abs(x)), np.sqrt(np.abs(x)),
           np.exp(x)]
    for name, a, b in zip(("sin", "cos", "arctan2", "log", "sqrt", "exp"), ref, out,
                          strict=True):
        print(f"  {name:8s} numpy vs numba: {np.mean(a != b):.2%} of 100 000 values differ")
    for j in (1, 2, 5):
        args = _case(np.random.default_rng(4), 100, j)
        for f, label in ((ekf_update, "numpy"), (ekf_update_numba, "numba"),
                         (ekf_update_split, "numba+numpy atan2/log")):
            n = 3000
            t0 = time.perf_counter()
            for _ in range(n):
                f(*args)
            print(f"  M=100 J={j} {label}: {1e6 * (time.perf_counter() - t0) / n:.1f} us/call")


if __name__ == "__main__":
    main()
