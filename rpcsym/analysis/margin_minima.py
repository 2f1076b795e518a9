"""The local minima of ``G_crit(tau)`` on a delay window, per pilot, with analytic derivatives: the smooth
constraints of :func:`rpcsym.design` (docs/design.md).

``min_tau G_crit(tau)`` over ``[tau_min, tau_max]`` equals the minimum of ``G_hat(w) = 1/|H_nom(jw)|`` over the
frequencies ``W`` whose branches ``tau_hat_k(w)`` meet the window. Its local minima (``kind``):

* ``peak``: an interior peak of ``|H_nom|`` (``Im L_s = 0``, ``L = ln H_nom``) inside ``W``; by the envelope
  theorem ``dG/dp = -G Re L_p``;
* ``tau_min`` / ``tau_max``: an end of ``W``, a crossing of the delay ``d`` (an end of the window) where
  ``G_hat`` rises into ``W``; the critical-gain formula at a fixed delay: ``dw/dp = -Im L_p / (Re L_s - d)``,
  ``dG/dp = -G (Re L_p - Im L_s dw/dp)``;
* ``edge``: an end of the map's frequency range inside ``W`` (fixed frequency, ``dG/dp = -G Re L_p``).

A switch of the critical crossing between two branches is a local *maximum* of ``G_crit(tau)``, never a minimum;
a turning point of a branch is never a minimum of its lower sheet. ``L_p`` comes from
:func:`rpcsym.analysis.gradients.response_derivatives` (generated matrix derivatives, exact; the same for every
pilot), ``L_s`` and ``L_ss`` from the modal form of the loop. Every local minimum is a necessary constraint, their
minimum is exact, and the set changes continuously (a peak leaving the window becomes the window-end minimum of
the same value).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from rpcsym.analysis.freqresp import frequency_grid, refine_frequencies
from rpcsym.analysis.gradients import response_derivatives
from rpcsym.analysis.stability import DEFAULT_DELAY_RANGE_S, StabilityMap, stability_map, system_grid_hz
from rpcsym.core.grids import DEFAULT_F_MIN_HZ
from rpcsym.core.limits import F_MIN_HZ, FREQ_POINTS_MAX, check_delay, check_frequency_range
from rpcsym.core.modal import modal_form
from rpcsym.core.pilot import pilot_response
from rpcsym.core.rootfind import solve_brackets
from rpcsym.model.hover_trim import apply_trim
from rpcsym.model.loops import Loop, loop as make_loop
from rpcsym.model.pilot_models import G_ACCEL, PILOTS, pilot as make_pilot
from rpcsym.model.rotorcraft import Rotorcraft
from rpcsym.parameters.registry import TRIM_INPUTS
from rpcsym.parameters.values import Params

__all__ = ["MarginPoint", "MinimumPoint", "GridResponse", "VehicleModal", "FastLoop", "pilot_grid", "point_gradient",
           "DesignState", "DesignEvaluator", "margin_points", "local_minima", "check_pilots", "check_window",
           "DEFAULT_PILOTS"]

_TWO_PI = 2.0 * math.pi
#: Pilots of Table 1 constrained by default.
DEFAULT_PILOTS: tuple[int, ...] = (1, 2, 3)

# ----------------------------------------------------------------------------------------------
# the local minima of G_crit(tau) on the delay window


@dataclass(frozen=True)
class MarginPoint:
    """One local minimum of ``G_crit(tau)`` on the delay window (a smooth constraint of :func:`rpcsym.design`).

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
class MinimumPoint:
    """A local minimum as found (internal units): ``w`` (rad/s), ``delay`` (s), ``L_s = d ln H/ds`` and ``H`` at
    ``j w``, ``fixed_delay`` the window end of a ``tau_min``/``tau_max`` point (``nan`` otherwise)."""

    kind: str
    w: float        # rad/s
    gain: float
    delay: float    # s
    branch: int
    L_s: complex    # d ln H / ds at j w
    H: complex
    fixed_delay: float  # the delay of a window-end point (nan otherwise)


