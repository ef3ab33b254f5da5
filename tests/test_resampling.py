"""Resampling schemes: unbiasedness, copy-count guarantees, filterpy as an oracle, ESS, policy.

filterpy's ``systematic_resample``, ``stratified_resample`` and ``multinomial_resample`` serve as
oracles: they draw from the module-level name ``filterpy.monte_carlo.resampling.random``, which the
tests point (with ``monkeypatch``, so nothing global is seeded) at a Generator seeded like ours;
both then see the same uniforms and must return the same ancestors.

filterpy's ``residual_resample`` is NOT an oracle: it computes the residual as
``weights - num_copies`` instead of ``N * weights - num_copies`` (rlabbe/filterpy issue #290), so
every residual of a particle that already got a copy is negative, the normalised cumulative sum is
not monotone, and the expected copy counts are wrong (weights [0.2, 0.2, 0.2, 0.4] give counts
[3, 0, 0, 1] instead of [0.8, 0.8, 0.8, 1.6]).
"""

import filterpy.monte_carlo.resampling as fp
import numpy as np
import pytest

from hybridslam.errors import ConfigError
from hybridslam.resampling import (
    RESAMPLERS,
    effective_sample_size,
    get_resampler,
    multinomial,
    normalize_log_weights,
    residual,
    should_resample,
    stratified,
    systematic,
)

SCHEMES = sorted(RESAMPLERS)


def _random_log_weights(seed, m):
    rng = np.random.default_rng(seed)
    return rng.normal(scale=1.5, size=m) + 30.0  # an offset a linear-weight code would overflow


def _counts(indices, m):
    return np.bincount(indices, minlength=m)


@pytest.mark.parametrize("name", SCHEMES)
def test_contract_sorted_int64_shape(name):
    scheme = get_resampler(name)
    lw = _random_log_weights(1, 50)
    for n in (None, 1, 17, 120):
        idx = scheme(lw, np.random.default_rng(2), n)
        assert idx.dtype == np.int64
        assert idx.shape == ((50,) if n is None else (n,))
        assert np.all(np.diff(idx) >= 0)
        assert idx.min() >= 0 and idx.max() < 50


@pytest.mark.parametrize("name", SCHEMES)
@pytest.mark.parametrize("n", [None, 13])
def test_mean_copy_count_is_n_w(name, n):
    m, draws = 8, 20000
    lw = _random_log_weights(3, m)
    w = np.exp(normalize_log_weights(lw))
    n_out = m if n is None else n
    rng = np.random.default_rng(4)
    scheme = get_resampler(name)
    total = np.zeros(m)
    for _ in range(draws):
        total += _counts(scheme(lw, rng, n), m)
    mean = total / draws
    # Multinomial per-particle variance, plus 1/4 (the most a floor/ceil count can have).
    tol = 5.0 * np.sqrt((n_out * w * (1 - w) + 0.25) / draws)
    np.testing.assert_array_less(np.abs(mean - n_out * w), tol)


def test_systematic_counts_are_floor_or_ceil():
    for seed in range(200):
        m = 5 + seed % 40
        lw = _random_log_weights(seed, m)
        expected = m * np.exp(normalize_log_weights(lw))
        c = _counts(systematic(lw, np.random.default_rng(seed)), m)
        assert np.all((c == np.floor(expected)) | (c == np.ceil(expected))), seed


def test_residual_counts_at_least_floor():
    for seed in range(200):
        m = 5 + seed % 40
        lw = _random_log_weights(seed, m)
        expected = m * np.exp(normalize_log_weights(lw))
        c = _counts(residual(lw, np.random.default_rng(seed)), m)
        floors = np.floor(expected)
        assert np.all(c >= floors), seed
        assert np.all(c <= floors + (m - floors.sum())), seed


def test_stratified_counts_within_one_of_floor_ceil():
    for seed in range(200):
        m = 5 + seed % 40
        lw = _random_log_weights(seed, m)
        expected = m * np.exp(normalize_log_weights(lw))
        c = _counts(stratified(lw, np.random.default_rng(seed)), m)
        assert np.all(np.abs(c - expected) < 2.0), seed


@pytest.mark.parametrize(
    "ours, oracle",
    [(systematic, fp.systematic_resample), (stratified, fp.stratified_resample)],
)
def test_matches_filterpy_given_the_same_uniforms(monkeypatch, ours, oracle):
    for seed in range(50):
        m = 3 + seed
        lw = _random_log_weights(seed, m)
        w = np.exp(normalize_log_weights(lw))
        monkeypatch.setattr(fp, "random", np.random.default_rng(seed).random)
        expected = oracle(w)
        got = ours(lw, np.random.default_rng(seed))
        np.testing.assert_array_equal(got, expected)


def test_multinomial_matches_filterpy_up_to_order(monkeypatch):
    for seed in range(50):
        m = 3 + seed
        lw = _random_log_weights(seed, m)
        w = np.exp(normalize_log_weights(lw))
        monkeypatch.setattr(fp, "random", np.random.default_rng(seed).random)
        expected = np.sort(fp.multinomial_resample(w))
        np.testing.assert_array_equal(multinomial(lw, np.random.default_rng(seed)), expected)


@pytest.mark.parametrize("name", SCHEMES)
def test_degenerate_weights_select_the_one_particle(name):
    scheme = get_resampler(name)
    one_hot = np.full(30, -np.inf)
    one_hot[7] = 0.0
    nearly = np.full(30, -1000.0)
    nearly[29] = 5.0
    for seed in range(20):
        assert np.all(scheme(one_hot, np.random.default_rng(seed)) == 7)
        assert np.all(scheme(nearly, np.random.default_rng(seed), 45) == 29)


