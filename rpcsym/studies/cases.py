"""The sensitivity studies of docs/model.md sec. 15, as data, and their runner.

Each study perturbs the nominal vehicle (pilot 1, hover, sea level standard) and, per case, draws the
gain/time-delay stability map of the pilot loop and the Bode plot of ``H_nom``. A :class:`Study` is a name,
a title and a list of :class:`Case`; a case is a label, parameter changes (absolute ``set``, relative
``scale`` or additive ``shift`` of the base value), the pilot, optional loop gearings (``cxy, g1c, g1s``),
and whether the hover trim is recomputed from ``ct_sigma`` (:func:`rpcsym.model.hover_trim.apply_trim`).

The first case of every study is its nominal case (drawn thick black); it is the base parameter set as
given (the nominal BO105 by default), which carries its own hover trim at ``ct_sigma = 0.065``.

Choices made here (the paper's text leaves them open):

* ``pilots`` (15.1): pilots 1, 2, 3 of Table 1; pilot 1 is nominal.
* ``inertia`` (15.2): ``ixx`` and ``iyy`` each x0.9 and x1.1, one at a time.
* ``lock`` (15.3): ``lock_number`` x0.9 and x1.1 (blade inertia constant, i.e. a density change), and the
  densities of "ISA -40 C" and 15000 ft ISA through :mod:`rpcsym.atmosphere`. "ISA -40 C" is read as sea
  level with temperature ISA - 40 K (density ratio 1.161), 15000 ft as ISA (ratio 0.629). Only the Lock
  number changes: ``ct_sigma`` and the trim are frozen, as in the paper's Lock-number study.
* ``omega`` (15.4): ``omega`` x0.9 and x1.1; the non-dimensional frequencies ``nu_*`` (per rev), the
  Lock number and ``ct_sigma`` are held, so the whole rotor spectrum scales with Omega.
* ``nu_beta`` (15.5): x0.97 and x1.03.
* ``nu_zeta`` (15.6): x0.95, x1.05 and the stiff in-plane value 1.005/rev.
* ``nu_theta`` (15.7): x0.8 and x1.2 of nominal ("80 % and above nominal").
* ``coning_collective`` (15.8): ``beta0`` and ``theta0`` each +/-0.5 deg, one at a time, every other
  parameter frozen (no re-trim).
* ``ct_sigma`` (15.9): C_T/sigma = 0.060 and 0.070, each with a consistent hover trim (``beta0``, ``theta0``,
  ``inflow`` and ``profile_drag`` from :func:`rpcsym.model.hover_trim.apply_trim`).
* ``lag_damper`` (15.10): ``lag_damping`` = 1.35e-2 and 2.70e-2.
* ``couplings`` (15.11): ``k_pbeta`` = -0.2, +0.2 and tan(26 deg) = 0.4877 (delta_3 = 26 deg); ``k_pzeta`` =
  -0.2 and +0.2. The magnitude 0.2 is our choice (the paper gives the signs only).
* ``cross_coupling`` (15.12, Eq. 10): |G_1C| = |G_1S| = 0.09 deg/%, ``g1c = -0.09`` (right stick: right
  roll) and ``g1s = +0.09`` (stick pull, delta_X > 0: theta_1s > 0, which pitches the nose up in our
  convention, docs/model.md sec. 2), so that C_XY > 0 is the paper's "right stick with a pull"; ``cxy`` in
  {0, +0.3, -0.3}; the case ``cxy = 0`` is this study's nominal. The paper's G_1S/G_1C = 1 is a ratio of
  magnitudes in its own sign convention; in ours the ratio is -1 (tested: a pull pitches the nose up).
  Reading "cxy +/-30 %" as C_XY = +/-0.3 is ours. With the larger gearing, the gains G_Y of this study are
  relative to G_1C = -0.09 deg/%, not to the -0.05 deg/% of the other studies.

The runner :func:`run_study` returns a :class:`StudyResult` holding, per case, the stability map (branch
curves), the critical gain over delays 0-0.6 s, the minimum critical gain (gain, delay, frequency) and the
Bode data of ``H_nom``; ``.plot()`` draws the two-panel figure, ``.to_json()`` / ``.write_csv()`` export the
curves and ``.summary()`` says how the minimum critical gain and its delay move against the nominal case.
"""
from __future__ import annotations

