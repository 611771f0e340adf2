"""Figures: matplotlib drawings of engagements, wear runs, forecasts and study reports.

Overview
--------
Every function takes results (no simulation happens here), draws on a new figure with the
non-interactive Agg canvas and returns the :class:`matplotlib.figure.Figure`;
:func:`save_figure` writes it atomically.  Nothing touches pyplot's global state, so the
functions are safe in worker processes and tests.

The recommended import is::

    from wearfilter.evaluation import figures as plotting
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from wearfilter.util.figures import new_figure, save_figure

__all__ = [
    "data_paths_figure",
    "rul_vs_time_figure",
    "new_figure",
    "save_figure",
    "engagement_figure",
    "parameter_distributions_figure",
    "wear_bounds_figure",
    "study_forecast_figure",
    "alpha_lambda_figure",
    "coverage_figure",
]

_MODE_COLORS = {
    "engaging": "#fde9c9",
    "engaged": "#d6ecd2",
    "disengaging": "#dbe4f3",
}


def _shade_modes(ax, trace) -> None:
    t = trace["t"].to_numpy()
    mode = trace["mode"].astype(str).to_numpy()
    start = 0
    for i in range(1, len(t) + 1):
        if i == len(t) or mode[i] != mode[start]:
            color = _MODE_COLORS.get(mode[start])
            if color is not None:
                ax.axvspan(t[start], t[min(i, len(t) - 1)], color=color, lw=0, zorder=0)
            start = i


def engagement_figure(result, *, title: str | None = None) -> Figure:
    """Four panels over time for one :class:`~wearfilter.clutch.EngagementResult`.

    1. input and clutch (friction) torque [kN m], 2. speeds and speed differential [rpm],
    3. chamber pressure [MPa] and normal force [kN], 4. plate temperature [deg C].
    Background colours mark the regimes (engaging, engaged = locked, disengaging).
    """
    tr = result.trace
    s = result.summary
    t = tr["t"].to_numpy()
    rpm = 60.0 / (2.0 * np.pi)
    fig, ax = new_figure(4, 1, figsize=(8, 9), sharex=True)
    for a in ax:
        _shade_modes(a, tr)
        a.grid(alpha=0.3)
    ax[0].plot(t, tr["torque_clutch"] / 1e3, label="clutch (friction) torque", color="C3")
    ax[0].plot(t, tr["torque_in"] / 1e3, label="input torque (PI)", color="C0", lw=1)
    ax[0].set_ylabel("torque [kN m]")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t, tr["omega_in"] * rpm, label="input speed", color="C0")
    ax[1].plot(t, tr["omega_out"] * rpm, label="output speed", color="C2")
    ax[1].plot(t, tr["slip_speed"] * rpm, label="speed differential", color="C3", ls="--")
    ax[1].set_ylabel("speed [rpm]")
    ax[1].legend(loc="center right", fontsize=8)
    ax[2].plot(t, tr["pressure"] / 1e6, color="C4", label="chamber pressure")
    ax[2].set_ylabel("pressure [MPa]", color="C4")
    a2 = ax[2].twinx()
    a2.plot(t, tr["normal_force"] / 1e3, color="C1", label="normal force")
    a2.plot(t, tr["position"] * 1e3 * 10, color="C7", ls=":", label="piston position x10 [mm]")
    a2.set_ylabel("normal force [kN]", color="C1")
    a2.legend(loc="center right", fontsize=8)
    ax[3].plot(t, tr["plate_temp"] - 273.15, color="C5")
    ax[3].set_ylabel("plate temp. [deg C]")
    ax[3].set_xlabel("time [s]")
    for a in ax:
        if np.isfinite(s.contact_time):
            a.axvline(s.contact_time, color="k", lw=0.6, ls="--")
        if np.isfinite(s.lock_time):
            a.axvline(s.lock_time, color="k", lw=0.6, ls="-.")
    ax[0].text(
        0.01,
        0.95,
        f"contact {s.contact_time:.3f} s, lock {s.lock_time:.3f} s, "
        f"slip energy {s.slip_energy / 1e3:.1f} kJ",
        transform=ax[0].transAxes,
        va="top",
        fontsize=8,
    )
    fig.suptitle(
        title
        or f"Engagement at {result.command.rpm:.0f} rpm, gap {result.gap * 1e3:.3f} mm "
        "(shading: engaging / engaged / disengaging)",
        fontsize=10,
    )
    return fig


def parameter_distributions_figure(parameters, *, n: int = 500, rng=None, volume=None,
                                   title: str | None = None) -> Figure:
    """Histograms of sampled wear-model inputs and, optionally, the wear volume (Figure 5).

    Parameters
    ----------
    parameters : wearfilter.wear.ParameterSet
        The uncertain inputs; each is sampled ``n`` times.
    volume : (n,) array [m^3], optional
        Wear-volume samples of one engagement, drawn as the last panel (in mm^3).
    """
    from wearfilter.util import as_generator

    g = as_generator(rng)
    ps = list(parameters.parameters)
    k = len(ps) + (volume is not None)
    ncol = 4
    nrow = int(np.ceil(k / ncol))
    fig, axes = new_figure(nrow, ncol, figsize=(12, 2.6 * nrow))
    axes = np.atleast_1d(axes).ravel()
    scale = {"rad": (180 / np.pi, "deg"), "Pa": (1e-9, "GPa")}
    for ax, p in zip(axes, ps):
        x = p.sample(n, g)
        f, unit = scale.get(p.unit, (1.0, p.unit))
        ax.hist(x * f, bins=30, color="C0", alpha=0.8, density=True)
        grid = np.linspace(*p.dist.ppf([0.001, 0.999]), 200)
        ax.plot(grid * f, p.dist.pdf(grid) / f, color="C3", lw=1.2)
        ax.set_title(f"{p.name} [{unit}] ({p.scope})", fontsize=9)
        ax.tick_params(labelsize=7)
    if volume is not None:
        ax = axes[len(ps)]
        v = np.asarray(volume) * 1e9
        ax.hist(v, bins=30, color="C2", alpha=0.85, density=True)
        ax.axvline(v.mean(), color="k", lw=1)
        ax.set_title("wear volume per engagement [mm^3]", fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes[k:]:
        ax.set_visible(False)
    fig.suptitle(title or f"Wear-model parameter distributions ({n} Monte Carlo samples; "
                 "red: law, bars: samples)", fontsize=10)
    return fig


def wear_bounds_figure(run, mc, *, level: float = 0.954, title: str | None = None) -> Figure:
    """Cumulative wear with Monte Carlo mean and bounds at varied speeds (Figure 6, left).

    ``run`` is a :class:`~wearfilter.world.Run`, ``mc`` a
    :class:`~wearfilter.wear.WearMCResult` over the same engagements.
    """
    e = run.engagements
    n = e["engagement"].to_numpy()
    lo, hi = mc.bounds(level)
    fig, (ax, ax2) = new_figure(2, 1, figsize=(9, 6.5), sharex=True,
                                gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(n, mc.mean() * 1e3, color="C0", label="Monte Carlo mean")
    ax.plot(n, lo * 1e3, color="C0", ls="--", lw=1, label=f"{level:.1%} bounds")
    ax.plot(n, hi * 1e3, color="C0", ls="--", lw=1)
    ax.plot(n, e["wear"] * 1e3, color="k", lw=1.2, label="true wear (seeded run)")
    ax.scatter(n, (e["stroke_measured"] - run.truth["gap_new"]) * 1e3, s=2, color="C7",
               alpha=0.4, label="measured stroke - new gap")
    ax.axhline(run.truth["wear_limit"] * 1e3, color="C3", lw=1, label="wear limit")
    ax.set_ylabel("stack thickness loss [mm]")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    ax2.step(n, e["rpm_cmd"], where="mid", color="C1")
    ax2.set_ylabel("speed [rpm]")
    ax2.set_xlabel("engagement")
    ax2.grid(alpha=0.3)
    fig.suptitle(title or f"Monte Carlo Archard wear over a run at varied speeds "
                 f"({mc.n_samples} samples per engagement)", fontsize=10)
    return fig


def study_forecast_figure(run, mc, forecasts, config, *, title: str | None = None) -> Figure:
    """Figure 6 for one study run: wear with Monte Carlo bounds, the true wear and failure,
    and each method's RUL forecasts (median and 90 % interval) drawn as failure-time bars."""
    e = run.engagements
    n = e["engagement"].to_numpy()
    lo, hi = mc.bounds(0.954)
    eol = run.end_of_life
    fig, (ax, ax2) = new_figure(2, 1, figsize=(10, 7.5), sharex=True,
                                gridspec_kw={"height_ratios": [3, 2]})
    ax.plot(n, mc.mean() * 1e3, color="C0", label="Monte Carlo mean wear")
    ax.fill_between(n, lo * 1e3, hi * 1e3, color="C0", alpha=0.15, label="MC 2-sigma")
    ax.plot(n, e["wear"] * 1e3, color="k", lw=1.2, label="true wear")
    ax.scatter(n, (e["stroke_measured"] - run.truth["gap_new"]) * 1e3, s=1.5, color="C7",
               alpha=0.35, label="measured stroke growth")
    ax.axhline(run.truth["wear_limit"] * 1e3, color="r", lw=1, label="wear limit")
    if eol:
        for a in (ax, ax2):
            a.axvline(eol, color="r", ls=":", lw=1.2)
    ax.set_ylabel("stack thickness loss [mm]")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    methods = list(dict.fromkeys(forecasts["method"]))
    width = 0.8 / max(len(methods), 1)
    for j, m in enumerate(methods):
        f = forecasts[forecasts["method"] == m]
        k = f["k"].to_numpy()
        y = np.arange(len(k)) + (j - (len(methods) - 1) / 2) * width
        ax2.hlines(y, k + f["lower_90"], k + f["upper_90"], color=f"C{j + 1}", lw=3,
                   alpha=0.6)
        ax2.plot(k + f["median"], y, "o", color=f"C{j + 1}", ms=4, label=m)
        ax2.plot(k, y, "|", color="k", ms=6)
    ks = sorted(set(forecasts["k"]))
    ax2.set_yticks(range(len(ks)), [f"from {k}" for k in ks])
    ax2.set_xlabel("engagement (bars: predicted failure, 90 % interval; dotted: true failure)")
    ax2.legend(fontsize=8, ncol=len(methods), loc="lower center", bbox_to_anchor=(0.5, 1.0),
               frameon=False)
    ax2.grid(alpha=0.3)
    ax.set_title(title or f"Run 0 (seed {run.truth['seed']}): wear and RUL forecasts",
                 fontsize=10)
    return fig