class _LoopEval:
    """``H, L_s, L_ss`` (``L = ln H_nom``) of one loop at real frequencies, many at once: the modal form of its
    state space (as the map's own evaluator; checked against the map's grid), else the loop's ``response`` and
    ``derivative`` (``L_ss`` then ``None``)."""

    #: Largest relative difference between the modal form and the map's grid response.
    MODAL_TOL = 1e-9

    def __init__(self, lp: Loop, smap: StabilityMap):
        self.lp, self.modal = lp, None
        A, B, C, D = (np.asarray(m, dtype=float) for m in lp.state_space())
        if B.ndim == 2 and B.shape[1] == 1 and C.shape[0] == 1:
            poles, res, d, ill = modal_form(A[None], B[None, :, 0], C[None, 0, :], D.reshape(1))
            if not ill[0]:
                poles, res, d = poles[0], res[0], complex(d[0])
                pick = np.unique(np.linspace(0, smap.omega.size - 1, min(smap.omega.size, 65)).astype(int))
                self.modal = (poles, res, d)
                with np.errstate(all="ignore"):
                    Hm = self(smap.omega[pick])[0]
                    err = np.max(np.abs(Hm - smap.response[pick]) / np.abs(smap.response[pick]))
                if not err <= self.MODAL_TOL:
                    self.modal = None

    def __call__(self, x):
        s = 1j * np.asarray(x, dtype=float).reshape(-1)
        if self.modal is None:
            H = self.lp.response(s)
            return H, self.lp.derivative(s) / H, None
        poles, res, d = self.modal
        t = 1.0 / (s[:, None] - poles)          # the modal sum of one case (rpcsym.core.modal.modal_response)
        rt = res * t
        H = rt.sum(axis=1) + d
        rt *= t
        d1 = -rt.sum(axis=1)
        d2 = 2.0 * (rt * t).sum(axis=1)
        L1 = d1 / H
        return H, L1, d2 / H - L1 * L1


class VehicleModal:
    """The vehicle through the gearing, ``h(s)`` (m/s^2 per stick %), from one modal form shared by all pilots:
    ``h, h'/h, (h'/h)'`` at real frequencies. ``ok`` is false when the modal form is ill-conditioned or disagrees
    with a direct solve (then the design uses full :class:`rpcsym.Loop` objects)."""

    MODAL_TOL = 1e-9

    def __init__(self, vehicle: Rotorcraft, params: Params):
        A, B, C, D = (np.asarray(m, dtype=float) for m in vehicle.state_space())
        gear = np.array([math.radians(params.g1c), params.cxy * math.radians(params.g1s)])
        b, d = B @ gear, float((D @ gear).reshape(-1)[0])
        poles, res, dd, ill = modal_form(A[None], b[None], C[None, 0], np.array([d]))
        self.poles, self.res, self.d = poles[0], res[0], complex(dd[0])
        self.ok = not bool(ill[0])
        if self.ok:  # three frequencies of the physical band against (sI - A)^-1
            wt = np.array([2.0, 13.0, 40.0])
            direct = np.array([C[0] @ np.linalg.solve(1j * x * np.eye(A.shape[0]) - A, b) + d for x in wt])
            err = np.max(np.abs(self(wt)[0] - direct) / np.abs(direct))
            self.ok = bool(err <= self.MODAL_TOL)

    def __call__(self, x, order: int = 2):
        s = 1j * np.asarray(x, dtype=float).reshape(-1)
        t = 1.0 / (s[:, None] - self.poles)
        rt = self.res * t
        h = rt.sum(axis=1) + self.d
        if not order:
            return h, None, None
        rt *= t
        l1 = -rt.sum(axis=1) / h
        return h, l1, 2.0 * (rt * t).sum(axis=1) / h - l1 * l1


class FastLoop:
    """``H_nom`` of one pilot on a shared :class:`VehicleModal` (what :class:`rpcsym.Loop` gives, without building
    the vehicle's evaluator once per pilot): ``response`` for :class:`StabilityMap`, ``__call__`` for the local
    minima."""

    def __init__(self, vm: VehicleModal, pl):
        self.vm, self.pilot = vm, pl

    def response(self, s):
        s = np.asarray(s, dtype=complex)
        h = self.vm(s.imag.reshape(-1), order=0)[0].reshape(s.shape)
        return -pilot_response(s, self.pilot.mu_p, self.pilot.t_z, self.pilot.t_p, self.pilot.xi,
                               self.pilot.w_n) * h / G_ACCEL

    def __call__(self, x):
        x = np.asarray(x, dtype=float).reshape(-1)
        h, l1, l2 = self.vm(x)
        p = self.pilot
        hpp, p1, p2 = pilot_response(1j * x, p.mu_p, p.t_z, p.t_p, p.xi, p.w_n, order=2)
        return -hpp * h / G_ACCEL, p1 + l1, p2 + l2