import csv
import math
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from rpcsym.core.jsonio import dumps
from rpcsym.core.outputs import open_atomic, write_text_atomic
from rpcsym.parameters import atmosphere
from rpcsym.parameters.values import Params, bo105

__all__ = ["Case", "Study", "STUDIES", "study_names", "get_study", "CaseResult", "StudyResult", "run_study",
           "run_case", "study_grid",
           "DELAYS_S", "DEFAULT_F_MIN_HZ", "DEFAULT_F_MAX_HZ", "DEFAULT_N_FREQ"]

#: Delays at which the critical gain curve is tabulated (s): 0-0.6 s in 1 ms steps (the dips of a sharp resonance are a few ms wide).
DELAYS_S: np.ndarray = np.linspace(0.0, 0.6, 601)
DEFAULT_F_MIN_HZ = 0.1
DEFAULT_F_MAX_HZ = 20.0
#: Frequency points of the stability map and the Bode plot in the report.
DEFAULT_N_FREQ = 2000


@dataclass(frozen=True)
class Case:
    """One case of a study.

    Parameters
    ----------
    label : str
        Legend text.
    set : mapping, optional
        Parameters set to absolute values.
    scale : mapping, optional
        Parameters multiplied by a factor (of the base value).
    shift : mapping, optional
        Parameters shifted by an amount (base value + shift, in the parameter's unit).
    pilot : int
        Pilot number of Table 1 (1, 2 or 3).
    cxy, g1c, g1s : float, optional
        Loop cross-coupling and gearings (deg/%); ``None`` takes the value of the parameter set.
    retrim : bool
        Recompute ``beta0, theta0, inflow, profile_drag`` from ``ct_sigma`` after the changes.
    """

    label: str
    set: Mapping[str, float] = field(default_factory=dict)
    scale: Mapping[str, float] = field(default_factory=dict)
    shift: Mapping[str, float] = field(default_factory=dict)
    pilot: int = 1
    cxy: float | None = None
    g1c: float | None = None
    g1s: float | None = None
    retrim: bool = False

    def params(self, base: Params) -> Params:
        """The parameter set of this case, built from ``base``."""
        changes: dict[str, float] = dict(self.set)
        for name, factor in self.scale.items():
            changes[name] = base[name] * factor
        for name, delta in self.shift.items():
            changes[name] = base[name] + delta
        p = base.replace(**changes) if changes else base
        if self.retrim:
            from rpcsym.model.hover_trim import apply_trim

            p = apply_trim(p)
        return p

    def loop_settings(self, p: Params) -> dict[str, float]:
        """``cxy, g1c, g1s`` for the loop (case values, else those of ``p``)."""
        return {"cxy": p.cxy if self.cxy is None else self.cxy,
                "g1c": p.g1c if self.g1c is None else self.g1c,
                "g1s": p.g1s if self.g1s is None else self.g1s}

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description."""
        return {"label": self.label, "set": dict(self.set), "scale": dict(self.scale), "shift": dict(self.shift),
                "pilot": self.pilot, "cxy": self.cxy, "g1c": self.g1c, "g1s": self.g1s, "retrim": self.retrim}


@dataclass(frozen=True)
class Study:
    """A named study: its first case is the nominal one."""

    name: str
    title: str
    section: str
    cases: tuple[Case, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "title": self.title, "section": self.section,
                "cases": [c.to_dict() for c in self.cases]}


_DEG = math.pi / 180.0
_NOM = Case("nominal")


def _density_cases() -> tuple[Case, ...]:
    out = []
    for label, (h, dt) in atmosphere.DENSITY_CASES.items():
        r = atmosphere.density_ratio(h, dt)
        out.append(Case(f"{label}, rho/rho0 {r:.3f}", scale={"lock_number": r}))
    return tuple(out)


#: Every study of docs/model.md sec. 15, in its order.
STUDIES: tuple[Study, ...] = (
    Study("pilots", "The three pilots (Table 1)", "15.1",
          (Case("pilot 1 (nominal)"), Case("pilot 2", pilot=2), Case("pilot 3", pilot=3))),
    Study("inertia", "Airframe roll and pitch inertia +/-10 %", "15.2",
          (_NOM, Case("Ixx -10 %", scale={"ixx": 0.9}), Case("Ixx +10 %", scale={"ixx": 1.1}),
           Case("Iyy -10 %", scale={"iyy": 0.9}), Case("Iyy +10 %", scale={"iyy": 1.1}))),
    Study("lock", "Lock number (air density, blade inertia constant)", "15.3",
          (_NOM, Case("Lock number -10 %", scale={"lock_number": 0.9}),
           Case("Lock number +10 %", scale={"lock_number": 1.1})) + _density_cases()),
    Study("omega", "Rotor speed +/-10 % (constant per-rev frequencies)", "15.4",
          (_NOM, Case("Omega -10 %", scale={"omega": 0.9}), Case("Omega +10 %", scale={"omega": 1.1}))),
    Study("nu_beta", "Rotating flap frequency +/-3 %", "15.5",
          (_NOM, Case("nu_beta -3 %", scale={"nu_beta": 0.97}), Case("nu_beta +3 %", scale={"nu_beta": 1.03}))),
    Study("nu_zeta", "Rotating lag frequency +/-5 % and stiff in-plane", "15.6",
          (_NOM, Case("nu_zeta -5 %", scale={"nu_zeta": 0.95}), Case("nu_zeta +5 %", scale={"nu_zeta": 1.05}),
           Case("nu_zeta = 1.005/rev (stiff in-plane)", set={"nu_zeta": 1.005}))),
    Study("nu_theta", "Blade pitch (torsion + control chain) frequency", "15.7",
          (_NOM, Case("nu_theta x0.8", scale={"nu_theta": 0.8}), Case("nu_theta x1.2", scale={"nu_theta": 1.2}))),
    Study("coning_collective", "Coning and collective +/-0.5 deg (frozen trim)", "15.8",
          (_NOM, Case("beta0 -0.5 deg", shift={"beta0": -0.5 * _DEG}),
           Case("beta0 +0.5 deg", shift={"beta0": 0.5 * _DEG}),
           Case("theta0 -0.5 deg", shift={"theta0": -0.5 * _DEG}),
           Case("theta0 +0.5 deg", shift={"theta0": 0.5 * _DEG}))),
    Study("ct_sigma", "Blade loading C_T/sigma with consistent hover trim", "15.9",
          (_NOM, Case("C_T/sigma = 0.060 (re-trimmed)", set={"ct_sigma": 0.060}, retrim=True),
           Case("C_T/sigma = 0.070 (re-trimmed)", set={"ct_sigma": 0.070}, retrim=True))),
    Study("lag_damper", "Added lag damper", "15.10",
          (_NOM, Case("lag damping 1.35e-2", set={"lag_damping": 1.35e-2}),
           Case("lag damping 2.70e-2", set={"lag_damping": 2.70e-2}))),
    Study("couplings", "Pitch-flap and pitch-lag kinematic couplings", "15.11",
          (_NOM, Case("K_pbeta = -0.2", set={"k_pbeta": -0.2}), Case("K_pbeta = +0.2", set={"k_pbeta": 0.2}),
           Case("K_pbeta = tan 26 deg", set={"k_pbeta": math.tan(26 * _DEG)}),
           Case("K_pzeta = -0.2", set={"k_pzeta": -0.2}), Case("K_pzeta = +0.2", set={"k_pzeta": 0.2}))),
    Study("cross_coupling", "Longitudinal/lateral stick cross-coupling (Eq. 10, |G_1C| = |G_1S| = 0.09 deg/%)",
          "15.12",
          (Case("C_XY = 0 (G_1C = -0.09, G_1S = +0.09 deg/%)", cxy=0.0, g1c=-0.09, g1s=0.09),
           Case("C_XY = +0.3 (right stick with a pull)", cxy=0.3, g1c=-0.09, g1s=0.09),
           Case("C_XY = -0.3 (right stick with a push)", cxy=-0.3, g1c=-0.09, g1s=0.09))),
)

_BY_NAME = {s.name: s for s in STUDIES}


def study_names() -> tuple[str, ...]:
    """The names of all studies, in the order of docs/model.md sec. 15."""
    return tuple(s.name for s in STUDIES)


def get_study(name: str) -> Study:
    """The study of that name.

    Raises
    ------
    ValueError
        Unknown name (the message lists the valid ones).
    """
    try:
        return _BY_NAME[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown study {name!r}; valid: {', '.join(study_names())}") from None


# --------------------------------------------------------------------------------------------------------
# Running a study

@dataclass
class CaseResult:
    """The results of one case.

    Attributes
    ----------
    case : Case
    params : Params
        The parameter set used.
    branches : list of (delay_s, gain, freq_hz) arrays
        Branch curves ``(tau_hat_k(w), G_hat(w), f)`` of the stability map (each a tuple of equal-length arrays;
        delays outside ``[0, max delay]`` are ``nan``).
    delays_s, critical_gain : ndarray
        The critical gain ``G_crit(tau)`` over :data:`DELAYS_S` (``inf`` where no branch crosses).
    critical_freq_hz : ndarray
        Frequency of the marginal oscillation at each delay (Hz).
    open_loop_stable : bool
        Whether ``H_nom`` has no right half-plane pole. If it has, the map still marks where a closed-loop
        root crosses the imaginary axis, but "below the boundary" is no longer "stable".
    window_min_gain, window_min_delay_s, window_min_freq_hz : float
        The lowest point of the stability boundary ``G_crit(tau)`` over the delay window (default 0-0.6 s),
        refined between the tabulated delays.
    global_min : (gain, delay_s, freq_hz)
        The lowest point of the whole map at any delay (``StabilityMap.min_gain``; ``gain <= window_min_gain``).
    f_hz, h_nom : ndarray
        Bode data: frequency (Hz) and the complex ``H_nom(j 2 pi f)`` (rad/rad).
    """

    case: Case
    params: Params
    branches: list
    delays_s: np.ndarray
    critical_gain: np.ndarray
    window_min_gain: float
    window_min_delay_s: float
    window_min_freq_hz: float
    f_hz: np.ndarray
    h_nom: np.ndarray
    critical_freq_hz: np.ndarray | None = None
    open_loop_stable: bool = True
    global_min: tuple[float, float, float] | None = None
    stability_map: Any = None

    @property
    def label(self) -> str:
        return self.case.label

    @property
    def magnitude_db(self) -> np.ndarray:
        return 20.0 * np.log10(np.abs(self.h_nom))

    @property
    def phase_deg(self) -> np.ndarray:
        return np.degrees(np.unwrap(np.angle(self.h_nom)))

    def to_dict(self, curves: bool = True) -> dict[str, Any]:
        d: dict[str, Any] = {"label": self.label, "case": self.case.to_dict(),
                             "open_loop_stable": self.open_loop_stable,
                             "window_min_gain": _num(self.window_min_gain), "window_min_delay_s": _num(self.window_min_delay_s),
                             "window_min_freq_hz": _num(self.window_min_freq_hz),
                             "global_min": ({"gain": _num(self.global_min[0]), "delay_s": _num(self.global_min[1]),
                                             "freq_hz": _num(self.global_min[2])} if self.global_min else None)}
        if curves:
            d["critical_gain"] = {"delay_s": _list(self.delays_s), "gain": _list(self.critical_gain)}
            d["critical_gain"]["freq_hz"] = (_list(self.critical_freq_hz)
                                             if self.critical_freq_hz is not None else None)
            d["branches"] = []
            for tau, g, f in self.branches:
                ok = np.isfinite(tau)
                d["branches"].append({"delay_s": _list(tau[ok]), "gain": _list(g[ok]), "freq_hz": _list(f[ok])})
            d["bode"] = {"f_hz": _list(self.f_hz, 10), "magnitude_db": _list(self.magnitude_db),
                         "phase_deg": _list(self.phase_deg)}
        return d


def _list(a, digits: int = 8) -> list:
    """An array as a JSON list, rounded to ``digits`` significant digits, non-finite values as ``None``."""
    return [float(f"{v:.{digits}g}") if math.isfinite(v) else None for v in np.asarray(a, float).tolist()]


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


@dataclass
class StudyResult:
    """The results of one study: one :class:`CaseResult` per case, the first is the nominal case."""

    study: Study
    results: list[CaseResult]

    @property
    def name(self) -> str:
        return self.study.name

    @property
    def nominal(self) -> CaseResult:
        return self.results[0]

    def summary(self) -> list[dict[str, Any]]:
        """Per case: the minimum critical gain and its delay, and their change against the nominal case.

        Keys ``label, window_min_gain, window_min_delay_s, window_min_freq_hz, gain_ratio`` (min gain / nominal min gain),
        ``delay_change_s`` (delay minus the nominal delay) and ``trend`` (``"more stable"``, ``"less stable"``
        or ``"same"`` for a ratio within 0.5 % of one).
        """
        nom = self.nominal
        rows = []
        for r in self.results:
            ratio = r.window_min_gain / nom.window_min_gain if nom.window_min_gain > 0 else math.nan
            if not math.isfinite(ratio):
                trend = "n/a"
            elif abs(ratio - 1.0) <= 5e-3:
                trend = "same"
            else:
                trend = "more stable" if ratio > 1 else "less stable"
            rows.append({"label": r.label, "window_min_gain": r.window_min_gain, "window_min_delay_s": r.window_min_delay_s,
                         "window_min_freq_hz": r.window_min_freq_hz, "gain_ratio": ratio,
                         "delay_change_s": r.window_min_delay_s - nom.window_min_delay_s, "trend": trend})
        return rows

    def summary_table(self, style: str = "markdown") -> str:
        """The summary as a table under the study's title (``style`` of :func:`rpcsym.core.tables.format_table`:
        ``markdown`` for the report, ``plain`` for the terminal)."""
        from rpcsym.core.tables import format_table

        rows = [(row["label"], f"{row['window_min_gain']:.4g}", f"{1e3 * row['window_min_delay_s']:.0f}",
                 f"{row['window_min_freq_hz']:.3f}", f"{row['gain_ratio']:.3f}", f"{1e3 * row['delay_change_s']:+.0f}",
                 row["trend"]) for row in self.summary()]
        table = format_table(("case", "min G_Y (-)", "at tau_Y (ms)", "f (Hz)", "G/G_nom (-)", "d tau (ms)", "trend"),
                             rows, style=style)
        return f"{self.study.section} {self.study.title}\n\n{table}"

    def to_dict(self, curves: bool = True) -> dict[str, Any]:
        return {"study": self.study.to_dict(), "summary": [{k: (_num(v) if isinstance(v, float) else v)
                                                             for k, v in row.items()} for row in self.summary()],
                "cases": [r.to_dict(curves) for r in self.results]}

    def to_json(self, path: str | Path | None = None, curves: bool = True) -> str:
        """JSON text of the study (and written to ``path`` if given); compact when it holds the curves."""
        text = dumps(self.to_dict(curves), indent=1, compact=curves)
        if path is not None:
            write_text_atomic(path, text + "\n")
        return text

    def write_csv(self, folder: str | Path) -> list[Path]:
        """Write ``<name>_critical_gain.csv``, ``<name>_bode.csv`` and ``<name>_branches.csv`` to ``folder``."""
        folder = Path(folder)
        paths = []
        p = folder / f"{self.name}_critical_gain.csv"
        with open_atomic(p) as fh:
            w = csv.writer(fh)
            w.writerow(["delay_s"] + [r.label + " G_crit" for r in self.results])
            for i, tau in enumerate(self.nominal.delays_s):
                w.writerow([f"{tau:.6g}"] + [f"{r.critical_gain[i]:.8g}" for r in self.results])
        paths.append(p)
        p = folder / f"{self.name}_bode.csv"
        with open_atomic(p) as fh:
            w = csv.writer(fh)
            w.writerow(["case", "f_hz", "magnitude_db", "phase_deg"])
            for r in self.results:
                for f, m, ph in zip(r.f_hz, r.magnitude_db, r.phase_deg):
                    w.writerow([r.label, f"{f:.10g}", f"{m:.8g}", f"{ph:.8g}"])
        paths.append(p)
        p = folder / f"{self.name}_branches.csv"
        with open_atomic(p) as fh:
            w = csv.writer(fh)
            w.writerow(["case", "branch", "delay_s", "gain", "freq_hz"])
            for r in self.results:
                for k, (tau, g, f) in enumerate(r.branches):
                    ok = np.isfinite(tau)
                    for a, b, c in zip(tau[ok], g[ok], f[ok]):
                        w.writerow([r.label, k, f"{a:.8g}", f"{b:.8g}", f"{c:.8g}"])
        paths.append(p)
        return paths

    def plot(self, fig=None, max_delay_s: float = 0.6):
        """The two-panel study figure (see :func:`rpcsym.presentation.figures.study_figure`)."""
        from rpcsym.studies.plotting import study_figure

        return study_figure(self, fig=fig, max_delay_s=max_delay_s)


def _loop_features(lp) -> tuple[np.ndarray, np.ndarray]:
    """Poles and (finite) zeros of ``H_nom`` in rad/s, from the loop's state space (Rosenbrock pencil)."""
    from rpcsym.core.grids import poles_and_zeros

    return poles_and_zeros(*lp.state_space())


