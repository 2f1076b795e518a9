"""The Nyquist verdict of a delayed loop ``L(s) = G exp(-s tau) H_nom(s)``: encirclements of -1, closed-loop
unstable roots, classical gain and phase margins, and the closest approach to -1.

The Nyquist criterion: with ``P`` open-loop poles in the right half-plane and ``N`` clockwise encirclements of
-1 by ``L(jw)``, ``-inf < w < inf``, the closed loop ``1 + L = 0`` has ``Z = N + P`` roots in the right
half-plane (for a delay too: ``exp(-s tau)`` is analytic and bounded in the right half-plane). ``N`` is counted
from the unwrapped argument of ``1 + L(jw)`` on ``0 <= w <= w_max`` (the curve is conjugate-symmetric) closed
through ``L = 0`` beyond ``w_max`` (valid when ``|L(j w_max)| < 1``, checked).

Near -1 the curve is refined (:func:`refine_near_critical`) so that neighbouring points are closer than a
fraction of their distance to -1: the winding count and the closest approach do not depend on the grid. The
closest approach and the crossovers are then solved on the continuous curve (scipy's bounded minimiser and
``brentq``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = ["NyquistVerdict", "refine_near_critical", "nyquist_verdict"]

#: Largest step ``|L_{i+1} - L_i|`` as a fraction of ``min |1 + L|`` of its two ends, near -1.
NEAR_STEP = 0.1
#: Only where ``|1 + L| <`` this is the curve refined (far from -1 the shape does not change the verdict).
NEAR_RADIUS = 2.0
#: Refinement rounds at most (each inserts three points into every offending interval).
NEAR_ROUNDS = 30


def refine_near_critical(L_of_w: Callable[[np.ndarray], np.ndarray], w: np.ndarray, L: np.ndarray,
                         max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Insert frequencies where the curve passes near -1 until ``|L_{i+1} - L_i| <= NEAR_STEP min|1 + L|`` there.

    Parameters
    ----------
    L_of_w : callable
        ``L(jw)`` for an array of angular frequencies (rad/s).
    w, L : ndarray
        Increasing frequencies (rad/s) and the curve on them.
    max_points : int
        The refinement stops before the grid would exceed this size (the size policy).

    Returns
    -------
    w, L : ndarray
    """
    w = np.asarray(w, dtype=float)
    L = np.asarray(L, dtype=complex)
    frac = np.array([0.25, 0.5, 0.75])
    for _ in range(NEAR_ROUNDS):
        d = np.abs(1.0 + L)
        near = np.minimum(d[1:], d[:-1])
        step = np.abs(np.diff(L))
        bad = np.nonzero((near < NEAR_RADIUS) & (step > NEAR_STEP * np.maximum(near, 1e-9)) & (step > 1e-12))[0]
        if bad.size == 0 or w.size + 3 * bad.size > max_points:
            break
        lw = np.log(w)
        new = np.exp(lw[bad, None] + frac[None, :] * (lw[bad + 1] - lw[bad])[:, None]).reshape(-1)
        pos = np.repeat(bad + 1, frac.size)
        L = np.insert(L, pos, L_of_w(new))
        w = np.insert(w, pos, new)
    return w, L


@dataclass(frozen=True)
class NyquistVerdict:
    """What the Nyquist curve says about the closed loop.

    Attributes
    ----------
    encirclements : int
        ``N``: clockwise encirclements of -1 by ``L(jw)``, ``-inf < w < inf``.
    open_loop_unstable : int
        ``P``: open-loop poles in the right half-plane.
    closed_loop_unstable : int
        ``Z = N + P``: closed-loop roots in the right half-plane.
    closest_distance : float
        ``min |1 + L(jw)|`` (-), solved on the continuous curve.
    closest_freq_hz : float
        Where (Hz).
    gain_margin : float
        The classical gain margin: the factor on ``G_Y`` (at the same delay) that brings the phase crossover
        nearest to it (in ``|log|``) onto -1 (``inf`` when ``L`` never crosses the negative real axis); < 1
        means a gain reduction.
    gain_margin_freq_hz : float
        Its phase-crossover frequency (Hz; ``nan`` without one).
    phase_margin_deg : float
        ``180 + arg L`` (deg, in (-180, 180]) at the gain crossover ``|L| = 1`` with the smallest ``|margin|``
        (``inf`` when ``|L|`` never reaches 1).
    phase_margin_freq_hz : float
        Its gain-crossover frequency (Hz; ``nan`` without one).
    phase_crossovers, gain_crossovers : list
        Every crossover: ``[(gain_margin, freq_hz), ...]`` and ``[(phase_margin_deg, freq_hz), ...]``.
    closed : bool
        The count is reliable: ``|L|`` is below 1 at the highest frequency and the curve near ``w = 0`` is
        resolved (otherwise ``note`` says why).
    note : str
        Empty, or why the count may be wrong.
    """

    encirclements: int
    open_loop_unstable: int
    closed_loop_unstable: int
    closest_distance: float
    closest_freq_hz: float
    gain_margin: float
    gain_margin_freq_hz: float
    phase_margin_deg: float
    phase_margin_freq_hz: float
    phase_crossovers: list = field(default_factory=list)
    gain_crossovers: list = field(default_factory=list)
    closed: bool = True
    note: str = ""

    @property
    def stable(self) -> bool:
        """``Z == 0``."""
        return self.closed_loop_unstable == 0

    def to_dict(self) -> dict:
        """Plain values in the JSON convention (``_hz``, ``_deg``; ``None`` for ``inf``/``nan``)."""
        from rpcsym.core.export import plain

        return plain({
            "encirclements": self.encirclements, "open_loop_unstable": self.open_loop_unstable,
            "closed_loop_unstable": self.closed_loop_unstable, "stable": self.stable,
            "closest_distance": self.closest_distance, "closest_freq_hz": self.closest_freq_hz,
            "gain_margin": self.gain_margin, "gain_margin_freq_hz": self.gain_margin_freq_hz,
            "phase_margin_deg": self.phase_margin_deg, "phase_margin_freq_hz": self.phase_margin_freq_hz,
            "phase_crossovers": [{"gain_margin": g, "freq_hz": f} for g, f in self.phase_crossovers],
            "gain_crossovers": [{"phase_margin_deg": p, "freq_hz": f} for p, f in self.gain_crossovers],
            "closed": self.closed, "note": self.note})

    def lines(self) -> list[str]:
        """The human verdict (three lines)."""
        z = self.closed_loop_unstable
        out = [f"Nyquist: N = {self.encirclements} clockwise encirclement(s) of -1, P = {self.open_loop_unstable} "
               f"open-loop unstable pole(s): Z = N + P = {z} closed-loop unstable root(s) "
               f"({'stable' if z == 0 else 'unstable'})" + (f" [{self.note}]" if self.note else "")]
        gm = ("none (L does not cross the negative real axis)" if not math.isfinite(self.gain_margin) else
              f"{self.gain_margin:.4g} ({20 * math.log10(self.gain_margin):+.2f} dB) at {self.gain_margin_freq_hz:.4g} Hz")
        pm = ("none (|L| does not reach 1)" if not math.isfinite(self.phase_margin_deg) else
              f"{self.phase_margin_deg:.4g} deg at {self.phase_margin_freq_hz:.4g} Hz")
        out.append(f"gain margin {gm}; phase margin {pm}")
        out.append(f"closest approach to -1: {self.closest_distance:.4g} at {self.closest_freq_hz:.5g} Hz")
        return out


