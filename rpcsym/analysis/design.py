"""Design for margin: the smallest change of chosen parameters that buys a required PAO margin (docs/design.md).

The requirement: for every chosen pilot, the critical gain at every delay of the window ``[tau_min, tau_max]``
(default ``[0, 0.6 s]``) is at least ``G_target`` (default 2). The problem

    minimise   f(x)  =  sum_i w_i ((x_i - x0_i) / (u_i - l_i))^2        (or +-(x_v - x0_v)/(u_v - l_v))
    subject to ln(G_j(x) / G_target) >= 0  for every local minimum j of G_crit(tau) on the window, every pilot
               l_i <= x_i <= u_i

is solved by SLSQP (:func:`scipy.optimize.minimize`) with analytic gradients.

Why local minima
----------------
``min_tau G_crit(tau)`` is not differentiable where the lowest point switches from one peak of ``|H_nom|`` to
another (the lag peak and the background maxima). It equals the minimum of ``G_hat(w) = 1/|H_nom(jw)|`` over
the frequencies ``W = {w : tau_hat_k(w) in [tau_min, tau_max] for some k}``, and each local minimum of
``G_hat`` on ``W`` is smooth in the parameters:

* ``peak``: an interior peak of ``|H_nom|`` (``Im L_s = 0``, ``L = ln H_nom``) inside ``W``; by the envelope
  theorem ``dG/dp = -G Re L_p``;
* ``tau_min`` / ``tau_max``: an end of ``W``, a crossing of the delay ``d`` (one of the window's ends) where
  ``G_hat`` rises into ``W``; the critical-gain formula at a fixed delay: ``dw/dp = -Im L_p / (Re L_s - d)``,
  ``dG/dp = -G (Re L_p - Im L_s dw/dp)``;
* ``edge``: an end of the map's frequency range inside ``W`` (fixed frequency, ``dG/dp = -G Re L_p``).

(A switch of the critical crossing between two branches is a local *maximum* of ``G_crit(tau)``, never a
minimum; a turning point of a branch is never a minimum of its lower sheet.) ``L_p`` comes from
:func:`rpcsym.analysis.gradients.response_derivatives` (generated matrix derivatives, exact), ``L_s`` from the
loop's ``derivative``. Every local minimum is a necessary constraint, their minimum is exact, and the set
changes continuously (a peak leaving the window becomes the window-end minimum of the same value).

SLSQP needs a fixed number of constraints: the local minima of all pilots are sorted by margin and fill a fixed
number of slots (the count at the start plus spares; unused slots hold a constant far from active). Sorting only
permutes the constraints, so the linearised feasible set is the same whichever minimum is the lowest.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from rpcsym.analysis.gradients import response_derivatives
from rpcsym.analysis.stability import DEFAULT_DELAY_RANGE_S, StabilityMap, stability_map
from rpcsym.core.limits import check_delay, check_frequency_range, check_real
from rpcsym.model.catalog import unused_parameters
from rpcsym.model.hover_trim import apply_trim
from rpcsym.model.loops import Loop, loop as make_loop
from rpcsym.model.pilot_models import PILOTS, pilot as make_pilot
from rpcsym.model.rotorcraft import Rotorcraft
from rpcsym.parameters.registry import SPEC_BY_NAME, TRIM_INPUTS, unknown_name_error, validate_value
from rpcsym.parameters.values import Params

__all__ = ["design", "DesignResult", "MarginPoint", "margin_points", "DEFAULT_TARGET", "DEFAULT_PILOTS",
           "ACTIVE_TOL"]

_TWO_PI = 2.0 * math.pi
#: Required critical gain of :func:`design` when none is given.
DEFAULT_TARGET: float = 2.0
#: Pilots of Table 1 constrained by default.
DEFAULT_PILOTS: tuple[int, ...] = (1, 2, 3)
#: A local minimum is reported as active when ``|ln(G / G_target)|`` is at most this.
ACTIVE_TOL: float = 1e-5
#: Feasible when every ``ln(G / G_target)`` is at least ``-FEAS_TOL``.
FEAS_TOL: float = 1e-7
#: Relative residual of the stationarity condition below which a feasible stop is a converged design.
KKT_TOL: float = 1e-6
#: Value of an unused constraint slot (``ln(G / G_target)``, far from active) and the spare slots.
_PAD = math.log(1e3)
_SPARE_SLOTS = 3
#: Weight of the tie-breaking change term of a one-variable objective (``min:NAME``, ``max:NAME``).
_TIE_WEIGHT = 1e-6


# ----------------------------------------------------------------------------------------------
# the local minima of G_crit(tau) on the delay window


@dataclass(frozen=True)
class MarginPoint:
    """One local minimum of ``G_crit(tau)`` on the delay window (a smooth constraint of :func:`design`).

    Attributes
    ----------
    pilot : int
        Pilot of Table 1.
    kind : str
        ``"peak"`` (a peak of ``|H_nom|``), ``"tau_min"`` / ``"tau_max"`` (an end of the delay window),
        ``"edge"`` (an end of the frequency range).
    gain, delay_s, freq_hz : float
        The point (``G_hat``, the smallest delay of the window on a branch at that frequency, Hz).
    branch : int
        Branch index ``k`` of that delay.
    d_gain : dict
        ``dG/dx`` per unit of each design variable (empty when not asked for).
    """

    pilot: int
    kind: str
    gain: float
    delay_s: float
    freq_hz: float
    branch: int
    d_gain: dict = field(default_factory=dict)

    def describe(self) -> str:
        """``pilot 1: peak of |H_nom| at 2.217 Hz, 221 ms (G = 2.135)``."""
        what = {"peak": "peak of |H_nom|", "tau_min": "window start", "tau_max": "window end",
                "edge": "edge of the frequency range"}[self.kind]
        return (f"pilot {self.pilot}: {what} at {self.freq_hz:.4g} Hz, {1e3 * self.delay_s:.0f} ms "
                f"(G = {self.gain:.4g})")


@dataclass(frozen=True, eq=False)
class _Point:
    kind: str
    w: float        # rad/s
    gain: float
    delay: float    # s
    branch: int
    L_s: complex    # d ln H / ds at j w
    H: complex
    fixed_delay: float  # the delay of a window-end point (nan otherwise)


def _phase_near(lp: Loop, smap: StabilityMap, i: int, x):
    """``H`` and the unwrapped phase at ``x`` (rad/s) continued from grid point ``i``."""
    H = lp.response(1j * np.asarray(x, dtype=float))
    return H, smap.phase[i] + np.angle(H / smap.response[i])


def _log_slope(lp: Loop, w: float) -> tuple[complex, complex]:
    s = np.array([1j * w])
    H = lp.response(s)
    return complex(H[0]), complex((lp.derivative(s) / H)[0])


def _local_minima(lp: Loop, smap: StabilityMap, tau_min: float, tau_max: float) -> list[_Point]:
    """Every local minimum of ``G_hat`` on the frequencies whose branches meet ``[tau_min, tau_max]``."""
    from scipy.optimize import brentq

    w, G, ph = smap.omega, smap.gain, smap.phase
    N = w.size
    lift = -np.floor((ph - math.pi - tau_min * w) / _TWO_PI)   # branch of the smallest delay >= tau_min
    t_lo = (ph - math.pi + _TWO_PI * lift) / w
    inside = t_lo <= tau_max
    out: list[_Point] = []

    def add(kind, x, i, fixed=math.nan):
        H, phase = _phase_near(lp, smap, i, x)
        H = complex(H)
        k = -math.floor((phase - math.pi - tau_min * x) / _TWO_PI)
        tau = (phase - math.pi + _TWO_PI * k) / x
        if kind in ("tau_min", "tau_max"):
            tau = fixed
        elif tau > tau_max:
            return
        _, Ls = _log_slope(lp, x)
        out.append(_Point(kind, float(x), 1.0 / abs(H), float(tau), int(k), Ls, H, fixed))

    # interior peaks of |H_nom| (grid minima of G_hat), refined on Im L_s = 0 (d G_hat/dw = G Im L_s)
    if N >= 3:
        cand = np.flatnonzero((G[1:-1] <= G[:-2]) & (G[1:-1] <= G[2:]) & (inside[1:-1] | inside[:-2] | inside[2:])) + 1
        for i in cand:
            a, b = float(w[i - 1]), float(w[i + 1])
            fa, fb = _log_slope(lp, a)[1].imag, _log_slope(lp, b)[1].imag
            x = float(w[i])
            if fa < 0 < fb:
                x = brentq(lambda v: _log_slope(lp, v)[1].imag, a, b, xtol=1e-14 * b, rtol=1e-15)
            add("peak", x, i)
    # ends of W: a crossing of tau_max (continuous) or of tau_min (the branch of the smallest delay changes)
    for i in np.flatnonzero(inside[:-1] != inside[1:]):
        j = i if inside[i] else i + 1          # the grid point inside W
        d = tau_min if lift[i] != lift[i + 1] else tau_max
        kind = "tau_min" if d == tau_min else "tau_max"
        k = lift[j]

        def F(v, k=k, d=d):
            return float(_phase_near(lp, smap, i, v)[1]) - math.pi + _TWO_PI * k - d * v

        a, b = float(w[i]), float(w[i + 1])
        fa, fb = F(a), F(b)
        if not fa * fb < 0:
            continue
        x = brentq(F, a, b, xtol=1e-14 * b, rtol=1e-15)
        _, Ls = _log_slope(lp, x)
        into = -1.0 if j == i else 1.0        # direction of W in frequency
        if Ls.imag * into > 0:                # G_hat rises into W: a local minimum
            add(kind, x, i, d)
    # ends of the frequency range
    if N >= 2:
        if inside[0] and G[1] > G[0]:
            add("edge", float(w[0]), 0)
        if inside[-1] and G[-2] > G[-1]:
            add("edge", float(w[-1]), N - 1)
    return out


def _point_gradient(p: _Point, Lp: np.ndarray) -> np.ndarray:
    """``dG/dx`` of one local minimum from ``L_p = d ln H/dx`` at its frequency (pilot-independent)."""
    if p.kind in ("tau_min", "tau_max"):
        Fw = p.L_s.real - p.fixed_delay
        wp = -Lp.imag / Fw
        return -p.gain * (Lp.real - p.L_s.imag * wp)
    return -p.gain * Lp.real


def margin_points(system=None, pilots: int | Sequence[int] = DEFAULT_PILOTS, delay_range=DEFAULT_DELAY_RANGE_S, *,
                  parameters: Iterable[str] | None = None, model: str = "residualized", f_min_hz: float | None = None,
                  f_max_hz: float = 20.0, n: int = 2000) -> list[MarginPoint]:
    """Every local minimum of ``G_crit(tau)`` on the delay window, per pilot, with analytic derivatives.

    Parameters
    ----------
    system : Rotorcraft or Params, optional
        The vehicle (default the nominal BO105); the loop gearing comes from its parameters.
    pilots : int or sequence of int
        Pilots of Table 1.
    delay_range : float or (float, float)
        ``tau_max`` (window ``[0, tau_max]``) or ``(tau_min, tau_max)`` in s.
    parameters : iterable of str, optional
        Names to differentiate (``d_gain``); none by default.
    model, f_min_hz, f_max_hz, n
        The model (for a parameter set) and the frequency grid of the maps (:func:`rpcsym.stability_map`).

    Returns
    -------
    list of MarginPoint
        Per pilot, by increasing gain; ``min(p.gain for p in ...)`` is ``min_tau G_crit(tau)`` over the window.
    """
    vehicle = system if isinstance(system, Rotorcraft) else Rotorcraft(system, model=model)
    pil = _check_pilots(pilots)
    lo, hi = _check_window(delay_range)
    check_frequency_range(0.1 if f_min_hz is None else f_min_hz, f_max_hz, n)
    names = tuple(parameters or ())
    ev = _Evaluator(vehicle.params, vehicle.model, names, (), pil, lo, hi, f_min_hz, f_max_hz, n)
    state = ev.state(vehicle.params, vehicle)
    grads = ev.gradients(state) if names else None
    out = []
    for j, (pilot_id, p) in enumerate(state.points):
        d = dict(zip(names, map(float, grads[j]))) if names else {}
        out.append(MarginPoint(pilot_id, p.kind, p.gain, p.delay, p.w / _TWO_PI, p.branch, d))
    out.sort(key=lambda m: (m.pilot, m.gain))
    return out


# ----------------------------------------------------------------------------------------------
# the checks of a design specification


def _check_pilots(pilots) -> tuple[int, ...]:
    if isinstance(pilots, (int, np.integer)) and not isinstance(pilots, bool):
        pilots = (int(pilots),)
    try:
        out = tuple(pilots)
    except TypeError:
        raise ValueError(f"pilots: {pilots!r} is not a pilot number or a sequence of them (1-{len(PILOTS)})") from None
    if not out:
        raise ValueError("pilots: give at least one pilot (1-3)")
    for p in out:
        if isinstance(p, bool) or not isinstance(p, (int, np.integer)):
            raise ValueError(f"pilots: {p!r} is not a pilot number (1-{len(PILOTS)})")
        make_pilot(int(p))  # the range check of Table 1
    if len(set(out)) != len(out):
        raise ValueError(f"pilots: repeated pilot in {list(out)}")
    return tuple(int(p) for p in out)


def _check_window(delay_range) -> tuple[float, float]:
    if isinstance(delay_range, (int, float, np.floating, np.integer)) and not isinstance(delay_range, bool):
        lo, hi = 0.0, delay_range
    else:
        try:
            lo, hi = delay_range
        except (TypeError, ValueError):
            raise ValueError(f"delay_range: {delay_range!r} is not tau_max or (tau_min, tau_max) in s") from None
    lo, hi = check_delay("tau_min", lo), check_delay("tau_max", hi)
    if not hi > lo:
        raise ValueError(f"delay_range: tau_max = {hi:g} s must be above tau_min = {lo:g} s")
    return lo, hi


def _check_variables(variables, model: str, nominal: Params) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    if isinstance(variables, Mapping):
        items = list(variables.items())
    else:
        try:
            items = list(variables)
        except TypeError:
            raise ValueError("variables: give {name: (lower, upper)} (see rpcsym params for the names)") from None
    if not items:
        raise ValueError("variables: give at least one design variable with bounds, e.g. {'lag_damping': (0, 0.05)}")
    names, lo, hi = [], [], []
    for item in items:
        try:
            name, bounds = item
            a, b = bounds
        except (TypeError, ValueError):
            raise ValueError(f"variables: {item!r} is not (name, (lower, upper))") from None
        if not isinstance(name, str):
            raise ValueError(f"variables: {name!r} is not a parameter name")
        if name not in SPEC_BY_NAME:
            raise ValueError(f"variables: {unknown_name_error(name)}")
        if name == "n_blades":
            raise ValueError("variables: 'n_blades' is an integer and cannot be a design variable")
        if name in names:
            raise ValueError(f"variables: {name!r} given twice")
        if unused_parameters([name], model, always_used=TRIM_INPUTS):
            raise ValueError(f"variables: model {model!r} does not use the parameter {name!r}; it has no effect")
        for which, v in (("lower", a), ("upper", b)):
            try:
                validate_value(name, v)
            except ValueError as exc:
                raise ValueError(f"variables: {which} bound of {name}: {exc}") from None
        a, b = float(a), float(b)
        if not a < b:
            raise ValueError(f"variables: bounds of {name} reversed or empty: lower {a:g} must be below upper {b:g}")
        x0 = float(nominal[name])
        if not a <= x0 <= b:
            raise ValueError(f"variables: the nominal {name} = {x0:g} is outside its bounds [{a:g}, {b:g}]; "
                             "widen the bounds or start from another parameter set")
        names.append(name)
        lo.append(a)
        hi.append(b)
    return tuple(names), np.array(lo), np.array(hi)


def _check_objective(objective: str, names: tuple[str, ...]) -> tuple[str, int]:
    if not isinstance(objective, str):
        raise ValueError(f"objective: {objective!r} is not 'change', 'min:NAME' or 'max:NAME'")
    if objective == "change":
        return "change", -1
    kind, sep, name = objective.partition(":")
    if not sep or kind not in ("min", "max"):
        raise ValueError(f"objective: {objective!r} is not 'change', 'min:NAME' or 'max:NAME'")
    if name not in names:
        raise ValueError(f"objective: {name!r} is not one of the design variables {list(names)}")
    return kind, names.index(name)


def _check_named_values(what: str, values, names: tuple[str, ...], positive: bool = False) -> dict[str, float]:
    if values is None:
        return {}
    if not isinstance(values, Mapping):
        raise ValueError(f"{what}: give {{name: value}} for design variables")
    out = {}
    for k, v in values.items():
        if k not in names:
            raise ValueError(f"{what}: {k!r} is not one of the design variables {list(names)}")
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{what}: {k} = {v!r} is not a number") from None
        if not math.isfinite(x) or (positive and not x > 0):
            raise ValueError(f"{what}: {k} = {v!r} outside the allowed range {'(0, inf)' if positive else '(-inf, inf)'}")
        out[k] = x
    return out


# ----------------------------------------------------------------------------------------------
# evaluation of a design


@dataclass(eq=False)
class _State:
    params: Params
    vehicle: Rotorcraft
    loops: dict                 # pilot -> Loop
    maps: dict                  # pilot -> StabilityMap
    points: list                # [(pilot, _Point)]
    grad: np.ndarray | None = None


class _Evaluator:
    """Builds the vehicle at a design and finds the local minima of every pilot's boundary; caches by design."""

    def __init__(self, base: Params, model: str, names, x0, pilots, tau_min, tau_max, f_min_hz, f_max_hz, n):
        self.base, self.model, self.names = base, model, tuple(names)
        self.retrim = any(nm in TRIM_INPUTS for nm in self.names)
        self.pilots = {p: make_pilot(p) for p in pilots}
        self.tau_min, self.tau_max = tau_min, tau_max
        self.grid = dict(f_min_hz=f_min_hz, f_max_hz=f_max_hz, n=n)
        self.cache: dict[bytes, _State] = {}
        self.maps_built = 0

    def params_at(self, x: np.ndarray) -> Params:
        p = self.base.replace(**{nm: float(v) for nm, v in zip(self.names, x)})
        return apply_trim(p) if self.retrim else p

    def at(self, x: np.ndarray) -> _State:
        key = np.asarray(x, dtype=float).tobytes()
        st = self.cache.get(key)
        if st is None:
            params = self.params_at(x)
            st = self.state(params, Rotorcraft(params, model=self.model))
            if len(self.cache) > 64:
                self.cache.clear()
            self.cache[key] = st
        return st

    def state(self, params: Params, vehicle: Rotorcraft) -> _State:
        loops, maps, points = {}, {}, []
        for pid, pl in self.pilots.items():
            lp = make_loop(vehicle, pl, cxy=params.cxy)
            smap = stability_map(lp, tau_max_s=max(self.tau_max, 1e-3), **self.grid)
            self.maps_built += 1
            loops[pid], maps[pid] = lp, smap
            points += [(pid, q) for q in _local_minima(lp, smap, self.tau_min, self.tau_max)]
        return _State(params, vehicle, loops, maps, points)

    def gradients(self, st: _State) -> np.ndarray:
        """``dG/dx`` (n_points, n_vars) of every local minimum."""
        if st.grad is None:
            P = len(self.names)
            if not st.points or not P:
                st.grad = np.zeros((len(st.points), P))
                return st.grad
            lp = next(iter(st.loops.values()))
            s = np.array([1j * q.w for _, q in st.points])
            dH = response_derivatives(lp, s, self.names)
            H = lp.response(s)
            Lp = np.array([dH[nm] / H for nm in self.names])   # (P, n_points): pilot-independent
            st.grad = np.array([_point_gradient(q, Lp[:, j]) for j, (_, q) in enumerate(st.points)])
        return st.grad


