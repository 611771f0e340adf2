"""Tests of the compiled forecast propagation (wear_paths): the law of the numpy evaluation,
reproducible from a seed whatever the number of threads, the vectorised exp."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from wearfilter.estimation import ClutchWearModel
from wearfilter.estimation import wear_paths as wp

U = {"load": 22_750.0, "sliding_distance": 11.84, "sliding_speed": 18.6, "temperature": 352.0}


def _numpy_propagate(m, x, us, g):
    """The forecast propagation evaluated with numpy only (an independent reference of the
    same law): the increments of ``increments`` drawn with numpy's generator, a cumsum."""
    K = x[:, 1]
    if m.K_noise > 0:
        steps = m.K_noise * g.standard_normal((len(us), x.shape[0]))
        K = x[None, :, 1] + np.cumsum(steps, axis=0) - steps
    dh = m.increments(K, us, rng=g, measured_inputs=False)
    return np.cumsum(dh, axis=0) + x[None, :, 0]


def _case(hot, n=3000, T=90):
    g0 = np.random.default_rng(3)
    x = np.column_stack([g0.uniform(0.0, 1e-3, n), g0.lognormal(np.log(2e-4), 0.2, n)])
    temps = g0.uniform(500.0, 600.0, T) if hot else g0.uniform(320.0, 420.0, T)
    us = [dict(U, load=float(w), temperature=float(t))
          for w, t in zip(g0.uniform(1e4, 3e4, T), temps)]
    return x, us


def _se_var(a):
    """Standard error of the sample variance of ``a``."""
    c = a - a.mean()
    return math.sqrt((np.mean(c ** 4) - np.mean(c ** 2) ** 2) / a.size)


@pytest.mark.parametrize("K_noise, hot", [(0.0, False), (0.0, True), (1e-6, False)])
def test_compiled_propagation_has_the_law_of_the_numpy_evaluation(monkeypatch, K_noise, hot):
    """The compiled propagation (scatter from per-block substreams) against the numpy
    evaluation from another seed (numpy's generator): the mean and the variance of the wear
    gained at a middle and at the last step agree within 4 standard errors of their
    difference.  Hot engagements (500-600 K) also draw the temperature error (the oxidative
    term is no longer negligible); K_noise > 0 makes K a random walk (per-step K)."""
    import wearfilter.estimation.clutch_model as cm

    m = ClutchWearModel(K_noise=K_noise)
    x, us = _case(hot)
    blocks, real = [], cm.wear_paths
    monkeypatch.setattr(cm, "wear_paths", lambda *a: blocks.append(real(*a)))
    p = m.propagate(x, us, rng=np.random.default_rng(11))
    assert len(blocks) == 1  # the compiled path ran (one call for all steps)
    q = _numpy_propagate(m, x, us, np.random.default_rng(12))
    for t in (44, len(us) - 1):
        a, b = p[t, :, 0] - x[:, 0], q[t] - x[:, 0]
        se = math.sqrt(a.var() / a.size + b.var() / b.size)
        assert abs(a.mean() - b.mean()) < 4 * se
        assert abs(a.var() - b.var()) < 4 * math.hypot(_se_var(a), _se_var(b))
    if K_noise == 0:
        np.testing.assert_array_equal(p[:, :, 1], np.broadcast_to(x[:, 1], p.shape[:2]))


def test_compiled_scatter_draws_follow_their_law():
    """The scatter recovered from the increments (constant conditions, no oxidation, K
    fixed per path: ``dh = K g s``) follows the model's log-normal law (Kolmogorov-Smirnov
    test; mean and variance within 4 standard errors) and is uncorrelated along the steps
    and across paths, also across the boundary of two substream blocks."""
    m = ClutchWearModel()
    n, T = 1000, 300  # 16 blocks of 64 paths (the last one short)
    x = np.column_stack([np.zeros(n), np.full(n, 2e-4)])
    p = m.propagate(x, [U] * T, rng=np.random.default_rng(5))
    g = m.F(U)[0, 1]
    s = np.diff(np.concatenate([x[None, :, 0], p[:, :, 0]]), axis=0) / (g * 2e-4)
    law = m._eng["scatter"].dist
    flat = s.ravel()
    assert stats.kstest(flat, law.cdf).pvalue > 1e-3
    assert abs(flat.mean() - law.mean()) < 4 * law.std() / math.sqrt(flat.size)
    assert abs(flat.var() - law.var()) < 4 * _se_var(flat)
    z = (s - s.mean()) / s.std()
    lim = 4 / math.sqrt(z.size)
    assert abs(np.mean(z[1:] * z[:-1])) < lim  # along the steps
    assert abs(np.mean(z[:, 1:] * z[:, :-1])) < lim  # neighbouring paths
    edge = wp.PATHS_PER_STREAM
    r = np.corrcoef(z[:, edge - 1], z[:, edge])[0, 1]  # across the first block boundary
    assert abs(r) < 4 / math.sqrt(T)


