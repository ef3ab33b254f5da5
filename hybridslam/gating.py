"""Compiled gate, likelihood and greedy assignment of unknown association (issue 13, target 3).

The per-(particle, observation, candidate) part of :func:`hybridslam.association.compatibility`
and :func:`hybridslam.association.greedy_assign` as numba kernels, so that a scan never holds
(M, J, K) arrays: per particle, the (J, K) squared Mahalanobis distances and log likelihoods
are formed in a scratch row and assigned at once. The per-(particle, candidate) terms (the
predicted observation with numpy's ``arctan2``, the innovation covariance by numpy's matmul,
``log det``) stay in numpy, so every value is the numpy code's bit for bit (``compiled.py``
says how): for candidate ``k`` of particle ``m`` and observation ``j``::

    nu  = [z_j0 - zp_mk0, wrap(z_j1 - zp_mk1)]
    d2  = (c nu0^2 - 2 b nu0 nu1 + a nu1^2) / det      (S = [[a, b], [., c]], det = a c - b S10)
    ll  = -0.5 (d2 + log det) - log(2 pi)

``inf`` / ``-inf`` where the candidate is not valid or ``d2`` is not finite.
"""

from __future__ import annotations

import math

import numpy as np

from .angles import wrap
from .compiled import LOG_2PI, kernel


@kernel
def _pair_row(m, z, zp, S, logdet, valid, d2, ll):
    # fills d2, ll (J, K) of particle m in the numpy expressions' order
    for k in range(zp.shape[1]):
        a = S[m, k, 0, 0]
        b = S[m, k, 0, 1]
        c = S[m, k, 1, 1]
        det = a * c - b * S[m, k, 1, 0]
        ok_k = valid[m, k]
        for j in range(z.shape[0]):
            nu0 = z[j, 0] - zp[m, k, 0]
            nu1 = wrap(z[j, 1] - zp[m, k, 1])
            v = (c * (nu0 * nu0) - 2.0 * b * nu0 * nu1 + a * (nu1 * nu1)) / det
            if ok_k and math.isfinite(v):
                d2[j, k] = v
                ll[j, k] = -0.5 * (v + logdet[m, k]) - LOG_2PI
            else:
                d2[j, k] = np.inf
                ll[j, k] = -np.inf


@kernel
def _greedy_row(score, out, cj, ck, cs):
    """numpy's greedy on one particle's (J, K) scores: repeated first-occurrence argmax (a
    nan wins, as in ``np.argmax``), stopping at a non-finite maximum; only the entries above
    ``-inf`` (kept in flat order in the scratch cj, ck, cs) can ever be the maximum."""
    nj, nk = score.shape
    g = 0
    for j in range(nj):
        for k in range(nk):
            s = score[j, k]
            if s != -np.inf:  # nan too
                cj[g] = j
                ck[g] = k
                cs[g] = s
                g += 1
    for _ in range(min(nj, nk)):
        best = -1
        bv = -np.inf
        for i in range(g):
            s = cs[i]
            if s != s:  # nan: np.argmax stops at the first one
                best = i
                bv = s
                break
            if s > bv:
                best = i
                bv = s
        if best < 0 or not math.isfinite(bv):
            return
        jj = cj[best]
        kk = ck[best]
        out[jj] = kk
        for i in range(g):
            if cj[i] == jj or ck[i] == kk:
                cs[i] = -np.inf


@kernel
def pair_terms(z, zp, S, logdet, valid, d2, ll):
    """d2, ll (M, J, K) from z (J, 2), zp (M, K, 2), S (M, K, 2, 2), logdet (M, K), valid
    (M, K) bool."""
    for m in range(zp.shape[0]):
        _pair_row(m, z, zp, S, logdet, valid, d2[m], ll[m])


@kernel
def greedy(score, out):
    """Greedy assignment of every particle: score (M, J, K), out (M, J) int64 preset to -1."""
    nj, nk = score.shape[1], score.shape[2]
    cj = np.empty(nj * nk, dtype=np.int64)
    ck = np.empty(nj * nk, dtype=np.int64)
    cs = np.empty(nj * nk)
    for m in range(score.shape[0]):
        _greedy_row(score[m], out[m], cj, ck, cs)


@kernel
def gate_and_assign(z, zp, S, logdet, valid, gate_d2, local, least):
    """Per particle: the (J, K) d2 and ll, the greedy over the pairs with ``d2 <= gate_d2``
    into ``local`` (M, J) int64 preset to -1 (candidate indices), and ``least`` (M, J), the
    least d2 over the candidates (``inf`` without any)."""
    nj, nk = z.shape[0], zp.shape[1]
    d2 = np.empty((nj, nk))
    ll = np.empty((nj, nk))
    cj = np.empty(nj * nk, dtype=np.int64)
    ck = np.empty(nj * nk, dtype=np.int64)
    cs = np.empty(nj * nk)
    for m in range(zp.shape[0]):
        _pair_row(m, z, zp, S, logdet, valid, d2, ll)
        for j in range(nj):
            lo = np.inf
            for k in range(nk):
                v = d2[j, k]
                if v < lo:
                    lo = v
                if not v <= gate_d2:
                    ll[j, k] = -np.inf
            least[m, j] = lo
        _greedy_row(ll, local[m], cj, ck, cs)


@kernel
def annulus(page_table, means, known, page, capacity, poses, lo, hi, slots, valid, count):
    """The pre-gate's candidates from paged maps: slot ``n`` of particle ``m`` lives at
    ``means[page_table[m, n // page], n % page]``. Pass 1 (``slots`` of width 0) counts the
    known slots with ``lo[m] <= q <= hi[m]``, ``q`` the squared distance to the pose, into
    ``count`` (M,); pass 2 writes them in increasing order into ``slots``, ``valid`` (M, K)."""
    fill = slots.shape[1] > 0
    for m in range(poses.shape[0]):
        px = poses[m, 0]
        py = poses[m, 1]
        qlo = lo[m]
        qhi = hi[m]
        c = 0
        for gi in range(page_table.shape[1]):  # page by page: no division per slot
            g = page_table[m, gi]
            base = gi * page
            for i in range(min(page, capacity - base)):
                if not known[g, i]:
                    continue
                dx = means[g, i, 0] - px
                dy = means[g, i, 1] - py
                q = dx * dx + dy * dy
                if q <= qhi and q >= qlo:
                    if fill:
                        slots[m, c] = base + i
                        valid[m, c] = True
                    c += 1
        count[m] = c


@kernel
def lowest_free(page_table, known, page, capacity, new, out):
    """For each particle, its new observations (``new`` (M, J) bool) take its free slots
    (``known`` False, paged as in :func:`annulus`) in increasing order into ``out`` (M, J),
    preset to 0; returns False if some particle has too few free slots."""
    for m in range(new.shape[0]):
        n = 0
        for j in range(new.shape[1]):
            if not new[m, j]:
                continue
            while n < capacity and known[page_table[m, n // page], n % page]:
                n += 1
            if n >= capacity:
                return False
            out[m, j] = n
            n += 1
    return True
