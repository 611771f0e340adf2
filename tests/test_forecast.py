"""Tests of prognostics.forecast: forecast_rul's crossings, returned paths and RUL law."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.special import gammaincc

from wearfilter.estimation import GaussianBelief, LinearDriftModel, StateSpaceModel
from wearfilter.prognostics import UsageScenarios, forecast_rul, future_inputs
from wearfilter.util import as_generator


def _drift(threshold=50.0, level_noise=0.2, rate0_std=0.1):
    return LinearDriftModel(0.0, 1.0, level0_std=0.5, rate0_std=rate0_std,
                            level_noise=level_noise, threshold=threshold)


def _leading_valid(paths):
    """Number of leading non-NaN rows per column, and whether any value follows a NaN."""
    nan = np.isnan(paths)
    first_nan = np.where(nan.any(axis=0), nan.argmax(axis=0), paths.shape[0])
    after = np.arange(paths.shape[0])[:, None] >= first_nan[None, :]
    return first_nan, bool(np.any(~nan & after))


# ---------------------------------------------------------------------------- returned paths
@pytest.mark.parametrize("n_samples", [100, 300])
def test_return_paths_holds_every_requested_path_up_to_its_crossing(n_samples):
    m = _drift()
    thr = m.threshold[1]
    d, paths = forecast_rul(m.initial_belief(), m, None, n_samples=n_samples, horizon=1000,
                            rng=5, return_paths=80)
    assert paths.shape[1] == 80
    assert not np.isnan(paths).all(axis=0).any()  # every requested path is there
    n_valid, value_after_nan = _leading_valid(paths)
    assert not value_after_nan  # NaN from the crossing on, nothing after
    assert not d.censored[:80].any()
    # the path of column j has exactly RUL_j steps: below the threshold before, at or
    # above it on the crossing step
    np.testing.assert_array_equal(n_valid, d.samples[:80])
    cols = np.arange(80)
    assert np.all(paths[n_valid - 1, cols] >= thr)
    below = np.arange(paths.shape[0])[:, None] < (n_valid - 1)[None, :]
    assert np.all(paths[below] < thr)
    assert paths.shape[0] == n_valid.max()  # no trailing all-NaN rows


def test_return_paths_values_are_the_model_path():
    # noise-free level, random rate: path k of sample j is level_j + rate_j (k + 1), built by
    # the same repeated addition the transition does (F x with dt = 1, zero noise)
    m = LinearDriftModel(0.0, 1.0, level0_std=0.3, rate0_std=0.05, level_noise=0.0,
                         threshold=40.0)
    b = m.initial_belief()
    d, paths = forecast_rul(b, m, None, n_samples=50, horizon=500, rng=7, return_paths=50)
    x0 = b.sample(50, rng=np.random.default_rng(7))  # the draws forecast_rul starts from
    ref = np.empty((paths.shape[0], 50))
    lvl = x0[:, 0].copy()
    for k in range(paths.shape[0]):
        lvl = lvl + x0[:, 1]
        ref[k] = lvl
    n_valid, _ = _leading_valid(paths)
    mask = np.arange(paths.shape[0])[:, None] < n_valid[None, :]
    np.testing.assert_array_equal(paths[mask], ref[mask])
    # and the crossing step is the first k with level >= threshold
    np.testing.assert_array_equal(d.samples, np.argmax(ref >= 40.0, axis=0) + 1.0)


def test_return_paths_censored_already_failed_and_few_paths():
    m = _drift(threshold=50.0)
    # sample 0 starts past the threshold (all NaN), sample 1 never reaches it within 20 steps
    belief = GaussianBelief([60.0, 1.0], np.diag([1e-12, 1e-12]), m.state_names)
    d, paths = forecast_rul(belief, m, None, n_samples=3, horizon=20, rng=0, return_paths=10)
    assert paths.shape == (0, 3) and d.samples.tolist() == [0.0, 0.0, 0.0]
    slow = GaussianBelief([0.0, 1.0], np.diag([1e-12, 1e-12]), m.state_names)
    d, paths = forecast_rul(slow, m, None, n_samples=4, horizon=20, rng=0, return_paths=2)
    assert d.censored.all() and paths.shape == (20, 2) and not np.isnan(paths).any()
    # unscented: 2d + 1 = 5 paths, fewer than asked
    d, paths = forecast_rul(m.initial_belief(), m, None, method="unscented", horizon=1000,
                            rng=0, return_paths=10)
    assert paths.shape[1] == 5 and not _leading_valid(paths)[1]


def test_return_paths_with_usage_scenarios():
    m = _drift(threshold=29.5, level_noise=0.0, rate0_std=0.0)
    m0 = m.initial_belief()
    point = GaussianBelief(m0.mean, np.diag([1e-30, 1e-30]), m.state_names)
    # scenario 0: dt = 1 per step, scenario 1: dt = 2 per step (twice as fast)
    sc = UsageScenarios(({"dt": 1.0}, {"dt": 2.0}))
    d, paths = forecast_rul(point, m, sc, n_samples=6, horizon=100, rng=0, return_paths=6)
    np.testing.assert_array_equal(d.samples, [30.0, 15.0] * 3)
    n_valid, after = _leading_valid(paths)
    assert not after and n_valid.tolist() == [30, 15] * 3


# ---------------------------------------------------------------------------- RUL law
class GammaProcess(StateSpaceModel):
    """Gamma-process degradation: x_{k+1} = x_k + G_k, G_k ~ Gamma(alpha, beta) i.i.d.

    From x_0 = 0 the level after k steps is Gamma(k alpha, beta), so the first-passage step
    of the threshold h has the closed form P(RUL <= k) = P(x_k >= h) = Q(k alpha, h / beta)
    (Q the regularised upper incomplete gamma function).  ``block_propagate`` gives the
    model its own all-steps-at-once ``propagate`` (like the clutch model) instead of the
    default loop over ``transition``.
    """

    def __init__(self, alpha=0.5, beta=1.0, h=100.0, block_propagate=False):
        super().__init__(state_names=("x",), measurement_names=("y",), threshold=("x", h))
        self.alpha, self.beta, self.block_propagate = alpha, beta, block_propagate

    def initial_belief(self):
        return GaussianBelief([0.0], [[0.0]], self.state_names)

    def transition_mean(self, x, u=None):
        return x + self.alpha * self.beta

    def transition(self, x, u=None, *, rng=None, eps=None):
        return x + as_generator(rng).gamma(self.alpha, self.beta, size=x.shape)

    def propagate(self, x, inputs, *, rng=None):
        if not self.block_propagate:
            return super().propagate(x, inputs, rng=rng)
        g = as_generator(rng).gamma(self.alpha, self.beta, size=(len(inputs),) + x.shape)
        return x[None] + np.cumsum(g, axis=0)

    def measure(self, x, u=None):
        return x

    def measurement_cov(self, u=None):
        return np.eye(1)

    def rul_cdf(self, k):
        """Exact P(RUL <= k), k >= 1 (RUL >= 1 since x_0 = 0 < h)."""
        return gammaincc(np.asarray(k, dtype=float) * self.alpha, self.thr / self.beta)

    @property
    def thr(self):
        return self.threshold[1]


@pytest.mark.parametrize(
    ("block_propagate", "block", "chunk", "n"),
    [(True, 64, 2048, 40_000), (False, 64, 2048, 40_000), (True, 1, 5000, 40_000),
     (True, 7, 333, 40_000), (True, 500, 2048, 40_000)],
)
def test_rul_law_is_the_closed_form_first_passage(block_propagate, block, chunk, n):
    """The empirical CDF of n independent paths against the exact first-passage CDF: at
    each step k of a grid, n F_n(k) ~ Binomial(n, F(k)), so |F_n(k) - F(k)| stays within
    4 binomial standard errors sqrt(F (1 - F) / n) (12 grid points: a false alarm about once
    in 1,300 runs); the mean within 4 standard errors sd / sqrt(n), with the exact mean
    sum_k P(RUL > k).  One step of bias (an off-by-one crossing) moves the mean by 1 step,
    10 standard errors (sd = 20 steps, n = 40,000), and F_n at the centre by about 8."""
    m = GammaProcess(block_propagate=block_propagate)
    d = forecast_rul(m.initial_belief(), m, None, n_samples=n, horizon=2000, rng=11,
                     block=block, chunk=chunk)
    assert not d.censored.any()
    k = np.arange(1, 2001)
    F = m.rul_cdf(k)
    assert F[-1] == pytest.approx(1.0, abs=1e-12)
    grid = np.arange(165, 241, 7)
    Fg = m.rul_cdf(grid)
    se = np.sqrt(Fg * (1.0 - Fg) / n)
    np.testing.assert_array_less(np.abs(d.cdf(grid) - Fg), 4.0 * se)
    surv = np.concatenate(([1.0], 1.0 - F[:-1]))  # P(RUL > j), j = 0 .. 1999
    j = np.arange(surv.size)
    mean = surv.sum()  # E[RUL] = sum_j P(RUL > j); E[RUL^2] = sum_j (2 j + 1) P(RUL > j)
    sd = np.sqrt(np.sum((2 * j + 1) * surv) - mean**2)
    assert abs(d.mean - mean) < 4.0 * sd / np.sqrt(n), (d.mean, mean, sd)


def test_censored_fraction_is_the_closed_form_survival():
    """Paths still below h at the horizon H are censored: their fraction is
    Binomial(n, 1 - F(H)) / n, within 4 binomial standard errors."""
    m = GammaProcess(block_propagate=True)
    n, H = 20_000, 195
    d = forecast_rul(m.initial_belief(), m, None, n_samples=n, horizon=H, rng=3)
    p = 1.0 - m.rul_cdf(H)
    assert abs(d.censored_fraction - p) < 4.0 * np.sqrt(p * (1 - p) / n)
    assert d.horizon == H and np.all(d.samples[d.censored] == H)


# ---------------------------------------------------------------------------- future usage
def test_table_rows_are_the_records_of_the_table():
    table = pd.DataFrame({
        "load": np.arange(5.0) / 3.0, "n": np.arange(5), "wet": [True, False] * 2 + [True],
        "tag": list("abcde"), "opt": pd.array([1, None, 3, 4, 5], dtype="Int64"),
        "t": pd.date_range("2020-01-01", periods=5), "f32": np.arange(5, dtype=np.float32) / 3,
    })
    rows = future_inputs(None, table, 10)
    records = table.to_dict("records")
    for k in range(12):  # cyclic beyond the table
        got, want = rows(k), records[k % 5]
        assert list(got) == list(want)
        for key, value in want.items():
            assert type(got[key]) is type(value) and (got[key] is value or got[key] == value)
    with pytest.raises(ValueError, match="future_usage is empty"):
        future_inputs(None, table.iloc[:0], 10)


def test_step_inputs_are_the_rows_of_the_usage():
    """The steps handed to a block propagation are the usage's mappings (cyclic beyond a
    table) and, for a table, the same values as columns (None for a missing or
    non-numeric column, or a usage that is not a table)."""
    from wearfilter.prognostics.forecast import _StepInputs

    table = pd.DataFrame({"load": np.arange(5.0) / 3.0, "n": np.arange(5),
                          "tag": list("abcde")})
    rows = future_inputs(None, table, 10)
    for k0, b in ((0, 5), (1, 3), (3, 6), (7, 2)):  # within the table and wrapping round
        steps = _StepInputs(rows, k0, b)
        assert len(steps) == b and list(steps) == [rows(k0 + i) for i in range(b)]
        assert steps[-1] == rows(k0 + b - 1)
        assert steps[1:3] == [rows(k0 + i) for i in range(1, min(b, 3))]
        want = np.array([[rows(k0 + i)[c] for c in ("n", "load")] for i in range(b)], float)
        np.testing.assert_array_equal(steps.as_array(("n", "load")), want)
        assert steps.as_array(("load", "tag")) is None
        assert steps.as_array(("load", "speed")) is None
    with pytest.raises(IndexError):
        _StepInputs(rows, 0, 3)[3]
    assert _StepInputs(lambda k: {"load": 1.0}, 0, 2).as_array(("load",)) is None


def test_blocks_respect_the_memory_cap():
    """No call propagates more than 2**22 numbers (steps x paths x states), however many
    paths go into one chunk."""
    m = GammaProcess(block_propagate=True, h=30.0)
    calls = []
    prop = m.propagate

    def spy(x, inputs, *, rng=None):
        calls.append(len(inputs) * x.size)
        return prop(x, inputs, rng=rng)

    m.propagate = spy
    d = forecast_rul(m.initial_belief(), m, None, n_samples=120_000, horizon=2000, rng=0,
                     chunk=120_000)
    assert not d.censored.any() and max(calls) <= 1 << 22 and len(calls) > 2