def alpha_lambda_figure(forecasts, config, *, title: str | None = None) -> Figure:
    """Alpha-lambda chart per method: predicted RUL (median, 90 % interval) relative to life
    against the fraction of life, over all runs, with the true RUL and the +-alpha cone."""
    methods = list(dict.fromkeys(forecasts["method"]))
    f = forecasts[~forecasts["censored"].astype(bool)]
    ncol = min(3, len(methods))
    nrow = int(np.ceil(len(methods) / ncol))
    fig, axes = new_figure(nrow, ncol, figsize=(4.2 * ncol, 3.6 * nrow), sharey=True,
                           squeeze=False)
    x = np.linspace(0, 1, 50)
    a = config.alpha
    for ax, m in zip(axes.ravel(), methods):
        d = f[f["method"] == m]
        life = d["t_pred"] + d["rul_true"]
        frac = d["life_fraction"]
        ax.fill_between(x, (1 - a) * (1 - x), (1 + a) * (1 - x), color="k", alpha=0.1,
                        label=f"true RUL +-{a:.0%}")
        ax.plot(x, 1 - x, color="k", lw=1)
        rng = np.random.default_rng(0)
        jit = frac + rng.uniform(-0.012, 0.012, len(frac))
        ax.vlines(jit, d["lower_90"] / life, d["upper_90"] / life, color="C0", alpha=0.35,
                  lw=1)
        rel = d["median"] / life
        ax.plot(jit, rel, ".", color="C3", ms=3, label="median (90 % bar)")
        off = rel > 1.2
        if off.any():  # medians above the chart: a marker on its top edge, and how many
            ax.plot(jit[off], np.full(int(off.sum()), 1.185), "^", color="C3", ms=4,
                    label="median above 1.2")
            ax.text(0.02, 1.13, f"{int(off.sum())} of {len(rel)} medians above 1.2",
                    fontsize=7, color="C3")
        ax.set_title(m, fontsize=10)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.2)
        ax.grid(alpha=0.3)
        ax.set_xlabel("fraction of life at prediction")
    for ax in axes[:, 0]:
        ax.set_ylabel("RUL / life")
    axes.ravel()[0].legend(fontsize=7, loc="upper right")
    for ax in axes.ravel()[len(methods):]:
        ax.set_visible(False)
    fig.suptitle(title or "Alpha-lambda chart: predicted vs true RUL over all units",
                 fontsize=10)
    return fig


