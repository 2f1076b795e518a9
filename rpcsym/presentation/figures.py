"""Printable figures of the studies, the hover trim, the modes and the delayed-loop analyses (matplotlib, Agg).

Every figure has labelled axes with units, a legend and the nominal case drawn thick black. The functions
return the ``matplotlib.figure.Figure``; :func:`save` writes it (PNG at 150 dpi by default, or PDF/SVG by
the file extension) and closes it.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from rpcsym.studies.cases import StudyResult

__all__ = ["use_agg", "map_figure", "study_figure", "summary_figure", "trim_figure", "modes_figure", "count_map_figure",
           "simulation_figure", "tornado_figure", "montecarlo_figure", "save", "save_pickled", "case_styles", "SIMULATOR_POINT"]

from rpcsym.core.plotting import log_ticks, probability_contours, pyplot as _pyplot, save_figure, use_agg  # noqa: F401
from rpcsym.core.labels import math_label, parameter_label
from rpcsym.studies.plotting import (SIMULATOR_LABEL, SIMULATOR_POINT, SIMULATOR_STYLE, case_styles,  # noqa: F401
                                     study_figure)


def summary_figure(results: Sequence["StudyResult"], fig=None):
    """Overview of all studies: per case, the minimum critical gain and its delay relative to the study's nominal.

    Left: ``G_min / G_min,nominal`` (log axis; right of 1 = more stable). Right: change of the delay of the
    minimum (ms). One row per perturbed case, grouped by study (A4 portrait).
    """
    import textwrap

    from rpcsym.core.labels import math_label

    plt = _pyplot()
    labels, ratios, dtau, groups = [], [], [], []
    for res in results:
        for row in res.summary()[1:]:
            # wrapped, never cut: the whole case label is readable (at most two lines of 34 characters)
            text = "\n".join(textwrap.wrap(f"{res.study.section} {row['label']}", 34, max_lines=2,
                                           placeholder="..."))
            labels.append(math_label(text))
            ratios.append(row["gain_ratio"])
            dtau.append(1e3 * row["delay_change_s"])
            groups.append(res.study.section)
    n = len(labels)
    if fig is None:
        fig = plt.figure(figsize=(8.3, max(4.0, 1.9 + 0.26 * n)))
    else:
        fig.clear()
    ax1, ax2 = fig.subplots(1, 2, sharey=True, gridspec_kw={"wspace": 0.12, "left": 0.33, "right": 0.97,
                                                             "top": 1 - 0.7 / fig.get_figheight(),
                                                             "bottom": 1.0 / fig.get_figheight()})
    y = np.arange(n)[::-1]
    r = np.array(ratios, float)
    colors = ["tab:green" if v > 1.005 else ("tab:red" if v < 0.995 else "0.6") for v in r]
    ax1.barh(y, r - 1.0, left=1.0, color=colors, height=0.7)
    ax1.axvline(1.0, color="black", linewidth=1.2)
    ax1.set_xscale("log")
    fin = r[np.isfinite(r) & (r > 0)]
    if fin.size:  # symmetric in log about 1, with a margin, so that both sides read alike
        span = max(float(np.max(np.abs(np.log(fin)))), math.log(1.1)) * 1.12
        ax1.set_xlim(math.exp(-span), math.exp(span))
    log_ticks(ax1, "x", subs=(1.0, 2.0, 5.0) if fin.size and span > math.log(2.5) else (1.0, 1.2, 1.5, 2.0, 3.0,
                                                                                         5.0, 7.0))
    ax1.set_xlabel("min critical gain / nominal (-)\n> 1: more stable")
    ax2.barh(y, dtau, color="tab:blue", height=0.7)
    ax2.axvline(0.0, color="black", linewidth=1.2)
    ax2.set_xlabel("delay of the minimum\nminus nominal (ms)")
    ax1.set_yticks(y, labels, fontsize=7)
    for i in range(1, n):
        if groups[i] != groups[i - 1]:
            for ax in (ax1, ax2):
                ax.axhline(y[i] + 0.5, color="0.8", linewidth=0.6)
    for ax in (ax1, ax2):
        ax.grid(True, axis="x", which="both", alpha=0.3)
        ax.set_ylim(-0.6, n - 0.4)
    fig.suptitle("Sensitivity of the stability-boundary minimum (pilot 1, hover, SLS)", fontsize=11)
    return fig


def map_figure(smap, unit: str = "ms", tau_max_s: float | None = None, nominal_gain: float = 1.0, fig=None):
    """The stability map of one loop (``rpcsym map``): boundary, branches, lowest point, nominal gain.

    The gain axis brackets the boundary ``G_crit`` over the drawn delays (and the lowest point and the nominal
    gain), not the far ends of the branches; the legend sits below the axes, so it covers no data.

    Parameters
    ----------
    smap : rpcsym.analysis.stability.StabilityMap
    unit : {"ms", "s"}
        Unit of the delay axis.
    tau_max_s : float, optional
        Largest delay drawn (default the map's ``tau_max_s``).
    nominal_gain : float
        The gain of the nominal loop, drawn as a dotted line.
    """
    plt = _pyplot()
    if fig is None:
        fig = plt.figure(figsize=(7.5, 5.8))
    else:
        fig.clear()
    ax = fig.add_subplot(1, 1, 1)
    tmax = smap.tau_max_s if tau_max_s is None else float(tau_max_s)
    scale = 1e3 if unit == "ms" else 1.0
    lp = smap.loop
    name = getattr(getattr(lp, "pilot", None), "name", "loop")
    smap.plot(ax=ax, unit=unit, tau_max_s=tmax, label=rf"{name}: boundary $G_{{crit}}(\tau_Y)$ (thin: all branches)",
              emphasise=True, envelope=True, color="black")
    low = smap.window_min_gain(tmax)  # the lowest point inside the drawn delays
    whole = smap.min_gain()
    where = ("" if whole.delay_s <= tmax else
             rf" (the whole map's, $G_Y$ = {whole.gain:.3g} at {scale * whole.delay_s:.3g} {unit}, lies beyond)")
    if np.isfinite(low.gain):
        ax.plot([scale * low.delay_s], [low.gain], "o", color="tab:red", markeredgecolor="black", zorder=6,
                markersize=8, label=rf"lowest point in 0-{scale * tmax:g} {unit}: $G_Y$ = {low.gain:.3g}, "
                                    rf"{scale * low.delay_s:.3g} {unit}, {low.freq_hz:.3g} Hz{where}")
    else:
        low = whole
    ax.axhline(nominal_gain, color="0.3", linestyle=":", label=rf"nominal loop $G_Y$ = {nominal_gain:g}")
    crit = smap.critical_gain(np.linspace(0.0, tmax, 400)).gain
    fin = crit[np.isfinite(crit)]
    lo = min([low.gain, nominal_gain] + ([float(fin.min())] if fin.size else []))
    hi = max([low.gain, nominal_gain] + ([float(fin.max())] if fin.size else []))
    ax.set_ylim(lo / 1.6, hi * 2.5)
    log_ticks(ax, "y")
    if smap.open_loop_unstable:
        ax.text(0.02, 0.98, f"open loop unstable ({smap.open_loop_unstable} poles in the right half-plane)",
                transform=ax.transAxes, va="top", color="tab:red", fontsize="small")
    ax.set_xlabel(rf"time delay $\tau_Y$ ({unit})")
    ax.set_ylabel(r"gain $G_Y$ (-, multiple of the nominal gearing)")
    ax.set_title(rf"Stability map, {name}, $C_{{XY}}$ = {getattr(lp, 'cxy', 0.0):g}: unstable above $G_{{crit}}$",
                 fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1, fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.93, bottom=0.25)
    return fig


def trim_figure(sweep: dict, nominal=None, fig=None):
    """Hover trim curves: ``theta0`` (0.75 R) and ``beta0`` (deg) and the inflow ratio against C_T/sigma.

    Parameters
    ----------
    sweep : dict
        The output of :func:`rpcsym.model.hover_trim.trim_sweep`.
    nominal : TrimResult, optional
        The nominal trim point, marked.
    """
    plt = _pyplot()
    if fig is None:
        fig = plt.figure(figsize=(10.5, 5.0))
    else:
        fig.clear()
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"wspace": 0.28, "left": 0.07, "right": 0.98, "bottom": 0.28,
                                                 "top": 0.89})
    c = sweep["ct_sigma"]
    ax1.plot(c, np.degrees(sweep["theta0"]), color="black", linewidth=2.2,
             label=r"collective $\theta_{0.75}$")
    ax1.plot(c, np.degrees(sweep["beta0"]), color="tab:blue", linewidth=2.0, linestyle="--",
             label=r"coning $\beta_0$")
    ax2.plot(c, sweep["inflow"], color="black", linewidth=2.2, label=r"inflow $\lambda$ (momentum theory)")
    # docs/model.md sec. 8 check point: C_T/sigma 0.070, lambda 0.049, theta 8.2 deg, beta0 2.2 deg
    ax1.plot([0.070], [8.2], marker="s", color="tab:red", linestyle="none", label=r"docs/model.md sec. 8: $\theta_{0.75}$ 8.2 deg")
    ax1.plot([0.070], [2.2], marker="^", color="tab:red", linestyle="none", label=r"docs/model.md sec. 8: $\beta_0$ 2.2 deg")
    ax2.plot([0.070], [0.049], marker="s", color="tab:red", linestyle="none", label=r"docs/model.md sec. 8: $\lambda$ 0.049")
    if nominal is not None:
        for ax in (ax1, ax2):
            ax.axvline(nominal.ct_sigma, color="0.5", linestyle=":", linewidth=1.0)
        ax1.plot([nominal.ct_sigma] * 2, [nominal.theta0_deg, nominal.beta0_deg], marker="o", color="black",
                 linestyle="none", label=rf"nominal, $C_T/\sigma$ = {nominal.ct_sigma:g}")
        ax2.plot([nominal.ct_sigma], [nominal.inflow], marker="o", color="black", linestyle="none",
                 label=rf"nominal, $C_T/\sigma$ = {nominal.ct_sigma:g}")
    ax1.set_ylabel("angle (deg)")
    ax2.set_ylabel(r"inflow ratio $\lambda = v_i/(\Omega R)$ (-)")
    for ax in (ax1, ax2):
        ax.set_xlabel(r"blade loading $C_T/\sigma$ (-)")
        ax.grid(True, alpha=0.3)
        # below the axes: inside they hid the sec. 8 reference markers
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2, frameon=False)
    fig.suptitle("Hover trim (blade-element momentum theory, uniform inflow, centre-spring flap)", fontsize=11)
    return fig


def modes_figure(rows: Sequence[dict], fig=None):
    """Eigenvalues in the complex plane: ours (both variants) beside Tables 2 and 3.

    Parameters
    ----------
    rows : sequence of dict
        Each ``{"label": str, "eigenvalues": array of complex (rad/s), "marker": str, "color": str}`` and
        optionally ``"names"`` (one per eigenvalue) to annotate the points.
    """
    plt = _pyplot()
    if fig is None:
        fig = plt.figure(figsize=(10.5, 5.0))
    else:
        fig.clear()
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"wspace": 0.25, "left": 0.07, "right": 0.98, "bottom": 0.12,
                                                 "top": 0.88})
    for row in rows:
        lam = np.asarray(row["eigenvalues"], complex)
        lam = lam[lam.imag >= -1e-9]
        kw = dict(marker=row.get("marker", "o"), color=row.get("color", "black"), linestyle="none",
                  markersize=row.get("markersize", 7), fillstyle=row.get("fillstyle", "full"),
                  label=row["label"])
        ax1.plot(lam.real, lam.imag, **kw)
        kw.pop("label")
        low = lam[np.abs(lam.imag) < 30]
        ax2.plot(low.real, low.imag, **kw)
        for name, z in zip(row.get("names") or (), np.asarray(row["eigenvalues"], complex)):
            ax = ax2 if abs(z.imag) < 30 else ax1
            right = z.real > -3.0  # near the imaginary axis: label to the left, inside the axes
            ax.annotate(name.replace("_", " "), (z.real, abs(z.imag)), textcoords="offset points",
                        xytext=(-6 if right else 4, 6), ha="right" if right else "left", fontsize=7,
                        color=row.get("color", "black"))
    for ax in (ax1, ax2):
        ax.axvline(0.0, color="0.5", linewidth=0.8)
        ax.set_xlabel("real part (rad/s)")
        ax.set_ylabel("imaginary part (rad/s)")
        ax.grid(True, alpha=0.3)
    ax1.set_title("all modes (upper half plane)", fontsize=10)
    ax2.set_title("low-frequency detail (|Im| < 30 rad/s)", fontsize=10)
    ax1.legend(fontsize=8, loc="best")
    fig.suptitle("Eigenvalues of the 6-DOF air-resonance model, hover SLS", fontsize=11)
    return fig


def count_map_figure(cmap, min_point=None, marks: Sequence[tuple[float, float, str, str]] = (), fig=None):
    """The filled unstable-root-count map of the delayed loop with its boundary and the simulator point.

    Parameters
    ----------
    cmap : rpcsym.analysis.root_count.CountMap
        From :func:`rpcsym.count_map` (delays in s, gains on a log grid).
    min_point : (gain, delay_s, freq_hz), optional
        The lowest point of the boundary, marked.
    marks : sequence of (delay_s, gain, label, color)
        Further points (e.g. the simulated cases), drawn as diamonds.
    """
    plt = _pyplot()
    if fig is None:
        fig = plt.figure(figsize=(9.0, 6.8))
    else:
        fig.clear()
    ax = fig.add_subplot(1, 1, 1)
    cmap.plot(ax=ax, unit="s", points=[(SIMULATOR_POINT[0], SIMULATOR_POINT[1], SIMULATOR_LABEL)], nominal_gain=1.0)
    from rpcsym.studies.plotting import draw_paper_minimum

    draw_paper_minimum(ax)  # the paper's pilot-1 minimum beside ours
    if min_point is not None:
        g, t, f = (float(v) for v in min_point)
        ax.plot([t], [g], marker="o", markersize=8, color="white", markeredgecolor="black", linestyle="none",
                zorder=6, label=rf"lowest point $G_Y$ = {g:.3g} at {1e3 * t:.0f} ms, {f:.2f} Hz")
    for t, g, label, color in marks:
        ax.plot([t], [g], marker="D", markersize=7, color=color, markeredgecolor="black", linestyle="none",
                zorder=6, label=math_label(label))
    log_ticks(ax, "y")
    ax.set_xlabel(r"time delay $\tau_Y$ (s)")
    ax.set_ylabel(r"gain $G_Y$ (-, multiple of the nominal gearing)")
    ax.set_title(r"Unstable closed-loop roots of $1 + G_Y\,e^{-s\tau_Y} H_{nom}(s)$, pilot 1 (hover, SLS)"
                 "\narrows: side where a root pair has entered the right half-plane", fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.09, right=0.98, top=0.91, bottom=0.24)
    return fig


def simulation_figure(cases: Sequence[dict], fig=None):
    """Time responses of the delayed loop at a few points, side by side.

    Parameters
    ----------
    cases : sequence of dict
        Each ``{"sim": SimulationResult, "label": str, "root": complex}``: the simulation (with a seat
        acceleration), a column title and the rightmost characteristic root (rad/s). The envelope
        ``exp(Re(s) t)`` of the root is drawn through the last peak of each response.
    """
    plt = _pyplot()
    n = len(cases)
    if fig is None:
        fig = plt.figure(figsize=(5.4 * n + 0.6, 6.8))
    else:
        fig.clear()
    # one y-scale per row across the columns (sharey), so that "below" and "above" compare at a glance; the
    # legend sits under the axes and hides no part of a response or of its envelope
    axes = fig.subplots(2, n, sharex=True, sharey="row", squeeze=False,
                        gridspec_kw={"hspace": 0.12, "wspace": 0.08, "left": 0.08, "right": 0.98,
                                     "top": 0.82, "bottom": 0.18})
    for j, case in enumerate(cases):
        sim, root = case["sim"], complex(case["root"])
        a_seat = sim.seat_acceleration if sim.seat_acceleration is not None else sim.y
        ax1, ax2 = axes[0, j], axes[1, j]
        ax1.plot(sim.t, a_seat, color="black", linewidth=1.2, label=r"lateral seat acceleration $a_Y$")
        # envelope of the rightmost root through the largest late peak
        late = sim.t >= 0.5 * sim.t[-1]
        if np.any(late):
            k = np.flatnonzero(late)[np.argmax(np.abs(a_seat[late]))]
            env = abs(a_seat[k]) * np.exp(root.real * (sim.t - sim.t[k]))
            keep = sim.t >= 0.25 * sim.t[-1]
            ax1.plot(sim.t[keep], env[keep], color="tab:red", linewidth=1.2, linestyle="--",
                     label=r"envelope $\pm e^{\mathrm{Re}(s)\,t}$ of the rightmost root $s$")
            ax1.plot(sim.t[keep], -env[keep], color="tab:red", linewidth=1.2, linestyle="--")
        ax2.plot(sim.t, sim.stick, color="black", linewidth=1.2, label=r"pilot stick $\delta_Y$")
        ax2.plot(sim.t, sim.u, color="tab:blue", linewidth=0.9, linestyle="--",
                 label=r"at the controls (delayed, $\times G_Y$, + 1 % pulse)")
        rate = sim.growth_rate()
        ax1.set_title(math_label(case["label"]) + "\n"
                      + rf"$G_Y$ = {sim.gain:.3g}, $\tau_Y$ = {1e3 * sim.delay:.0f} ms: simulated growth "
                        rf"{rate:+.4f} 1/s," + "\n"
                      + rf"rightmost root $s$ = {root.real:+.4f} {root.imag:+.3f}j rad/s "
                        rf"({abs(root.imag) / (2 * math.pi):.2f} Hz)", fontsize=9)
        if j == 0:
            ax1.set_ylabel(r"seat acceleration $a_Y$ (m/s$^2$)")
            ax2.set_ylabel("lateral stick (%)")
        ax2.set_xlabel("time t (s)")
        for ax in (ax1, ax2):
            ax.grid(True, alpha=0.3)
        ax2.set_xlim(sim.t[0], sim.t[-1])
    handles, labels = [], []
    for ax in (axes[0, 0], axes[1, 0]):
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8.5, frameon=False, bbox_to_anchor=(0.5, 0.0))
    fig.suptitle("Delayed closed loop, pilot 1: response to a 1 % lateral stick pulse of 50 ms", fontsize=11)
    return fig


def tornado_figure(gradient, top: int = 12, fig=None):
    """The tornado plot of :meth:`rpcsym.analysis.gradients.Gradient.plot` on a figure sized for its labels."""
    plt = _pyplot()
    if fig is None:
        fig = plt.figure(figsize=(8.5, 0.38 * top + 2.2))
    else:
        fig.clear()
    ax = fig.add_subplot(1, 1, 1)
    gradient.plot(ax=ax, top=top)
    which = "min" if gradient.min_gain["status"] == "ok" else "critical"
    drawn = [r["name"] for r in gradient.ranked(which) if not math.isnan(r["normalised"])][:top]
    negative = [n for n in drawn if gradient.values.get(n, 0.0) < 0]
    if negative:
        fig.text(0.01, 0.005, "negative parameters (" + ", ".join(parameter_label(n) for n in negative)
                 + r"): $(p/G)\,\partial G/\partial p$ is the effect of a larger magnitude; see $\partial G/\partial p$ "
                 "for the sign", fontsize=7, color="0.3", ha="left", va="bottom")
    fig.tight_layout(rect=(0, 0.03 if negative else 0, 1, 1))
    return fig


def montecarlo_figure(result, fig=None):
    """Monte-Carlo over the pilot population: ``P(unstable)`` over the plane and the minimum-gain histogram.

    Parameters
    ----------
    result : rpcsym.analysis.montecarlo.MonteCarloResult
        Its ``delays_s, gains, probability, nominal_gain, min_gain, nominal_min_gain, valid`` are used.
    """
    plt = _pyplot()
    if fig is None:
        fig = plt.figure(figsize=(12.0, 5.2))
    else:
        fig.clear()
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": (1.35, 1.0), "wspace": 0.25, "left": 0.06,
                                                "right": 0.98, "top": 0.86, "bottom": 0.12})
    d = np.asarray(result.delays_s, float)
    g = np.asarray(result.gains, float)
    T, G = np.meshgrid(d, g, indexing="ij")
    cs = ax1.contourf(T, G, result.probability, levels=np.linspace(0.0, 1.0, 11), cmap="magma_r")
    fig.colorbar(cs, ax=ax1, label="P(unstable) (-)")
    probability_contours(ax1, T, G, result.probability, result.valid)
    nom = np.asarray(result.nominal_gain, float)
    fin = np.isfinite(nom)
    ax1.plot(d[fin], nom[fin], color="tab:cyan", linewidth=2.6,
             label=r"nominal pilot 1: boundary $G_{crit}(\tau_Y)$")
    ax1.axhline(1.0, color="crimson", linewidth=2.0, label=r"nominal gain $G_Y$ = 1")
    ax1.plot([SIMULATOR_POINT[0]], [SIMULATOR_POINT[1]], label=SIMULATOR_LABEL, **SIMULATOR_STYLE)
    ax1.set_yscale("log")
    ax1.set_xlim(d[0], d[-1])
    ax1.set_ylim(g[0], g[-1])
    log_ticks(ax1, "y")
    ax1.set_xlabel(r"time delay $\tau_Y$ (s)")
    ax1.set_ylabel(r"gain $G_Y$ (-, multiple of the nominal gearing)")
    ax1.set_title(f"probability of instability over {result.valid} pilots", fontsize=10)
    ax1.legend(loc="lower right", fontsize=8, framealpha=0.9)
    mg = np.asarray(result.min_gain, float)
    mg = mg[np.isfinite(mg) & (mg > 0)]
    if mg.size:
        bins = np.geomspace(mg.min(), mg.max() * 1.0001, 30) if mg.max() > mg.min() else 10
        ax2.hist(mg, bins=bins, color="0.6", label=f"{mg.size} sampled pilots")
    ax2.axvline(result.nominal_min_gain, color="black", linewidth=2.6,
                label=f"nominal pilot 1: {result.nominal_min_gain:.3g}")
    ax2.axvline(1.0, color="crimson", linewidth=2.0, label=r"$G_Y$ = 1 (nominal gain)")
    ax2.set_xscale("log")
    log_ticks(ax2, "x")
    ax2.set_xlabel("minimum critical gain over all delays (-)")
    ax2.set_ylabel("pilots (-)")
    ax2.set_title("lowest point of each pilot's stability map", fontsize=10)
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8)
    fig.suptitle("Monte-Carlo over the pilot population (Table 1 spread, lognormal per parameter), nominal BO105",
                 fontsize=11)
    return fig


def save_pickled(blob: bytes, path: str, dpi: int = 150, pdf: bool = False) -> str:
    """Unpickle a figure and write it (PNG at ``dpi``; also a PDF beside it with ``pdf``): the job of a
    figure-rendering worker process (:class:`rpcsym.presentation.report.FigureWriter`)."""
    import pickle

    use_agg()
    fig = pickle.loads(blob)
    if pdf:
        save_figure(fig, Path(path).with_suffix(".pdf"), dpi="figure", close=False)  # atomic (rpcsym.core.outputs)
    save(fig, path, dpi=dpi)
    return path


def save(fig, path: str | Path, dpi: int = 150) -> Path:
    """Write a figure atomically (no fixed temporary, see :mod:`rpcsym.core.outputs`) and close it."""
    return save_figure(fig, path, dpi=dpi)
