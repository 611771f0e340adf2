"""The history-length-dependent error of the calibrated usage projection
(:class:`wearfilter.evaluation.clutch_source.ProjectionError`)."""

import math

import numpy as np
import pytest

from wearfilter.evaluation.clutch_source import ProjectionError, fit_projection_error


def _points(sd_of_log_k, n_units=6, seed=0):
    rng = np.random.default_rng(seed)
    lk, er, un = [], [], []
    for u in range(n_units):
        for f in (0.2, 0.4, 0.6, 0.8, 0.9):
            x = math.log(f * rng.uniform(900.0, 1500.0))
            lk.append(x)
            er.append(sd_of_log_k(x) * rng.standard_normal())
            un.append(u)
    return np.array(lk), np.array(er), np.array(un)


def test_constant_errors_give_one_sd():
    """Errors of one sd at every history length: the leave-one-unit-out score picks the
    constant model (infinite bandwidth) and sd(k) is the pooled root-mean-square."""
    lk, er, un = _points(lambda x: 0.04)
    pe = fit_projection_error(lk, er, un)
    assert math.isinf(pe.bandwidth)
    rms = float(np.sqrt(np.mean(er ** 2)))
    assert pe.pooled == pytest.approx(rms)
    assert pe.sd(150) == pytest.approx(rms) and pe.sd(1200) == pytest.approx(rms)


def test_errors_that_shrink_with_the_history_are_followed():
    """Errors of sd 0.08 early (k < 400) and 0.01 late: a finite bandwidth is chosen and
    sd(k) is within a factor 1.6 of the truth at both ends (30 points in each regime: the
    relative error of an RMS of n normal draws is about 1 / sqrt(2 n) = 13 %)."""
    lk, er, un = _points(lambda x: 0.08 if x < math.log(400.0) else 0.01, n_units=12)
    pe = fit_projection_error(lk, er, un)
    assert math.isfinite(pe.bandwidth)
    assert 0.08 / 1.6 < pe.sd(220) < 0.08 * 1.6
    assert 0.01 / 1.6 < pe.sd(1100) < 0.01 * 1.6
    # far from every point (all kernel weights underflow): the nearest point's error
    far = ProjectionError((math.log(100.0), math.log(1000.0)), (0.05, -0.02), 0.15)
    assert far.sd(10 ** 9) == pytest.approx(0.02, rel=1e-12)
    assert far.sd(1) == pytest.approx(0.05, rel=1e-12)


def test_empty_and_bad_input():
    assert ProjectionError().sd(100) == 0.0 and ProjectionError().pooled == 0.0
    with pytest.raises(ValueError, match="same number"):
        fit_projection_error([1.0, 2.0], [0.1], [0, 1])
    with pytest.raises(ValueError, match="finite"):
        fit_projection_error([1.0, np.nan], [0.1, 0.2], [0, 1])
