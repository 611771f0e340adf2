"""The history-length-dependent error of the calibrated usage projection
(:class:`wearfilter.evaluation.projection.ProjectionError`) and its use in the clutch
forecasts' future usage."""

import math

import numpy as np
import pytest

from wearfilter.evaluation.projection import ProjectionError, fit_projection_error


def _points(sd_of_log_k, n_units=6, seed=0, bias=0.0):
    rng = np.random.default_rng(seed)
    lk, er, un = [], [], []
    for u in range(n_units):
        for f in (0.2, 0.4, 0.6, 0.8, 0.9):
            x = math.log(f * rng.uniform(900.0, 1500.0))
            lk.append(x)
            er.append(bias + sd_of_log_k(x) * rng.standard_normal())
            un.append(u)
    return np.array(lk), np.array(er), np.array(un)


def test_constant_errors_give_one_sd():
    """Errors of one sd at every history length: the leave-one-unit-out score picks the
    constant model (infinite bandwidth) and sd(k) is the pooled root-mean-square; over
    seeds, a bias-corrected form may win by chance, but never with a mean further than 3
    standard errors (0.04 / sqrt(30)) from 0."""
    for seed in range(1, 8):
        pe = fit_projection_error(*_points(lambda x: 0.04, seed=seed))
        assert abs(pe.mean(500)) < 3 * 0.04 / math.sqrt(30)
    lk, er, un = _points(lambda x: 0.04, seed=2)
    pe = fit_projection_error(lk, er, un)
    assert math.isinf(pe.bandwidth) and not pe.biased
    assert pe.mean(150) == 0.0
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


def test_a_bias_the_fleet_shares_is_corrected():
    """Errors of mean 0.05 and sd 0.01 in every unit: the bias-corrected form is chosen, its
    mean is within 4 standard errors (0.01 / sqrt(n), n = 60) of 0.05 and its sd within a
    factor 1.6 of 0.01 (the zero-mean form would give an sd of 0.051 and no shift)."""
    lk, er, un = _points(lambda x: 0.01, n_units=12, bias=0.05)
    pe = fit_projection_error(lk, er, un)
    assert pe.biased
    for k in (200, 600, 1200):
        assert abs(pe.mean(k) - 0.05) < 4 * 0.01 / math.sqrt(er.size)
        assert 0.01 / 1.6 < pe.sd(k) < 0.01 * 1.6
    # a bias of one unit only is not the fleet's: the zero-mean form stays
    lk, er, un = _points(lambda x: 0.02, n_units=8, seed=3)
    er = np.where(un == 0, er + 0.08, er)
    assert not fit_projection_error(lk, er, un).biased


def _realistic_case(n_engagements=300):
    """A short realistic-world clutch case (seed 5, one prediction point at half its life)
    and its robust model."""
    from wearfilter.estimation import ClutchRobustModel
    from wearfilter.evaluation import ClutchSource
    from wearfilter.world import World, preset

    P = preset("bench")
    src = ClutchSource(n_runs=1, preset="bench", n_engagements=n_engagements,
                       world=World.named("realistic", usage=P.missions))
    case = src.case(0, seed=5, fractions=(0.5,))
    model = ClutchRobustModel.from_run(case.run, params=P.params, wear_model=P.wear_model,
                                       command=P.command, wear_limit=src.wear_limit)
    return case, model


def test_future_usage_applies_the_learned_bias():
    """The clutch forecast's future load-distance is scaled by exp(projection_mean): with the
    same generator the scenarios' sliding distances are exactly 1.1 x those without."""
    case, model = _realistic_case()
    k = case.steps[0]
    base = {"calibrate_projection": True, "projection_sd": 0.03, "usage_scenarios": 3}
    a = case.future_usage(model, k, None, np.random.default_rng(1), base)
    b = case.future_usage(model, k, None, np.random.default_rng(1),
                          {**base, "projection_mean": math.log(1.1)})
    for sa, sb in zip(a.scenarios, b.scenarios):
        np.testing.assert_allclose(sb["sliding_distance"], 1.1 * sa["sliding_distance"],
                                   rtol=1e-12)
        np.testing.assert_array_equal(sb["temperature"], sa["temperature"])


