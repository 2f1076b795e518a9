"""The main job: a complete BO105 analysis written to a folder (``rpcsym report``).

Contents of the output folder (all linked from ``index.md``):

* ``modes.md``, ``modes.json``, ``modes.png`` - the eigenvalues of both model variants (rigid control chain and
  statically residualised pitch) beside the paper's Tables 2 and 3;
* ``trim.png``, ``trim.csv`` - hover trim against C_T/sigma (0.04-0.10);
* ``parameters.md`` - the parameter set used, with units, sources and status;
* per study of MODEL.md section 8: ``study_<name>.png`` (stability map and Bode plot), ``<name>.json``
  (summary and every curve), ``<name>_critical_gain.csv``, ``<name>_bode.csv``, ``<name>_branches.csv``;
* ``summary.md`` - per study and case, how the minimum critical gain and its delay move against nominal.

A progress bar (tqdm) is written to stderr.
"""
from __future__ import annotations

import csv
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .params import Params, bo105

__all__ = ["ReportOptions", "write_report", "modes_comparison", "check_output_folder"]


@dataclass(frozen=True)
class ReportOptions:
    """Resolution of the report.

    Attributes
    ----------
    n_freq : int
        Frequency points (log-spaced over 0.1-20 Hz) of each stability map and Bode plot.
    n_delays : int
        Delays of the critical-gain curves (uniform over 0-0.6 s).
    dpi : int
        Resolution of the PNG figures.
    studies : tuple of str or None
        Study names to run (default all).
    pdf : bool
        Also write every figure as PDF (vector, for print).
    """

    n_freq: int = 2000
    n_delays: int = 601
    dpi: int = 150
    studies: tuple[str, ...] | None = None
    pdf: bool = False

    @classmethod
    def quick(cls, studies: Sequence[str] | None = None, pdf: bool = False) -> "ReportOptions":
        """Coarse grids for tests and previews."""
        return cls(n_freq=300, n_delays=31, dpi=60, studies=tuple(studies) if studies else None, pdf=pdf)

    @property
    def delays_s(self) -> np.ndarray:
        return np.linspace(0.0, 0.6, self.n_delays)


def check_output_folder(out: str | Path) -> Path:
    """Create the output folder if needed and check that it is writable.

    Raises
    ------
    ValueError
        The folder cannot be created or written to (one-line message).
    """
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".rpcsym-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"output folder {str(out)!r} is not writable: {exc.strerror or exc}") from None
    return out


# --------------------------------------------------------------------------------------------------------
# Modes beside Tables 2 and 3

def _mode_eigenvalue(mode) -> complex:
    """The eigenvalue (rad/s, upper half plane) of a mode object of rpcsym.modes."""
    for attr in ("eigenvalue", "lam", "value", "root"):
        if hasattr(mode, attr):
            lam = complex(getattr(mode, attr))
            return complex(lam.real, abs(lam.imag))
    if isinstance(mode, dict) and "eigenvalue" in mode:  # pragma: no cover
        lam = mode["eigenvalue"]
        lam = complex(lam[0], lam[1]) if isinstance(lam, (list, tuple)) else complex(lam)
        return complex(lam.real, abs(lam.imag))
    raise TypeError(f"cannot read an eigenvalue from {type(mode).__name__}")


def _freq_damp(lam: complex) -> tuple[float | None, float | None]:
    if abs(lam.imag) < 1e-9:
        return None, None
    wn = abs(lam)
    return abs(lam.imag) / (2 * math.pi), -lam.real / wn


