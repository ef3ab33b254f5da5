"""Standard normal draws of a ``numpy.random.Generator``, bit for bit and in the same stream
order, at a compiled kernel's speed (issue 13, target 2).

``Generator.standard_normal`` is numpy's ziggurat (Marsaglia and Tsang, 2000) over 64-bit words
of the bit generator, called through a function pointer per word: about 12 ns per normal on the
project's machine, the largest serial part of a FastSLAM step at M = 10 000 (20 000 normals per
step). The same words can be taken in bulk (``BitGenerator.random_raw``, about 3 ns each) and
turned into normals by the same ziggurat in a numba kernel (about 3 ns each). The ziggurat per
normal, with the 256-layer tables ``wi``, ``ki``, ``fi`` and the tail start ``r``::

    u       = next 64-bit word
    i       = u & 0xff;  sign = (u >> 8) & 1;  a = (u >> 9) & (2^52 - 1)
    x       = a wi[i] (negated if sign)
    accept x                          if a < ki[i]          (98.5 % of the words)
    tail    (i = 0): xx = -(1/r) log1p(-U1), yy = -log1p(-U2) until 2 yy > xx^2;
            return +-(r + xx)
    wedge   (i > 0): accept x if (fi[i-1] - fi[i]) U + fi[i] < exp(-x^2 / 2), else start over

with ``U = (next word >> 11) 2^-53``. A normal takes one word, or more where it is rejected, so
the words a request needs are not known in advance and may never be drawn ahead of use (the
generator's state must end where numpy's would). :func:`standard_normal` therefore draws as
many words as normals are still missing (a lower bound of the words they need), decodes them,
and keeps the words of a normal left unfinished for the next round: three or four rounds, and
never a word too many.

The tables are numba's port of numpy's (``numba.np.random._constants``, used by numba's own
``Generator`` support). The fast path is taken only for a plain ``numpy.random.Generator``
over a bit generator whose ``random_raw`` words are the words ``standard_normal`` reads
(PCG64, PCG64DXSM, Philox, SFC64; not MT19937, whose raw words are 32-bit), for a shape given
as an int or a tuple of non-negative ints, and only once the tables' digest is the one this
module was checked against and a sampled check against numpy passed, on first use in the
process; otherwise, and for small requests, numpy draws. Either way the numbers are numpy's
(``tests/test_normals.py`` compares 20 million draws bit for bit, rejections and tails
included).

One difference remains: numpy fills a request under the bit generator's lock, ours takes it
once per round, so a generator shared by two threads may interleave their words differently
(the numbers stay normal; the streams are not numpy's). The project gives every run its own
generator.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from .compiled import kernel

# below this many normals numpy's own call is as fast (the rounds cost some microseconds)
FAST_FROM = 4096

# normals decoded per round at most: 256 KB of words and normals, well inside L2
_SLICE = 16384

_WORD_GENERATORS = (np.random.PCG64, np.random.PCG64DXSM, np.random.Philox, np.random.SFC64)
# sha256 of the tables' bytes (ki as int64, wi, fi) and of r, 1/r as float64, as numba 0.68
# ships them: a sampled check alone would miss most changes of ki and fi (a wrong threshold
# is only seen where a draw falls between the two values)
_TABLES_SHA256 = "be2df104f9983119c6286df9d3e96a4e2755b4d7c96f0c6cd115b9bc38a59d42"
_TO_UNIT = 1.0 / 9007199254740992.0  # 2^-53

try:  # numba's copy of numpy's ziggurat tables; not public API, hence the self-check
    from numba.np.random import _constants as _zig

    _KI = np.asarray(_zig.ki_double, dtype=np.uint64).astype(np.int64)
    _WI = np.asarray(_zig.wi_double, dtype=np.float64)
    _FI = np.asarray(_zig.fi_double, dtype=np.float64)
    _R = float(_zig.ziggurat_nor_r)
    _INV_R = float(_zig.ziggurat_nor_inv_r)
    _tables = _KI.shape == (256,) and _WI.shape == (256,) and _FI.shape == (256,)
except (ImportError, AttributeError, TypeError, ValueError):
    _tables = False


def tables_digest() -> str:
    """sha256 of the ziggurat tables this module would use (hex)."""
    h = hashlib.sha256()
    for a in (_KI, _WI, _FI, np.array([_R, _INV_R])):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


_checked: bool | None = None  # the self-check's verdict, once per process


@kernel
def _decode(words, out, start, stop, ki, wi, fi, r, inv_r):
    # normals from the words into out[start:stop], until it is full or the words run out;
    # returns (the index one past the last normal written, the words used by those normals)
    n = stop
    n_words = words.shape[0]
    i = start
    j = 0
    while i < n:
        first = j  # the normal being drawn starts here; on running out it restarts here
        done = False
        while not done:
            if j >= n_words:
                return i, first
            u = words[j]
            j += 1
            layer = np.int64(u & np.uint64(0xFF))
            u = u >> np.uint64(8)
            sign = np.int64(u & np.uint64(1))
            a = np.int64((u >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF))
            # x (-1) is exact: the sign without a branch that mispredicts half the time
            x = (float(a) * wi[layer]) * (1.0 - 2.0 * float(sign))
            if a < ki[layer]:
                out[i] = x
                done = True
            elif layer == 0:
                while True:
                    if j + 2 > n_words:
                        return i, first
                    u1 = float(words[j] >> np.uint64(11)) * _TO_UNIT
                    u2 = float(words[j + 1] >> np.uint64(11)) * _TO_UNIT
                    j += 2
                    xx = -inv_r * math.log1p(-u1)
                    yy = -math.log1p(-u2)
                    if yy + yy > xx * xx:
                        out[i] = -(r + xx) if (a >> 8) & 1 else r + xx
                        done = True
                        break
            else:
                if j >= n_words:
                    return i, first
                u1 = float(words[j] >> np.uint64(11)) * _TO_UNIT
                j += 1
                if (fi[layer - 1] - fi[layer]) * u1 + fi[layer] < math.exp(-0.5 * x * x):
                    out[i] = x
                    done = True
        i += 1
    return i, j


def _fast_normals(bitgen, n: int) -> np.ndarray:
    out = np.empty(n)
    done = 0
    carry = np.empty(0, dtype=np.uint64)  # the words of a normal left unfinished
    while done < n:
        # a slice at a time, so that the words stay in cache; every missing normal of it needs
        # at least one more word, the unfinished one at least one beyond its carried words:
        # never a word drawn that numpy would not have drawn
        stop = min(n, done + _SLICE)
        words = bitgen.random_raw(stop - done)
        if carry.size:
            words = np.concatenate((carry, words))
        done, used = _decode(words, out, done, stop, _KI, _WI, _FI, _R, _INV_R)
        carry = words[used:]
    return out


def _self_check() -> bool:
    # the fast path against numpy on a fixed seed, once per process (about 0.1 ms, plus the
    # kernel's load from numba's cache)
    n = 4 * FAST_FROM
    try:
        ours = _fast_normals(np.random.PCG64(20261222), n)
    except Exception:  # noqa: BLE001 - any failure of the fast path means: use numpy's
        return False
    ref = np.random.Generator(np.random.PCG64(20261222)).standard_normal(n)
    return bool(np.array_equal(ours.view(np.uint64), ref.view(np.uint64)))


def tables_known() -> bool:
    """Whether numba's tables are present and the ones this module was checked against (no
    compilation: the compile-ahead check asks this before the kernel exists)."""
    return bool(_tables) and tables_digest() == _TABLES_SHA256


def fast_path_available() -> bool:
    """Whether :func:`standard_normal` may use the compiled ziggurat in this process (the
    first call compiles it, or loads it from numba's cache, and runs the sampled check)."""
    global _checked
    if _checked is None:
        _checked = tables_known() and _self_check()
    return _checked


def standard_normal(rng: np.random.Generator, shape) -> np.ndarray:
    """``rng.standard_normal(shape)``: the same numbers, and ``rng`` left in the same state.

    Parameters
    ----------
    rng : the generator to draw from
    shape : int or tuple of ints

    Returns
    -------
    float64 array of ``shape``.
    """
    if isinstance(shape, (int, np.integer)):
        dims = (int(shape),)
    elif isinstance(shape, tuple):
        dims = shape
    else:  # None, lists, arrays: numpy's own reading of them
        return rng.standard_normal(shape)
    n = math.prod(dims)
    # numpy refuses a negative dimension before drawing anything, whatever the product
    if n < FAST_FROM or min(dims) < 0 or type(rng) is not np.random.Generator:
        return rng.standard_normal(shape)
    bitgen = rng.bit_generator
    if type(bitgen) not in _WORD_GENERATORS or not fast_path_available():
        return rng.standard_normal(shape)
    return _fast_normals(bitgen, n).reshape(dims)
