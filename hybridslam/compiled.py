"""Compiled kernels: the one decorator and the helpers they share (issue 13, target 1).

The filter's hot loops (landmark EKFs, the motion model over a block, log-sum-exp) are numba
kernels: one call per epoch instead of some thirty numpy calls on arrays of a few hundred
elements, whose per-call overhead dominated a FastSLAM 1.0 step at M = 100
(``docs/libraries.md`` says why numba). Each kernel follows the numpy code it replaced operation
by operation, in the same association and with no fused multiply-adds or ``fastmath``, and
sums with :func:`pairwise_sum`, numpy's own summation order, so that its results are the
numpy ones bit for bit (the elementary functions are the C library's in both). Compiled
code is cached on disk (``cache=True``): only the first run after an install compiles, and
``hybridslam-run`` does that in a second process while the physics runs
(:mod:`hybridslam.warmup`).

Large filters (M = 10 000, or long blocks) share the particles of the passes that dominate
them out over numba's threads (:class:`ThreadedKernel`), with the serial kernels' bits.
"""

from __future__ import annotations

import contextlib
import math
import types

import numba
import numpy as np

# log(2 pi), as hybridslam.gaussian has it
LOG_2PI = float(np.log(2.0 * np.pi))

# index 0 as a typed integer: a literal 0 passed from one kernel to another compiles the
# callee a second time for the type Literal[int](0), a second or so of a first run each
FIRST = np.int64(0)


def kernel(fn):
    """Compile ``fn`` with numba: no Python objects, cached, the GIL released, numpy's float
    semantics (a division by zero gives inf or nan, as the numpy code did, never an exception)."""
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


# Below this many independent iterations (particles x steps, say) a threaded call costs more in
# waking the threads than it saves: small filters keep the serial form (M = 100 on the kinematic
# webmap: 900 per block of 9 steps). A physics episode's blocks of ~60 steps reach it at M = 100,
# where two threads are within the noise to 15 % faster (docs/benchmarks.md, fifth pass).
PARALLEL_WORK = 4096


class ThreadedKernel:
    """A kernel (used as a decorator) whose outer loop (``numba.prange``) runs over independent
    iterations, compiled twice from one source: serially (``prange`` is ``range`` there) and
    with numba's parallel loops over ``numba.get_num_threads()`` threads. A call names its
    ``work`` (the iteration count); the threaded form runs where ``work >= PARALLEL_WORK`` and
    more than one thread is allowed, and is compiled on first use only (large filters).

    Each iteration writes its own outputs and reads only its inputs, so both forms give the same
    bits whatever the thread count (no reduction crosses iterations). The thread count is numba's:
    ``NUMBA_NUM_THREADS`` (default: the CPUs this process may use) or ``numba.set_num_threads``;
    joblib's workers (``hydra/launcher=joblib``) get their share of the cores through it.
    """

    def __init__(self, fn):
        self.py_func = fn
        self.serial = kernel(fn)
        self._threaded = None

    @property
    def threaded(self):
        if self._threaded is None:
            # a distinct qualified name: numba's cache keys entries by function and signature,
            # not by the parallel flag, so one name for both forms would load the wrong one
            fn = self.py_func
            twin = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + "_threaded",
                                      fn.__defaults__, fn.__closure__)
            twin.__qualname__ = fn.__qualname__ + "_threaded"
            twin.__module__ = fn.__module__
            self._threaded = numba.njit(cache=True, nogil=True, error_model="numpy",
                                        parallel=True)(twin)
        return self._threaded

    def __call__(self, work: int, *args):
        return (self.threaded if use_threads(work) else self.serial)(*args)


_forced: bool | None = None


def use_threads(work: int) -> bool:
    """Whether a threaded kernel with ``work`` iterations runs threaded."""
    if _forced is not None:
        return _forced
    return work >= PARALLEL_WORK and numba.get_num_threads() > 1


@contextlib.contextmanager
def forced_threads(on: bool):
    """Inside the block every threaded kernel runs threaded (``on``) or serially, whatever its
    work: the tests compare the two forms, the compile-ahead warm-up compiles both."""
    global _forced
    before, _forced = _forced, on
    try:
        yield
    finally:
        _forced = before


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
    return top + math.log(pairwise_sum(buf, FIRST, m))


@kernel
def matmul_into(a, b, out):
    """``out = a @ b`` for small 2-D float arrays, each entry summed over k in ascending order
    (a kernel's form of numpy's product of tiny matrices; the last bits may differ from BLAS)."""
    n, p = a.shape
    q = b.shape[1]
    for r in range(n):
        for c in range(q):
            acc = a[r, 0] * b[0, c]
            for k in range(1, p):
                acc += a[r, k] * b[k, c]
            out[r, c] = acc


@kernel
def matmul_bt_into(a, b, out):
    """``out = a @ b.T`` for small 2-D float arrays (as :func:`matmul_into`)."""
    n, p = a.shape
    q = b.shape[0]
    for r in range(n):
        for c in range(q):
            acc = a[r, 0] * b[c, 0]
            for k in range(1, p):
                acc += a[r, k] * b[c, k]
            out[r, c] = acc


@kernel
def cholesky3_into(a, jitter, out):
    """Lower Cholesky factor of ``a + jitter I`` (3, 3) from its lower triangle; returns False
    (``out`` undefined) when the matrix is not positive definite."""
    d0 = a[0, 0] + jitter
    if not d0 > 0.0:
        return False
    l00 = math.sqrt(d0)
    l10 = a[1, 0] / l00
    l20 = a[2, 0] / l00
    d1 = a[1, 1] + jitter - l10 * l10
    if not d1 > 0.0:
        return False
    l11 = math.sqrt(d1)
    l21 = (a[2, 1] - l20 * l10) / l11
    d2 = a[2, 2] + jitter - l20 * l20 - l21 * l21
    if not d2 > 0.0:
        return False
    out[0, 0], out[0, 1], out[0, 2] = l00, 0.0, 0.0
    out[1, 0], out[1, 1], out[1, 2] = l10, l11, 0.0
    out[2, 0], out[2, 1], out[2, 2] = l20, l21, math.sqrt(d2)
    return True


@kernel
def log_gaussian3(d, chol):
    """``log N(d; 0, L L^T)`` of a (3,) difference with the lower factor ``chol`` (3, 3)."""
    s0 = d[0] / chol[0, 0]
    s1 = (d[1] - chol[1, 0] * s0) / chol[1, 1]
    s2 = (d[2] - chol[2, 0] * s0 - chol[2, 1] * s1) / chol[2, 2]
    logdet = 2.0 * (math.log(chol[0, 0]) + math.log(chol[1, 1]) + math.log(chol[2, 2]))
    return -0.5 * (s0 * s0 + s1 * s1 + s2 * s2 + logdet + 3.0 * LOG_2PI)

