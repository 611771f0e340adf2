"""Compiled pieces of the clutch wear forecast: standard normal draws and the wear paths.

Overview
--------
:meth:`ClutchWearModel.propagate <wearfilter.estimation.ClutchWearModel.propagate>`
advances thousands of forecast paths over hundreds of engagements at once.  Its random
draws and its cumulative sum run here, compiled:

* :func:`fill_standard_normal` -- standard normal variates from a
  :class:`numpy.random.Generator`, drawn in place by numba's implementation of the
  generator's own algorithm: the same numbers, in the same order, as
  ``rng.standard_normal(out.shape)`` (and the generator ends in the same state), about
  three times faster;
* :func:`wear_paths` -- ``wear_t = wear_0 + sum_{i <= t} (K + K_ox,i) g_i s_i`` for every
  path in one pass over the steps, drawing the engagement scatter ``s`` (normal or
  log-normal) as it goes (the running sum sequential along the steps, as ``numpy.cumsum``,
  without any (T, n) array).  The standard normals come from deterministic substreams, one
  per block of :data:`PATHS_PER_STREAM` paths: numpy's PCG64 step and standard normal
  ziggurat (inlined, the state in registers) on a stream seeded from a key
  (:func:`substream_key`, one draw of the caller's generator) and the block number, so the
  blocks can be shared out over threads (:func:`set_threads`) and the numbers still depend
  only on the seed;
* :func:`normal_form` -- ``(kind, shape, loc, scale)`` of a frozen normal or log-normal
  ``scipy.stats`` law, the form in which :class:`wearfilter.wear.UncertainParameter`
  draws them (``loc + scale z`` or ``loc + scale exp(shape z)``).

The recommended import is::

    from wearfilter.estimation.wear_paths import fill_standard_normal, wear_paths
"""

from __future__ import annotations

import math
import threading

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic
from numba.np.random._constants import (
    fi_double,
    ki_double,
    wi_double,
    ziggurat_nor_inv_r,
    ziggurat_nor_r,
)

__all__ = ["fill_standard_normal", "wear_paths", "normal_form", "substream_key",
           "set_threads", "get_threads", "PATHS_PER_STREAM"]

_JIT = dict(cache=True, nogil=True, error_model="numpy")

# --------------------------------------------------------------------------------------------
# numpy's PCG64 and standard normal ziggurat, inlined (the generator state in registers)
# --------------------------------------------------------------------------------------------
#: the 128-bit multiplier of numpy's PCG64 (PCG_DEFAULT_MULTIPLIER_128)
_PCG_MULT = (2549297995355413924 << 64) + 4865540595714422341
_U1, _U8, _U11, _U58, _U63 = (np.uint64(v) for v in (1, 8, 11, 58, 63))
_U_FF, _U_M52 = np.uint64(0xFF), np.uint64(0x000FFFFFFFFFFFFF)


@intrinsic
def _pcg_step(typingctx, hi, lo, inc_hi, inc_lo):
    """``state * MULT + inc`` modulo 2**128 on (high, low) 64-bit halves (one LLVM i128
    multiply-add): the state step of numpy's PCG64."""
    u64 = types.uint64
    sig = types.UniTuple(u64, 2)(u64, u64, u64, u64)

    def codegen(context, builder, signature, args):
        i128, i64 = ir.IntType(128), ir.IntType(64)
        c64 = ir.Constant(i128, 64)

        def wide(a, b):
            return builder.or_(builder.shl(builder.zext(a, i128), c64), builder.zext(b, i128))

        st = builder.add(builder.mul(wide(args[0], args[1]), ir.Constant(i128, _PCG_MULT)),
                         wide(args[2], args[3]))
        hi2 = builder.trunc(builder.lshr(st, c64), i64)
        return context.make_tuple(builder, signature.return_type, (hi2, builder.trunc(st, i64)))

    return sig, codegen


@numba.njit(inline="always")
def _next64(hi, lo, ih, il):
    """(next 64-bit output, new state halves) of PCG64 (XSL-RR output of the new state)."""
    hi, lo = _pcg_step(hi, lo, ih, il)
    v = hi ^ lo
    rot = hi >> _U58
    return (v >> rot) | (v << ((-rot) & _U63)), hi, lo


@numba.njit(inline="always")
def _next_double(hi, lo, ih, il):
    r, hi, lo = _next64(hi, lo, ih, il)
    return (r >> _U11) * (1.0 / 9007199254740992.0), hi, lo