def _converged(a, b, fx, sel):
    return (b - a <= 1e-13 * np.abs(b)) | (fx == 0)


def _solve(F, x, a, b, fa, fb, newton: bool) -> np.ndarray:
    """Roots of ``F(x, sel) -> (f, f')`` (or ``f``) in the brackets ``[a, b]`` (a sign change between ``fa`` and
    ``fb``), from the grid points ``x``: plain Newton steps while they stay inside the bracket (the grid is fine,
    they converge in a few steps), then :func:`rpcsym.core.rootfind.solve_brackets` for what is left."""
    x = x.copy()
    todo = np.arange(x.size)
    if newton:
        for _ in range(8):
            f, df = F(x[todo], todo)
            with np.errstate(divide="ignore", invalid="ignore"):
                xn = x[todo] - f / df
            ok = (xn > a[todo]) & (xn < b[todo])
            x[todo[ok]] = xn[ok]
            todo = todo[~(ok & (np.abs(f / df) <= 1e-14 * np.abs(xn)))]
            if not todo.size:
                return x
    if todo.size:
        x[todo] = solve_brackets(lambda xx, sel: F(xx, todo[sel]), a[todo].copy(), b[todo].copy(), fa[todo].copy(),
                                 fb[todo].copy(), x[todo].copy(), np.ones(todo.size, dtype=bool), _converged)
    return x


