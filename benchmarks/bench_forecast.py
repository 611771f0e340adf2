"""Benchmark: time to forecast the RUL, against ProgPy's MonteCarlo predictor in the same run.

Clutch (one seeded life, forecast from mid-life): the filter-based forecast
(``forecast_rul``: particle-filter belief at mid-life propagated through the Monte Carlo
Archard process under the planned usage until every path crosses the limit) with 2,000 and
10,000 samples, the share of its time spent in the model's ``propagate``, and the DXS
forecast of the paper (``dxs_rul_distribution`` on the Monte Carlo mean wear).  Target: under
20 ms for 2,000 samples (one thread, the default; the same forecast with two threads is
printed too: the numbers do not depend on the thread count).

Light models (2,000 paths from the prior): ``LinearDriftModel`` (ProgPy runs it through the
adapter ``as_progpy_model``, as ``time_progpy_forecast`` does) and ProgPy's own
``ParisLawCrackGrowth`` (ProgPy on its native model, wearfilter on ``from_progpy_model``).
Printed: microseconds per sample path for both and the ratio.  Target: at least 300 x on the
light model.  ProgPy is optional (extra ``progpy``); without it only the wearfilter times are
printed.

Run: ``python benchmarks/bench_forecast.py``
"""

from __future__ import annotations

import time

import numpy as np

from wearfilter.estimation import ClutchWearModel, ParticleFilter
from wearfilter.prognostics import dxs_rul_distribution, forecast_rul
from wearfilter.wear import MonteCarloArchard
from wearfilter.world import simulate_run


def _best(fn, repeat=5):
    fn()
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def main() -> None:
    run = simulate_run(seed=0)
    model = ClutchWearModel.from_run(run)
    k = run.n // 2
    pf = ParticleFilter(model, n_particles=10_000, rng=0)
    belief = pf.run(model.measurements[:k], model.inputs.iloc[:k]).belief
    e = run.engagements
    fut = model.future_inputs(run.profile, 4000, belief.mean, start=k,
                              start_temp=float(e["start_temp"].iloc[k]))
    true_rul = run.true_rul(k)
    print(f"run seed 0: end of life {run.end_of_life}, forecast at engagement {k}, "
          f"true RUL {true_rul:.0f}")
    print(f"{'forecast':36s} {'ms':>9s} {'median':>8s} {'90% interval':>16s}")
    res = {}
    for n in (2000, 10_000):
        t, d = _best(lambda n=n: forecast_rul(belief, model, fut, n_samples=n,
                                              horizon=4000, rng=1))
        res[n] = t
        lo, hi = d.interval(0.9)
        print(f"{'forecast_rul, ' + format(n, ',') + ' samples':36s} {t * 1e3:9.1f} "
              f"{d.median:8.0f} {f'[{lo:.0f}, {hi:.0f}]':>16s}")
    mc = MonteCarloArchard().simulate(run.conditions()[:k], rng=0)
    y, ys = mc.mean(), mc.std()
    t, d = _best(lambda: dxs_rul_distribution(y, 0.1, run.truth["wear_limit"], y_std=ys[-1],
                                              horizon=4000))
    lo, hi = d.interval(0.9)
    print(f"{'DXS on Monte Carlo mean wear':36s} {t * 1e3:9.1f} {d.median:8.0f} "
          f"{f'[{lo:.0f}, {hi:.0f}]':>16s}")
    t_all, t_prop, t_cpu = _time_in_propagate(model, lambda: forecast_rul(
        belief, model, fut, n_samples=2000, horizon=4000, rng=1))
    print(f"target < 20 ms for 2,000 samples: {'met' if t_all < 0.02 else 'NOT met'}: fastest "
          f"of 5 runs {t_all * 1e3:.1f} ms, {t_prop * 1e3:.1f} ms of them in "
          f"{type(model).__name__}.propagate ({t_cpu * 1e3:.1f} ms of process CPU time)")
    from wearfilter.estimation import wear_paths

    old = wear_paths.set_threads(2)  # the same numbers, the blocks of paths on two threads
    try:
        t2, _, c2 = _time_in_propagate(model, lambda: forecast_rul(
            belief, model, fut, n_samples=2000, horizon=4000, rng=1))
    finally:
        wear_paths.set_threads(old)
    print(f"the same with wear_paths.set_threads(2): fastest of 5 runs {t2 * 1e3:.1f} ms "
          f"({c2 * 1e3:.1f} ms of process CPU time), {t2 / t_all:.2f} x the time of one thread")
    try:
        from wearfilter.interop import progpy as wp
    except ImportError as exc:
        wp = None
        print(f"ProgPy not timed: {exc}")
    if wp is not None:
        t_pp = _fastest(lambda: wp.time_progpy_forecast(model, belief, fut, n_samples=2000),
                        repeat=2, warm=False)
        print(f"{'ProgPy MonteCarlo, 2,000 (timed on 50)':36s} {t_pp * 1e3:9.1f}   "
              f"(ratio {t_pp / res[2000]:.0f} x)")
    light_models(wp)