@numba.njit(inline="always")
def _pcg_normal(hi, lo, ih, il):
    """(standard normal, new state halves): numpy's ziggurat (``random_standard_normal``)
    on the PCG64 stream, the numbers of ``Generator.standard_normal``."""
    while True:
        r, hi, lo = _next64(hi, lo, ih, il)
        idx = r & _U_FF
        r >>= _U8
        sign = r & _U1
        rabs = (r >> _U1) & _U_M52
        # the sign as a factor of +-1 (exact), not a branch: a random branch mispredicts
        # half of the time, and this one cost as much as the rest of the draw
        x = rabs * wi_double[idx] * (1.0 - 2.0 * np.float64(sign))
        if rabs < ki_double[idx]:
            return x, hi, lo
        if idx == 0:  # the tail beyond ziggurat_nor_r
            while True:
                d1, hi, lo = _next_double(hi, lo, ih, il)
                xx = -ziggurat_nor_inv_r * np.log1p(-d1)
                d2, hi, lo = _next_double(hi, lo, ih, il)
                yy = -np.log1p(-d2)
                if yy + yy > xx * xx:
                    if (rabs >> _U8) & _U1:
                        return -(ziggurat_nor_r + xx), hi, lo
                    return ziggurat_nor_r + xx, hi, lo
        else:
            d, hi, lo = _next_double(hi, lo, ih, il)
            if (fi_double[idx - 1] - fi_double[idx]) * d + fi_double[idx] < np.exp(-0.5 * x * x):
                return x, hi, lo


# --------------------------------------------------------------------------------------------
# deterministic substreams: one PCG64 stream per block of paths
# --------------------------------------------------------------------------------------------
#: paths per random substream: block ``b`` holds the paths ``[b P, (b + 1) P)``
PATHS_PER_STREAM = 64
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1, _MIX2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_U27, _U30, _U31 = np.uint64(27), np.uint64(30), np.uint64(31)
_U0 = np.uint64(0)


@numba.njit(inline="always")
def _splitmix64(x):
    """Output number ``x / golden`` of SplitMix64 (Steele, Lea and Flood 2014): the
    finaliser of the state ``x`` (a multiple of the golden-ratio increment past the seed)."""
    z = (x ^ (x >> _U30)) * _MIX1
    z = (z ^ (z >> _U27)) * _MIX2
    return z ^ (z >> _U31)


@numba.njit(inline="always")
def _substream(key, b):
    """PCG64 state ``(hi, lo, inc_hi, inc_lo)`` of substream ``b`` of ``key``: seeded as
    numpy seeds a PCG64 (``pcg_setseq_128_srandom_r``: state 0, increment ``2 seq + 1``, one
    step, add the initial state, one step) with ``initstate = (w0, w1)`` and ``initseq = (w2,
    w3)``, the outputs ``4 b .. 4 b + 3`` of SplitMix64 seeded with ``key``.  Distinct
    blocks get distinct increments, i.e. distinct PCG streams."""
    x = key + np.uint64(4 * b) * _GOLDEN
    w0 = _splitmix64(x + _GOLDEN)
    w1 = _splitmix64(x + np.uint64(2) * _GOLDEN)
    w2 = _splitmix64(x + np.uint64(3) * _GOLDEN)
    w3 = _splitmix64(x + np.uint64(4) * _GOLDEN)
    ih, il = (w2 << _U1) | (w3 >> _U63), (w3 << _U1) | _U1
    hi, lo = _pcg_step(_U0, _U0, ih, il)  # state 0: one step gives the increment
    lo2 = lo + w1
    hi = hi + w0 + (np.uint64(1) if lo2 < lo else _U0)
    hi, lo = _pcg_step(hi, lo2, ih, il)
    return hi, lo, ih, il


def substream_key(rng: np.random.Generator) -> np.uint64:
    """The key of the substreams of one :func:`wear_paths` call: one 64-bit draw of ``rng``
    (any bit generator), which advances it by that draw only."""
    return rng.integers(0, 2**64, dtype=np.uint64)


@numba.njit(**_JIT)
def _fill(g, flat):
    for i in range(flat.size):
        flat[i] = g.standard_normal()


def fill_standard_normal(rng: np.random.Generator, out: np.ndarray) -> np.ndarray:
    """Fill the C-contiguous float array ``out`` with standard normals from ``rng`` (in
    memory order, as ``rng.standard_normal(out.shape)`` would) and return it."""
    if not (out.flags.c_contiguous and out.dtype == np.float64):
        raise ValueError("out must be a C-contiguous float64 array")
    _fill(rng, out.reshape(-1))
    return out


