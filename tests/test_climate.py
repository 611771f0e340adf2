"""The fleet's seasonal climate and a unit's season (:mod:`wearfilter.prognostics.climate`),
and the empirical usage that turns the seasons."""

import math

import numpy as np
import pandas as pd
import pytest

from wearfilter.prognostics.climate import (
    SeasonalAmbient,
    SeasonalClimate,
    daily_ambient,
    fit_climate,
)
from wearfilter.world import EmpiricalUsage

TRUE = SeasonalClimate(mean=288.0, amplitude=12.0, period=182.0, weather_sd=6.0)


def _histories(n_units=6, seed=0):
    rng = np.random.default_rng(seed)
    hs, phases = [], rng.uniform(0.0, 2.0 * math.pi, n_units)
    for ph in phases:
        d = np.arange(int(rng.integers(250, 450)))
        hs.append(TRUE.curve(d, ph) + TRUE.weather_sd * rng.standard_normal(d.size))
    return hs, phases


def test_fit_recovers_the_climate():
    """Six units of 250-450 days: the period, amplitude, mean and weather sd are within 4
    standard errors of the truth (amplitude and mean: sd 6 / sqrt(days of a unit / 2) and
    / sqrt(days) per unit, over 6 units; the weather sd 6 / sqrt(2 n); the period's error
    is about sd / (A sqrt(n) * span) in radians of a cycle, well under 2 % here)."""
    hs, _ = _histories()
    c = fit_climate(hs)
    n = sum(h.size for h in hs)
    assert abs(c.period - 182.0) / 182.0 < 0.02
    assert abs(c.amplitude - 12.0) < 4 * 6.0 / math.sqrt(n / 2)
    assert abs(c.mean - 288.0) < 4 * 6.0 / math.sqrt(n)
    assert abs(c.weather_sd - 6.0) < 4 * 6.0 / math.sqrt(2 * n)


def test_phase_posterior_finds_the_unit_season():
    """After 60 days the posterior of the phase is centred within 3 posterior sd of the
    truth (circular distance) and narrower than after 10 days."""
    hs, phases = _histories(seed=4)
    widths = []
    for days in (10, 60):
        ph, p = TRUE.phase_posterior(hs[0][:days])
        z = np.sum(p * np.exp(1j * ph))
        centre, r = float(np.angle(z)), float(abs(z))
        sd = math.sqrt(-2.0 * math.log(r))  # circular sd
        widths.append(sd)
        dist = abs((centre - phases[0] + math.pi) % (2 * math.pi) - math.pi)
        assert dist < 3 * sd + 2 * math.pi / 360
    assert widths[1] < widths[0]


def test_draws_follow_the_season_and_are_seeded():
    """The mean of many futures is the seasonal curve averaged over the phase posterior
    (within 4 Monte Carlo standard errors), close to the true phase's; the same seed gives
    the same days."""
    hs, phases = _histories(seed=2)
    sa = SeasonalAmbient(TRUE, tuple(hs[1][:120]))
    a = sa.draw(50, np.random.default_rng(7))
    np.testing.assert_array_equal(a, sa.draw(50, np.random.default_rng(7)))
    rng = np.random.default_rng(8)
    many = np.array([sa.draw(50, rng) for _ in range(400)])
    ph, p = TRUE.phase_posterior(hs[1][:120])
    expected = p @ TRUE.curve(120 + np.arange(50)[None, :], ph[:, None])
    se = many.std(axis=0, ddof=1) / math.sqrt(len(many))
    assert np.all(np.abs(many.mean(axis=0) - expected) < 4 * se)
    truth = TRUE.curve(120 + np.arange(50), phases[1])
    phase_sd = math.sqrt(-2.0 * math.log(abs(np.sum(p * np.exp(1j * ph)))))
    assert np.all(np.abs(expected - truth) < 3 * TRUE.amplitude * phase_sd)


def test_daily_ambient_and_bad_input():
    idle = [600.0, 600.0, 90000.0, 600.0, 90000.0]
    amb = [280.0, 282.0, 284.0, 290.0, 292.0]
    np.testing.assert_allclose(daily_ambient(idle, amb), [282.0, 291.0])
    with pytest.raises(ValueError, match="same"):
        daily_ambient([1.0], [280.0, 281.0])
    with pytest.raises(ValueError, match="period"):
        SeasonalClimate(mean=288.0, amplitude=12.0, period=0.5, weather_sd=6.0)
    with pytest.raises(ValueError, match="weather_sd"):
        SeasonalClimate(mean=288.0, amplitude=12.0, period=182.0, weather_sd=0.0)
    with pytest.raises(ValueError, match="histories"):
        fit_climate([])
    with pytest.raises(ValueError, match="daily is empty"):
        SeasonalAmbient(TRUE, ())


def test_empirical_usage_turns_the_seasons():
    """Without a climate the bootstrapped days keep their own ambient (the same numbers as
    before); with one, every engagement of a drawn day has that day's drawn ambient, and the
    speeds and gaps are still the observed days'."""
    rng = np.random.default_rng(3)
    n = 80
    idle = np.where(np.arange(n) % 4 == 3, 86400.0, 600.0)
    hist = pd.DataFrame({"rpm_cmd": rng.uniform(2000, 4000, n), "idle_time": idle,
                         "ambient_temp": np.repeat(280.0 + np.arange(n // 4), 4)})
    plain = EmpiricalUsage(hist).schedule(60, rng=np.random.default_rng(1))
    assert set(plain["ambient_temp"]) <= set(hist["ambient_temp"])
    sa = SeasonalAmbient(TRUE, tuple(daily_ambient(idle, hist["ambient_temp"])))
    s = EmpiricalUsage(hist, ambient=sa).schedule(60, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(s["rpm"], plain["rpm"])
    np.testing.assert_array_equal(s["idle_time"], plain["idle_time"])
    day = np.r_[0, np.cumsum(s["idle_time"].to_numpy()[:-1] >= 6 * 3600.0)]
    for d in np.unique(day):  # one ambient per drawn day
        assert np.unique(s["ambient_temp"].to_numpy()[day == d]).size == 1
    assert not set(s["ambient_temp"]) <= set(hist["ambient_temp"])