def _open_loop_stable(poles: np.ndarray) -> bool:
    """No pole of the open loop in the right half-plane (the attitude integrators at 0 are allowed)."""
    scale = max(1.0, float(np.max(np.abs(poles)))) if poles.size else 1.0
    return bool(np.all(poles.real <= 1e-9 * scale))


#: Points per lightly damped pole or zero: the phase of its factor moves by about pi / _PER_FEATURE per step.
_PER_FEATURE = 48


def study_grid(lp, f_min_hz: float = DEFAULT_F_MIN_HZ, f_max_hz: float = DEFAULT_F_MAX_HZ,
               n: int = DEFAULT_N_FREQ) -> tuple[np.ndarray, np.ndarray]:
    """Frequency grid (Hz) for a loop: ``n`` log-spaced points refined around its poles and zeros.

    A pole or zero ``sigma + j w0`` turns the phase of ``H_nom`` by up to pi within a few ``|sigma|`` of
    ``w0``; a lightly damped one (the lag progressive mode has well under 1 % damping) is not resolved by a
    plain log grid. Around each feature with ``w0`` in the range, ``_PER_FEATURE`` points
    ``w0 + |sigma| tan(theta)`` with ``theta`` uniform in (-pi/2, pi/2) give equal phase steps of its factor.

    Returns
    -------
    f_hz : ndarray
        Sorted unique frequencies in ``[f_min_hz, f_max_hz]``.
    poles : ndarray
        The open-loop poles (rad/s).
    """
    from rpcsym.analysis.freqresp import frequency_grid
    from rpcsym.core.grids import cluster_points

    base = frequency_grid(f_min_hz, f_max_hz, n)
    poles, zeros = _loop_features(lp)
    theta = np.linspace(-0.5 * np.pi, 0.5 * np.pi, _PER_FEATURE + 2)[1:-1]
    # only features sharper than the base grid need refinement
    pts = cluster_points(np.concatenate([poles, zeros]), np.tan(theta), 2 * np.pi * f_min_hz, 2 * np.pi * f_max_hz,
                         width_floor=1e-9, max_rel_width=2.0 * np.log(f_max_hz / f_min_hz) / max(n - 1, 1))
    parts = [base, pts[np.isfinite(pts)] / (2 * np.pi)]
    f = np.unique(np.concatenate(parts))
    keep = np.concatenate(([True], np.diff(f) > 1e-12 * f[1:]))
    return f[keep], poles