@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.MT19937])
def test_same_seed_same_paths_whatever_the_threads(bit_generator):
    """The same seed gives the same paths bit for bit with 1, 2 or 3 threads (the substream
    of a block depends on the key and the block only), and the generator ends in the same
    state; another seed gives other paths.  Any bit generator keys the substreams."""
    m = ClutchWearModel()
    x, us = _case(hot=True, n=1000, T=80)  # 80 000 path-steps: threaded when asked
    assert len(us) * x.shape[0] >= wp.MIN_THREADED_WORK
    old = wp.get_threads()
    try:
        runs = []
        for k in (1, 2, 3):
            wp.set_threads(k)
            g = np.random.Generator(bit_generator(8))
            runs.append((m.propagate(x, us, rng=g), g.random()))
    finally:
        wp.set_threads(old)
    for p, end in runs[1:]:
        np.testing.assert_array_equal(p, runs[0][0])
        assert end == runs[0][1]
    other = m.propagate(x, us, rng=np.random.Generator(bit_generator(9)))
    assert not np.array_equal(other[:, :, 0], runs[0][0][:, :, 0])
    assert wp.set_threads(0) == old and wp.get_threads() == 1  # at least one thread
    wp.set_threads(old)


def test_substream_blocks_do_not_depend_on_the_other_paths():
    """A block's paths are drawn from its own substream: the first 64 paths of a call are
    the same whether 64 or 200 paths are propagated (the same key), so sharing blocks out
    over threads cannot change them; the blocks differ from each other."""
    P = wp.PATHS_PER_STREAM
    T = 30
    gain = np.full(T, 1e-3)

    def paths(n, key=7):
        out = np.empty((T, n, 2))
        wp.wear_paths(np.uint64(key), True, 0.3, 0.0, 1.0, np.full((1, n), 2e-4), gain,
                      np.empty((0, 0)), np.zeros(n), np.full(n, 2e-4), out)
        return out

    a, b = paths(P), paths(200)
    np.testing.assert_array_equal(a, b[:, :P])
    assert not np.array_equal(b[:, :P, 0], b[:, P:2 * P, 0])
    np.testing.assert_array_equal(b[:, :, 1], 2e-4)
    assert not np.array_equal(paths(P, key=8)[:, :, 0], a[:, :, 0])


def test_vectorised_exp_is_within_one_ulp():
    """The block exp of the log-normal scatter is within 1 ulp of the C library's exp
    (``math.exp``, glibc's, correctly rounded in nearly every case) over [-745, 710] (beyond
    EXP_SAFE it is math.exp itself), with exact values at 0.  Not numpy's exp: its SIMD
    kernels differ by CPU (numpy 1.26 with AVX-512 is itself up to 1 ulp from libm's, and
    2 ulp from ours in a few of 200,000 points)."""
    import numba

    @numba.njit
    def block_exp(x):
        y = x.copy()
        w = np.empty(x.size)
        for i0 in range(0, x.size, 64):
            m = min(64, x.size - i0)
            zz, ww = y[i0:i0 + 64].copy(), w[:64]
            wp._exp_block(zz, m, ww.view(np.uint64), ww)
            y[i0:i0 + m] = zz[:m]
        return y

    g = np.random.default_rng(0)
    for lim in (1.0, 30.0, 700.0):
        x = g.uniform(-lim, lim, 200_000)
        y, ref = block_exp(x), np.array([math.exp(v) for v in x])
        assert np.max(np.abs(y - ref) / np.spacing(ref)) <= 1.0
    edge = np.array([0.0, -0.0, 699.9, -699.9, 705.0, -740.0, 709.7])
    np.testing.assert_array_equal(block_exp(edge)[:2], 1.0)
    ref = np.array([math.exp(v) for v in edge])
    assert np.all(np.abs(block_exp(edge) - ref) <= np.spacing(ref))
