"""The stability map of the loop H_nom with the uncertainty operator K(s) = G_Y exp(-s tau_Y) (MODEL.md section 4).

For every frequency w > 0 the loop ``G exp(-j w tau) H_nom(jw) = -1`` is marginal on the branches

    G_hat(w) = 1 / |H_nom(jw)|,    tau_hat_k(w) = (phi(w) - pi + 2 pi k) / w >= 0,   k integer,

with ``phi`` the unwrapped phase of ``H_nom(jw)`` (continuous in w; its value at the lowest frequency of the
grid is the principal one, which fixes the numbering of the branches). At a fixed delay the critical gain is
the smallest ``G_hat`` over all crossings ``tau_hat_k(w) = tau`` in the frequency range of the map.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.optimize

from .freqresp import _positive_finite, frequency_grid

__all__ = ["StabilityMap", "MapPoint", "CriticalGain", "stability_map"]

_TWO_PI = 2.0 * np.pi


class MapPoint(NamedTuple):
    """One point of the stability boundary."""

    gain: float
    """``G_Y`` (-)."""
    delay_s: float
    """``tau_Y`` (s)."""
    freq_hz: float
    """Frequency of the marginal oscillation (Hz)."""


@dataclass(frozen=True, eq=False)
class CriticalGain:
    """Critical gains at given delays (arrays of the shape of the delays given; floats for a scalar).

    Attributes
    ----------
    delay_s : ndarray
        The delays (s).
    gain : ndarray
        ``G_crit``: the loop is stable for ``0 < G_Y < G_crit`` (open loop stable); ``inf`` where no branch
        reaches the delay inside the map's frequency range.
    freq_hz : ndarray
        Frequency of the marginal oscillation (Hz); ``nan`` where ``gain`` is ``inf``.
    branch : ndarray
        Branch index ``k`` of the critical crossing (float; ``nan`` where ``gain`` is ``inf``).
    """

    delay_s: np.ndarray
    gain: np.ndarray
    freq_hz: np.ndarray
    branch: np.ndarray

    def __iter__(self):
        """Unpack as ``gain, freq_hz = result``."""
        return iter((self.gain, self.freq_hz))


def _nonnegative_delays(delay_s) -> np.ndarray:
    d = np.asarray(delay_s)
    if np.iscomplexobj(d) or not np.issubdtype(d.dtype, np.number):
        raise ValueError("delay_s: delays must be real numbers (s)")
    d = d.astype(float)
    if not np.all(np.isfinite(d)) or np.any(d < 0):
        raise ValueError("delay_s: delays must be finite and in the allowed range [0, inf) (s)")
    return d


class StabilityMap:
    """The stability map of a loop: branch curves ``(tau_hat_k(w), G_hat(w))``.

    Build it with :func:`stability_map`.

    Attributes
    ----------
    loop : rpcsym.Loop
    freq_hz, omega : ndarray
        The frequency grid (Hz, rad/s).
    response : ndarray, complex
        ``H_nom(j omega)``.
    gain : ndarray
        ``G_hat(w) = 1 / |H_nom(jw)|`` (-).
    phase : ndarray
        Unwrapped ``arg H_nom(jw)`` (rad).
    tau_max_s : float
        Largest delay of the branches listed in :attr:`branches` and drawn by :meth:`plot` (s).
    """

    #: Largest change of ``log H_nom`` (magnitude and phase, in nepers/rad) between neighbouring grid points
    #: before the grid is refined there.
    MAX_STEP = 0.5
    #: Refinement rounds (each halves the offending intervals in log frequency).
    MAX_ROUNDS = 40

    def __init__(self, loop, freq_hz: np.ndarray, tau_max_s: float = 1.0, refine: bool = True):
        self.loop = loop
        self.tau_max_s = _positive_finite("tau_max_s", tau_max_s, "s")
        w = _TWO_PI * np.asarray(freq_hz, dtype=float)
        H = self._checked(loop.response(1j * w))
        if refine:
            w, H = self._refine_grid(w, H)
        self.omega = w
        self.freq_hz = w / _TWO_PI
        self.response = H
        self.gain = 1.0 / np.abs(H)
        step = np.angle(H[1:] / H[:-1])
        self.phase = np.angle(H[0]) + np.concatenate(([0.0], np.cumsum(step)))
        big = np.abs(step).max(initial=0.0)
        if big > 0.5 * np.pi:
            warnings.warn(f"stability_map: the phase of H_nom changes by {big:.2f} rad between two grid points; "
                          f"the branches may be wrong (a pole or zero on the imaginary axis?)", RuntimeWarning,
                          stacklevel=3)

    @staticmethod
    def _checked(H: np.ndarray) -> np.ndarray:
        if np.any(H == 0) or not np.all(np.isfinite(H)):
            raise ValueError("loop: H_nom(jw) is zero or not finite on the frequency grid (a pole or zero on "
                             "the imaginary axis)")
        return H

    def _refine_grid(self, w: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Insert log-midpoints wherever ``|log(H_{i+1}/H_i)| > MAX_STEP`` (lightly damped poles or zeros)."""
        for _ in range(self.MAX_ROUNDS):
            r = H[1:] / H[:-1]
            bad = np.nonzero(np.hypot(np.log(np.abs(r)), np.angle(r)) > self.MAX_STEP)[0]
            if bad.size == 0:
                break
            # three points per offending interval: it shrinks by 4 per round
            frac = np.array([0.25, 0.5, 0.75])
            lw = np.log(w)
            new = np.exp(lw[bad, None] + frac[None, :] * (lw[bad + 1] - lw[bad])[:, None]).reshape(-1)
            Hn = self._checked(self.loop.response(1j * new))
            pos = np.repeat(bad + 1, frac.size)
            w = np.insert(w, pos, new)
            H = np.insert(H, pos, Hn)
        return w, H

    def __repr__(self) -> str:
        return (f"StabilityMap({self.loop!r}, {self.freq_hz[0]:g}-{self.freq_hz[-1]:g} Hz, "
                f"n={self.freq_hz.size})")

    # --- branches ---------------------------------------------------------------------------
    def branch_indices(self, tau_max_s: float | None = None) -> np.ndarray:
        """The branch indices ``k`` whose delays meet ``[0, tau_max_s]`` somewhere on the grid."""
        tmax = self.tau_max_s if tau_max_s is None else _positive_finite("tau_max_s", tau_max_s, "s")
        w, base = self.omega, self.phase - np.pi
        # tau_k = (base + 2 pi k)/w in [0, tmax]  <=>  k in [-base/(2 pi), (tmax w - base)/(2 pi)]
        k_lo = math.ceil(np.min(-base / _TWO_PI))
        k_hi = math.floor(np.max((tmax * w - base) / _TWO_PI))
        return np.arange(k_lo, k_hi + 1)

    def branch(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Branch ``k``: ``(tau_hat_k(w), G_hat(w))`` on the whole grid (delays may be negative)."""
        return (self.phase - np.pi + _TWO_PI * k) / self.omega, self.gain

    @property
    def branches(self) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """Every branch meeting ``[0, tau_max_s]``: ``(k, tau_hat_k, G_hat)``, delays outside set to ``nan``."""
        out = []
        for k in self.branch_indices():
            tau = (self.phase - np.pi + _TWO_PI * k) / self.omega
            tau = np.where((tau >= 0) & (tau <= self.tau_max_s), tau, np.nan)
            out.append((int(k), tau, self.gain))
        return out

    # --- continuous phase between grid points ------------------------------------------------
    def _phase_at(self, w: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unwrapped phase and ``H`` at ``w`` inside grid interval ``idx`` (continuous from grid point idx)."""
        H = self.loop.response(1j * w)
        return self.phase[idx] + np.angle(H / self.response[idx]), H

    # --- critical gain ----------------------------------------------------------------------
    def critical_gain(self, delay_s) -> CriticalGain:
        """The critical gain at given delays, refined with a root finder on the continuous branch function.

        Parameters
        ----------
        delay_s : float or array_like
            Delays ``tau_Y`` (s), >= 0.

        Returns
        -------
        CriticalGain
            ``gain``, ``freq_hz``, ``branch`` of the shape of ``delay_s`` (floats for a scalar).

        Raises
        ------
        ValueError
            Negative or non-finite delays.
        """
        tau_in = _nonnegative_delays(delay_s)
        taus = tau_in.reshape(-1)
        w = self.omega
        N = w.size
        c = (self.phase - np.pi) / _TWO_PI
        rows, idx, ms = [], [], []
        chunk = max(1, 2_000_000 // N)
        wn = w / _TWO_PI
        for start in range(0, taus.size, chunk):
            t = taus[start:start + chunk]
            g = np.subtract(c, np.multiply.outer(t, wn))
            np.floor(g, out=g)  # g[j, i] = floor(tau_hat equation); a change marks a crossing
            r, i = np.nonzero(g[:, 1:] != g[:, :-1])
            if r.size == 0:
                continue
            ga, gb = g[r, i], g[r, i + 1]
            n_each = np.abs(gb - ga).astype(np.int64)
            lo = np.minimum(ga, gb)
            rr = np.repeat(r, n_each)
            ii = np.repeat(i, n_each)
            offset = np.arange(rr.size) - np.repeat(np.cumsum(n_each) - n_each, n_each)
            rows.append(rr + start)
            idx.append(ii)
            ms.append(np.repeat(lo, n_each) + 1 + offset)
        gain = np.full(taus.size, np.inf)
        freq = np.full(taus.size, np.nan)
        branch = np.full(taus.size, np.nan)
        if rows:
            rows = np.concatenate(rows)
            idx = np.concatenate(idx)
            m = np.concatenate(ms).astype(float)
            w_star, G_star = self._refine_crossings(idx, taus[rows], m)
            order = np.lexsort((G_star, rows))
            first = np.ones(order.size, dtype=bool)
            first[1:] = rows[order][1:] != rows[order][:-1]
            best = order[first]
            gain[rows[best]] = G_star[best]
            freq[rows[best]] = w_star[best] / _TWO_PI
            branch[rows[best]] = -m[best]
        shape = tau_in.shape
        if shape == ():
            return CriticalGain(float(tau_in), float(gain[0]), float(freq[0]), float(branch[0]))
        return CriticalGain(tau_in, gain.reshape(shape), freq.reshape(shape), branch.reshape(shape))

    def _refine_crossings(self, idx, tau, m, max_iter: int = 60):
        """Solve ``phi(w) - pi - tau w - 2 pi m = 0`` in grid interval ``idx`` (Illinois regula falsi)."""
        w = self.omega
        a, b = w[idx].copy(), w[idx + 1].copy()
        base = np.pi + _TWO_PI * m

        def F(x, sel):
            ph, H = self._phase_at(x, idx[sel])
            return ph - base[sel] - tau[sel] * x, H

        fa = self.phase[idx] - base - tau * a
        fb = self.phase[idx + 1] - base - tau * b
        # the unwrapped grid phase and the continuous phase agree at the right end of the interval
        x = np.where(np.abs(fa) <= np.abs(fb), a, b)
        side = np.zeros(a.size, dtype=np.int8)
        active = (fa != 0) & (fb != 0)
        for _ in range(max_iter):
            sel = np.nonzero(active)[0]
            if sel.size == 0:
                break
            A, B, FA, FB = a[sel], b[sel], fa[sel], fb[sel]
            xs = (A * FB - B * FA) / (FB - FA)
            bad = ~((xs > A) & (xs < B))
            xs[bad] = 0.5 * (A[bad] + B[bad])
            fx, _ = F(xs, sel)
            x[sel] = xs
            left = np.sign(fx) == np.sign(FA)
            # Illinois: halve the function value kept on the side that did not move twice in a row
            s_prev = side[sel]
            new_a = np.where(left, xs, A)
            new_b = np.where(left, B, xs)
            new_fa = np.where(left, fx, np.where(s_prev == -1, 0.5 * FA, FA))
            new_fb = np.where(left, np.where(s_prev == 1, 0.5 * FB, FB), fx)
            a[sel], b[sel], fa[sel], fb[sel] = new_a, new_b, new_fa, new_fb
            side[sel] = np.where(left, 1, -1)
            done = (new_b - new_a <= 4e-16 * new_b) | (np.abs(fx) <= 1e-15 * (1.0 + np.abs(base[sel])))
            active[sel[done]] = False
        H = self.loop.response(1j * x)
        return x, 1.0 / np.abs(H)

    # --- the lowest point -------------------------------------------------------------------
    def min_gain(self) -> MapPoint:
        """The lowest point of the map: ``G = 1/max|H_nom|`` at the smallest non-negative delay of that frequency.

        The peak of ``|H_nom(jw)|`` on the grid is refined with a bounded scalar optimiser between its grid
        neighbours.

        Returns
        -------
        MapPoint
            ``(gain, delay_s, freq_hz)``.
        """
        w = self.omega
        i = int(np.argmin(self.gain))
        if 0 < i < w.size - 1:
            res = scipy.optimize.minimize_scalar(
                lambda x: -np.log(np.abs(self.loop.response(1j * x))), bounds=(w[i - 1], w[i + 1]),
                method="bounded", options={"xatol": 1e-13 * w[i]})
            x = float(res.x)
            j = i if x >= w[i] else i - 1
        else:
            x = float(w[i])
            j = min(i, w.size - 2)
        ph, H = self._phase_at(np.array([x]), np.array([j]))
        G = float(1.0 / np.abs(H[0]))
        if G > self.gain[i]:  # never worse than the grid
            x, G, ph = float(w[i]), float(self.gain[i]), np.array([self.phase[i]])
        delay = float(np.mod(ph[0] - np.pi, _TWO_PI) / x)
        return MapPoint(G, delay, x / _TWO_PI)

    @property
    def open_loop_unstable(self) -> int:
        """Number of open-loop poles in the right half-plane (0 when the loop has no ``unstable_poles``).

        When it is not 0 the loop is unstable at every gain below the critical one too: ``G_crit`` is then
        only the first crossing of the boundary.
        """
        fn = getattr(self.loop, "unstable_poles", None)
        return int(np.size(fn())) if callable(fn) else 0

    # --- root counting (delegated) ----------------------------------------------------------
    def unstable_count(self, delay, gain):
        """Number of closed-loop roots in the right half-plane; see :func:`rpcsym.root_count.unstable_count`."""
        from .root_count import unstable_count

        return unstable_count(self, delay, gain)

    # --- plotting ---------------------------------------------------------------------------
    def plot(self, ax=None, unit: str = "ms", tau_max_s: float | None = None, label: str | None = None,
             emphasise: bool = False, envelope: bool = False, **kwargs):
        """Draw the map: ``G_Y`` (log axis) against ``tau_Y``, all branches in one colour and one legend entry.

        Parameters
        ----------
        ax : Axes, optional
        unit : {"ms", "s"}
            Unit of the delay axis.
        tau_max_s : float, optional
            Largest delay drawn (default :attr:`tau_max_s`).
        label : str, optional
            Legend label (default the pilot's name).
        emphasise : bool
            Thick line (the nominal case of a study).
        envelope : bool
            Also draw the stability boundary proper, ``G_crit(tau_Y)`` (the lower envelope of the branches,
            from :meth:`critical_gain` on 600 delays), as the labelled line; the branches are then thin.
        **kwargs
            Passed to ``Axes.plot``.

        Returns
        -------
        Axes
        """
        import matplotlib.pyplot as plt

        if unit not in ("ms", "s"):
            raise ValueError(f"unit: {unit!r} is not one of 'ms', 's'")
        scale = 1e3 if unit == "ms" else 1.0
        tmax = self.tau_max_s if tau_max_s is None else _positive_finite("tau_max_s", tau_max_s, "s")
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 5))
        if label is None:
            label = getattr(getattr(self.loop, "pilot", None), "name", None)
        if emphasise:
            kwargs.setdefault("linewidth", 2.5)
        color = kwargs.pop("color", None)
        branch_kw = dict(kwargs)
        if envelope:
            delays = np.linspace(0.0, tmax, 600)
            (line,) = ax.plot(scale * delays, self.critical_gain(delays).gain, color=color, label=label, **kwargs)
            color = line.get_color()
            branch_kw.update(linewidth=0.8, alpha=0.45)
        for n, k in enumerate(self.branch_indices(tmax)):
            tau = (self.phase - np.pi + _TWO_PI * k) / self.omega
            tau = np.where((tau >= 0) & (tau <= tmax), tau, np.nan)
            lab = None if envelope or n else label
            (line,) = ax.plot(scale * tau, self.gain, color=color, label=lab, **branch_kw)
            color = line.get_color()
        ax.set_yscale("log")
        ax.set_xlim(0, scale * tmax)
        ax.set_xlabel(f"delay tau_Y ({unit})")
        ax.set_ylabel("gain G_Y (-)")
        ax.grid(True, which="both", alpha=0.3)
        if label is not None:
            ax.legend()
        return ax