def _window_minimum(smap, delays: np.ndarray, gcrit: np.ndarray, fcrit: np.ndarray) -> tuple[float, float, float]:
    """The lowest point of ``G_crit(tau)`` over the delay window, refined between grid delays."""
    from scipy.optimize import minimize_scalar

    finite = np.isfinite(gcrit)
    if not np.any(finite):
        return math.inf, math.nan, math.nan
    i = int(np.nanargmin(np.where(finite, gcrit, np.nan)))
    best = (float(gcrit[i]), float(delays[i]), float(fcrit[i]))
    if delays.size < 3:
        return best
    lo, hi = float(delays[max(i - 1, 0)]), float(delays[min(i + 1, delays.size - 1)])
    if hi <= lo:
        return best

    def g(t: float) -> float:
        v = float(smap.critical_gain(t).gain)
        return v if math.isfinite(v) else 1e300

    res = minimize_scalar(g, bounds=(lo, hi), method="bounded", options={"xatol": 1e-7})
    if res.success and res.fun < best[0]:
        c = smap.critical_gain(float(res.x))
        best = (float(c.gain), float(res.x), float(c.freq_hz))
    return best


def _case_key(case: Case, p: Params, f_min_hz, f_max_hz, n, delays: np.ndarray, model: str) -> tuple:
    """What a case's numbers depend on (not its label): the parameters, pilot, loop settings, grids and model."""
    return (p, case.pilot, tuple(sorted(case.loop_settings(p).items())), float(f_min_hz), float(f_max_hz), int(n),
            delays.tobytes(), str(model))


