"""Compiled kernels: the one decorator and the helpers they share (issue 13, target 1).

The filter's hot loops (landmark EKFs, the motion model over a block, log-sum-exp) are numba
kernels: one call per epoch instead of some thirty numpy calls on arrays of a few hundred
elements, whose per-call overhead dominated a FastSLAM 1.0 step at M = 100
(``docs/libraries.md`` says why numba). Each kernel follows the numpy code it replaced operation
by operation, in the same association and with no fused multiply-adds or ``fastmath``, and
sums with :func:`pairwise_sum`, numpy's own summation order, so that its results are the
numpy ones bit for bit (the elementary functions are the C library's in both). Compiled
code is cached on disk (``cache=True``): only the first run after an install compiles.
"""

from __future__ import annotations

import math

import numba
import numpy as np


def kernel(fn):
    """Compile ``fn`` with numba: no Python objects, cached, the GIL released, numpy's float
    semantics (a division by zero gives inf or nan, as the numpy code did, never an exception)."""
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


@kernel
def _block_sum(a, lo, n):
    # numpy's leaf: a plain loop below 8 terms, eight accumulators up to 128
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    top = n - n % 8
    while i < top:
        k = lo + i
        r0 += a[k]
        r1 += a[k + 1]
        r2 += a[k + 2]
        r3 += a[k + 3]
        r4 += a[k + 4]
        r5 += a[k + 5]
        r6 += a[k + 6]
        r7 += a[k + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@kernel
def pairwise_sum(a, lo, n):
    """``np.sum(a[lo:lo + n])`` of a 1-D float64 array, bit for bit: numpy's pairwise summation
    (leaves of at most 128 terms, longer runs halved at a multiple of 8). The halving is walked
    with an explicit stack: numba's on-disk cache does not hold recursive functions."""
    if n <= 128:
        return _block_sum(a, lo, n)
    lo_s = np.empty(64, np.int64)
    n_s = np.empty(64, np.int64)
    stage = np.empty(64, np.int64)
    left = np.empty(64)
    sp = 0
    lo_s[0], n_s[0], stage[0] = lo, n, 0
    ret = 0.0
    while sp >= 0:
        k = n_s[sp]
        if k <= 128:
            ret = _block_sum(a, lo_s[sp], k)
            sp -= 1
            continue
        h = k // 2
        h -= h % 8
        if stage[sp] == 0:  # descend into the left half
            stage[sp] = 1
            lo_s[sp + 1], n_s[sp + 1], stage[sp + 1] = lo_s[sp], h, 0
            sp += 1
        elif stage[sp] == 1:  # the left half's sum is in ret: descend into the right one
            left[sp] = ret
            stage[sp] = 2
            lo_s[sp + 1], n_s[sp + 1], stage[sp + 1] = lo_s[sp] + h, k - h, 0
            sp += 1
        else:
            ret = left[sp] + ret
            sp -= 1
    return ret


@kernel
def log_sum_exp(lw, scale):
    """``log sum exp(scale * lw)`` of (M,) log weights with a finite maximum, as
    ``top + log(np.sum(np.exp(scale * lw - top)))``."""
    m = lw.shape[0]
    top = -np.inf
    for i in range(m):
        v = scale * lw[i]
        if v > top:
            top = v
    buf = np.empty(m)
    for i in range(m):
        buf[i] = math.exp(scale * lw[i] - top)
    return top + math.log(pairwise_sum(buf, 0, m))