def _fastest(fn, repeat=5, warm=True):
    """Shortest wall time [s] of ``repeat`` calls (the least disturbed by other load); for a
    function that returns a time itself, the shortest returned value."""
    if warm:
        fn()
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        best = min(best, out if isinstance(out, float) else dt)
    return best


def _time_in_propagate(model, fn, repeat=5):
    """(wall time, time inside ``model.propagate``, process CPU time) [s] of the fastest of
    ``repeat`` calls (the CPU time is the least one: other load on the machine delays the
    wall time of a call more than its CPU time)."""
    spent = [0.0]
    prop = model.propagate

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        out = prop(*args, **kwargs)
        spent[0] += time.perf_counter() - t0
        return out

    model.propagate = timed  # instance attribute: forecast_rul calls this one
    best, cpu = (np.inf, np.inf), np.inf
    try:
        for _ in range(repeat):
            spent[0] = 0.0
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            cpu = min(cpu, time.process_time() - c0)
            best = min(best, (time.perf_counter() - t0, spent[0]))
    finally:
        del model.propagate
    return best[0], best[1], cpu


def light_models(wp, n=2000) -> None:
    """Microseconds per sample path of forecast_rul and ProgPy's MonteCarlo on light models."""
    from wearfilter.estimation import LinearDriftModel

    print()
    print(f"light models, {n:,} paths from the prior: microseconds per sample path")
    print(f"{'model':34s} {'median RUL':>10s} {'wearfilter':>10s} {'ProgPy':>10s} {'ratio':>8s}")
    drift = LinearDriftModel(0.0, 1.0, level0_std=0.5, rate0_std=0.1, level_noise=0.1,
                             threshold=200.0)
    rows = [("LinearDriftModel (ProgPy: adapter)", drift, drift.initial_belief(), None)]
    if wp is not None:
        import warnings

        from progpy.models.experimental.paris_law import ParisLawCrackGrowth
        from progpy.uncertain_data import MultivariateNormalDist

        warnings.simplefilter("ignore", DeprecationWarning)  # ProgPy's own deprecations
        u = {"k_max": 20.0, "k_min": 5.0}  # 5e-7 m per step: about 180 steps to 1e-4 m
        pm = ParisLawCrackGrowth(c=5e-7 / 15.0, m=1.0, dndt=1.0, crack_limit=1e-4,
                                 process_noise=2e-7, measurement_noise=2e-6)
        x0 = MultivariateNormalDist(["c_l"], np.array([1e-5]), np.array([[1e-12]]))
        paris = wp.from_progpy_model(pm, inputs=u, x0=x0, vectorized=True)
        rows.append(("ParisLawCrackGrowth (ProgPy: own)", paris, paris.initial_belief(),
                     (pm, u)))
    ratios = [_light_row(wp, n, *row) for row in rows]
    if wp is not None:
        print(f"target >= 300 x on the light model (LinearDriftModel): "
              f"{'met' if ratios[0] >= 300 else 'NOT met'}")


def _light_row(wp, n, name, model, belief, native):
    """Print one light-model row; return ProgPy's time per path over forecast_rul's."""
    t_wf = _fastest(lambda: forecast_rul(belief, model, None, n_samples=n, horizon=10_000,
                                         rng=1)) / n
    d = forecast_rul(belief, model, None, n_samples=n, horizon=10_000, rng=1)
    if wp is None:
        print(f"{name:34s} {d.median:10.0f} {t_wf * 1e6:10.2f}")
        return None
    if native is None:  # ProgPy's MonteCarlo on the adapter of the wearfilter model
        t_pp = _fastest(lambda: wp.time_progpy_forecast(model, belief, {}, n_samples=50,
                                                        horizon=10_000, rng=0),
                        repeat=3, warm=False) / 50
    else:  # ProgPy's MonteCarlo on its own model
        pm, u = native
        t_pp = _fastest(lambda: wp.progpy_forecast_rul(pm, belief, u, n_samples=50,
                                                       horizon=10_000, rng=0),
                        repeat=3, warm=False) / 50
    print(f"{name:34s} {d.median:10.0f} {t_wf * 1e6:10.2f} {t_pp * 1e6:10.0f} "
          f"{t_pp / t_wf:7.0f}x")
    return t_pp / t_wf


if __name__ == "__main__":
    main()