def run_case(case: Case, base: Params, f_min_hz: float = DEFAULT_F_MIN_HZ, f_max_hz: float = DEFAULT_F_MAX_HZ,
             n: int = DEFAULT_N_FREQ, delays_s: Sequence[float] | None = None,
             model: str = "residualized", cache: dict | None = None) -> CaseResult:
    """Run one case (see :func:`run_study`; ``cache`` shares results between cases with the same numbers)."""
    if cache is not None:
        p = case.params(base)
        delays = DELAYS_S if delays_s is None else np.asarray(delays_s, float)
        key = _case_key(case, p, f_min_hz, f_max_hz, n, delays, model)
        hit = cache.get(key)
        if hit is None:
            hit = cache[key] = run_case(case, base, f_min_hz, f_max_hz, n, delays_s, model)
        return hit if hit.case == case else dataclasses.replace(hit, case=case)
    from rpcsym.model.loops import loop as make_loop
    from rpcsym.model.pilot_models import pilot as make_pilot
    from rpcsym.model.rotorcraft import Rotorcraft
    from rpcsym.analysis.stability import StabilityMap

    p = case.params(base)
    vehicle = Rotorcraft(p, model=model)
    lp = make_loop(vehicle, make_pilot(case.pilot), **case.loop_settings(p))
    delays = DELAYS_S if delays_s is None else np.asarray(delays_s, float)
    tau_max = float(np.max(delays)) if delays.size and np.max(delays) > 0 else 0.6
    grid, poles = study_grid(lp, f_min_hz, f_max_hz, n)
    smap = StabilityMap(lp, grid, tau_max_s=tau_max)
    crit = smap.critical_gain(delays)
    gcrit = np.asarray(crit.gain, float)
    global_min = tuple(float(v) for v in smap.min_gain())
    gmin, tmin, fmin = _window_minimum(smap, delays, gcrit, np.asarray(crit.freq_hz, float))
    f_hz = np.asarray(smap.freq_hz, float)
    h = np.asarray(smap.response, dtype=complex)
    branches = [(np.asarray(tau, float), np.asarray(g, float), f_hz) for _k, tau, g in smap.branches]
    return CaseResult(case=case, params=p, branches=branches, delays_s=delays,
                      critical_gain=gcrit, window_min_gain=gmin, window_min_delay_s=tmin,
                      window_min_freq_hz=fmin, f_hz=f_hz, h_nom=h, critical_freq_hz=np.asarray(crit.freq_hz, float),
                      open_loop_stable=_open_loop_stable(poles), global_min=global_min, stability_map=smap)


