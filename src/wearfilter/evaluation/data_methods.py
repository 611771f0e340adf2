"""RUL baselines of degradation data beside Gebraeel's: trajectory similarity and a
maximum-likelihood mixed-effects model with Bayesian updating.

Overview
--------
``similarity`` (data)
    similarity-based RUL by trajectory matching (Wang et al. 2008): the unit's readings so
    far are matched to every other unit's fitted path by a time shift, and the forecast is
    the similarity-weighted mixture of the matched paths' remaining lives
    (:func:`~wearfilter.fleet.mixed.similarity_rul`);
``mixed_effects`` (data)
    the random-coefficient model fitted by maximum likelihood to the training units (Lu &
    Meeker 1993), the unit's coefficients updated by Bayes' rule with its readings, the RUL
    the first passage of the updated path (:func:`~wearfilter.fleet.baseline_rul` with the
    prior of :func:`~wearfilter.fleet.mixed.fit_mixed_effects`).

Both work on the model's time axis (the effective time with covariates) and convert the RUL
to the data's time with the acceleration at the last reading.  Neither uses the unit being
forecast in any fit.

The recommended import is::

    import wearfilter.evaluation.data_methods  # registers the methods
"""

from __future__ import annotations

from wearfilter.evaluation.methods import MethodContext
from wearfilter.evaluation.registry import register_method

__all__ = ["method_similarity", "method_mixed_effects"]


def method_similarity(ctx: MethodContext) -> list:
    """Similarity-based (trajectory-matching) RUL with the fold's library of paths."""
    from wearfilter.fleet.mixed import rescale_rul, similarity_rul

    c = ctx.case
    lib, me = c.plan.similarity_library(c.index)
    z = c.prior.transform.forward(c.y)
    out = []
    for k in c.steps:
        a = float(c.accel[k - 1])
        d = similarity_rul(lib, c.tau[:k], z[:k], exclude=me, horizon=c.n_steps * c.step * a,
                           n_samples=int(ctx.settings["n_samples"]), rng=ctx.rng)
        out.append(rescale_rul(d, 1.0 / a))
    return out


def method_mixed_effects(ctx: MethodContext) -> list:
    """Mixed-effects (ML) random-coefficient model with Bayesian updating (Lu & Meeker)."""
    from wearfilter.fleet import baseline_rul
    from wearfilter.fleet.mixed import rescale_rul

    c = ctx.case
    prior = c.plan.mixed_prior(c.index)
    out = []
    for k in c.steps:
        a = float(c.accel[k - 1])
        d = baseline_rul(prior, c.tau[:k], c.y[:k], t_now=float(c.tau[k - 1]),
                         threshold=c.threshold, n_samples=int(ctx.settings["n_samples"]),
                         horizon=c.n_steps * c.step * a, rng=ctx.rng)
        out.append(rescale_rul(d, 1.0 / a))
    return out


register_method("similarity", method_similarity, {"n_samples": 2000},
                "similarity-based RUL (trajectory matching, Wang et al. 2008)",
                sources=("data",))
register_method("mixed_effects", method_mixed_effects, {"n_samples": 2000},
                "ML mixed-effects model with Bayesian updating (Lu & Meeker 1993)",
                sources=("data",))