# ----------------------------------------------------------------------------------------------
# the result


@dataclass(eq=False)
class DesignResult:
    """The answer of :func:`design`.

    Attributes
    ----------
    variables : tuple of str
        The design variables.
    bounds : dict
        ``{name: (lower, upper)}``.
    units : dict
        Unit of each variable.
    nominal, design, start : dict
        The nominal values, the design found (or, when infeasible, the design of the best margin reachable)
        and the starting point.
    objective : str
        ``"change"``, ``"min:NAME"`` or ``"max:NAME"``; ``weights`` its weights per variable.
    objective_value : float
        The objective at :attr:`design`.
    target : float
        ``G_target``.
    pilots : tuple of int
    delay_range_s : (float, float)
        The delay window.
    feasible : bool
        Every pilot's ``G_crit >= target`` on the whole window at :attr:`design`.
    best_margin : float
        The lowest ``G_crit`` over the window and the pilots at :attr:`design` (when infeasible: the best reachable
        within the bounds).
    success : bool
        The optimiser converged (and the design is feasible).
    message : str
        One line: what was found.
    margins_before, margins_after : dict
        Per pilot: ``gain, delay_s, freq_hz, kind`` of the lowest local minimum of ``G_crit(tau)`` on the window.
    constraints : list of dict
        Every local minimum at the design: ``pilot, kind, gain, margin`` (``ln(G/G_target)``), ``delay_s,
        freq_hz, branch, active, multiplier`` (objective per unit of ``G_target``), ``d_gain`` (``dG/dx``).
    bound_multipliers : dict
        Per variable at a bound: ``d objective / d bound`` (the price of widening that bound), else 0.
    history : list of dict
        Per iteration: ``iteration, objective, max_violation``, the variables and ``min_gain_pilot<N>``.
    iterations, evaluations : int
        Optimiser iterations and design evaluations (each: one stability map per pilot).
    """

    variables: tuple
    bounds: dict
    units: dict
    nominal: dict
    design: dict
    start: dict
    objective: str
    weights: dict
    objective_value: float
    target: float
    pilots: tuple
    delay_range_s: tuple
    feasible: bool
    best_margin: float
    success: bool
    message: str
    margins_before: dict
    margins_after: dict
    constraints: list
    bound_multipliers: dict
    history: list
    iterations: int
    evaluations: int
    maps_before: dict = field(default_factory=dict, repr=False)
    maps_after: dict = field(default_factory=dict, repr=False)

    @property
    def active(self) -> list[dict]:
        """The active constraints at the design (``|ln(G/G_target)| <= ACTIVE_TOL``)."""
        return [c for c in self.constraints if c["active"]]

    @property
    def change(self) -> dict:
        """``design - nominal`` per variable."""
        return {n: self.design[n] - self.nominal[n] for n in self.variables}

    def describe_active(self) -> list[str]:
        """One line per active constraint."""
        out = []
        for c in self.active:
            p = MarginPoint(c["pilot"], c["kind"], c["gain"], c["delay_s"], c["freq_hz"], c["branch"])
            out.append(p.describe() + f", multiplier {c['multiplier']:.4g} per unit of G_target")
        return out

    def __repr__(self) -> str:
        d = ", ".join(f"{n}={self.design[n]:.6g}" for n in self.variables)
        return (f"DesignResult({d}; feasible={self.feasible}, best_margin={self.best_margin:.6g}, "
                f"target={self.target:g}, {self.iterations} iterations)")

    def to_dict(self) -> dict[str, Any]:
        """Plain types for JSON (every attribute but the maps; delays in s, frequencies in Hz)."""
        from rpcsym.core.export import plain

        keys = ("variables", "bounds", "units", "nominal", "design", "start", "objective", "weights",
                "objective_value", "target", "pilots", "feasible", "best_margin", "success", "message",
                "margins_before", "margins_after", "constraints", "bound_multipliers", "history", "iterations",
                "evaluations")
        d = {k: getattr(self, k) for k in keys}
        d["delay_range_s"] = list(self.delay_range_s)
        d["change"] = self.change
        d["active"] = [i for i, c in enumerate(self.constraints) if c["active"]]
        return plain(d)

    def to_json(self, path) -> None:
        """Write :meth:`to_dict` as JSON."""
        from rpcsym.core.export import write_json

        write_json(self.to_dict(), path)

    def history_table(self) -> dict[str, np.ndarray]:
        """The iteration history as columns (``iteration, objective, max_violation``, the variables,
        ``min_gain_pilot<N>``)."""
        keys = ["iteration", "objective", "max_violation", *self.variables,
                *(f"min_gain_pilot{p}" for p in self.pilots)]
        return {k: np.array([h[k] for h in self.history], dtype=float) for k in keys}

    def to_csv(self, path) -> None:
        """Write :meth:`history_table` as CSV (one row per iteration)."""
        from rpcsym.core.export import write_csv

        write_csv(path, self.history_table())

    def plot(self, fig=None):
        """The stability maps before (grey) and after (colour) per pilot, with the target and the active minima,
        and the path of the design (variables as a fraction of their range, lowest margin per pilot).

        Returns
        -------
        Figure
        """
        from rpcsym.analysis.design_plot import design_figure

        return design_figure(self, fig=fig)