def run_study(name: str | Study, base: Params | None = None, f_min_hz: float = DEFAULT_F_MIN_HZ,
              f_max_hz: float = DEFAULT_F_MAX_HZ, n: int = DEFAULT_N_FREQ,
              delays_s: Sequence[float] | None = None, model: str = "residualized",
              cache: dict | None = None) -> StudyResult:
    """Run every case of a study.

    Parameters
    ----------
    name : str or Study
        A name of :func:`study_names` or a :class:`Study`.
    base : Params, optional
        The nominal parameter set (default the nominal BO105).
    f_min_hz, f_max_hz, n : float, float, int
        Frequency grid of the stability map and of the Bode data (log-spaced, Hz).
    delays_s : sequence of float, optional
        Delays of the critical gain curve (default :data:`DELAYS_S`, 0-0.6 s).
    model : str
        A generated model (``rpcsym models``; default the statically residualized Table 3 model).
    cache : dict, optional
        Shared between calls (e.g. ``study all``, the report): a case whose parameters, pilot, loop, grids and
        model equal an earlier one's (the nominal case of most studies) reuses its result.

    Returns
    -------
    StudyResult

    Raises
    ------
    ValueError
        Unknown study name or invalid parameters of a case.
    """
    study = name if isinstance(name, Study) else get_study(name)
    if base is None:
        base = bo105()
    results = []
    for c in study.cases:
        try:
            results.append(run_case(c, base, f_min_hz, f_max_hz, n, delays_s, model, cache=cache))
        except ValueError as exc:
            raise ValueError(f"study {study.name!r}, case {c.label!r}: {exc}") from None
    return StudyResult(study, results)