def local_minima(ev, smap, tau_min: float, tau_max: float) -> list[MinimumPoint]:
    """Every local minimum of ``G_hat`` on the frequencies whose branches meet ``[tau_min, tau_max]``; ``ev(x) ->
    (H, L_s, L_ss or None)`` at real frequencies (:class:`_LoopEval`, :class:`FastLoop`)."""
    w, G, ph, Hg = smap.omega, smap.gain, smap.phase, smap.response
    N = w.size
    lift = -np.floor((ph - math.pi - tau_min * w) / _TWO_PI)   # branch of the smallest delay >= tau_min
    inside = (ph - math.pi + _TWO_PI * lift) / w <= tau_max

    # interior peaks of |H_nom| (grid minima of G_hat): Im L_s = 0 (d G_hat/dw = G Im L_s; its slope Re L_ss),
    # bracketed by the grid neighbours
    pk = np.flatnonzero((G[1:-1] <= G[:-2]) & (G[1:-1] <= G[2:]) & (inside[1:-1] | inside[:-2] | inside[2:])) + 1 \
        if N >= 3 else np.zeros(0, dtype=int)
    # ends of W: a crossing of tau_max (continuous) or of tau_min (the branch of the smallest delay changes) on the
    # branch k of the grid point inside W: phi(w) - pi + 2 pi k - d w = 0 (slope Re L_s - d)
    en = np.flatnonzero(inside[:-1] != inside[1:])
    j_in = np.where(inside[en], en, en + 1)
    d = np.where(lift[en] != lift[en + 1], tau_min, tau_max)
    k = lift[j_in]
    fa_e = ph[en] - math.pi + _TWO_PI * k - d * w[en]
    fb_e = ph[en + 1] - math.pi + _TWO_PI * k - d * w[en + 1]
    ok_e = fa_e * fb_e < 0
    en, j_in, d, k, fa_e, fb_e = en[ok_e], j_in[ok_e], d[ok_e], k[ok_e], fa_e[ok_e], fb_e[ok_e]
    npk = pk.size
    x = np.concatenate([w[pk], w[j_in]]).astype(float)
    a = np.concatenate([w[pk - 1], w[en]]).astype(float)
    b = np.concatenate([w[pk + 1], w[en + 1]]).astype(float)
    ref = np.concatenate([pk, en])
    fa = np.concatenate([ev(a[:npk])[1].imag if npk else np.zeros(0), fa_e])
    fb = np.concatenate([ev(b[:npk])[1].imag if npk else np.zeros(0), fb_e])
    is_pk = np.arange(x.size) < npk
    solvable = np.where(is_pk, (fa < 0) & (fb > 0), True)
    dd = np.concatenate([np.zeros(npk), d])
    kk_e = np.concatenate([np.zeros(npk), k])

    def F(xx, sel):
        H, L1, L2 = ev(xx)
        f_end = ph[ref[sel]] + np.angle(H / Hg[ref[sel]]) - math.pi + _TWO_PI * kk_e[sel] - dd[sel] * xx
        f = np.where(is_pk[sel], L1.imag, f_end)
        if L2 is None:
            return f
        return f, np.where(is_pk[sel], L2.real, L1.real - dd[sel])

    sv = np.flatnonzero(solvable)
    if sv.size:
        x[sv] = _solve(lambda xx, sel: F(xx, sv[sel]), x[sv], a[sv], b[sv], fa[sv], fb[sv], getattr(ev, "modal", True) is not None)
    # an end is a local minimum where G_hat rises into W; the ends of the frequency range likewise
    kinds = ["peak"] * npk + ["tau_min" if dv == tau_min else "tau_max" for dv in d]
    fixed = [math.nan] * npk + list(map(float, d))
    if x.size:
        L1 = ev(x)[1]
        into = np.where(j_in == en, -1.0, 1.0)   # direction of W in frequency
        keep = np.concatenate([np.ones(npk, dtype=bool), L1[npk:].imag * into > 0])
    else:
        keep = np.zeros(0, dtype=bool)
    xs, refs = list(x[keep]), list(ref[keep])
    kinds = [kd for kd, kp in zip(kinds, keep) if kp]
    fixed = [fx for fx, kp in zip(fixed, keep) if kp]
    if N >= 2:
        for i, nb in ((0, 1), (N - 1, N - 2)):
            if inside[i] and G[nb] > G[i]:
                kinds.append("edge")
                xs.append(float(w[i]))
                refs.append(i)
                fixed.append(math.nan)
    if not xs:
        return []
    x = np.array(xs, dtype=float)
    ref = np.array(refs)
    H, L1, _ = ev(x)
    phase = ph[ref] + np.angle(H / Hg[ref])
    kk = -np.floor((phase - math.pi - tau_min * x) / _TWO_PI)
    tau = (phase - math.pi + _TWO_PI * kk) / x
    out = []
    for m, kind in enumerate(kinds):
        t = fixed[m] if kind in ("tau_min", "tau_max") else float(tau[m])
        if kind in ("peak", "edge") and t > tau_max:
            continue   # the peak left the window: the window end next to it takes over
        out.append(MinimumPoint(kind, float(x[m]), float(1.0 / abs(H[m])), t, int(kk[m]), complex(L1[m]), complex(H[m]),
                          fixed[m]))
    return out