# ----------------------------------------------------------------------------------------------
# the optimiser


def _lowest(points, pilots) -> dict:
    out = {}
    for p in pilots:
        mine = [q for pid, q in points if pid == p]
        if not mine:
            out[p] = {"gain": math.inf, "delay_s": math.nan, "freq_hz": math.nan, "kind": "none"}
            continue
        q = min(mine, key=lambda q: q.gain)
        out[p] = {"gain": q.gain, "delay_s": q.delay, "freq_hz": q.w / _TWO_PI, "kind": q.kind}
    return out


def _progress_writer(progress) -> Callable[[str], None] | None:
    if progress is True:
        return lambda line: (sys.stderr.write(line + "\n"), sys.stderr.flush())
    if callable(progress):
        return progress
    return None


def design(system=None, variables: Mapping[str, tuple[float, float]] | None = None, *,
           target: float = DEFAULT_TARGET, pilots: int | Sequence[int] = DEFAULT_PILOTS,
           delay_range=DEFAULT_DELAY_RANGE_S, objective: str = "change", weights: Mapping[str, float] | None = None,
           start: Mapping[str, float] | None = None, model: str = "residualized", f_min_hz: float | None = None,
           f_max_hz: float = 20.0, n: int = 2000, max_iter: int = 60, progress: bool | Callable = False
           ) -> DesignResult:
    """The smallest change of the design variables that gives ``G_crit >= target`` over the delay window.

    Parameters
    ----------
    system : Rotorcraft or Params, optional
        The nominal design (default the nominal BO105); any generated model (``model`` for a parameter set).
    variables : mapping
        ``{name: (lower, upper)}``: the design variables (any parameters of ``rpcsym params`` but ``n_blades``,
        used by the model) and their bounds (inside the registry's range, lower below upper, the nominal value
        inside). Default ``{"lag_damping": (0, 0.05)}``. Trim inputs (``ct_sigma`` ...) re-trim the hover at
        every design.
    target : float
        ``G_target`` (> 0).
    pilots : int or sequence of int
        Pilots of Table 1 (default all three); the constraint holds for each.
    delay_range : float or (float, float)
        ``tau_max`` of the window ``[0, tau_max]`` or ``(tau_min, tau_max)`` (s; default 0.6).
    objective : str
        ``"change"`` (default): minimise ``sum_i w_i ((x_i - x0_i)/(u_i - l_i))^2``, the weighted change from
        nominal with each change as a fraction of its bound range; ``"min:NAME"`` / ``"max:NAME"``: minimise /
        maximise one variable (a change term of weight 1e-6 breaks ties among the others).
    weights : mapping, optional
        ``{name: w_i > 0}`` of the ``"change"`` objective (default 1).
    start : mapping, optional
        Starting values of some variables (default the nominal values), inside the bounds.
    model, f_min_hz, f_max_hz, n
        The model (for a parameter set) and the frequency grid of every map (:func:`rpcsym.stability_map`).
    max_iter : int
        SLSQP iterations at most.
    progress : bool or callable
        One line per iteration on stderr (``True``) or passed to the callable.

    Returns
    -------
    DesignResult
        When the target cannot be met within the bounds: ``feasible=False``, the design of the best margin
        reachable (``best_margin``) and a one-line ``message``.

    Raises
    ------
    ValueError
        A bad specification: unknown or unused parameter, bounds reversed or outside the parameter's range,
        nominal or start outside the bounds, bad target, pilot, delay window, objective or weights.

    Examples
    --------
    >>> import rpcsym
    >>> r = rpcsym.design(variables={"lag_damping": (0.0, 0.05)}, pilots=[1], target=2.0)  # doctest: +SKIP
    >>> r.design["lag_damping"], r.active  # doctest: +SKIP
    """
    from scipy.optimize import minimize

    if system is None or isinstance(system, Params):
        vehicle = Rotorcraft(system, model=model)
    elif isinstance(system, Rotorcraft):
        vehicle = system
    else:
        raise ValueError(f"system: expected an rpcsym.Rotorcraft or Params, got {type(system).__name__}")
    base = vehicle.params
    names, lo, hi = _check_variables({"lag_damping": (0.0, 0.05)} if variables is None else variables,
                                     vehicle.model, base)
    target = check_real("target", target, 0.0, 1e6, "-", lower_open=True)
    pil = _check_pilots(pilots)
    tau_min, tau_max = _check_window(delay_range)
    kind, iobj = _check_objective(objective, names)
    w_in = _check_named_values("weights", weights, names, positive=True)
    st_in = _check_named_values("start", start, names)
    check_frequency_range(0.1 if f_min_hz is None else f_min_hz, f_max_hz, n)
    max_iter = int(check_real("max_iter", max_iter, 1, 10000))
    for nm, v in st_in.items():
        i = names.index(nm)
        if not lo[i] <= v <= hi[i]:
            raise ValueError(f"start: {nm} = {v:g} is outside its bounds [{lo[i]:g}, {hi[i]:g}]")
    say = _progress_writer(progress)

    x0 = np.array([float(base[nm]) for nm in names])
    r = hi - lo
    wts = np.array([w_in.get(nm, 1.0) for nm in names])
    ev = _Evaluator(base, vehicle.model, names, x0, pil, tau_min, tau_max, f_min_hz, f_max_hz, n)
    xs = np.array([st_in.get(nm, x0[i]) for i, nm in enumerate(names)])
    z_lo, z_hi = (lo - x0) / r, (hi - x0) / r

    def x_of(z):
        return np.clip(x0 + r * np.asarray(z, dtype=float), lo, hi)

    def f(z):
        z = np.asarray(z, dtype=float)
        if kind == "change":
            return float(np.sum(wts * z * z))
        sign = 1.0 if kind == "min" else -1.0
        return float(sign * z[iobj] + _TIE_WEIGHT * np.sum(z * z))

    def f_grad(z):
        z = np.asarray(z, dtype=float)
        if kind == "change":
            return 2 * wts * z
        g = 2 * _TIE_WEIGHT * z
        g[iobj] += 1.0 if kind == "min" else -1.0
        return g

    start_state = ev.at(x_of((xs - x0) / r))
    n_slots = len(start_state.points) + _SPARE_SLOTS

    def sorted_points(z):
        st = ev.at(x_of(z))
        order = sorted(range(len(st.points)), key=lambda j: st.points[j][1].gain)[:n_slots]
        return st, order

    def cons(z):
        st, order = sorted_points(z)
        c = np.full(n_slots, _PAD)
        c[:len(order)] = [math.log(st.points[j][1].gain / target) for j in order]
        return c

    def cons_jac(z):
        st, order = sorted_points(z)
        g = ev.gradients(st)
        J = np.zeros((n_slots, len(names)))
        for s, j in enumerate(order):
            J[s] = g[j] * r / st.points[j][1].gain
        return J

    history: list[dict] = []

    def record(z):
        st = ev.at(x_of(z))
        low = _lowest(st.points, pil)
        viol = max(0.0, -min((math.log(q.gain / target) for _, q in st.points), default=math.inf))
        x = x_of(z)
        row = {"iteration": len(history), "objective": f(z), "max_violation": viol}
        row.update({nm: float(v) for nm, v in zip(names, x)})
        row.update({f"min_gain_pilot{p}": low[p]["gain"] for p in pil})
        history.append(row)
        if say:
            say(f"design: iteration {row['iteration']:3d}  objective {row['objective']:.6g}  "
                + "  ".join(f"{nm}={v:.6g}" for nm, v in zip(names, x)) + "  G_min "
                + " ".join(f"p{p} {low[p]['gain']:.5g}" for p in pil))

    z_start = (xs - x0) / r
    record(z_start)
    bounds = list(zip(z_lo, z_hi))
    opts = {"maxiter": max_iter, "ftol": 1e-12}
    res = minimize(f, z_start, jac=f_grad, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}], options=opts, callback=record)
    z_best = np.clip(np.asarray(res.x, dtype=float), z_lo, z_hi)
    mult = np.asarray(getattr(res, "multipliers", np.zeros(n_slots)), dtype=float)
    feasible = bool(cons(z_best).min() >= -FEAS_TOL)
    success = bool(res.success) and feasible
    if not feasible:
        # the best margin reachable: maximise t subject to c_j(z) >= t within the bounds
        def g_obj(y):
            return -float(y[-1])

        def g_grad(y):
            out = np.zeros(y.size)
            out[-1] = -1.0
            return out

        def g_cons(y):
            return cons(y[:-1]) - y[-1]

        def g_jac(y):
            return np.hstack([cons_jac(y[:-1]), -np.ones((n_slots, 1))])

        y0 = np.append(z_best, cons(z_best).min())
        best = minimize(g_obj, y0, jac=g_grad, method="SLSQP", bounds=bounds + [(None, None)],
                        constraints=[{"type": "ineq", "fun": g_cons, "jac": g_jac}], options=opts)
        z_try = np.clip(best.x[:-1], z_lo, z_hi)
        if cons(z_try).min() > cons(z_best).min():
            z_best = z_try
        if cons(z_best).min() >= -FEAS_TOL:  # a feasible point exists after all: solve again from it
            res = minimize(f, z_best, jac=f_grad, method="SLSQP", bounds=bounds,
                           constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}], options=opts, callback=record)
            z_best = np.clip(np.asarray(res.x, dtype=float), z_lo, z_hi)
            mult = np.asarray(getattr(res, "multipliers", np.zeros(n_slots)), dtype=float)
            feasible = bool(cons(z_best).min() >= -FEAS_TOL)
            success = bool(res.success) and feasible
        else:
            mult = np.zeros(n_slots)
    if not history or np.any(np.array([history[-1][nm] for nm in names]) != x_of(z_best)):
        record(z_best)

    # --- the answer at the design ---------------------------------------------------------------
    st, order = sorted_points(z_best)
    grads = ev.gradients(st)
    slot_of = {j: s for s, j in enumerate(order)}
    x_best = x_of(z_best)
    constraints = []
    lam_z = np.zeros(len(names))
    for j, (pid, q) in sorted(enumerate(st.points), key=lambda t: t[1][1].gain):
        margin = math.log(q.gain / target)
        s = slot_of.get(j)
        lam = float(mult[s]) if s is not None and s < mult.size and feasible else 0.0
        active = feasible and abs(margin) <= ACTIVE_TOL
        if s is not None and feasible:
            lam_z += lam * grads[j] * r / q.gain
        constraints.append({"pilot": pid, "kind": q.kind, "gain": q.gain, "margin": margin, "delay_s": q.delay,
                            "freq_hz": q.w / _TWO_PI, "branch": q.branch, "active": bool(active),
                            # d objective / d G_target: the constraint is ln G - ln G_target >= 0
                            "multiplier": lam / target if active else 0.0,
                            "d_gain": dict(zip(names, map(float, grads[j])))})
    # bound multipliers from the stationarity condition grad f = sum lam grad c + mu; what is left is the KKT residual
    gf = f_grad(z_best)
    mu = gf - lam_z
    bound_mult, resid = {}, mu.copy()
    for i, nm in enumerate(names):
        at_lo, at_hi = z_best[i] <= z_lo[i] + 1e-12, z_best[i] >= z_hi[i] - 1e-12
        bound_mult[nm] = float(mu[i] / r[i]) if (at_lo or at_hi) and feasible else 0.0
        if (at_lo and mu[i] >= 0) or (at_hi and mu[i] <= 0):
            resid[i] = 0.0
    kkt = float(np.linalg.norm(resid) / max(np.linalg.norm(gf), 1e-300)) if np.any(gf) else 0.0
    if feasible and not success and kkt <= KKT_TOL and np.all(mult[:len(order)] >= -1e-9):
        success = True  # SLSQP stopped on rounding (e.g. "positive directional derivative") at a KKT point
    before = _lowest(ev.at(x0).points, pil)
    after = _lowest(st.points, pil)
    best_margin = min((q.gain for _, q in st.points), default=math.inf)
    obj_text = {"change": "the smallest change", "min": f"the smallest {names[iobj]}",
                "max": f"the largest {names[iobj]}"}[kind]
    design_text = ", ".join(f"{nm} = {v:.6g}" for nm, v in zip(names, x_best))
    win = f"[{1e3 * tau_min:.0f}, {1e3 * tau_max:.0f}] ms"
    if feasible:
        msg = (f"{obj_text} giving G_crit >= {target:g} on {win} for pilots {', '.join(map(str, pil))}: "
               f"{design_text} (lowest G_crit {best_margin:.6g})")
        if not success:
            msg += f"; the optimiser stopped early: {res.message} (KKT residual {kkt:.2g})"
    else:
        worst = min(st.points, key=lambda t: t[1].gain) if st.points else None
        where = (f", pilot {worst[0]} at {worst[1].w / _TWO_PI:.4g} Hz, {1e3 * worst[1].delay:.0f} ms"
                 if worst else "")
        msg = (f"the target G_crit >= {target:g} on {win} cannot be met within the bounds: the best margin "
               f"reachable is G = {best_margin:.6g}{where}, at {design_text}")
    maps_before = ev.at(x0).maps
    return DesignResult(
        variables=names, bounds={nm: (float(a), float(b)) for nm, a, b in zip(names, lo, hi)},
        units={nm: SPEC_BY_NAME[nm].unit for nm in names}, nominal=dict(zip(names, map(float, x0))),
        design=dict(zip(names, map(float, x_best))), start=dict(zip(names, map(float, xs))), objective=objective,
        weights=dict(zip(names, map(float, wts))), objective_value=f(z_best), target=float(target), pilots=pil,
        delay_range_s=(tau_min, tau_max), feasible=feasible, best_margin=float(best_margin), success=success,
        message=msg, margins_before=before, margins_after=after, constraints=constraints,
        bound_multipliers=bound_mult, history=history, iterations=int(getattr(res, "nit", 0)),
        evaluations=ev.maps_built // len(pil), maps_before=maps_before, maps_after=st.maps)