def coverage_figure(forecasts, config, *, title: str | None = None) -> Figure:
    """Empirical coverage of central intervals against the nominal level (from the PIT
    values), per method, with the binomial 95 % band of a calibrated forecaster counted over
    the independent units (the forecasts of one unit are correlated)."""
    methods = list(dict.fromkeys(forecasts["method"]))
    f = forecasts[~forecasts["censored"].astype(bool) & forecasts["pit"].notna()]
    nominal = np.linspace(0.05, 0.99, 40)
    fig, ax = new_figure(1, 1, figsize=(6.5, 5.5))
    n_max = 0  # independent units: forecasts of one unit are correlated (scoring module)
    for j, m in enumerate(methods):
        p = f.loc[f["method"] == m, "pit"].to_numpy(float)
        n_max = max(n_max, int(f.loc[f["method"] == m, "unit"].nunique()))
        if not p.size:
            continue  # nothing failed: no coverage to draw
        cov = [np.mean(np.abs(p - 0.5) <= lv / 2) for lv in nominal]
        ax.plot(nominal, cov, "-", color=f"C{j}", label=m)
    if n_max:
        band = 1.96 * np.sqrt(nominal * (1 - nominal) / n_max)
        ax.fill_between(nominal, nominal - band, nominal + band, color="k", alpha=0.1,
                        label=f"95 % band ({n_max} units)")
    ax.plot([0, 1], [0, 1], color="k", lw=0.8)
    ax.set_xlabel("nominal central-interval level")
    ax.set_ylabel("empirical coverage of the true RUL")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title or "Coverage vs nominal (calibration)", fontsize=10)
    return fig