def point_gradient(p: MinimumPoint, Lp: np.ndarray) -> np.ndarray:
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
        Names to differentiate (``d_gain``); none by default. Trim inputs (``ct_sigma`` ...) act through the hover
        trim (the parameter set should be trimmed), the others with the trim frozen, as in :func:`rpcsym.gradient`.
    model, f_min_hz, f_max_hz, n
        The model (for a parameter set) and the frequency grid of the maps (:func:`rpcsym.stability_map`).

    Returns
    -------
    list of MarginPoint
        Per pilot, by increasing gain; ``min(p.gain for p in ...)`` is ``min_tau G_crit(tau)`` over the window.
    """
    vehicle = system if isinstance(system, Rotorcraft) else Rotorcraft(system, model=model)
    pil = check_pilots(pilots)
    lo, hi = check_window(delay_range)
    check_frequency_range(0.1 if f_min_hz is None else f_min_hz, f_max_hz, n)
    names = tuple(parameters or ())
    ev = DesignEvaluator(vehicle.params, vehicle.model, names, (), pil, lo, hi, f_min_hz, f_max_hz, n)
    state = ev.state(vehicle.params, vehicle)
    grads = ev.gradients(state) if names else None
    out = []
    for j, (pilot_id, p) in enumerate(state.points):
        d = dict(zip(names, map(float, grads[j]))) if names else {}
        out.append(MarginPoint(pilot_id, p.kind, p.gain, p.delay, p.w / _TWO_PI, p.branch, d))
    out.sort(key=lambda m: (m.pilot, m.gain))
    return out


def check_pilots(pilots) -> tuple[int, ...]:
    """Pilot numbers of Table 1 (an int or a sequence, no repeats); ``ValueError`` naming the field otherwise."""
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


def check_window(delay_range) -> tuple[float, float]:
    """``(tau_min, tau_max)`` (s) from ``tau_max`` or a pair, inside the size policy, ``tau_max > tau_min``."""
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


@dataclass(frozen=True, eq=False)
class GridResponse:
    """``H_nom`` of one pilot on a refined grid: what :func:`local_minima` reads of a :class:`StabilityMap`
    (``omega`` rad/s, ``response``, ``gain = 1/|H|``, unwrapped ``phase``)."""

    omega: np.ndarray
    response: np.ndarray
    gain: np.ndarray
    phase: np.ndarray


def pilot_grid(lp: "FastLoop", w: np.ndarray, h: np.ndarray) -> GridResponse | None:
    """The pilot's ``H_nom`` on the vehicle's refined grid (refined further where the pilot needs it)."""
    p = lp.pilot
    H = -pilot_response(1j * w, p.mu_p, p.t_z, p.t_p, p.xi, p.w_n) * h / G_ACCEL
    w, H = refine_frequencies(lp.response, w, H, StabilityMap.MAX_STEP, StabilityMap.MAX_ROUNDS)
    if not (np.all(np.isfinite(H)) and np.all(H != 0)):
        return None
    step = np.angle(H[1:] / H[:-1])
    if np.abs(step).max(initial=0.0) > 0.5 * math.pi:
        return None
    phase = np.angle(H[0]) + np.concatenate(([0.0], np.cumsum(step)))
    return GridResponse(w, H, 1.0 / np.abs(H), phase)


# ----------------------------------------------------------------------------------------------
# evaluation of a design


@dataclass(eq=False)
class DesignState:
    """One evaluated design: its parameters, vehicle, per-pilot loops and grids, local minima (and their ``dG/dx``
    once asked for)."""

    params: Params
    vehicle: Rotorcraft
    loops: dict                 # pilot -> Loop
    maps: dict                  # pilot -> GridResponse (or StabilityMap)
    points: list                # [(pilot, MinimumPoint)]
    shared: tuple | None = None  # (VehicleModal, refined grid w, h on it) when the modal form serves every pilot
    grad: np.ndarray | None = None
    extra: dict = field(default_factory=dict)   # per-design results of other constraints (the population)


class DesignEvaluator:
    """Builds the vehicle at a design and finds the local minima of every pilot's boundary; caches by design."""

    def __init__(self, base: Params, model: str, names, x0, pilots, tau_min, tau_max, f_min_hz, f_max_hz, n):
        self.base, self.model, self.names = base, model, tuple(names)
        self.retrim = any(nm in TRIM_INPUTS for nm in self.names)
        self.pilots = {p: make_pilot(p) for p in pilots}
        self.tau_min, self.tau_max = tau_min, tau_max
        self.grid = dict(f_min_hz=f_min_hz, f_max_hz=f_max_hz, n=n)
        self.cache: dict[bytes, DesignState] = {}
        self.maps_built = 0
        self._omega = None

    def params_at(self, x: np.ndarray) -> Params:
        p = self.base.replace(**{nm: float(v) for nm, v in zip(self.names, x)})
        return apply_trim(p) if self.retrim else p

    def at(self, x: np.ndarray) -> DesignState:
        key = np.asarray(x, dtype=float).tobytes()
        st = self.cache.get(key)
        if st is None:
            params = self.params_at(x)
            st = self.state(params, Rotorcraft(params, model=self.model))
            if len(self.cache) > 64:
                self.cache.clear()
            self.cache[key] = st
        return st

    def _fix_grid(self, loops) -> None:
        """The frequency grid of every map of the run, chosen once from the first design's loops: the map's own
        choice (a decade below the slowest pole or zero, :func:`rpcsym.analysis.stability.system_grid_hz`) and half
        an octave more, at the same density. One grid for all designs: the local minima do not jump with the grid,
        and the poles and zeros are not recomputed per design."""
        g = self.grid
        if g["f_min_hz"] is not None:
            return
        lo = min(system_grid_hz(lp, None, g["f_max_hz"], g["n"])[0] for lp in loops)
        per_decade = (g["n"] - 1) / math.log10(g["f_max_hz"] / DEFAULT_F_MIN_HZ)
        f_lo = min(lo, DEFAULT_F_MIN_HZ) / 2 ** 0.5
        n = int(math.ceil(per_decade * math.log10(g["f_max_hz"] / f_lo))) + 1
        self.grid = dict(f_min_hz=max(f_lo, F_MIN_HZ), f_max_hz=g["f_max_hz"], n=min(n, FREQ_POINTS_MAX))

    def state(self, params: Params, vehicle: Rotorcraft) -> DesignState:
        loops, maps, points = {}, {}, []
        self._fix_grid([make_loop(vehicle, pl, cxy=params.cxy) for pl in self.pilots.values()]
                       if self.grid["f_min_hz"] is None else ())
        vm = VehicleModal(vehicle, params)
        shared = self._shared_grid(vm) if vm.ok else None
        for pid, pl in self.pilots.items():
            self.maps_built += 1
            grid = None
            if shared is not None:
                lp = FastLoop(vm, pl)
                grid = pilot_grid(lp, *shared)
            if grid is None:   # the modal form is ill-conditioned (or the response not finite): full loop and map
                lp = make_loop(vehicle, pl, cxy=params.cxy)
                grid = stability_map(lp, tau_max_s=max(self.tau_max, 1e-3), **self.grid)
                ev = _LoopEval(lp, grid)
            else:
                ev = lp
            loops[pid], maps[pid] = lp, grid
            points += [(pid, q) for q in local_minima(ev, grid, self.tau_min, self.tau_max)]
        return DesignState(params, vehicle, loops, maps, points, (vm, *shared) if shared is not None else None)

    def _shared_grid(self, vm: "VehicleModal"):
        """The run's log grid refined where the vehicle's ``h`` changes fast (as :class:`StabilityMap` refines),
        and ``h`` on it: shared by the pilots."""
        if self._omega is None:
            self._omega = _TWO_PI * frequency_grid(self.grid["f_min_hz"], self.grid["f_max_hz"], self.grid["n"])
        w, h = refine_frequencies(lambda s: vm(np.imag(s), order=0)[0], self._omega, None, StabilityMap.MAX_STEP,
                                  StabilityMap.MAX_ROUNDS)
        return (w, h) if np.all(np.isfinite(h)) and np.all(h != 0) else None

    def full_maps(self, st: DesignState) -> dict:
        """Maps of full :class:`rpcsym.Loop` objects at a design (for figures: they also give critical gains)."""
        return {pid: stability_map(make_loop(st.vehicle, pl, cxy=st.params.cxy),
                                   tau_max_s=max(self.tau_max, 1e-3), **self.grid)
                for pid, pl in self.pilots.items()}

    def gradients(self, st: DesignState) -> np.ndarray:
        """``dG/dx`` (n_points, n_vars) of every local minimum."""
        if st.grad is None:
            P = len(self.names)
            if not st.points or not P:
                st.grad = np.zeros((len(st.points), P))
                return st.grad
            Lp = self.log_derivatives(st, np.array([q.w for _, q in st.points]))
            st.grad = np.array([point_gradient(q, Lp[:, j]) for j, (_, q) in enumerate(st.points)])
        return st.grad

    def log_derivatives(self, st: DesignState, w: np.ndarray) -> np.ndarray:
        """``L_p = d ln H_nom / dx`` (n_vars, len(w)) at real frequencies ``w`` (rad/s): the same for every pilot
        (:func:`rpcsym.analysis.gradients.response_derivatives` on the loop of the first pilot)."""
        pl = next(iter(self.pilots.values()))
        lp = make_loop(st.vehicle, pl, cxy=st.params.cxy)
        s = 1j * np.asarray(w, dtype=float)
        dH = response_derivatives(lp, s, self.names)
        H = lp.response(s)
        return np.array([dH[nm] / H for nm in self.names])

