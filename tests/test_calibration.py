"""Calibration checked both ways: interval coverage of the filters with bands derived from
the number of independent runs (sized so that 86 % against a nominal 90 % fails), PIT
uniformity, run-level counting of the correlated forecasts of one run, and the non-linear
growth filters against the exact posterior of the same runs.

Every truth is drawn from the model's prior, so the exact posterior covers at the nominal
level (Bayesian coverage); the tests count runs, the independent units.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from wearfilter.estimation import (
    ExponentialGrowthModel,
    ExtendedKalmanFilter,
    KalmanFilter,
    LinearDriftModel,
    ParticleFilter,
    UnscentedKalmanFilter,
)
from wearfilter.util import child_seeds

#: two-sided 99 % normal quantile: a calibrated estimator fails a band 1 % of the time
Z = float(stats.norm.ppf(0.995))
#: the coverage that a 90 % check must reject
BAD = 0.86


def runs_to_reject(nominal: float, bad: float, z: float = Z, margin: float = 0.005) -> int:
    """Smallest number of independent runs whose band ``nominal +- z sd`` excludes
    ``bad`` by ``margin``: ``n >= (z sqrt(p (1 - p)) / (|p - bad| - margin))^2``."""
    return math.ceil((z * math.sqrt(nominal * (1 - nominal)) / (abs(nominal - bad) - margin))
                     ** 2)


def band(nominal: float, n: int, z: float = Z) -> tuple[float, float]:
    """The two-sided band of a share counted over ``n`` independent runs."""
    sd = math.sqrt(nominal * (1 - nominal) / n)
    return nominal - z * sd, nominal + z * sd


N_RUNS = runs_to_reject(0.9, BAD)


def test_the_band_rejects_86_percent_both_sides():
    lo, hi = band(0.9, N_RUNS)
    assert lo > BAD and hi < 0.9 + (0.9 - BAD)  # 86 % and 94 % both fail
    assert N_RUNS < 600  # affordable in the default suite
    lo50, hi50 = band(0.5, N_RUNS)
    assert hi50 - lo50 < 0.12


# --------------------------------------------------------------------------------------------
# a linear-Gaussian degradation model: the Kalman filter is the exact posterior
# --------------------------------------------------------------------------------------------
def _drift():
    return LinearDriftModel(0.0, 1.0, level0_std=0.5, rate0_std=0.3, level_noise=0.2,
                            measurement_std=1.0, threshold=40.0)


def _rate_posteriors(n_runs: int, seed: int, T: int = 15):
    """(truth, posterior mean, posterior sd) of the static rate after T readings."""
    m = _drift()
    kf = KalmanFilter(m)
    out = np.empty((n_runs, 3))
    for i, ss in enumerate(child_seeds(seed, n_runs)):
        states, ys = m.simulate(T, rng=np.random.default_rng(ss))
        b = kf.run(ys, quantiles=None).belief
        out[i] = states[-1, 1], b.mean[1], b.std[1]
    return out


def _hits(post: np.ndarray, level: float, scale: float = 1.0) -> float:
    z = stats.norm.ppf(0.5 + level / 2)
    return float(np.mean(np.abs(post[:, 0] - post[:, 1]) <= z * scale * post[:, 2]))


@pytest.fixture(scope="module")
def rate_posteriors():
    return _rate_posteriors(N_RUNS, seed=2024)


@pytest.mark.parametrize("level", [0.5, 0.9])
def test_kalman_coverage_is_nominal_on_both_sides(rate_posteriors, level):
    lo, hi = band(level, N_RUNS)
    assert lo <= _hits(rate_posteriors, level) <= hi


@pytest.mark.parametrize("scale", [0.75, 1.4])
def test_the_coverage_check_rejects_too_narrow_and_too_wide_intervals(rate_posteriors, scale):
    # the same runs with the posterior sd scaled: 90 % intervals then cover about 80 % or
    # 98 %, which the band must reject (the check can fail, on either side)
    lo, hi = band(0.9, N_RUNS)
    cov = _hits(rate_posteriors, 0.9, scale)
    assert not lo <= cov <= hi, cov


def _pit_p_value(post: np.ndarray, scale: float = 1.0) -> float:
    pit = stats.norm.cdf(post[:, 0], post[:, 1], scale * post[:, 2])
    return float(stats.kstest(pit, "uniform").pvalue)


def test_pit_is_uniform_for_the_exact_posterior(rate_posteriors):
    assert _pit_p_value(rate_posteriors) > 0.01


@pytest.mark.parametrize("scale", [0.75, 1.4])
def test_pit_check_rejects_miscalibrated_posteriors(rate_posteriors, scale):
    assert _pit_p_value(rate_posteriors, scale) < 0.01


# --------------------------------------------------------------------------------------------
# several intervals per run, correlated, counted at the run level
# --------------------------------------------------------------------------------------------
def _run_level_hits(n_runs: int, seed: int, points=(4, 8, 12, 16, 20)):
    """(n_runs, len(points)) hits of the 90 % interval of the static rate after each number
    of readings: the intervals of one run share its truth and its readings."""
    m = _drift()
    kf = KalmanFilter(m)
    z = stats.norm.ppf(0.95)
    out = np.empty((n_runs, len(points)), dtype=bool)
    for i, ss in enumerate(child_seeds(seed, n_runs)):
        states, ys = m.simulate(max(points), rng=np.random.default_rng(ss))
        h = kf.run(ys, keep=points, quantiles=None)
        for j, k in enumerate(points):
            b = h.belief_at(k)
            out[i, j] = abs(b.mean[1] - states[-1, 1]) <= z * b.std[1]
    return out


def test_coverage_counted_at_the_run_level():
    hits = _run_level_hits(N_RUNS, seed=5)
    shares = hits.mean(axis=1)  # per run
    pooled = float(shares.mean())
    se_run = float(shares.std(ddof=1) / math.sqrt(shares.size))
    se_naive = math.sqrt(pooled * (1 - pooled) / hits.size)
    # the intervals of one run err together: counted per interval, the band would be too
    # narrow (the design effect is well above 1)
    assert se_run > 1.2 * se_naive, (se_run, se_naive)
    assert abs(pooled - 0.9) <= Z * se_run, (pooled, se_run)


# --------------------------------------------------------------------------------------------
# non-linear growth: the filters against the exact posterior of the same runs
# --------------------------------------------------------------------------------------------
def exact_log_rate_posterior(m: ExponentialGrowthModel, ys: np.ndarray, n_grid: int = 2001):
    """Exact posterior of the log growth rate on a grid: given the rate the model is
    linear-Gaussian in the level, so the Kalman filter gives the exact marginal likelihood
    of each grid value.  Returns (grid, normalised weights)."""
    b0 = m.initial_belief()
    mu0, s0 = float(b0.mean[1]), float(b0.std[1])
    grid = np.linspace(mu0 - 6 * s0, mu0 + 6 * s0, n_grid)
    a = np.exp(np.exp(grid))
    mu = np.full(n_grid, float(b0.mean[0]))
    P = np.full(n_grid, float(b0.cov[0, 0]))
    q, r = m.process_std ** 2, m.measurement_std ** 2
    ll = -0.5 * ((grid - mu0) / s0) ** 2
    for y in ys[:, 0]:  # loop over the readings, vectorised over the grid
        mu, P = a * mu, a * a * P + q
        S = P + r
        ll += -0.5 * ((y - mu) ** 2 / S + np.log(S))
        K = P / S
        mu, P = mu + K * (y - mu), (1 - K) * P
    w = np.exp(ll - ll.max())
    return grid, w / w.sum()


def _growth_runs(n_runs: int, seed: int, T: int = 30, n_particles: int = 1000):
    m = ExponentialGrowthModel()
    out = {k: [] for k in ("exact", "ekf", "ukf", "pf")}
    theta = []
    for ss in child_seeds(seed, n_runs):
        g = np.random.default_rng(ss)
        states, ys = m.simulate(T, rng=g)
        theta.append(states[-1, 1])
        grid, w = exact_log_rate_posterior(m, ys)
        c = np.cumsum(w)
        out["exact"].append((grid[np.searchsorted(c, 0.05)], grid[np.searchsorted(c, 0.95)]))
        for key, f in (("ekf", ExtendedKalmanFilter(m)), ("ukf", UnscentedKalmanFilter(m)),
                       ("pf", ParticleFilter(m, n_particles, rng=g))):
            last = f.run(ys).table.iloc[-1]
            out[key].append((last.log_rate_q05, last.log_rate_q95))
    th = np.asarray(theta)
    return {k: (np.asarray(v)[:, 0] <= th) & (th <= np.asarray(v)[:, 1])
            for k, v in out.items()}


@pytest.fixture(scope="module")
def growth_hits():
    return _growth_runs(N_RUNS, seed=31)


def test_exact_growth_posterior_covers_at_the_nominal_level(growth_hits):
    # the harness: simulation and exact posterior agree, so the band holds for the exact
    lo, hi = band(0.9, N_RUNS)
    assert lo <= growth_hits["exact"].mean() <= hi


@pytest.mark.parametrize("key", ["ukf", "pf", "ekf"])
def test_growth_filters_cover_like_the_exact_posterior(growth_hits, key):
    # paired on the same runs (McNemar): the filter's interval may only disagree with the
    # exact one by chance, and its coverage must lie in the nominal band
    ex, f = growth_hits["exact"], growth_hits[key]
    discordant = int(np.sum(ex != f))
    assert abs(int(f.sum()) - int(ex.sum())) <= Z * math.sqrt(max(discordant, 1)), key
    lo, hi = band(0.9, N_RUNS)
    assert lo <= f.mean() <= hi, (key, f.mean())