def test_ratio_slope_is_the_least_squares_slope_of_the_backtest(monkeypatch):
    """With backtest errors linear in the slope, e_i(b) = y_i - b x_i, the chosen slope is
    the least-squares one, sum(x y) / sum(x^2), to the optimiser's tolerance; one beyond
    the bound gives the bound; and a slope that does not beat 0 is not taken."""
    import wearfilter.evaluation.clutch_backtest as cs

    rng = np.random.default_rng(4)
    x = rng.normal(0.0, 5.0, 40)
    y = -0.006 * x + 0.01 * rng.standard_normal(40)
    want = float(np.sum(x * y) / np.sum(x * x))

    def errors(y):
        return lambda points, b: (np.zeros(40), y - b * x, np.arange(40) // 5)

    monkeypatch.setattr(cs, "_backtest_errors", errors(y))
    assert cs.ratio_slope([None]) == pytest.approx(want, abs=2e-5)
    monkeypatch.setattr(cs, "_backtest_errors", errors(-0.05 * x))
    assert cs.ratio_slope([None], bound=0.02) == pytest.approx(-0.02, abs=2e-5)
    def flat(points, b):  # least at exactly 0
        return np.zeros(3), np.array([0.01, -0.01, 0.0]) + b * b, np.arange(3)

    monkeypatch.setattr(cs, "_backtest_errors", flat)
    assert cs.ratio_slope([None]) == 0.0
    assert cs.ratio_slope([]) == 0.0  # no backtest point: no slope


def test_projection_with_a_temperature_slope():
    """With a temperature slope the calibration still reproduces the history's summed
    load-distance, and the future engagements' sliding distances carry
    ratio exp(slope (start_temp - T_ref)) each (a colder start: more sliding, for a
    negative slope); the temperatures are untouched."""
    from wearfilter.evaluation.clutch_backtest import T_SLOPE_REF

    case, model = _realistic_case()
    k = case.steps[0]
    lr, st, wl_p, _ = case.projection_ratios(model, k)
    slope = -0.007
    ratio, _, got = case.projection_calibration(model, k, slope)
    assert got == slope
    fitted = ratio * np.exp(slope * (st - T_SLOPE_REF)) * wl_p
    assert float(np.sum(fitted)) == pytest.approx(float(np.sum(np.exp(lr) * wl_p)), rel=1e-12)
    base = {"calibrate_projection": True, "projection_sd": 0.0, "usage_scenarios": 2}
    a = case.future_usage(model, k, None, np.random.default_rng(1), base)
    b = case.future_usage(model, k, None, np.random.default_rng(1),
                          {**base, "projection_slope": slope})
    r0, _, _ = case.projection_calibration(model, k, 0.0)
    for sa, sb in zip(a.scenarios, b.scenarios):
        t0 = np.asarray(sa["start_temp"], dtype=float)
        want = sa["sliding_distance"] / r0 * ratio * np.exp(slope * (t0 - T_SLOPE_REF))
        np.testing.assert_allclose(sb["sliding_distance"], want, rtol=1e-12)
        np.testing.assert_array_equal(sb["temperature"], sa["temperature"])


def test_seasonal_usage_setting_is_checked():
    """A method setting ``seasonal_usage`` that is not a boolean is refused with a one-line
    error naming it, before any training fleet is simulated."""
    from wearfilter.evaluation.clutch_source import robust_problem

    case, _ = _realistic_case(50)
    with pytest.raises(ValueError, match=r"^seasonal_usage = 'yes': expected true or false$"):
        robust_problem(case, {"seasonal_usage": "yes"}, "kf")