def _wrap_deg(x: float) -> float:
    y = (x + 180.0) % 360.0 - 180.0
    return 180.0 if y == -180.0 else y


def nyquist_verdict(L_of_w: Callable[[np.ndarray], np.ndarray], w: np.ndarray, L: np.ndarray,
                    open_loop_unstable: int) -> NyquistVerdict:
    """The verdict of the curve ``L`` on the increasing frequencies ``w`` (rad/s, refined near -1 by
    :func:`refine_near_critical`), ``L_of_w`` the continuous curve and ``open_loop_unstable`` = ``P``."""
    from scipy.optimize import brentq, minimize_scalar

    w = np.asarray(w, dtype=float)
    L = np.asarray(L, dtype=complex)

    def one(x: float) -> complex:
        return complex(np.asarray(L_of_w(np.array([float(x)])))[0])

    notes = []
    # --- encirclements -------------------------------------------------------------------------------
    try:
        L0 = one(0.0)
        if not np.isfinite(L0):
            raise ValueError
    except (ValueError, ZeroDivisionError, FloatingPointError):
        L0 = complex(L[0].real, 0.0)
        if abs(L[0].imag) > 0.1 * max(abs(1.0 + L[0]), 1e-12):
            notes.append("the curve is not closed near w = 0")
    F = 1.0 + np.concatenate(([L0], L))
    if np.any(F == 0):
        notes.append("the curve passes through -1 (marginal)")
    sweep = float(np.sum(np.angle(F[1:] / F[:-1])))  # continuous change of arg(1 + L) over 0 <= w <= w_max
    if abs(L[-1]) >= 1.0:
        notes.append(f"|L| = {abs(L[-1]):.3g} >= 1 at the highest frequency")
    # both halves (the negative frequencies mirror the positive ones) and the closure through L = 0 beyond
    # +-w_max (arg(1 + L) returns to 0 there and leaves to -arg(1 + L(j w_max)))
    total = 2.0 * (sweep - float(np.angle(F[-1])))
    ccw = int(round(total / (2 * np.pi)))
    N = -ccw
    P = int(open_loop_unstable)
    # --- closest approach ----------------------------------------------------------------------------
    d = np.abs(1.0 + L)
    i = int(np.argmin(d))
    dist, w_star = float(d[i]), float(w[i])
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    if hi > lo:
        res = minimize_scalar(lambda x: abs(1.0 + one(x)), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-10 * hi})
        if res.success and res.fun < dist:
            dist, w_star = float(res.fun), float(res.x)
    # --- crossovers ----------------------------------------------------------------------------------
    phase_x, gain_x = [], []
    im, mag1 = L.imag, np.abs(L) - 1.0
    for j in np.nonzero(np.sign(im[1:]) * np.sign(im[:-1]) < 0)[0]:
        x = brentq(lambda t: one(t).imag, w[j], w[j + 1], xtol=1e-13 * w[j + 1])
        re = one(x).real
        if re < 0:
            phase_x.append((-1.0 / re, x / (2 * np.pi)))
    for j in np.nonzero(np.sign(mag1[1:]) * np.sign(mag1[:-1]) < 0)[0]:
        x = brentq(lambda t: abs(one(t)) - 1.0, w[j], w[j + 1], xtol=1e-13 * w[j + 1])
        gain_x.append((_wrap_deg(180.0 + math.degrees(np.angle(one(x)))), x / (2 * np.pi)))
    gm, gm_f = math.inf, math.nan
    if phase_x:
        gm, gm_f = min(phase_x, key=lambda t: abs(math.log(t[0])))
    pm, pm_f = math.inf, math.nan
    if gain_x:
        pm, pm_f = min(gain_x, key=lambda t: abs(t[0]))
    return NyquistVerdict(N, P, N + P, dist, w_star / (2 * np.pi), float(gm), float(gm_f), float(pm), float(pm_f),
                          phase_x, gain_x, closed=not notes, note="; ".join(notes))
