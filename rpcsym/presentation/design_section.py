"""The report's "Design for margin" section: the smallest lag damper, the smallest pitch-lag coupling and the best
combination that give ``G_crit >= G_target`` over the delay window for the three pilots (docs/design.md).

One call from :mod:`rpcsym.presentation.report`::

    index += design_section(out, params, model=options.model, dpi=options.dpi)
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

from rpcsym.analysis.design import DEFAULT_PILOTS, DEFAULT_TARGET, DesignResult, design
from rpcsym.analysis.stability import DEFAULT_DELAY_RANGE_S
from rpcsym.parameters.values import Params, bo105

__all__ = ["design_section", "design_cases"]


def _around(params: Params, name: str, lo: float, hi: float) -> tuple[float, float]:
    """``(lo, hi)``, stretched by its width beyond the nominal value when that lies outside (a nominal BO105 with
    a damper or a coupling already fitted)."""
    x0 = float(params[name])
    if x0 > hi:
        return lo, x0 + (hi - lo)
    if x0 < lo:
        return x0 - (hi - lo), hi
    return lo, hi


def design_cases(params: Params) -> list[tuple[str, str, dict]]:
    """``(file stem, title, variables)`` of the three designs: the damper alone (``[0, 0.05]``), the pitch-lag
    coupling alone (``[-0.3, 0]``), and the combination of damper, pitch-lag and pitch-flap (``[-0.3, 0.3]``)
    couplings and the blade pitch frequency (+-20 %); bounds stretched to hold the nominal value."""
    nt = float(params.nu_theta)
    lag = _around(params, "lag_damping", 0.0, 0.05)
    kpz = _around(params, "k_pzeta", -0.3, 0.0)
    kpb = _around(params, "k_pbeta", -0.3, 0.3)
    return [
        ("design_lag_damping", "smallest lag damper", {"lag_damping": lag}),
        ("design_k_pzeta", "smallest pitch-lag coupling", {"k_pzeta": kpz}),
        ("design_combination", "best combination (smallest weighted change)",
         {"lag_damping": lag, "k_pzeta": kpz, "k_pbeta": kpb, "nu_theta": (0.8 * nt, 1.2 * nt)}),
    ]


def _fmt(x: float, spec: str = ".4g") -> str:
    return "-" if not math.isfinite(x) else format(x, spec)


def _design_text(r: DesignResult) -> str:
    return ", ".join(f"{n} = {r.design[n]:.4g}" + (f" ({r.change[n]:+.3g})" if r.nominal[n] else "")
                     for n in r.variables)


def design_section(out: str | Path, params: Params | None = None, *, model: str = "residualized",
                   target: float = DEFAULT_TARGET, pilots=DEFAULT_PILOTS, tau_max_s: float = DEFAULT_DELAY_RANGE_S,
                   dpi: int = 150, save: Callable | None = None) -> list[str]:
    """Run the three designs, write their files into ``out`` and return the section's Markdown lines.

    Files: ``<stem>.json`` per design (:meth:`DesignResult.to_dict`), ``design_combination.csv`` (its iteration
    history) and ``design_combination.png`` (maps before and after, path of the design).

    Parameters
    ----------
    out : str or Path
        An existing folder.
    params : Params, optional
        The nominal design (default the nominal BO105).
    model, target, pilots, tau_max_s
        As :func:`rpcsym.design`.
    dpi : int
        Resolution of the figure.
    save : callable, optional
        ``save(fig, path, dpi=...)`` (the report's saver); default :func:`rpcsym.core.plotting.save_figure`.

    Returns
    -------
    list of str
        Markdown lines (a level-2 heading, a table, the figure).
    """
    from rpcsym.core.plotting import save_figure

    out = Path(out)
    params = bo105() if params is None else params
    save = save or (lambda fig, path, dpi=dpi: save_figure(fig, path, dpi=dpi, bbox_inches="tight"))
    win = f"[0, {1e3 * tau_max_s:.0f}] ms"
    pl = ", ".join(map(str, pilots))
    lines = ["## Design for margin", "",
             f"The smallest design change that gives a critical gain G_crit >= {target:g} at every delay of {win} for "
             f"pilots {pl} (`rpcsym design`, docs/design.md): SLSQP on every local minimum of G_crit(tau) with "
             "analytic gradients, the change of each variable counted as a fraction of its bound range. The "
             "multiplier is the price of margin: the increase of the objective per unit of G_target.", "",
             "| design | bounds | result | lowest G_crit before -> after, per pilot | active minimum | multiplier |",
             "|---|---|---|---|---|---|"]
    results = {}
    for stem, title, variables in design_cases(params):
        r = design(params, variables, target=target, pilots=pilots, delay_range=tau_max_s, model=model)
        results[stem] = r
        r.to_json(out / f"{stem}.json")
        bounds = "; ".join(f"{n} in [{a:.4g}, {b:.4g}]" for n, (a, b) in r.bounds.items())
        margins = "; ".join(f"{p}: {_fmt(r.margins_before[p]['gain'], '.3g')} -> {_fmt(r.margins_after[p]['gain'], '.3g')}"
                            for p in r.pilots)
        if not r.feasible:
            result = f"**not reachable**: best G_crit {r.best_margin:.4g} at {_design_text(r)}"
        elif not r.active:
            result = "no change needed (the nominal design meets the target)"
        else:
            result = _design_text(r)
        act = "; ".join(f"pilot {c['pilot']} {c['kind']} {c['freq_hz']:.3g} Hz, {1e3 * c['delay_s']:.0f} ms"
                        for c in r.active) or "-"
        mult = "; ".join(f"{c['multiplier']:.3g}" for c in r.active) or "-"
        lines.append(f"| [{title}]({stem}.json) | {bounds} | {result} | {margins} | {act} | {mult} |")
    combo = results["design_combination"]
    combo.to_csv(out / "design_combination.csv")
    save(combo.plot(), out / "design_combination.png", dpi=dpi)
    lines += ["", "![design for margin](design_combination.png)", "",
              "[The combination](design_combination.png): G_crit(tau_Y) of every pilot before (dashed) and after (blue), "
              "the target and the active minimum; the path of the design per iteration "
              "([history](design_combination.csv)).", ""]
    return lines
