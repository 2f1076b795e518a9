"""The two-panel study figure (stability map + Bode of H_nom of every case), drawn by ``StudyResult.plot``.

matplotlib is imported only when a figure is drawn (:mod:`rpcsym.core.plotting`).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import math

import numpy as np

from rpcsym.core.labels import math_label
from rpcsym.core.plotting import log_ticks, pyplot as _pyplot

if TYPE_CHECKING:  # pragma: no cover
    from rpcsym.studies.cases import StudyResult

__all__ = ["study_figure", "case_styles", "SIMULATOR_POINT", "SIMULATOR_STYLE", "SIMULATOR_LABEL",
           "legend_rows_height", "PAPER_MINIMUM", "PAPER_LAG_PEAK_HZ", "draw_paper_minimum", "draw_paper_lag_peak"]

#: The paper's pilot-1 minimum of the boundary (docs/model.md sec. 17): "G slightly above 1, about 200 ms", on
#: the lag regressive mode; drawn (and checked, ``report/agreement.md``) as the band gain 1-1.3, delay 150-250 ms.
PAPER_MINIMUM = {"gain": (1.0, 1.3), "delay_s": (0.15, 0.25)}
PAPER_MINIMUM_LABEL = r"paper: pilot-1 minimum, $G_Y$ slightly above 1 at about 200 ms"
#: The paper's lag regressive peak of ``|H_YC|``, "near 2 Hz" (Table 3: 2.223 Hz); the band drawn and checked.
PAPER_LAG_PEAK_HZ = (1.8, 2.4)
PAPER_LAG_PEAK_LABEL = "paper: lag regressive peak near 2 Hz (Table 3: 2.22 Hz)"
_PAPER_STYLE = {"facecolor": "none", "edgecolor": "tab:purple", "hatch": "////", "linewidth": 1.2, "zorder": 4}


def draw_paper_minimum(ax, scale: float = 1.0, label: bool = True):
    """The paper's pilot-1 minimum (:data:`PAPER_MINIMUM`) as a hatched box on a map axis (delays times
    ``scale``: 1 for s, 1e3 for ms). Returns the patch."""
    from matplotlib.patches import Rectangle

    (g0, g1), (d0, d1) = PAPER_MINIMUM["gain"], PAPER_MINIMUM["delay_s"]
    patch = Rectangle((scale * d0, g0), scale * (d1 - d0), g1 - g0, label=PAPER_MINIMUM_LABEL if label else None,
                      **_PAPER_STYLE)
    ax.add_patch(patch)
    return patch


def draw_paper_lag_peak(ax, label: bool = True):
    """The paper's lag regressive peak (:data:`PAPER_LAG_PEAK_HZ`) as a shaded band on a frequency axis."""
    lo, hi = PAPER_LAG_PEAK_HZ
    return ax.axvspan(lo, hi, color="tab:purple", alpha=0.12, zorder=0, label=PAPER_LAG_PEAK_LABEL if label else None)


#: The flight-simulator PAO (docs/model.md sec. 14): gain 2.5 x nominal at 100 ms added + about 40 ms latency.
SIMULATOR_POINT = (0.14, 2.5)
#: How every figure marks the simulator point: a gold star, a colour no case line or marker uses.
SIMULATOR_STYLE = {"marker": "*", "markersize": 14, "color": "gold", "markeredgecolor": "black",
                   "markeredgewidth": 0.9, "linestyle": "none", "zorder": 7}
SIMULATOR_LABEL = r"simulator PAO (2.5 $\times$ nominal, 0.14 s)"


def legend_rows_height(n_labels: int, ncol: int, fontsize: float = 9.0) -> float:
    """Height (inches) of a frameless legend of ``n_labels`` entries in ``ncol`` columns."""
    rows = -(-n_labels // max(ncol, 1))
    return rows * 1.45 * fontsize / 72.0 + 0.1

_NOMINAL_STYLE = {"color": "black", "linewidth": 2.6, "linestyle": "-", "zorder": 2.5}  # under the cases
_LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)))


def case_styles(n: int) -> list[dict]:
    """Line styles of ``n`` cases: the first (nominal) thick black, the others coloured and dashed."""
    plt = _pyplot()
    colors = plt.get_cmap("tab10").colors
    out = [dict(_NOMINAL_STYLE)]
    for i in range(1, n):
        out.append({"color": colors[(i - 1) % len(colors)], "linewidth": 1.6,
                    "linestyle": _LINESTYLES[(i - 1) % len(_LINESTYLES)], "zorder": 3})
    return out


