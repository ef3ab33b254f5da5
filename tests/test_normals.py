"""hybridslam.normals: numpy's standard normals, bit for bit, with the generator left where
numpy leaves it."""

from __future__ import annotations

import numpy as np
import pytest

from hybridslam import normals
from hybridslam.normals import FAST_FROM, standard_normal

WORD_GENERATORS = ("PCG64", "PCG64DXSM", "Philox", "SFC64")


def _pair(name, seed):
    make = getattr(np.random, name)
    return np.random.Generator(make(seed)), np.random.Generator(make(seed))


def _same_bits(a, b):
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def test_the_fast_path_is_taken_here():
    # the self-check passes on this install: otherwise every test below compares numpy to itself
    assert normals.fast_path_available()


@pytest.mark.parametrize("name", WORD_GENERATORS)
def test_a_run_of_requests_gives_numpys_numbers_and_state(name):
    ours, ref = _pair(name, 11)
    sizes = [1, FAST_FROM - 1, FAST_FROM, FAST_FROM + 1, 5000, (3, 1000, 2), 20000, (7, 333)]
    for size in sizes * 3:
        a = ref.standard_normal(size)
        b = standard_normal(ours, size)
        assert _same_bits(a, b), size
        # interleaved with another kind of draw: the stream position must be numpy's exactly
        assert ref.random() == ours.random()
    assert repr(ref.bit_generator.state) == repr(ours.bit_generator.state)


def test_twenty_million_draws_agree_rejections_and_tails_included():
    # about 1.5 % of the words miss the fast test: 1.47 % go to the wedge's exp test, 1 in
    # ~3800 to the tail's log1p loop; millions of draws exercise every path many times
    ours, ref = _pair("PCG64", 20261222)
    a = ref.standard_normal(20_000_000)
    b = standard_normal(ours, 20_000_000)
    assert _same_bits(a, b)
    assert np.abs(b).max() > 5.0  # a tail draw (beyond r = 3.65) is among them
    assert repr(ref.bit_generator.state) == repr(ours.bit_generator.state)


def test_a_buffered_32_bit_word_is_left_alone():
    # a float32 draw leaves half a word buffered in the bit generator; numpy's normals do not
    # touch it, nor may ours
    ours, ref = _pair("PCG64", 3)
    for g in (ours, ref):
        g.random(dtype=np.float32)
    assert _same_bits(ref.standard_normal(9000), standard_normal(ours, 9000))
    assert ref.random(dtype=np.float32) == ours.random(dtype=np.float32)
    assert repr(ref.bit_generator.state) == repr(ours.bit_generator.state)


def test_other_generators_and_small_requests_are_numpys_own_call(monkeypatch):
    calls = []
    monkeypatch.setattr(normals, "_fast_normals",
                        lambda *a: calls.append(a) or pytest.fail("fast path taken"))
    mt_ours, mt_ref = _pair("MT19937", 5)  # its raw words are 32-bit: not the ziggurat's
    assert _same_bits(mt_ref.standard_normal(10000), standard_normal(mt_ours, 10000))
    ours, ref = _pair("PCG64", 5)
    assert _same_bits(ref.standard_normal((4, 7)), standard_normal(ours, (4, 7)))
    assert not calls


def test_a_failed_self_check_falls_back_to_numpy(monkeypatch):
    monkeypatch.setattr(normals, "_checked", None)
    monkeypatch.setattr(normals, "_self_check", lambda: False)
    monkeypatch.setattr(normals, "_fast_normals", lambda *a: pytest.fail("fast path taken"))
    ours, ref = _pair("PCG64", 6)
    assert _same_bits(ref.standard_normal(10000), standard_normal(ours, 10000))
    assert not normals.fast_path_available()


def test_the_self_check_catches_a_wrong_table(monkeypatch):
    wrong = normals._WI.copy()
    wrong[17] = np.nextafter(wrong[17], 1.0)
    monkeypatch.setattr(normals, "_WI", wrong)
    assert not normals._self_check()


def test_changed_tables_are_refused_by_their_digest(monkeypatch):
    # a threshold of ki one lower changes only draws that fall between the two values: the
    # sampled check would miss it, the digest does not
    monkeypatch.setattr(normals, "_checked", None)
    ki = normals._KI.copy()
    ki[100] -= 1
    monkeypatch.setattr(normals, "_KI", ki)
    assert normals._self_check()  # the sampled check alone passes
    assert not normals.tables_known() and not normals.fast_path_available()
    ours, ref = _pair("PCG64", 8)
    assert _same_bits(ref.standard_normal(10000), standard_normal(ours, 10000))


def test_requests_numpy_reads_its_own_way_are_numpys(monkeypatch):
    monkeypatch.setattr(normals, "_fast_normals", lambda *a: pytest.fail("fast path taken"))
    ours, ref = _pair("PCG64", 9)
    assert ref.standard_normal(None) == standard_normal(ours, None)  # a scalar
    assert _same_bits(ref.standard_normal(np.array(5000)), standard_normal(ours, np.array(5000)))
    assert _same_bits(ref.standard_normal([2, 3000]), standard_normal(ours, [2, 3000]))
    legacy, legacy_ref = np.random.RandomState(1), np.random.RandomState(1)
    assert _same_bits(legacy_ref.standard_normal(6000), standard_normal(legacy, 6000))

    class Antithetic(np.random.Generator):
        def standard_normal(self, size=None, dtype=np.float64, out=None):
            return -super().standard_normal(size)

    mine = Antithetic(np.random.PCG64(9))
    assert _same_bits(-np.random.default_rng(9).standard_normal(6000),
                      standard_normal(mine, 6000))
    assert repr(ref.bit_generator.state) == repr(ours.bit_generator.state)


def test_a_negative_dimension_is_refused_before_any_draw():
    ours, ref = _pair("PCG64", 10)
    for g in (ours, ref):
        with pytest.raises(ValueError, match="negative dimensions"):
            (standard_normal if g is ours else np.random.Generator.standard_normal)(
                g, (-2, -5000))
    assert repr(ref.bit_generator.state) == repr(ours.bit_generator.state)
