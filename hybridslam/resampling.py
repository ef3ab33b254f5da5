"""Resampling schemes and the weight bookkeeping around them.

The contract of every scheme is::

    indices = scheme(log_weights, rng, n=None)

``log_weights`` : (M,) unnormalised log weights. ``-inf`` marks a particle with no mass; NaN,
    ``+inf`` and an all ``-inf`` vector are errors.
``rng`` : a :class:`numpy.random.Generator`; nothing here touches the global ``numpy.random``.
``n`` : how many ancestors to draw, default M.
``indices`` : (n,) int64 ancestor indices, sorted ascending, so the copies of one particle are
    contiguous. Every scheme is unbiased: the expected number of copies of particle i is
    ``n * w_i`` with ``w`` the normalised weights.

The filter then copies every particle array with ``poses[indices]`` (fancy indexing copies) and
resets the log weights to zero.

Schemes, in increasing order of how little noise they add:

- ``multinomial``: n independent draws from ``w``.
- ``stratified``: one uniform draw in each of the n strata ``[k/n, (k+1)/n)``.
- ``residual``: ``floor(n w_i)`` copies of each particle deterministically, the rest drawn
  multinomially from the residual weights ``n w_i - floor(n w_i)``.
- ``systematic``: the stratified positions with one shared offset; each particle gets
  ``floor(n w_i)`` or ``ceil(n w_i)`` copies.

All are vectorised: one ``np.searchsorted`` over the cumulative weights (and one ``np.repeat``
for the deterministic part of ``residual``), never a Python loop over particles.

Select a scheme by name with :func:`get_resampler`; decide *when* to resample with
:func:`should_resample`; :class:`ResamplingPolicy` is the two together (a scheme wrapped by its
policy, as Stone Soup's ``ESSResampler`` wraps a resampler), the one object a filter calls.
The effective sample size :func:`effective_sample_size` is computed from the
logs, so weights far below ``exp(-745)`` do not underflow to a division by zero.
"""

from __future__ import annotations

import math

import numpy as np

from .compiled import FIRST, kernel, log_sum_exp, pairwise_sum
from .errors import ConfigError

__all__ = [
    "RESAMPLERS",
    "RESAMPLE_POLICIES",
    "ResamplingPolicy",
    "effective_sample_size",
    "get_resampler",
    "multinomial",
    "normalize_log_weights",
    "normalized_weights",
    "residual",
    "should_resample",
    "stratified",
    "systematic",
]

RESAMPLE_POLICIES = ("ess", "always", "never")


# --- weights --------------------------------------------------------------------------------
@kernel
def _weight_faults(lw):
    # (any NaN, any +inf, all -inf) in one pass
    nan = posinf = False
    neginf = 0
    for v in lw:
        if v != v:
            nan = True
        elif v == np.inf:
            posinf = True
        elif v == -np.inf:
            neginf += 1
    return nan, posinf, neginf == lw.shape[0]


def _check_log_weights(log_weights) -> np.ndarray:
    lw = np.ascontiguousarray(log_weights, dtype=np.float64)
    if lw.ndim != 1 or lw.size == 0:
        raise ConfigError(f"log_weights must have shape (M,) with M >= 1, got shape {lw.shape}")
    nan, posinf, all_neginf = _weight_faults(lw)
    if nan:
        raise ConfigError(f"log_weights contain NaN at indices {np.flatnonzero(np.isnan(lw))}")
    if posinf:
        raise ConfigError(f"log_weights contain +inf at indices {np.flatnonzero(np.isposinf(lw))}")
    if all_neginf:
        raise ConfigError(f"log_weights are all -inf (M={lw.size}): no particle has mass")
    return lw


def _logsumexp(lw: np.ndarray) -> float:
    # finite maximum: _check_log_weights rejects +inf and all -inf
    return float(log_sum_exp(lw, 1.0))