def modes_comparison(params: Params | None = None) -> dict:
    """Our named modes of both variants beside the reference Tables 2 (rigid) and 3 (residualised).

    Returns
    -------
    dict
        ``{"rigid": [row, ...], "residualized": [row, ...]}``; each row has ``name``, ``ours`` and ``paper``
        (each ``{"real", "imag", "freq_hz", "damping"}``) and the differences ``d_freq_hz`` and
        ``d_damping_points`` (percentage points).
    """
    from . import reference
    from .rotorcraft import Rotorcraft

    if params is None:
        params = bo105()
    out: dict[str, list] = {}
    for key, residualize in (("rigid", False), ("residualized", True)):
        ms = Rotorcraft(params, residualize=residualize).modes()
        rows = []
        for name, ref in reference.table(residualize).items():
            try:
                lam = _mode_eigenvalue(ms.by_name(name))
            except (KeyError, ValueError, LookupError):
                lam = complex(math.nan, math.nan)
            f, z = _freq_damp(lam)
            ours = {"real": lam.real, "imag": lam.imag, "freq_hz": f, "damping": z}
            paper = {"real": ref.real, "imag": ref.imag, "freq_hz": ref.freq_hz, "damping": ref.damping}
            row = {"name": name, "ours": ours, "paper": paper,
                   "d_freq_hz": (f - ref.freq_hz) if (f is not None and ref.freq_hz is not None) else None,
                   "d_damping_points": (100 * (z - ref.damping)) if (z is not None and ref.damping is not None)
                   else None,
                   "d_real": lam.real - ref.real}
            rows.append(row)
        names = set(reference.table(residualize))
        extra = [{"name": m.name, "real": m.eigenvalue.real, "imag": abs(m.eigenvalue.imag),
                  "freq_hz": _freq_damp(complex(m.eigenvalue))[0], "damping": _freq_damp(complex(m.eigenvalue))[1]}
                 for m in ms if m.name not in names]
        out[key] = rows
        out[key + "_other"] = extra
        out[key + "_eigenvalues"] = [complex(v) for v in Rotorcraft(params, residualize=residualize).eigenvalues()]
    return out


def _fmt_lam(re: float, im: float) -> str:
    if not math.isfinite(re):
        return "not found"
    if abs(im) < 1e-9:
        return f"{re:.4f}"
    return f"{re:.4f} ± {abs(im):.4f}i"


def _fmt(x, spec: str, scale: float = 1.0) -> str:
    return "-" if x is None or not math.isfinite(x) else format(scale * x, spec)


