"""The closed-form multi-step propagation of the drift models (forecast fast path)."""

from __future__ import annotations

import numpy as np
import pytest

from wearfilter.estimation import LinearDriftModel, StateSpaceModel
from wearfilter.fleet import FleetPrior, fleet_model
from wearfilter.fleet.noise import FilterNoise
from wearfilter.fleet.ssm import TransformedDriftModel
from wearfilter.fleet.transforms import Transform


def _loop(model, x, inputs, seed):
    """The generic step loop of StateSpaceModel.propagate."""
    return StateSpaceModel.propagate(model, x, inputs, rng=seed)


@pytest.mark.parametrize("irregular", [False, True])
def test_random_walk_rate_equals_step_loop(irregular):
    """With a random-walk rate the fast path uses the same variates as the loop."""
    m = LinearDriftModel(0.1, 0.5, level_noise=0.2, rate_noise=0.3, measurement_std=0.1)
    x = np.random.default_rng(1).normal(size=(300, 2))
    dts = np.random.default_rng(2).uniform(0.1, 2.0, 40) if irregular else np.full(40, 0.7)
    us = [{"dt": float(d)} for d in dts]
    fast = m.propagate(x, us, rng=5)
    assert fast.shape == (40, 300, 2)
    np.testing.assert_allclose(fast, _loop(m, x, us, 5), rtol=0, atol=1e-11)


def test_no_noise_gives_straight_lines():
    m = LinearDriftModel(0.0, 1.0, level_noise=0.0, rate_noise=0.0, measurement_std=0.1)
    x = np.array([[0.0, 2.0], [1.0, -0.5]])
    us = [{"dt": 0.5}, {"dt": 1.0}, {"dt": 0.25}]
    out = m.propagate(x, us, rng=0)
    t = np.cumsum([0.5, 1.0, 0.25])
    np.testing.assert_allclose(out[:, :, 0], x[:, 0] + np.outer(t, x[:, 1]), atol=1e-14)
    np.testing.assert_array_equal(out[:, :, 1], np.broadcast_to(x[:, 1], (3, 2)))
    np.testing.assert_allclose(out, _loop(m, x, us, 0), atol=1e-14)


@pytest.mark.parametrize("irregular", [False, True])
def test_static_rate_law(irregular):
    """Static rate, Brownian level: z_k = z0 + r t_k + N(0, s^2 t_k), with the increments
    independent; checked against the moments with standard-error bands (4 sigma)."""
    s = 0.3
    m = LinearDriftModel(0.0, 1.0, level_noise=s, rate_noise=0.0, measurement_std=0.1)
    n = 20_000
    x = np.column_stack([np.full(n, 1.0), np.full(n, 0.5)])
    dts = np.random.default_rng(3).uniform(0.2, 1.5, 12) if irregular else np.full(12, 0.8)
    us = [{"dt": float(d)} for d in dts]
    out = m.propagate(x, us, rng=np.random.default_rng(11))
    t = np.cumsum(dts)
    np.testing.assert_array_equal(out[:, :, 1], 0.5)
    z = out[:, :, 0]
    var = s * s * t
    se_mean = np.sqrt(var / n)
    assert np.all(np.abs(z.mean(axis=1) - (1.0 + 0.5 * t)) < 4 * se_mean)
    se_var = var * np.sqrt(2.0 / (n - 1))  # sd of a Gaussian sample variance
    assert np.all(np.abs(z.var(axis=1, ddof=1) - var) < 4 * se_var)
    inc = np.diff(z, axis=0)  # independent increments: correlation ~ N(0, 1/n)
    r = np.corrcoef(inc[0], inc[1])[0, 1]
    assert abs(r) < 4 / np.sqrt(n)


def test_seeded_and_empty():
    m = LinearDriftModel(0.0, 1.0, level_noise=0.1, measurement_std=0.1)
    x = np.zeros((5, 2))
    us = [{"dt": 1.0}] * 4
    np.testing.assert_array_equal(m.propagate(x, us, rng=7), m.propagate(x, us, rng=7))
    assert m.propagate(x, [], rng=7).shape == (0, 5, 2)
    with pytest.raises(ValueError, match="x has shape"):
        m.propagate(np.zeros((5, 3)), us, rng=7)


def test_subclass_overriding_transition_gets_the_loop():
    class Shifted(LinearDriftModel):
        def transition(self, x, u=None, *, rng=None, eps=None):
            return super().transition(x, u, rng=rng, eps=eps) + 1.0

    m = Shifted(0.0, 1.0, level_noise=0.1, measurement_std=0.1)
    x = np.zeros((4, 2))
    us = [{"dt": 1.0}] * 3
    np.testing.assert_array_equal(m.propagate(x, us, rng=2), _loop(m, x, us, 2))


def _prior(kind: str) -> FleetPrior:
    import pandas as pd

    tr = Transform("log") if kind == "log" else Transform("identity")
    return FleetPrior(model="exponential" if kind == "log" else "linear", transform=tr,
                      mean=np.array([0.0, 0.4]), cov=np.diag([0.01, 0.004]), noise_std=0.05,
                      measurement_std=0.05, units=(), unit_params=pd.DataFrame(),
                      threshold=5.0)


def test_fleet_models_use_the_fast_path():
    """Both fleet models propagate like their step loops (random-walk rate: same draws)."""
    noise = FilterNoise(0.05, 0.02, 0.05, "original")
    m = fleet_model(_prior("log"), noise)
    assert isinstance(m, TransformedDriftModel)
    x = np.random.default_rng(0).multivariate_normal([0.0, 0.4], np.diag([0.01, 0.004]), 200)
    us = [{"dt": 0.5}] * 30
    np.testing.assert_allclose(m.propagate(x, us, rng=4), _loop(m, x, us, 4), atol=1e-11)
    lin = fleet_model(_prior("log"), FilterNoise(0.05, 0.02, 0.05, "transformed"))
    np.testing.assert_allclose(lin.propagate(x, us, rng=4), _loop(lin, x, us, 4), atol=1e-11)