@kernel
def _normalized(lw):
    m = lw.shape[0]
    top = -np.inf
    for v in lw:
        top = max(top, v)
    w = np.empty(m)
    for i in range(m):
        w[i] = math.exp(lw[i] - top)
    total = pairwise_sum(w, FIRST, m)
    for i in range(m):
        w[i] = w[i] / total
    return w


def normalized_weights(log_weights) -> np.ndarray:
    """Linear weights (M,) summing to 1, ``exp(lw - max) / sum(exp(lw - max))`` (one compiled
    pass; no checks: the caller's log weights are the filter's own)."""
    return _normalized(np.ascontiguousarray(log_weights, dtype=np.float64))


def normalize_log_weights(log_weights) -> np.ndarray:
    """Log weights shifted so that ``sum(exp(.)) == 1``.

    Parameters
    ----------
    log_weights : (M,) unnormalised log weights (``-inf`` allowed, not all)

    Returns
    -------
    (M,) float64 normalised log weights: ``lw - logsumexp(lw)``.
    """
    lw = _check_log_weights(log_weights)
    return lw - _logsumexp(lw)


def effective_sample_size(log_weights) -> float:
    """Kish's effective sample size ``1 / sum_i w_i^2`` of the normalised weights.

    Computed as ``exp(2 logsumexp(lw) - logsumexp(2 lw))``, which never forms a weight that could
    underflow. Uniform weights give M exactly (the two sums' round-off would put it an ulp off,
    below M for M = 37 or 1000, and equal weights would then resample at a threshold of 1.0,
    whose rule ``ESS < M`` they never meet); any other weights at most M; a single particle
    holding all mass gives 1.
    """
    lw = _check_log_weights(log_weights)
    if lw[0] == lw.max() == lw.min():
        return float(lw.size)
    return min(float(np.exp(2.0 * log_sum_exp(lw, 1.0) - log_sum_exp(lw, 2.0))), float(lw.size))


def should_resample(log_weights, policy: str, threshold: float) -> bool:
    """Whether to resample now.

    Parameters
    ----------
    log_weights : (M,) unnormalised log weights
    policy : ``"ess"`` (resample when ``ESS < threshold * M``), ``"always"`` or ``"never"``
    threshold : float in (0, 1], the ESS fraction; checked for every policy so that a bad
        configuration fails at the first step rather than when the policy is switched.
    """
    if policy not in RESAMPLE_POLICIES:
        raise ConfigError(
            f"resample policy {policy!r} is unknown; choose one of {RESAMPLE_POLICIES}"
        )
    try:
        fraction = float(threshold)
    except (TypeError, ValueError) as err:
        raise ConfigError(
            f"resample threshold must be a number in (0, 1], got {threshold!r}"
        ) from err
    if not 0.0 < fraction <= 1.0:
        raise ConfigError(
            f"resample threshold must lie in (0, 1] (fraction of M), got {threshold!r}"
        )
    if policy == "always":
        return True
    if policy == "never":
        return False
    lw = _check_log_weights(log_weights)
    return effective_sample_size(lw) < fraction * lw.size


# --- schemes --------------------------------------------------------------------------------
def _prepare(log_weights, n):
    """Normalised weights (M,), cumulative weights (M,) ending in exactly 1, the count n."""
    lw = _check_log_weights(log_weights)
    m = lw.size
    if n is None:
        n = m
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ConfigError(f"resample count n must be a positive integer, got {n!r}")
    weights = np.exp(lw - _logsumexp(lw))
    cumulative = np.minimum(np.cumsum(weights), 1.0)
    # Round-off may leave the total at 1 - 1e-16: a position drawn above it would select a
    # particle past the last one with mass (possibly a -inf particle), so from that particle on
    # the cumulative sum is exactly 1.
    last = int(np.flatnonzero(weights > 0.0)[-1])
    cumulative[last:] = 1.0
    return weights, cumulative, int(n), last