def modes_markdown(cmp: dict) -> str:
    """The modes comparison as Markdown tables."""
    lines = ["# Modes of the 6-DOF model beside the paper's Tables 2 and 3", "",
             "Eigenvalues in rad/s, frequency (imaginary part / 2 pi) in Hz, damping in % of critical. "
             "Hover, sea level standard, nominal BO105 parameters (see parameters.md).", ""]
    for key, title in (("rigid", "Rigid control chain (Table 2)"),
                       ("residualized", "Statically residualised blade pitch (Table 3, the model of all studies)")):
        lines += [f"## {title}", "",
                  "| mode | ours: eigenvalue | Hz | damping % | paper: eigenvalue | Hz | damping % | "
                  "d Hz | d damping (points) |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in cmp[key]:
            o, p = r["ours"], r["paper"]
            lines.append(f"| {r['name']} | {_fmt_lam(o['real'], o['imag'])} | {_fmt(o['freq_hz'], '.3f')} | "
                         f"{_fmt(o['damping'], '.2f', 100)} | {_fmt_lam(p['real'], p['imag'])} | "
                         f"{_fmt(p['freq_hz'], '.3f')} | {_fmt(p['damping'], '.2f', 100)} | "
                         f"{_fmt(r['d_freq_hz'], '+.3f')} | {_fmt(r['d_damping_points'], '+.2f')} |")
        lines.append("")
        other = cmp.get(key + "_other") or []
        if other:
            lines.append("Other roots of our model (not in the paper's table): " + "; ".join(
                f"{m['name']} {_fmt_lam(m['real'], m['imag'])}" for m in other) + ".")
            lines.append("")
    return "\n".join(lines)


def _modes_json(cmp: dict) -> dict:
    def fix(v):
        if isinstance(v, complex):
            return [v.real, v.imag]
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        if isinstance(v, list):
            return [fix(x) for x in v]
        return v

    return fix(cmp)


def _modes_figure(cmp: dict):
    from . import reference
    from .figures import modes_figure

    rows = [
        {"label": "ours, rigid chain", "eigenvalues": cmp["rigid_eigenvalues"], "marker": "o",
         "color": "tab:blue", "fillstyle": "none", "markersize": 9},
        {"label": "ours, residualised", "eigenvalues": cmp["residualized_eigenvalues"], "marker": "o",
         "color": "black"},
        {"label": "paper Table 2 (rigid)", "marker": "x", "color": "tab:blue", "markersize": 9,
         "eigenvalues": [complex(m.real, m.imag) for m in reference.TABLE2]},
        {"label": "paper Table 3 (residualised)", "marker": "+", "color": "tab:red", "markersize": 11,
         "eigenvalues": [complex(m.real, m.imag) for m in reference.TABLE3],
         "names": [m.name for m in reference.TABLE3]},
    ]
    return modes_figure(rows)


def _parameters_markdown(params: Params) -> str:
    lines = ["# Parameters used", "", "| name | value | unit | status | source |", "|---|---|---|---|---|"]
    for name in params:
        info = params.info(name)
        src = info.source.replace("|", "/")
        plaus = f" (plausible {info.plausible[0]:g}-{info.plausible[1]:g})" if info.plausible else ""
        lines.append(f"| {name} | {params[name]:.6g} | {info.unit} | {info.status}{plaus} | {src} |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------------------
# The report

def _progress(total: int, disable: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc="rpcsym report", unit="step", file=sys.stderr, disable=disable,
                dynamic_ncols=True)


def _nominal_loop_lines(results) -> list[str]:
    """Key figures of the nominal pilot-1 loop, beside the simulator experiment (MODEL.md section 4)."""
    nom = next((r.nominal for r in results if r.nominal.case.g1c is None and r.nominal.case.pilot == 1
                and not r.nominal.case.set and not r.nominal.case.scale and not r.nominal.case.shift), None)
    if nom is None:
        return ["(no study with the nominal case was run)", ""]
    lines = [f"- lowest point of the stability boundary over 0-{nom.delays_s[-1]:.1f} s: G_Y = {nom.min_gain:.3g} "
             f"at tau_Y = {1e3 * nom.min_delay_s:.0f} ms, {nom.min_freq_hz:.2f} Hz"]
    if nom.global_min is not None:
        g, t, f = nom.global_min
        lines.append(f"- lowest point of the whole map (any delay): G_Y = {g:.3g} at {1e3 * t:.0f} ms, {f:.2f} Hz")
    if nom.stability_map is not None:
        c = nom.stability_map.critical_gain(0.14)
        lines.append(f"- at the simulator's delay (100 ms added + about 40 ms latency = 140 ms): "
                     f"G_crit = {float(c.gain):.3g} at {float(c.freq_hz):.2f} Hz; the simulator showed an incipient "
                     f"PAO at 2.5 x nominal gain, lag regressive mode at 2.28 Hz")
    if not nom.open_loop_stable:
        lines.append("- **the nominal open loop H_nom has a right half-plane pole**: the curves still mark where a "
                     "closed-loop root crosses the imaginary axis, but the region below the boundary is not stable")
    return lines + [""]


def write_report(out: str | Path = "report", params: Params | None = None, options: ReportOptions | None = None,
                 progress: bool = True) -> Path:
    """Write the complete analysis to a folder and return the path of its ``index.md``.

    Parameters
    ----------
    out : path
        Output folder (created if needed).
    params : Params, optional
        The nominal parameter set (default the nominal BO105).
    options : ReportOptions, optional
        Grid resolution and the studies to run (default: full resolution, every study).
    progress : bool
        Show a tqdm progress bar on stderr.

    Raises
    ------
    ValueError
        Unwritable output folder or an unknown study name.
    """
    from . import studies as st
    from .figures import save as _save
    from .figures import summary_figure, trim_figure
    from .trim import trim, trim_sweep

    def save(fig, path, dpi):
        if options.pdf:
            fig.savefig(Path(path).with_suffix(".pdf"))
        _save(fig, path, dpi=dpi)

    t_start = time.perf_counter()
    options = options or ReportOptions()
    params = bo105() if params is None else params
    names = options.studies or st.study_names()
    study_list = [st.get_study(n) for n in names]  # validates the names before any work
    out = check_output_folder(out)

    index: list[str] = ["# rpcsym report: BO105 roll/lateral rotorcraft-pilot coupling", "",
                        "Hover, sea level standard, pilot 1 unless stated. Model: 6-DOF air resonance "
                        "(cyclic flap, cyclic lag, airframe roll and pitch), blade pitch statically residualised "
                        "(Table 3 model) for all studies. Gains G_Y are multiples of the nominal loop (gearing "
                        "G_1C); delays tau_Y in s; the loop is unstable above the stability boundary.", ""]
    summary_lines: list[str] = ["# Sensitivity summary", "",
                                "Per study, the minimum of the stability boundary (critical gain G_Y and its "
                                "delay tau_Y) and how it moves against the study's nominal case: a larger "
                                "minimum gain means more stable.", ""]
    total = 3 + len(study_list) + 1
    all_results = []
    with _progress(total, not progress) as bar:
        # modes
        bar.set_postfix_str("modes")
        cmp = modes_comparison(params)
        (out / "modes.md").write_text(modes_markdown(cmp), encoding="utf-8")
        (out / "modes.json").write_text(json.dumps(_modes_json(cmp), indent=1) + "\n", encoding="utf-8")
        save(_modes_figure(cmp), out / "modes.png", dpi=options.dpi)
        (out / "parameters.md").write_text(_parameters_markdown(params), encoding="utf-8")
        bar.update()

        # trim
        bar.set_postfix_str("trim")
        sweep = trim_sweep(params)
        nominal_trim = trim(params)
        save(trim_figure(sweep, nominal_trim), out / "trim.png", dpi=options.dpi)
        with (out / "trim.csv").open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["ct_sigma", "ct", "inflow", "theta0_deg", "beta0_deg", "profile_drag"])
            for i in range(len(sweep["ct_sigma"])):
                w.writerow([f"{sweep['ct_sigma'][i]:.6g}", f"{sweep['ct'][i]:.8g}", f"{sweep['inflow'][i]:.8g}",
                            f"{math.degrees(sweep['theta0'][i]):.8g}", f"{math.degrees(sweep['beta0'][i]):.8g}",
                            f"{sweep['profile_drag'][i]:.8g}"])
        bar.update()

        index += ["## Vehicle", "",
                  "- [Modes beside Tables 2 and 3](modes.md) ([data](modes.json)), "
                  "![eigenvalues](modes.png)",
                  f"- [Hover trim](trim.png) ([data](trim.csv)): at C_T/sigma = {nominal_trim.ct_sigma:g}, "
                  f"theta_0.75 = {nominal_trim.theta0_deg:.2f} deg, beta0 = {nominal_trim.beta0_deg:.2f} deg, "
                  f"lambda = {nominal_trim.inflow:.4f}",
                  "- [Parameters used](parameters.md)", ""]
        bar.update()

        # studies
        index += ["## Studies (MODEL.md section 8)", "",
                  "| study | figure | data | nominal min G_Y | at tau_Y (ms) |", "|---|---|---|---|---|"]
        for study in study_list:
            bar.set_postfix_str(study.name)
            res = st.run_study(study, base=params, n=options.n_freq, delays_s=options.delays_s)
            fig_name = f"study_{study.name}.png"
            save(res.plot(), out / fig_name, dpi=options.dpi)
            res.to_json(out / f"{study.name}.json")
            csvs = res.write_csv(out)
            nom = res.nominal
            csv_links = ", ".join(f"[{p.name.split('_')[-1][:-4]}]({p.name})" for p in csvs)
            title = study.title.replace("|", "\\|")
            index.append(f"| {study.section} {title} | [{fig_name}]({fig_name}) | "
                         f"[json]({study.name}.json), {csv_links} | {nom.min_gain:.3g} | "
                         f"{1e3 * nom.min_delay_s:.0f} |")
            summary_lines += ["## " + res.summary_table(), ""]
            all_results.append(res)
            bar.update()

        index += ["", "### The nominal loop (pilot 1, Eq. 6)", ""] + _nominal_loop_lines(all_results)

        bar.set_postfix_str("summary")
        save(summary_figure(all_results), out / "summary.png", dpi=options.dpi)
        summary_lines[4:4] = ["![overview](summary.png)", ""]
        (out / "summary.md").write_text("\n".join(summary_lines) + "\n", encoding="utf-8")
        index += ["", "[Sensitivity summary (all studies)](summary.md): ![overview](summary.png)", ""]
        index += ["## Figures", ""] + [f"### {s.section} {s.title}\n\n![{s.name}](study_{s.name}.png)\n"
                                       for s in study_list]
        elapsed = time.perf_counter() - t_start
        index += ["", f"Generated by rpcsym in {elapsed:.0f} s "
                      f"({options.n_freq} frequency points per map, {options.n_delays} delays)."]
        (out / "index.md").write_text("\n".join(index) + "\n", encoding="utf-8")
        bar.update()
    return out / "index.md"