# --------------------------------------------------------------------------------------------
# exp of a block of values, vectorisable (no library call): at most 1 ulp from math.exp
# --------------------------------------------------------------------------------------------
_LOG2E = 1.4426950408889634
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  # fdlibm's split
_ROUND = 6755399441055744.0  # 1.5 * 2**52: x + _ROUND rounds x to an integer in its low bits
_U1023, _U52 = np.uint64(1023), np.uint64(52)
#: Taylor coefficients 1 / k! (k = 2 .. 13): the remainder is below 5e-18 on |r| <= ln(2) / 2
_C = tuple(1.0 / math.factorial(k) for k in range(2, 14))
_C2, _C3, _C4, _C5, _C6, _C7, _C8, _C9, _C10, _C11, _C12, _C13 = _C
#: largest |x| of the polynomial path (2**k stays a normal number); beyond it math.exp
EXP_SAFE = 700.0


@numba.njit(inline="always")
def _exp_block(x, m, scale_bits, w):
    """``x[:m] = exp(x[:m])`` in place, the loops vectorisable: ``exp(x) = 2**k exp(r)`` with
    ``k`` the integer nearest ``x / ln 2`` and ``r = x - k ln 2`` (Cody-Waite, fdlibm's split
    of ln 2), ``exp(r)`` by its Taylor polynomial of degree 13 and ``2**k`` assembled in the
    exponent bits (``scale_bits``, a uint64 view of ``w``); at most 1 ulp from ``math.exp``
    (measured over 2e6 points per decade up to 700).  Values beyond :data:`EXP_SAFE` go to
    ``math.exp``."""
    big = False
    for i in range(m):
        xi = x[i]
        big |= math.fabs(xi) > EXP_SAFE
        w[i] = xi * _LOG2E + _ROUND
    if big:
        for i in range(m):
            x[i] = math.exp(x[i])
        return
    for i in range(m):
        kd = w[i] - _ROUND
        r = (x[i] - kd * _LN2_HI) - kd * _LN2_LO
        q = _C13 * r + _C12
        q = q * r + _C11
        q = q * r + _C10
        q = q * r + _C9
        q = q * r + _C8
        q = q * r + _C7
        q = q * r + _C6
        q = q * r + _C5
        q = q * r + _C4
        q = q * r + _C3
        q = q * r + _C2
        q = q * r + 1.0
        x[i] = q * r + 1.0
    for i in range(m):
        scale_bits[i] = (scale_bits[i] + _U1023) << _U52  # the low bits of w hold k
    for i in range(m):
        x[i] = x[i] * w[i]


@numba.njit(**_JIT)
def _wear_blocks(key, b0, b1, lognormal, shape, loc, scale, K, gain, kox, wear0, kcol, out):
    """:func:`wear_paths` for the path blocks ``b0 .. b1 - 1`` (compiled, no GIL)."""
    T, n = out.shape[0], out.shape[1]
    per_step_k = K.shape[0] > 1
    has_ox = kox.shape[0] > 0
    per_path_ox = has_ox and kox.shape[1] > 1
    write_k = kcol.shape[0] > 0
    P = PATHS_PER_STREAM
    cum, z, w, inc = np.empty(P), np.empty(P), np.empty(P), np.empty(P)
    bits = w.view(np.uint64)
    for b in range(b0, b1):
        hi, lo, ih, il = _substream(key, b)
        j0 = b * P
        m = min(n - j0, P)
        cum[:] = 0.0
        for t in range(T):  # steps outside, paths inside (the order of the draws)
            for i in range(m):
                z[i], hi, lo = _pcg_normal(hi, lo, ih, il)
            if lognormal:
                for i in range(m):
                    z[i] = z[i] * shape
                _exp_block(z, m, bits, w)
            kt = t if per_step_k else 0
            gt = gain[t]
            if not has_ox:  # the increment per unit scatter, branches outside the loops
                for i in range(m):
                    inc[i] = K[kt, j0 + i] * gt
            elif per_path_ox:
                for i in range(m):
                    inc[i] = (K[kt, j0 + i] + kox[t, j0 + i]) * gt
            else:
                ko = kox[t, 0]
                for i in range(m):
                    inc[i] = (K[kt, j0 + i] + ko) * gt
            for i in range(m):
                c = cum[i] + inc[i] * (z[i] * scale + loc)
                cum[i] = c
                out[t, j0 + i, 0] = c + wear0[j0 + i]
            if write_k:
                for i in range(m):
                    out[t, j0 + i, 1] = kcol[j0 + i]


