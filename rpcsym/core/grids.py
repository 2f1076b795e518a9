"""Frequency grids chosen from the system: the lower edge below its slowest pole or zero (batched).

A crossing of the stability boundary can lie below a fixed lowest frequency (a slow airframe mode: the
critical gain of ``ixx = 80000`` at 0.1 s is at 0.085 Hz). Below a decade under the slowest non-zero pole or
zero of ``H_nom`` the response is a power law of ``w`` and no branch turns any more, so a grid that reaches that
far holds every crossing of the physical band.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["DEFAULT_F_MIN_HZ", "DEFAULT_F_MAX_HZ", "BELOW_SLOWEST", "ABOVE_FASTEST", "lower_edge", "upper_edge", "extended_log_grid", "extension_points", "poles_and_zeros",
           "cluster_points"]

#: Lowest frequency of the map when the system needs no lower one (Hz).
DEFAULT_F_MIN_HZ = 0.1
#: The grid reaches this fraction of the slowest non-zero pole or zero magnitude.
BELOW_SLOWEST = 0.1
#: Highest frequency of the map when the system needs no higher one (Hz).
DEFAULT_F_MAX_HZ = 20.0
#: Above the grid, ``|H|`` is probed up to this multiple of the fastest pole magnitude (beyond the fastest pole
#: a proper ``H`` only falls: the slope is (zeros - poles below) x 20 dB/decade <= 0).
ABOVE_FASTEST = 3.0


def lower_edge(features, w_min: float, factor: float = BELOW_SLOWEST) -> np.ndarray:
    """Lowest grid frequency (rad/s) of every case: ``min(w_min, factor * min |z|)`` over the finite, non-zero
    features ``z`` (poles and zeros, rad/s) of the case.

    Parameters
    ----------
    features : complex ndarray, shape (n, F)
        Poles and zeros of each case (``nan`` entries are ignored).
    w_min : float
        The lower edge when no feature is slower (rad/s).
    """
    z = np.asarray(features, dtype=complex)
    z = z.reshape(1, -1) if z.ndim == 1 else z
    mag = np.abs(z)
    mag = np.where(np.isfinite(mag), mag, np.nan)
    scale = np.maximum(1.0, np.nanmax(np.where(np.isnan(mag), -np.inf, mag), axis=1, initial=1.0))
    slow = np.where(mag > 1e-6 * scale[:, None], mag, np.inf).min(axis=1, initial=np.inf)
    return np.minimum(w_min, factor * slow)


def upper_edge(poles, w_max: float, magnitude, w_cap: float, factor: float = ABOVE_FASTEST,
               n_probe: int = 64) -> tuple[float, float, float]:
    """How far above ``w_max`` (rad/s) the grid must reach: ``(w_top, w_peak, peak)``.

    ``|H|`` is probed (``magnitude(w)``) on ``n_probe`` log-spaced frequencies from ``w_max`` to
    ``min(w_cap, factor * max |pole|)`` and at the frequencies ``Im p`` of the poles in that range (where a
    lightly damped peak sits). If it rises anywhere above its value at ``w_max`` (a peak above the grid, where a
    crossing can have a lower gain than any below), ``w_top`` is the end of the probed range and ``w_peak``,
    ``peak`` the highest probe; else ``w_top = w_max`` (nothing above the grid needs it).
    """
    p = np.asarray(poles, dtype=complex).reshape(-1)
    mag = np.abs(p[np.isfinite(p)])
    top = min(float(w_cap), factor * float(mag.max(initial=0.0)))
    if not top > w_max:
        return float(w_max), float("nan"), float("nan")
    im = np.abs(p.imag[np.isfinite(p)])
    probe = np.unique(np.concatenate([np.geomspace(w_max, top, n_probe), im[(im > w_max) & (im < top)]]))
    with np.errstate(all="ignore"):
        m = np.abs(np.asarray(magnitude(probe)))
    if not (m.size > 1 and np.all(np.isfinite(m))):
        return float(w_max), float("nan"), float("nan")
    k = int(np.argmax(m[1:])) + 1
    if m[k] <= m[0] * (1.0 + 1e-9):
        return float(w_max), float("nan"), float("nan")
    return float(top), float(probe[k]), float(m[k])


#: Density of the extension below ``w_min`` relative to the base grid (the map refines where the response
#: changes fast, and the batched grid clusters points around every pole and zero).
EXTENSION_DENSITY = 0.25


def extension_points(w_lo: float, w_min: float, w_max: float, n: int) -> int:
    """Points of the extension from ``w_lo`` up to (not including) ``w_min`` (0 when ``w_lo >= w_min``)."""
    if not w_lo < w_min:
        return 0
    return max(2, math.ceil(EXTENSION_DENSITY * (int(n) - 1) * math.log(w_min / w_lo) / math.log(w_max / w_min)))


def extended_log_grid(w_lo: float, w_min: float, w_max: float, n: int) -> np.ndarray:
    """``n`` log-spaced frequencies from ``w_min`` to ``w_max`` (rad/s), preceded by log-spaced points from
    ``w_lo`` (when ``w_lo < w_min``, :func:`extension_points` of them)."""
    base = np.geomspace(w_min, w_max, int(n))
    if not w_lo < w_min:
        return base
    m = extension_points(w_lo, w_min, w_max, n)
    return np.concatenate([np.geomspace(w_lo, w_min, m + 1)[:-1], base])


#: a pencil eigenvalue larger than this times the largest pole magnitude (and than 1 rad/s) is an infinite zero
#: that rounding left finite (QZ returns them as huge finite numbers, e.g. 2e12 rad/s)
INFINITE_ZERO_FACTOR = 1e8


def poles_and_zeros(A, B, C, D) -> tuple[np.ndarray, np.ndarray]:
    """Poles and finite transmission zeros (rad/s) of a SISO state space (Rosenbrock pencil).

    The pencil's infinite eigenvalues can come out of QZ as huge finite numbers; those beyond
    :data:`INFINITE_ZERO_FACTOR` times the largest pole magnitude are dropped (they would otherwise set the
    scale below which :func:`lower_edge` ignores features, and hide the slow poles)."""
    import scipy.linalg

    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (A, B, C, D))
    k = A.shape[0]
    M = np.block([[A, B], [C, D]])
    E = np.zeros((k + 1, k + 1))
    E[:k, :k] = np.eye(k)
    with np.errstate(all="ignore"):
        zeros = scipy.linalg.eigvals(M, E)
    poles = np.linalg.eigvals(A)
    limit = INFINITE_ZERO_FACTOR * max(1.0, float(np.max(np.abs(poles), initial=0.0)))
    return poles, zeros[np.isfinite(zeros) & (np.abs(zeros) < limit)]


def cluster_points(features, offsets, w_lo, w_hi, width_floor: float = 0.0, max_rel_width: float = np.inf,
                   pad: float = np.nan) -> np.ndarray:
    """Grid points clustered around every oscillatory pole or zero ``sigma + j w0`` (``w0 > 0``), batched.

    A lightly damped feature turns the phase by up to pi within a few ``|sigma|`` of ``w0``; the points
    ``w0 + max(|sigma|, width_floor w0) * offsets`` resolve it whatever its damping (e.g. ``tan(theta)`` with
    ``theta`` uniform in (-pi/2, pi/2): equal phase steps of its factor).

    Parameters
    ----------
    features : complex ndarray, shape (n, F) or (F,)
    offsets : ndarray, shape (T,)
    w_lo, w_hi : float or ndarray of shape (n,)
        Only points strictly inside ``(w_lo, w_hi)`` (rad/s) are kept.
    width_floor : float
        Smallest half-width relative to ``w0``.
    max_rel_width : float
        Features wider than ``max_rel_width * w0`` (resolved by the base grid) get no cluster.
    pad : float
        Value of the points dropped (``nan``: drop them with ``np.isfinite``; ``w_hi``-like values keep a common
        length).

    Returns
    -------
    ndarray, shape (n, F * T)
    """
    z = np.asarray(features, dtype=complex)
    z = z.reshape(1, -1) if z.ndim == 1 else z
    off = np.asarray(offsets, dtype=float)
    w0 = z.imag
    lo = np.reshape(w_lo, (-1, 1, 1)) if np.ndim(w_lo) else w_lo
    hi = np.reshape(w_hi, (-1, 1, 1)) if np.ndim(w_hi) else w_hi
    with np.errstate(invalid="ignore", over="ignore"):
        width = np.maximum(np.abs(z.real), width_floor * np.abs(w0))
        osc = (w0 > 0) & (width <= max_rel_width * w0)
        pts = w0[:, :, None] + width[:, :, None] * off
        ok = osc[:, :, None] & (pts > lo) & (pts < hi)
    return np.where(ok, pts, pad).reshape(z.shape[0], -1)