def stability_map(loop, f_min_hz: float = 0.1, f_max_hz: float = 20.0, n: int = 4000,
                  tau_max_s: float = 1.0, refine: bool = True) -> StabilityMap:
    """The stability map of a loop on ``n`` log-spaced frequencies (refined where ``H_nom`` changes fast).

    Parameters
    ----------
    loop : rpcsym.Loop
    f_min_hz, f_max_hz : float
        Frequency range (Hz), ``0 < f_min_hz < f_max_hz``.
    n : int
        Number of log-spaced frequencies, >= 2.
    tau_max_s : float
        Largest delay of the listed and drawn branches (s); :meth:`StabilityMap.critical_gain` works at
        any delay.
    refine : bool
        Insert frequencies where ``log H_nom`` changes by more than :attr:`StabilityMap.MAX_STEP` between
        neighbours (lightly damped modes), so that the unwrapped phase and the peaks are resolved; the map's
        ``freq_hz`` is then the refined grid. A warning says when the phase is still not resolved.

    Raises
    ------
    ValueError
        Empty or non-positive frequency range, ``n < 2``, ``tau_max_s <= 0``.

    Examples
    --------
    >>> import rpcsym
    >>> smap = rpcsym.stability_map(rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.pilot(1)))
    >>> gain, delay_s, freq_hz = smap.min_gain()
    """
    return StabilityMap(loop, frequency_grid(f_min_hz, f_max_hz, n), tau_max_s=tau_max_s, refine=refine)