#: path-steps (steps x paths) of a call below which :func:`wear_paths` uses one thread
MIN_THREADED_WORK = 1 << 16
#: threads of :func:`wear_paths` (see :func:`set_threads`); one by default
_threads = [1]


def set_threads(n: int) -> int:
    """Set the number of threads of :func:`wear_paths` (at least 1); return the previous
    one.  The numbers drawn do not depend on it.  The default is one: on a machine whose
    cores are busy with other work, the threads of a call wait for each other (the 2,000-path
    clutch forecast took 2.4 times as long with two threads on two shared cores), and a
    process pool already keeps the cores busy.  More threads pay on idle cores."""
    old = _threads[0]
    _threads[0] = max(1, int(n))
    return old


def get_threads() -> int:
    """The number of threads of :func:`wear_paths` (see :func:`set_threads`)."""
    return _threads[0]


def wear_paths(key, lognormal, shape, loc, scale, K, gain, kox, wear0, kcol, out) -> None:
    """Draw the engagement scatter and advance the wear paths over a block of steps, in one
    pass: ``out[t, j, 0] = sum_{i <= t} dh_ij + wear0_j`` with ``dh_ij = (K_ij + kox_ij) g_i
    s_ij`` (no ``kox``: ``K_ij g_i s_ij``) and the scatter ``s_ij = loc + scale z_ij``
    (normal) or ``loc + scale exp(shape z_ij)`` (log-normal), ``z_ij`` standard normals.

    Random numbers: the paths are taken in blocks of :data:`PATHS_PER_STREAM`; block ``b``
    draws from its own PCG64 stream (:func:`_substream` of ``key`` and ``b``), step by step,
    path by path within the block, with numpy's standard normal ziggurat (the algorithm of
    ``Generator.standard_normal``).  The blocks are shared out over :func:`get_threads`
    threads (calls of at least :data:`MIN_THREADED_WORK` path-steps); the numbers depend
    only on ``key`` and the inputs, not on the number of threads.  The running sum of each
    path is sequential over the steps (the order of ``numpy.cumsum``).

    Parameters
    ----------
    key : numpy.uint64
        Substream key (:func:`substream_key`).
    lognormal : bool
        Log-normal scatter (else normal).
    shape, loc, scale : float [-]
        The scatter law (``shape`` unused for a normal one).
    K : (1, n) or (T, n) ndarray [-]
        Wear coefficients (one row for all steps, or one per step).
    gain : (T,) ndarray [m]
        ``g_i = N_if W_i L_i / (3 H0 A_face)``.
    kox : (0, 0), (T, 1) or (T, n) ndarray [-]
        Oxidative coefficients (empty: none).
    wear0 : (n,) ndarray [m]
        Wear at the start of each path.
    kcol : (n,) or (0,) ndarray
        Written to ``out[t, j, 1]`` for every step (empty: column 1 is left alone).
    out : (T, n, d) ndarray
        Receives the wear in column 0.
    """
    key = np.uint64(key)
    args = (bool(lognormal), float(shape), float(loc), float(scale), K, gain, kox, wear0,
            kcol, out)
    nb = -(-out.shape[1] // PATHS_PER_STREAM)
    k = min(_threads[0], nb) if out.shape[0] * out.shape[1] >= MIN_THREADED_WORK else 1
    if k <= 1:
        _wear_blocks(key, 0, nb, *args)
        return
    cuts = [nb * i // k for i in range(k + 1)]
    errors = []

    def part(b0, b1):
        try:
            _wear_blocks(key, b0, b1, *args)
        except BaseException as exc:  # re-raised in the calling thread
            errors.append(exc)

    workers = [threading.Thread(target=part, args=(cuts[i], cuts[i + 1]))
               for i in range(1, k)]
    for w in workers:
        w.start()
    part(cuts[0], cuts[1])
    for w in workers:
        w.join()
    if errors:
        raise errors[0]


def normal_form(dist) -> tuple[str, float, float, float] | None:
    """``(kind, shape, loc, scale)`` of a frozen ``scipy.stats`` normal (``kind = "norm"``,
    shape 0) or log-normal (``"lognorm"``) law, else None."""
    name = getattr(getattr(dist, "dist", None), "name", None)
    if name not in ("norm", "lognorm"):
        return None
    shapes, loc, scale = dist.dist._parse_args(*dist.args, **dist.kwds)
    return name, (float(shapes[0]) if shapes else 0.0), float(loc), float(scale)
