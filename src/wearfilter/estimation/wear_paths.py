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
  log-normal) as it goes (the draws, the increments and the running sum of
  ``numpy.cumsum`` along the steps, bit for bit, without any (T, n) array);
* :func:`scatter_source` / :func:`restore_source` -- what :func:`wear_paths` draws from: a
  PCG64 generator's state, whose stream (numpy's PCG64 step and standard normal ziggurat,
  inlined with the state in registers) is drawn about a third faster than through the
  generator, and the generator advanced to the state reached; any other bit generator is
  drawn through numba's implementation;
* :func:`normal_form` -- ``(kind, shape, loc, scale)`` of a frozen normal or log-normal
  ``scipy.stats`` law, the form in which :class:`wearfilter.wear.UncertainParameter`
  draws them (``loc + scale z`` or ``loc + scale exp(shape z)``).

The recommended import is::

    from wearfilter.estimation.wear_paths import fill_standard_normal, wear_paths
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic, overload
from numba.np.random._constants import (
    fi_double,
    ki_double,
    wi_double,
    ziggurat_nor_inv_r,
    ziggurat_nor_r,
)

__all__ = ["fill_standard_normal", "wear_paths", "normal_form", "scatter_source",
           "restore_source"]

_JIT = dict(cache=True, nogil=True, error_model="numpy")

# --------------------------------------------------------------------------------------------
# numpy's PCG64 and standard normal ziggurat, inlined (the generator state in registers)
# --------------------------------------------------------------------------------------------
#: the 128-bit multiplier of numpy's PCG64 (PCG_DEFAULT_MULTIPLIER_128)
_PCG_MULT = (2549297995355413924 << 64) + 4865540595714422341
_MASK64 = (1 << 64) - 1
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
        x = rabs * wi_double[idx]
        if sign:
            x = -x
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


def _draw(src, hi, lo, ih, il):  # pragma: no cover - compiled only (see the overload)
    raise NotImplementedError


@overload(_draw, inline="always")
def _draw_impl(src, hi, lo, ih, il):
    """A standard normal from ``src``: a PCG64 state array (inlined stream, the state in
    ``hi, lo``) or any numpy Generator (numba's implementation, through its bit generator)."""
    if isinstance(src, types.Array):
        return lambda src, hi, lo, ih, il: _pcg_normal(hi, lo, ih, il)
    return lambda src, hi, lo, ih, il: (src.standard_normal(), hi, lo)


def _state(src, i):  # pragma: no cover - compiled only
    raise NotImplementedError


@overload(_state, inline="always")
def _state_impl(src, i):
    if isinstance(src, types.Array):
        return lambda src, i: src[i]
    return lambda src, i: np.uint64(0)


def _set_state(src, hi, lo):  # pragma: no cover - compiled only
    raise NotImplementedError


@overload(_set_state, inline="always")
def _set_state_impl(src, hi, lo):
    if isinstance(src, types.Array):
        def impl(src, hi, lo):
            src[0] = hi
            src[1] = lo
        return impl
    return lambda src, hi, lo: None


def scatter_source(rng: np.random.Generator):
    """What :func:`wear_paths` draws from: the state ``[state_hi, state_lo, inc_hi, inc_lo]``
    (uint64) of a PCG64 generator (drawn inline, faster), else the generator itself.  Give
    the result back to :func:`restore_source` after the draws."""
    bg = rng.bit_generator
    if type(bg) is not np.random.PCG64:
        return rng
    s = bg.state["state"]
    a, b = int(s["state"]), int(s["inc"])
    return np.array([a >> 64, a & _MASK64, b >> 64, b & _MASK64], dtype=np.uint64)


def restore_source(rng: np.random.Generator, src) -> None:
    """Advance ``rng`` to the state reached by the draws from ``scatter_source(rng)``."""
    if src is rng:
        return
    bg = rng.bit_generator
    st = bg.state
    st["state"]["state"] = (int(src[0]) << 64) | int(src[1])
    bg.state = st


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


@numba.njit(**_JIT)
def wear_paths(src, lognormal, shape, loc, scale, K, gain, kox, wear0, cum, kcol, out):
    """Draw the engagement scatter and advance the wear paths over a block of steps, in one
    pass: ``out[t, j, 0] = (cum_j + sum_{i <= t} dh_ij) + wear0_j`` with
    ``dh_ij = (K_ij + kox_ij) g_i s_ij`` (no ``kox``: ``K_ij g_i s_ij``) and the scatter
    ``s_ij = loc + scale z_ij`` (normal) or ``loc + scale exp(shape z_ij)`` (log-normal),
    ``z_ij`` the generator's standard normals drawn step by step, path by path.

    The same numbers as ``rng.standard_normal((T, n))`` turned into the scatter with numpy
    (``z * shape``, ``exp``, ``* scale``, ``+ loc``) and summed as ``numpy.cumsum(axis=0)``,
    bit for bit, and the generator ends in the same state; no (T, n) array is formed.

    Parameters
    ----------
    src : numpy.random.Generator or (4,) uint64 ndarray
        Random source (advanced by ``T n`` standard normals): a generator, or the PCG64
        state of :func:`scatter_source` (updated in place; :func:`restore_source`).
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
    cum : (n,) ndarray [m]
        Wear gained before this block (zeros for the first); updated in place.
    kcol : (n,) or (0,) ndarray
        Written to ``out[t, j, 1]`` for every step (empty: column 1 is left alone).
    out : (T, n, d) ndarray
        Receives the wear in column 0.
    """
    T, n = out.shape[0], out.shape[1]
    per_step_k = K.shape[0] > 1
    has_ox = kox.shape[0] > 0
    per_path_ox = has_ox and kox.shape[1] > 1
    write_k = kcol.shape[0] > 0
    hi, lo, ih, il = _state(src, 0), _state(src, 1), _state(src, 2), _state(src, 3)
    for t in range(T):  # steps outside, paths inside: the order of the draws and of cumsum
        kt = t if per_step_k else 0
        gt = gain[t]
        for j in range(n):
            s, hi, lo = _draw(src, hi, lo, ih, il)
            if lognormal:
                s = math.exp(s * shape)
            s = s * scale + loc
            if has_ox:
                base = (K[kt, j] + kox[t, j if per_path_ox else 0]) * gt
            else:
                base = K[kt, j] * gt
            cum[j] += base * s
            out[t, j, 0] = cum[j] + wear0[j]
            if write_k:
                out[t, j, 1] = kcol[j]
    _set_state(src, hi, lo)


def normal_form(dist) -> tuple[str, float, float, float] | None:
    """``(kind, shape, loc, scale)`` of a frozen ``scipy.stats`` normal (``kind = "norm"``,
    shape 0) or log-normal (``"lognorm"``) law, else None."""
    name = getattr(getattr(dist, "dist", None), "name", None)
    if name not in ("norm", "lognorm"):
        return None
    shapes, loc, scale = dist.dist._parse_args(*dist.args, **dist.kwds)
    return name, (float(shapes[0]) if shapes else 0.0), float(loc), float(scale)