def data_paths_figure(forecasts, data, threshold: float) -> Figure:
    """Every path of a degradation data set with the threshold, and one failed unit's
    forecasts (median and 90 % interval of the failure time from each prediction point)."""
    fig, (a0, a1) = new_figure(1, 2, figsize=(12, 4.8))
    failed = set(data.failed_units)
    for i, (lab, t, y) in enumerate(data):
        if lab in failed:
            a0.plot(t, y, "-o", ms=2.5, lw=1, color=f"C{i % 10}")
        else:
            a0.plot(t, y, "-", lw=1, color="0.6")
    a0.axhline(threshold, color="k", ls="--", lw=1, label=f"threshold {threshold:g}")
    a0.plot([], [], color="0.6", label="censored units")
    a0.set_xlabel("time")
    a0.set_ylabel("value")
    a0.set_title(f"{len(data)} paths ({len(failed)} reach the threshold)", fontsize=10)
    a0.legend(fontsize=8)
    a0.grid(alpha=0.3)
    fr = forecasts[~forecasts["censored"].astype(bool)]
    if fr.empty:
        a1.text(0.5, 0.5, "no failed unit to show", ha="center", transform=a1.transAxes)
        return fig
    eol = (fr["t_pred"] + fr["rul_true"]).groupby(fr["unit"]).first().sort_values()
    unit = str(eol.index[len(eol) // 2])  # the unit with the median failure time
    t, y = data.unit(unit)
    a1.plot(t, y, "-o", ms=3, color="k", label=f"unit {unit} readings")
    a1.axhline(threshold, color="k", ls="--", lw=1)
    tf = float(eol[unit])
    a1.axvline(tf, color="C3", lw=1, label=f"failure time {tf:.4g}")
    sub = fr[fr["unit"] == unit]
    methods = list(dict.fromkeys(sub["method"]))
    preds = sorted(sub["t_pred"].unique())
    span = float(np.ptp(y)) or 1.0
    for k, tp in enumerate(preds):
        a1.axvline(tp, color="0.7", lw=0.8, ls=":")
        for mi, m in enumerate(methods):
            r = sub[(sub["method"] == m) & (sub["t_pred"] == tp)]
            if r.empty:
                continue
            r = r.iloc[0]
            yy = threshold - span * (0.06 + 0.05 * mi + 0.25 * k)
            a1.errorbar(tp + r["median"], yy, xerr=[[r["median"] - r["lower_90"]],
                                                     [r["upper_90"] - r["median"]]],
                        fmt="o", ms=4, color=f"C{mi}", capsize=2,
                        label=m if k == 0 else None)
            a1.plot([tp, tp + r["median"]], [yy, yy], color=f"C{mi}", lw=0.5, alpha=0.5)
    a1.set_xlabel("time")
    a1.set_ylabel("value")
    a1.set_title(f"unit {unit}: predicted failure time (median, 90 % int.)\n"
                 "from each prediction time (dotted)", fontsize=9)
    a1.legend(fontsize=8, loc="best")
    a1.grid(alpha=0.3)
    return fig


def rul_vs_time_figure(forecasts) -> Figure:
    """Per method: the median RUL and its 90 % interval against the prediction time, with the
    true RUL line of every failed unit."""
    methods = list(dict.fromkeys(forecasts["method"]))
    fr = forecasts[~forecasts["censored"].astype(bool)]
    fig, axes = _grid(len(methods), 3.0)
    units = list(dict.fromkeys(fr["unit"]))
    for ax, m in zip(axes, methods):
        sub = fr[fr["method"] == m]
        for k, u in enumerate(units):
            s = sub[sub["unit"] == u]
            if s.empty:
                continue
            c = f"C{k % 10}"
            tf = float((s["t_pred"] + s["rul_true"]).iloc[0])
            ax.plot([0, tf], [tf, 0], color=c, lw=0.7, alpha=0.6)  # truth r* = t_f - t
            ax.errorbar(s["t_pred"], s["median"],
                        yerr=[s["median"] - s["lower_90"], s["upper_90"] - s["median"]],
                        fmt="o", ms=3, color=c, capsize=2, lw=0.8)
        ax.set_title(f"{m}: median RUL, 90 % interval; lines: truth", fontsize=9)
        ax.set_xlabel("prediction time")
        ax.set_ylabel("RUL (failed units)")
        ax.grid(alpha=0.3)
    return fig


def _grid(n: int, height: float):
    """A figure with ``n`` panels on at most 3 columns (shared y axes); spare ones hidden."""
    ncol = min(3, n)
    nrow = int(math.ceil(n / ncol))
    fig, axes = new_figure(nrow, ncol, figsize=(4.6 * ncol, height * nrow + 0.6), sharey=True,
                           squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]
