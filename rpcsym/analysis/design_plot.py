"""The figure of a margin design (:meth:`rpcsym.analysis.design.DesignResult.plot`): stability maps before and
after per pilot, and the path of the design."""
from __future__ import annotations

import numpy as np

from rpcsym.core.labels import parameter_label
from rpcsym.core.plotting import log_ticks, pyplot

__all__ = ["design_figure"]

_BEFORE = {"color": "0.55", "linewidth": 1.4, "linestyle": "--"}
_AFTER = {"color": "tab:blue", "linewidth": 2.4}
_TARGET = {"color": "tab:red", "linewidth": 1.0, "linestyle": ":"}


def _envelope(smap, delays):
    return np.asarray(smap.critical_gain(delays).gain, dtype=float)


def design_figure(result, fig=None):
    """Top: ``G_crit(tau_Y)`` of every pilot before (dashed grey) and after (blue) the design, the target (red
    dotted), the delay window (shaded) and the active local minima (red circles). Bottom: the variables as a
    change from nominal as a fraction of their bound range and the lowest ``G_crit`` of every pilot, per iteration.

    Returns
    -------
    Figure
    """
    plt = pyplot()
    pilots = list(result.pilots)
    npl = len(pilots)
    if fig is None:
        fig = plt.figure(figsize=(max(9.0, 3.6 * npl), 8.6))
    gs = fig.add_gridspec(2, 2 * npl, height_ratios=(1.15, 1.0), hspace=0.55, wspace=0.9 if npl > 1 else 0.4, top=0.86, bottom=0.15,
                          left=0.08, right=0.98)
    lo, hi = result.delay_range_s
    t_end = max(hi * 1.15, 0.3)
    delays = np.linspace(0.0, t_end, 480)
    scale = 1e3
    top = []
    for c, p in enumerate(pilots):
        ax = fig.add_subplot(gs[0, 2 * c:2 * c + 2])
        ax.axvspan(scale * lo, scale * hi, color="0.93", zorder=0, label="delay window")
        b = result.maps_before.get(p)
        a = result.maps_after.get(p)
        ys = []
        if b is not None:
            g = _envelope(b, delays)
            ys.append(g)
            ax.plot(scale * delays, g, label="before (nominal)", **_BEFORE)
        if a is not None:
            g = _envelope(a, delays)
            ys.append(g)
            ax.plot(scale * delays, g, label="after (design)", **_AFTER)
        ax.axhline(result.target, label=rf"target $G_Y$ = {result.target:g}", **_TARGET)
        act = [k for k in result.active if k["pilot"] == p]
        if act:
            ax.plot([scale * k["delay_s"] for k in act], [k["gain"] for k in act], "o", color="tab:red",
                    markerfacecolor="none", markersize=9, markeredgewidth=1.6, label="active minimum", zorder=6)
        elif not result.feasible:   # the minimum that limits the best margin reachable
            mine = [k for k in result.constraints if k["pilot"] == p]
            if mine and min(k["gain"] for k in mine) <= result.best_margin * (1 + 1e-6):
                k = min(mine, key=lambda k: k["gain"])
                ax.plot([scale * k["delay_s"]], [k["gain"]], "x", color="tab:red", markersize=9, markeredgewidth=1.8,
                        label="limiting minimum", zorder=6)
        finite = np.concatenate([y[np.isfinite(y)] for y in ys]) if ys else np.array([result.target])
        y_lo = min(result.target, float(finite.min(initial=result.target))) / 1.35
        y_hi = max(result.target * 3, float(np.quantile(finite, 0.9)) if finite.size else 1.0) * 1.3
        ax.set_yscale("log")
        ax.set_ylim(y_lo, y_hi)
        log_ticks(ax)
        ax.set_xlim(0, scale * t_end)
        ax.set_xlabel(r"delay $\tau_Y$ (ms)")
        ax.set_ylabel(r"critical gain $G_{crit}$ (-)")
        ax.set_title(f"pilot {p}")
        ax.grid(True, which="both", alpha=0.3)
        top.append(ax)
    seen: dict = {}
    for axx in top:  # one legend for the maps (the active marker may appear on one panel only)
        for hh, ll in zip(*axx.get_legend_handles_labels()):
            seen.setdefault(ll, hh)
    fig.legend(list(seen.values()), list(seen.keys()), loc="upper center", ncol=len(seen), frameon=False,
               bbox_to_anchor=(0.5, 0.955))

    it = np.array([h["iteration"] for h in result.history], dtype=float)
    half = npl
    ax1 = fig.add_subplot(gs[1, :half])
    for nm in result.variables:
        lo_b, hi_b = result.bounds[nm]
        frac = (np.array([h[nm] for h in result.history]) - result.nominal[nm]) / (hi_b - lo_b)
        ax1.plot(it, frac, marker="o", markersize=3.5, label=parameter_label(nm))
    ax1.axhline(0.0, color="0.3", linewidth=0.8)
    ax1.set_xlabel("iteration")
    ax1.set_ylabel("change from nominal / bound range (-)")
    ax1.set_title("path of the design")
    ax1.grid(True, alpha=0.3)
    ax1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=min(2, len(result.variables)), frameon=False,
               fontsize="small")
    ax2 = fig.add_subplot(gs[1, half:])
    for p in pilots:
        ax2.plot(it, [h[f"min_gain_pilot{p}"] for h in result.history], marker="o", markersize=3.5,
                 label=f"pilot {p}")
    ax2.axhline(result.target, **_TARGET)
    ax2.set_yscale("log")
    vals = np.array([h[f"min_gain_pilot{p}"] for h in result.history for p in pilots], dtype=float)
    vals = vals[np.isfinite(vals)]
    if vals.size:
        ax2.set_ylim(min(vals.min(), result.target) / 1.15, max(vals.max(), result.target) * 1.15)
    log_ticks(ax2)
    ax2.set_xlabel("iteration")
    ax2.set_ylabel(r"lowest $G_{crit}$ on the window (-)")
    ax2.set_title("margin along the path")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=len(pilots), frameon=False, fontsize="small")
    state = "feasible" if result.feasible else "infeasible: best reachable"
    fig.suptitle(f"margin design ({state}): lowest $G_{{crit}}$ {result.best_margin:.3g}, target {result.target:g}",
                 y=0.995, fontsize="medium")
    return fig