def study_figure(result: "StudyResult", fig=None, max_delay_s: float = 0.6, show_branches: bool = True):
    """The two-panel figure of a study.

    Left: the stability boundary ``G_crit(tau_Y)`` of every case (log gain axis), the nominal case thick black
    with its full map (every branch ``(tau_hat_k(w), G_hat(w))``) in light grey, the minimum of each case
    marked. Right: Bode magnitude (dB) and phase (deg) of ``H_nom`` against frequency in Hz.

    Parameters
    ----------
    result : StudyResult
    fig : matplotlib Figure, optional
        Figure to draw into (cleared); default a new 11.7 x 6.2 in (A4 landscape width) figure.
    max_delay_s : float
        Right end of the delay axis (s).
    show_branches : bool
        Draw the nominal case's branch curves in grey.
    """
    plt = _pyplot()
    if fig is None:
        fig = plt.figure(figsize=(11.7, 6.0))
    else:
        fig.clear()
    with_sim = all(r.case.g1c is None for r in result.results)
    with_paper = result.study.name == "pilots" or any(r.label == "nominal" for r in result.results)
    n_labels = len(result.results) + int(show_branches) + int(with_sim) + 2 * int(with_paper)
    ncol = min(3, n_labels)
    legend_h = legend_rows_height(n_labels, ncol)
    # x label (about 0.55 in) + the legend below it, no empty band between them
    bottom = (legend_h + 0.62) / fig.get_figheight()
    gs = fig.add_gridspec(2, 2, width_ratios=(1.15, 1.0), hspace=0.08, wspace=0.22,
                          left=0.07, right=0.98, top=0.90, bottom=bottom)
    ax_map = fig.add_subplot(gs[:, 0])
    ax_mag = fig.add_subplot(gs[0, 1])
    ax_ph = fig.add_subplot(gs[1, 1], sharex=ax_mag)
    styles = case_styles(len(result.results))

    # --- stability map -----------------------------------------------------------------------------------
    drawn = [np.asarray(r.critical_gain, float)[(np.asarray(r.delays_s) <= max_delay_s)] for r in result.results]
    finite = np.concatenate([d[np.isfinite(d) & (d > 0)] for d in drawn] + [np.zeros(0)])
    mins = [r.window_min_gain for r in result.results if math.isfinite(r.window_min_gain) and r.window_min_gain > 0]
    g_lo = min([1.0] + mins + ([float(finite.min())] if finite.size else []))
    g_hi = max([1.0] + mins + ([float(finite.max())] if finite.size else []))
    if show_branches:
        nom = result.nominal
        for k, (tau, g, _f) in enumerate(nom.branches):
            keep = (tau >= 0) & (tau <= max_delay_s * 1.02)
            if np.any(keep):
                ax_map.plot(np.where(keep, tau, np.nan), g, color="0.75", linewidth=0.8, zorder=1,
                            label="nominal: map branches k" if k == 0 else None)
    for r, st in zip(result.results, styles):
        g = np.where(np.isfinite(r.critical_gain), r.critical_gain, np.nan)
        label = math_label(r.label if r.open_loop_stable else f"{r.label} (open loop unstable)")
        ax_map.plot(r.delays_s, g, label=label, **st)
        if math.isfinite(r.window_min_gain):
            ax_map.plot([r.window_min_delay_s], [r.window_min_gain], marker="o", markersize=6 if st is styles[0] else 5,
                        color=st["color"], markeredgecolor="black", markeredgewidth=0.5, zorder=6,
                        linestyle="none")
    ax_map.axhline(1.0, color="0.4", linewidth=0.8, linestyle=":", zorder=2)
    ax_map.text(0.005, 1.0, r" nominal gain $G_Y = 1$", va="bottom", ha="left", fontsize=8, color="0.3",
                transform=ax_map.get_yaxis_transform())
    if with_sim:
        ax_map.plot([SIMULATOR_POINT[0]], [SIMULATOR_POINT[1]], label=SIMULATOR_LABEL, **SIMULATOR_STYLE)
        g_lo, g_hi = min(g_lo, SIMULATOR_POINT[1]), max(g_hi, SIMULATOR_POINT[1])
    if with_paper:
        draw_paper_minimum(ax_map)
        g_lo = min(g_lo, PAPER_MINIMUM["gain"][0])
    ax_map.set_yscale("log")
    ax_map.set_xlim(0.0, max_delay_s)
    # the band that matters: every case's boundary over the drawn delays, the minima and G_Y = 1 (the far
    # ends of the nominal branches are clipped)
    ax_map.set_ylim(g_lo / 1.5, g_hi * 1.8)
    log_ticks(ax_map, "y")
    ax_map.set_xlabel(r"time delay $\tau_Y$ (s)")
    ax_map.set_ylabel(r"gain $G_Y$ (-, multiple of the nominal gearing)")
    title = "stability map: unstable above the boundary"
    if not all(r.open_loop_stable for r in result.results):
        title = "stability map (roots cross the imaginary axis on the curves)"
    ax_map.set_title(title, fontsize=10)
    ax_map.grid(True, which="both", alpha=0.3)

    # --- Bode ----------------------------------------------------------------------------------------------
    for r, st in zip(result.results, styles):
        ax_mag.semilogx(r.f_hz, r.magnitude_db, **st)
        ax_ph.semilogx(r.f_hz, r.phase_deg, **st)
    ax_mag.set_ylabel(r"$|H_{nom}|$ (dB)")
    ax_mag.set_title(r"Bode plot of $H_{nom}(j 2\pi f)$", fontsize=10)
    ax_ph.set_ylabel(r"arg $H_{nom}$ (deg)")
    ax_ph.set_xlabel("frequency f (Hz)")
    plt.setp(ax_mag.get_xticklabels(), visible=False)
    for ax in (ax_mag, ax_ph):
        ax.grid(True, which="both", alpha=0.3)
    f0 = result.nominal.f_hz
    ax_ph.set_xlim(f0[0], f0[-1])
    if with_paper:
        draw_paper_lag_peak(ax_mag)
        draw_paper_lag_peak(ax_ph, label=False)

    handles, labels = ax_map.get_legend_handles_labels()
    if with_paper:
        h2, l2 = ax_mag.get_legend_handles_labels()
        handles, labels = handles + [h for h, t in zip(h2, l2) if t == PAPER_LAG_PEAK_LABEL], \
            labels + [t for t in l2 if t == PAPER_LAG_PEAK_LABEL]
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=9, frameon=False,
               bbox_to_anchor=(0.5, 0.01))
    fig.suptitle(math_label(f"Study {result.study.section}: {result.study.title} (pilot 1 unless stated; hover, SLS)"),
                 fontsize=12)
    return fig