def _select(cumulative: np.ndarray, positions: np.ndarray, last: int) -> np.ndarray:
    # side="right" picks the first i with cumulative[i] > u, so a particle of zero weight (an
    # empty interval) is never chosen; the clip covers a stratum position rounded up to 1.0.
    idx = np.searchsorted(cumulative, positions, side="right")
    return np.minimum(idx, last).astype(np.int64)


def multinomial(log_weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """n independent ancestor draws with probabilities ``w`` (see the module docstring)."""
    _, cumulative, n, last = _prepare(log_weights, n)
    return np.sort(_select(cumulative, rng.random(n), last))


def stratified(log_weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """One uniform position in each stratum ``[k/n, (k+1)/n)``, k = 0..n-1."""
    _, cumulative, n, last = _prepare(log_weights, n)
    positions = (np.arange(n) + rng.random(n)) / n
    return _select(cumulative, positions, last)  # positions increase, so indices are sorted


def systematic(log_weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Positions ``(u + k) / n`` with one shared ``u ~ U[0, 1)``."""
    _, cumulative, n, last = _prepare(log_weights, n)
    positions = (rng.random() + np.arange(n)) / n
    return _select(cumulative, positions, last)


def residual(log_weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """``floor(n w_i)`` copies of particle i, the remaining ones multinomial on the residuals.

    The residual weights are ``n w_i - floor(n w_i)`` (Liu and Chen 1998). Every particle gets at
    least ``floor(n w_i)`` copies.
    """
    weights, _, n, _ = _prepare(log_weights, n)
    expected = n * weights
    copies = np.floor(expected).astype(np.int64)
    deterministic = np.repeat(np.arange(weights.size, dtype=np.int64), copies)
    n_rest = n - deterministic.size
    if n_rest == 0:
        return deterministic
    remainder = expected - copies
    if remainder.sum() <= 0.0:  # only round-off can leave copies to draw but no residual mass
        remainder = weights
    with np.errstate(divide="ignore"):
        drawn = multinomial(np.log(remainder), rng, n_rest)
    return np.sort(np.concatenate([deterministic, drawn]))


RESAMPLERS = {
    "multinomial": multinomial,
    "stratified": stratified,
    "systematic": systematic,
    "residual": residual,
}


def get_resampler(name: str):
    """The scheme registered under ``name`` in :data:`RESAMPLERS`."""
    try:
        return RESAMPLERS[name]
    except (KeyError, TypeError) as err:
        raise ConfigError(
            f"resampler {name!r} is unknown; choose one of {sorted(RESAMPLERS)}"
        ) from err


class ResamplingPolicy:
    """A scheme and when to apply it: ``indices = policy(log_weights, rng)``, None when the
    policy says not now (see :func:`should_resample`).

    Parameters
    ----------
    scheme : a name in :data:`RESAMPLERS` or a scheme ``(log_weights, rng) -> indices``
    policy : ``ess`` (resample when ``ESS < threshold * M``), ``always`` or ``never``
    threshold : the ESS fraction in (0, 1]
    """

    def __init__(self, scheme="systematic", policy: str = "ess", threshold: float = 0.75):
        self.scheme = get_resampler(scheme) if isinstance(scheme, str) else scheme
        should_resample(np.zeros(1), policy, threshold)  # checks policy and threshold now
        self.policy = policy
        self.threshold = threshold

    def __call__(self, log_weights, rng: np.random.Generator, neff: float | None = None
                 ) -> np.ndarray | None:
        """Ancestor indices, or None. ``neff``: the ESS of ``log_weights`` where the caller
        has it already (the filter reports it), so that it is not computed twice."""
        if neff is None or self.policy != "ess":
            if not should_resample(log_weights, self.policy, self.threshold):
                return None
        elif not neff < float(self.threshold) * np.shape(log_weights)[0]:
            return None
        return self.scheme(log_weights, rng)