@pytest.mark.parametrize("name", SCHEMES)
def test_minus_inf_particles_are_never_selected(name):
    scheme = get_resampler(name)
    rng = np.random.default_rng(11)
    for _ in range(300):
        lw = rng.normal(size=25)
        dead = rng.random(25) < 0.5
        dead[rng.integers(25)] = False
        lw[dead] = -np.inf
        lw[-1] = -np.inf  # a dead last particle is where cumulative round-off would land
        idx = scheme(lw, rng)
        assert not dead[idx].any() and not np.isneginf(lw[idx]).any()


@pytest.mark.parametrize("name", SCHEMES)
def test_same_seed_same_indices(name):
    scheme = get_resampler(name)
    lw = _random_log_weights(5, 200)
    a = scheme(lw, np.random.default_rng(99))
    b = scheme(lw, np.random.default_rng(99))
    c = scheme(lw, np.random.default_rng(100))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_ess_uniform_one_hot_and_known_value():
    assert effective_sample_size(np.zeros(40)) == pytest.approx(40.0, rel=1e-12)
    assert effective_sample_size(np.full(40, 1000.0)) == pytest.approx(40.0, rel=1e-12)
    one_hot = np.full(40, -np.inf)
    one_hot[3] = -5.0
    assert effective_sample_size(one_hot) == pytest.approx(1.0, rel=1e-12)
    w = np.array([0.5, 0.25, 0.25])
    assert effective_sample_size(np.log(w) - 900.0) == pytest.approx(1.0 / np.sum(w**2))


def test_normalize_log_weights():
    lw = np.array([800.0, 801.0, -np.inf, 799.0])
    out = normalize_log_weights(lw)
    assert np.exp(out).sum() == pytest.approx(1.0, abs=1e-12)
    assert np.isneginf(out[2])
    np.testing.assert_allclose(np.diff(out[[0, 1]]), 1.0)


@pytest.mark.parametrize("m", [10, 37, 100, 1000])
def test_equal_weights_never_resample_even_at_threshold_one(m):
    # the two log-sum-exps round to an ESS an ulp above M (37, 1000) or below it; equal
    # weights must meet neither ESS > M nor the rule ESS < 1.0 M
    from hybridslam.resampling import ResamplingPolicy

    lw = np.zeros(m)
    assert effective_sample_size(lw) <= m
    policy = ResamplingPolicy("systematic", "ess", 1.0)
    rng = np.random.default_rng(0)
    assert policy(lw, rng) is None
    assert policy(lw, rng, neff=effective_sample_size(lw)) is None


def test_should_resample_policies():
    skewed = np.log([0.97, 0.01, 0.01, 0.01])  # ESS ~ 1.06
    uniform = np.zeros(4)
    assert should_resample(skewed, "ess", 0.5)
    assert not should_resample(uniform, "ess", 0.5)
    assert not should_resample(uniform, "ess", 1.0)  # ESS == M is not below M
    assert should_resample(uniform, "always", 0.5)
    assert not should_resample(skewed, "never", 0.5)


@pytest.mark.parametrize("threshold", [0.0, -0.1, 1.5, float("nan"), "half"])
def test_bad_threshold_is_config_error(threshold):
    with pytest.raises(ConfigError, match="threshold"):
        should_resample(np.zeros(3), "ess", threshold)


def test_unknown_policy_and_resampler_list_the_choices():
    with pytest.raises(ConfigError, match="always"):
        should_resample(np.zeros(3), "sometimes", 0.5)
    with pytest.raises(ConfigError, match="systematic") as info:
        get_resampler("sistematic")
    for name in SCHEMES:
        assert name in str(info.value)


@pytest.mark.parametrize(
    "bad",
    [
        np.array([]),
        np.zeros((2, 2)),
        np.array([0.0, np.nan]),
        np.full(3, -np.inf),
        np.array([0.0, np.inf]),
    ],
)
def test_bad_log_weights_are_config_errors(bad):
    for name in SCHEMES:
        with pytest.raises(ConfigError, match="log_weights"):
            get_resampler(name)(bad, np.random.default_rng(0))
    with pytest.raises(ConfigError):
        effective_sample_size(bad)


@pytest.mark.parametrize("n", [0, -3, 2.5, True])
def test_bad_count_is_config_error(n):
    with pytest.raises(ConfigError, match="n must be"):
        systematic(np.zeros(4), np.random.default_rng(0), n)


class _LargestUniform:
    """A stand-in Generator whose every uniform is the largest double below 1."""

    def random(self, size=None):
        top = np.nextafter(1.0, 0.0)
        return top if size is None else np.full(size, top)


@pytest.mark.parametrize("name", SCHEMES)
def test_cumulative_round_off_never_reaches_a_dead_particle(name):
    # Ten weights of 0.1 sum to 1 - 2**-53 in floating point; a uniform at the very top would fall
    # past them onto the -inf particle (or past the end) without the cumulative guard.
    lw = np.append(np.log(np.full(10, 0.1)), -np.inf)
    assert np.cumsum(np.exp(normalize_log_weights(lw)))[-1] < 1.0
    idx = get_resampler(name)(lw, _LargestUniform(), 11)
    assert idx.max() == 9
