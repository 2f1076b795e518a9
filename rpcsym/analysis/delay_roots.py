"""Rightmost characteristic roots of the delayed closed loop.

Closing the loop ``H_nom(s) = C (sI - A)^-1 B`` with the uncertainty operator ``K(s) = G exp(-s tau)`` as a
negative feedback, ``u(t) = -G y(t - tau)``, gives the retarded delay differential equation

    x'(t) = A x(t) + A_1 x(t - tau),    A_1 = -G B C,

whose characteristic roots are the zeros of ``det(sI - A + G e^{-s tau} B C) = det(sI - A) (1 + G e^{-s tau}
H(s))``. They split into

* the *fixed* roots: eigenvalues of the uncontrollable or unobservable part of ``(A, B, C)`` (for the hover
  vehicle the attitude integrators at s = 0, which the seat acceleration does not see). They do not depend on
  ``G`` or ``tau`` and are reported separately (:attr:`DelayRoots.fixed`);
* the *loop* roots: the zeros of ``1 + G e^{-s tau} H(s)``, computed on a minimal realisation.

Method
------
1. **Spectral discretisation of the infinitesimal generator.** Because ``A_1 = -G B C`` has rank one, only
   the scalar ``v = C x`` needs a history. The equivalent system ``x' = A x - G B v(t - tau)`` has the state
   ``(x(t), v(t + theta))``, ``theta`` in ``[-tau, 0]``, and the generator ``d/dtheta`` on the history with the
   boundary value ``v(t + 0) = C x(t)``. Collocating the history at the ``N + 1`` Chebyshev extremal points
   ``theta_j = tau (cos(j pi / N) - 1) / 2`` (``theta_0 = 0``, ``theta_N = -tau``) with the Chebyshev
   differentiation matrix gives a matrix of size ``n + N`` (``n`` the minimal order) instead of the
   ``n (N + 1)`` of the generic method (Breda, Maset and Vermiglio 2005), with the same spectral accuracy:
   its eigenvalue ``lambda`` is exact up to the error of the collocation polynomial ``p`` (``p' = lambda p``
   at the ``N`` nodes, ``p(0) = 1``) as an approximation of ``exp(lambda theta)``.
2. **Order.** That error is below ~1e-8 for ``|lambda| tau <= N - 10`` (measured on the Lambert-W oracle
   ``s + a + G e^{-s tau} = 0``); the inaccurate eigenvalues lie outside that disc. The default order is
   ``N = ceil(rho tau) + 12``, with ``rho = 1.05 max(|open-loop poles|, w_c)`` and ``w_c`` the highest
   frequency where ``G |H(jw)| >= 1`` (a root with ``Re s >= 0`` needs ``G |H(s)| >= 1``): every unstable
   root and every root near an open-loop pole is inside the trusted disc ``|s| <= (N - 10) / tau``.
   Eigenvalues outside the disc are discarded (the generic n (N + 1) method has spurious ones just outside
   it too). If one of the ``n`` rightmost roots falls outside the disc, ``N`` is raised (x1.5 or to what
   they need) and the eigenvalues recomputed; ``N`` is capped at 1000 with a ``RuntimeWarning``.
3. **Newton polish.** Each trusted eigenvalue with ``Im >= 0`` is refined by Newton's method on
   ``f(s) = 1 + G e^{-s tau} H(s)``, ``f'(s) = G e^{-s tau} (H'(s) - tau H(s))``, with ``H`` and
   ``H' = -C (sI - A)^-2 B`` evaluated by back-substitution on the complex Schur form of the balanced
   minimal realisation, or by the Markov series ``sum_k C A^(k-1) B s^-k`` beyond 8 times the largest pole
   modulus (no cancellation at high frequency); the conjugates are mirrored, duplicates merged. The result
   is accurate to about 1e-12 relative (a start where Newton fails keeps its discretised value and is
   counted in :attr:`DelayRoots.unpolished`).

For ``tau = 0`` the roots are the eigenvalues of ``A - G B C`` (no discretisation).
"""
from __future__ import annotations

import math
import warnings
import weakref
from dataclasses import dataclass, field

import numpy as np

from rpcsym.core.limits import ORDER_MAX, ROOTS_MAX, check_delay, check_gain
import scipy.linalg

__all__ = ["DelaySystem", "DelayRoots", "delay_system", "rightmost_roots", "chebyshev_order",
           "UNSTABLE_ATOL"]

#: A root counts as unstable when its real part exceeds this (rad/s). Fixed roots at the origin that belong
#: to defective (Jordan) blocks are computed with errors of order sqrt(eps) ||A||, hence not 0.
UNSTABLE_ATOL = 1e-6

#: Markov series: terms beyond the relative degree, and the radius (in units of the largest pole modulus)
#: beyond which it replaces the Schur evaluation; (1/8)^36 ~ 3e-33.
_N_MARKOV = 36
_SERIES_FACTOR = 8.0

#: Relative rank tolerance of the controllability/observability staircase.
_RANK_RTOL = 1e-9

_CACHE: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


# --- the prepared system -------------------------------------------------------------------------------
def _staircase(A: np.ndarray, B: np.ndarray, rtol: float) -> tuple[np.ndarray, int]:
    """Orthogonal ``Q`` with ``Q^T A Q = [[Ac, *], [0, Anc]]``, ``Q^T B = [Bc; 0]``; returns ``Q, nc``."""
    n = A.shape[0]
    Q = np.eye(n)
    At = A.copy()
    scale_a = max(np.linalg.norm(A, 2), np.finfo(float).tiny)
    block = B.copy()
    scale = max(np.linalg.norm(B, 2), np.finfo(float).tiny)
    k = 0
    while k < n:
        U, sv, _ = np.linalg.svd(block, full_matrices=True)
        r = int(np.sum(sv > rtol * scale))
        if r == 0:
            break
        T = np.eye(n)
        T[k:, k:] = U
        At = T.T @ At @ T
        Q = Q @ T
        block = At[k + r:, k:k + r]
        k += r
        scale = scale_a
    return Q, k


def _balance(A, B, C):
    """``(D^-1 A D, D^-1 B, C D)`` with the power-of-two diagonal ``D`` of ``scipy.linalg.matrix_balance``."""
    if A.shape[0] == 0:
        return A, B, C
    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    return A * (1.0 / scale)[:, None] * scale[None, :], B / scale[:, None], C * scale[None, :]


def _minimal(A, B, C, rtol=_RANK_RTOL):
    """Minimal realisation ``(Am, Bm, Cm)`` and the eigenvalues of the removed (fixed) part."""
    Q, nc = _staircase(A, B, rtol)
    At, Bt, Ct = Q.T @ A @ Q, Q.T @ B, C @ Q
    fixed = [np.linalg.eigvals(At[nc:, nc:])] if nc < A.shape[0] else []
    Ac, Bc, Cc = At[:nc, :nc], Bt[:nc], Ct[:, :nc]
    Q2, no = _staircase(Ac.T, Cc.T, rtol)
    Ao, Bo, Co = Q2.T @ Ac @ Q2, Q2.T @ Bc, Cc @ Q2
    if no < nc:
        fixed.append(np.linalg.eigvals(Ao[no:, no:]))
    fixed = np.concatenate(fixed) if fixed else np.zeros(0, complex)
    return Ao[:no, :no], Bo[:no], Co[:, :no], fixed.astype(complex)


class DelaySystem:
    """A strictly proper SISO loop ``H(s) = C (sI - A)^-1 B`` prepared for delayed-feedback analysis.

    Holds a minimal realisation (orthogonal staircase, relative rank tolerance 1e-9), its complex Schur
    form for fast exact evaluation of ``H`` and ``H'``, the fixed roots (eigenvalues of the removed
    uncontrollable/unobservable part) and the open-loop poles.

    Parameters
    ----------
    A, B, C : array_like
        Shapes (n, n), (n, 1), (1, n).
    D : array_like, optional
        Must be zero: a feedthrough would make the delayed loop neutral, not retarded.

    Raises
    ------
    ValueError
        Wrong shapes, non-finite entries, a non-zero ``D``, or a loop with ``H = 0``.
    """

    def __init__(self, A, B, C, D=None):
        A = np.atleast_2d(np.asarray(A, dtype=float))
        B = np.asarray(B, dtype=float)
        C = np.asarray(C, dtype=float)
        B = B.reshape(-1, 1) if B.ndim == 1 else B
        C = C.reshape(1, -1) if C.ndim == 1 else C
        n = A.shape[0]
        if A.ndim != 2 or A.shape != (n, n):
            raise ValueError(f"A: must be a square matrix, got shape {A.shape}")
        if B.shape != (n, 1):
            raise ValueError(f"B: must have shape ({n}, 1) (SISO loop), got {B.shape}")
        if C.shape != (1, n):
            raise ValueError(f"C: must have shape (1, {n}) (SISO loop), got {C.shape}")
        for name, m in (("A", A), ("B", B), ("C", C)):
            if not np.all(np.isfinite(m)):
                raise ValueError(f"{name}: entries must be finite")
        if D is not None:
            D = np.asarray(D, dtype=float)
            if D.size != 1:
                raise ValueError(f"D: must be 1x1 (SISO loop), got shape {D.shape}")
            if D.reshape(()) != 0.0:
                raise ValueError(f"D: must be 0 (strictly proper loop; a feedthrough makes the delayed loop "
                                 f"neutral), got {float(D.reshape(())):g}")
        self.A, self.B, self.C = A, B, C
        self.open_loop_poles = np.linalg.eigvals(A)
        # diagonal balancing (exact similarity in floating point) before the rank decisions and the Schur form:
        # it keeps companion-like realisations from losing digits
        Ab, Bb, Cb = _balance(A, B, C)
        Am, Bm, Cm, fixed = _minimal(Ab, Bb, Cb)
        if Am.shape[0]:
            Am, Bm, Cm = _balance(Am, Bm, Cm)
        if Am.shape[0] == 0:
            raise ValueError("A, B, C: the loop transfer function is identically zero (no controllable and "
                             "observable state)")
        self.Am, self.Bm, self.Cm = Am, Bm, Cm
        self.fixed = fixed
        T, Z = scipy.linalg.schur(Am.astype(complex), output="complex")
        self._T = T
        self._diag = np.diag(T).copy()
        self._b = (Z.conj().T @ Bm)[:, 0]
        self._c = (Cm @ Z)[0]
        self.poles = self._diag.copy()
        self._residues = _modal_residues(T, self._b, self._c)
        # Markov parameters M_k = C A^(k-1) B: H(s) = sum_k M_k s^-k for |s| > rho(A). The first non-zero one
        # gives the relative degree m and the asymptote H ~ M_m / s^m; the exactly-zero ones are set to 0.
        v = Bm[:, 0].copy()
        markov = []
        m = None
        for k in range(1, Am.shape[0] + _N_MARKOV + 1):
            mk = float(Cm[0] @ v)
            if m is None and abs(mk) <= 1e-12 * np.linalg.norm(Cm) * np.linalg.norm(v) and k <= Am.shape[0]:
                mk = 0.0
            elif m is None:
                m = k
            markov.append(mk)
            v = Am @ v
            if m is not None and k >= m + _N_MARKOV:
                break
        self.relative_degree = int(m)
        self.markov = markov[m - 1]
        self._markov = np.array(markov)
        #: Beyond this modulus H is evaluated by its Markov series (exact to rounding, no cancellation).
        self.series_radius = _SERIES_FACTOR * float(np.max(np.abs(self._diag)))

    @property
    def order(self) -> int:
        """Order of the minimal realisation."""
        return self.Am.shape[0]

    def __repr__(self) -> str:
        return f"DelaySystem(order {self.A.shape[0]}, minimal {self.order}, {self.fixed.size} fixed roots)"

    def _solve(self, s: np.ndarray, derivative: bool):
        far = np.abs(s) > self.series_radius
        if np.any(far):
            H = np.empty(s.shape, dtype=complex)
            dH = np.empty(s.shape, dtype=complex) if derivative else None
            Hn, dHn = self._solve_schur(s[~far], derivative)
            H[~far] = Hn
            z = 1.0 / s[far]
            M = self._markov
            acc = np.zeros(z.shape, dtype=complex)
            for mk in M[::-1]:  # sum_k M_k z^k, Horner
                acc = (acc + mk) * z
            H[far] = acc
            if derivative:
                dH[~far] = dHn
                k = np.arange(1, M.size + 1)
                acc = np.zeros(z.shape, dtype=complex)
                for kk, mk in zip(k[::-1], M[::-1]):  # d/ds sum M_k s^-k = -sum k M_k z^(k+1)
                    acc = (acc + kk * mk) * z
                dH[far] = -acc * z
            return H, dH
        return self._solve_schur(s, derivative)

    def _solve_schur(self, s: np.ndarray, derivative: bool):
        T, d = self._T, self._diag
        n = d.size
        shape = s.shape
        s = s.reshape(-1)
        X = np.empty((n, s.size), dtype=complex)
        X[n - 1] = self._b[n - 1] / (s - d[n - 1])
        for i in range(n - 2, -1, -1):
            X[i] = (self._b[i] + T[i, i + 1:] @ X[i + 1:]) / (s - d[i])
        H = (self._c @ X).reshape(shape)
        if not derivative:
            return H, None
        Y = np.empty_like(X)
        Y[n - 1] = X[n - 1] / (s - d[n - 1])
        for i in range(n - 2, -1, -1):
            Y[i] = (X[i] + T[i, i + 1:] @ Y[i + 1:]) / (s - d[i])
        return H, -(self._c @ Y).reshape(shape)

    def _newton_response(self, s: np.ndarray):
        """``H`` and ``H'`` at the Newton iterates (1-D ``s``): the partial fractions ``sum_k r_k / (s - p_k)`` on
        the Schur poles where the modal basis is well conditioned (one vectorised expression), else the Schur
        back-substitution; beyond :attr:`series_radius` the Markov series (as :meth:`response_and_derivative`)."""
        r = self._residues
        if r is None or np.any(np.abs(s) > self.series_radius):
            return self.response_and_derivative(s)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / (s[:, None] - self._diag[None, :])
            return inv @ r, -(inv * inv) @ r

    def response(self, s) -> np.ndarray:
        """``H(s)`` at complex ``s`` (rad/s), shape of ``s``."""
        s = np.asarray(s, dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._solve(s, False)[0]

    def response_and_derivative(self, s) -> tuple[np.ndarray, np.ndarray]:
        """``H(s)`` and ``dH/ds``, shape of ``s``."""
        s = np.asarray(s, dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._solve(s, True)

    def delay_matrices(self, gain: float) -> tuple[np.ndarray, np.ndarray]:
        """``A`` and ``A_1 = -G B C`` of ``x' = A x + A_1 x(t - tau)`` (full, non-minimal state)."""
        return self.A, -float(gain) * (self.B @ self.C)

    @property
    def _wc_grid(self):
        g = getattr(self, "_wc_cache", None)
        if g is None:
            mags = np.abs(np.concatenate([self.poles, self.open_loop_poles]))
            hi = max(float(np.max(mags)) if mags.size else 1.0, 1e-3)
            lo = max(float(np.min(mags[mags > 0])) if np.any(mags > 0) else 1.0, 1e-6)
            w = np.unique(np.concatenate([np.geomspace(lo * 1e-3, hi * 1e3, 1500),
                                          np.abs(self.poles.imag[self.poles.imag != 0])]))
            g = (w, np.abs(self.response(1j * w)))
            self._wc_cache = g
        return g

    def crossover_bound(self, gain: float) -> float:
        """Highest frequency (rad/s) where ``gain |H(jw)| >= 1`` on a grid, with the asymptote beyond it; 0 if none."""
        w, mag = self._wc_grid
        above = np.nonzero(gain * mag >= 1.0)[0]
        if above.size == 0:
            return 0.0
        if above[-1] == w.size - 1:  # beyond the grid: |H| ~ |markov| / w^m
            return float((gain * abs(self.markov)) ** (1.0 / self.relative_degree))
        return float(w[above[-1] + 1])


def delay_system(system) -> DelaySystem:
    """A :class:`DelaySystem` from a loop-like object or arrays.

    Parameters
    ----------
    system : DelaySystem, loop-like or tuple
        A :class:`DelaySystem` (returned as is); an object with ``state_space()`` returning ``(A, B, C, D)``
        (e.g. :class:`rpcsym.model.loops.Loop`; the prepared system is cached per object); an object with a
        ``loop`` attribute (e.g. a stability map); or a tuple ``(A, B, C)`` or ``(A, B, C, D)``.

    Raises
    ------
    ValueError
        Anything else, or an invalid state space.
    """
    if isinstance(system, DelaySystem):
        return system
    if isinstance(system, (tuple, list)):
        if len(system) not in (3, 4):
            raise ValueError(f"system: a tuple must be (A, B, C) or (A, B, C, D), got {len(system)} items")
        return DelaySystem(*system)
    if not hasattr(system, "state_space") and hasattr(system, "loop"):
        system = system.loop
    if hasattr(system, "state_space"):
        try:
            cached = _CACHE.get(system)
        except TypeError:
            cached = None
        if cached is not None:
            return cached
        prepared = DelaySystem(*system.state_space())
        try:
            _CACHE[system] = prepared
        except TypeError:
            pass
        return prepared
    raise ValueError(f"system: expected a loop with state_space(), a DelaySystem or (A, B, C), "
                     f"got {type(system).__name__}")


def check_gain_delay(gain, delay) -> tuple[float, float]:
    """Validated scalar ``(gain, delay)``: gain in ``[0, GAIN_MAX]``, delay in ``[0, DELAY_MAX_S]`` (the size
    policy, :mod:`rpcsym.core.limits`); ``ValueError`` naming the field otherwise."""
    return check_gain("gain", gain), check_delay("delay", delay)


#: largest condition number of the modal basis of the Schur form for which Newton evaluates H in partial fractions
_MODAL_COND_MAX = 1e6


def _modal_residues(T: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray | None:
    """Residues ``r_k`` of ``c (sI - T)^-1 b = sum_k r_k / (s - T_kk)`` for an upper-triangular ``T``, or None when
    its eigenvector basis is ill conditioned (near-repeated poles: partial fractions lose digits there)."""
    n = T.shape[0]
    d = np.diag(T)
    V = np.eye(n, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(1, n):  # eigenvector k of T: V[k, k] = 1, back-substitution above it
            for i in range(k - 1, -1, -1):
                V[i, k] = -(T[i, i + 1:k + 1] @ V[i + 1:k + 1, k]) / (d[i] - d[k])
    if not np.all(np.isfinite(V)):
        return None
    V /= np.linalg.norm(V, axis=0)
    if np.linalg.cond(V) > _MODAL_COND_MAX:
        return None
    return (c @ V) * np.linalg.solve(V, b)


# --- spectral discretisation --------------------------------------------------------------------------
def _cheb(N: int) -> np.ndarray:
    """Chebyshev differentiation matrix on the N+1 extremal points cos(j pi / N) (Trefethen)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.ones(N + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(N + 1)
    dX = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (dX + np.eye(N + 1))
    return D - np.diag(D.sum(axis=1))


_CHEB_CACHE: dict[int, np.ndarray] = {}

#: Trusted radius of the order-N discretisation: ``|lambda| tau <= N - _TRUST_MARGIN``.
_TRUST_MARGIN = 10
_ORDER_EXTRA = 12
_ORDER_MAX = ORDER_MAX
#: Below this ``rho tau`` (largest loop frequency times the delay) the delay is treated by polishing the undelayed
#: roots instead of the collocation (whose ~2/tau entries would swamp the spectrum).
_TINY_DELAY = 1e-6


def chebyshev_order(system, gain: float, delay: float) -> int:
    """Default discretisation order ``N = ceil(rho tau) + 12`` (see the module docstring)."""
    sys_ = delay_system(system)
    gain, delay = check_gain_delay(gain, delay)
    rho = 1.05 * max(float(np.max(np.abs(sys_.poles))), sys_.crossover_bound(gain))
    return int(min(_ORDER_MAX, math.ceil(rho * delay) + _ORDER_EXTRA))


def discretised_generator(system, gain: float, delay: float, order: int) -> np.ndarray:
    """The ``(n + N) x (n + N)`` collocation matrix of the delayed loop (minimal state, N = ``order``)."""
    sys_ = delay_system(system)
    N = int(order)
    Dc = _CHEB_CACHE.get(N)
    if Dc is None:
        Dc = _CHEB_CACHE.setdefault(N, _cheb(N))
    Dt = (2.0 / delay) * Dc
    n = sys_.order
    M = np.zeros((n + N, n + N))
    M[:n, :n] = sys_.Am
    M[:n, n + N - 1] = -gain * sys_.Bm[:, 0]
    M[n:, :n] = np.outer(Dt[1:, 0], sys_.Cm[0])
    M[n:, n:] = Dt[1:, 1:]
    return M


# --- Newton ---------------------------------------------------------------------------------------------
def _newton(sys_: DelaySystem, gain: float, delay: float, s0: np.ndarray, tol: float = 1e-13,
            maxiter: int = 40) -> tuple[np.ndarray, np.ndarray]:
    s = s0.astype(complex).copy()
    done = np.zeros(s.shape, bool)
    real = s.imag == 0
    for _ in range(maxiter):
        act = np.nonzero(~done)[0]
        if act.size == 0:
            break
        sa = s[act]
        H, dH = sys_._newton_response(sa)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            q = gain * np.exp(-sa * delay) * H
            step = (1.0 + q) / (q * (dH / H - delay))
        step = np.where(real[act], step.real, step)
        bad = ~np.isfinite(step)
        step[bad] = 0.0
        s[act] = sa - step
        fin = np.abs(step) <= tol * np.maximum(1.0, np.abs(s[act]))
        done[act[fin & ~bad]] = True
        s[act[bad]] = np.nan
        done[act[bad]] = True
    ok = done & np.isfinite(s)
    return s, ok


def _dedupe(s: np.ndarray, rtol: float = 1e-8) -> np.ndarray:
    out: list[complex] = []
    for z in s[np.argsort(-s.real)]:
        if not any(abs(z - y) <= rtol * max(1.0, abs(z)) for y in out):
            out.append(z)
    return np.array(out, dtype=complex)


def _sort(s: np.ndarray) -> np.ndarray:
    return s[np.lexsort((-s.imag, -np.round(s.real, 12)))]


# --- result ----------------------------------------------------------------------------------------------
@dataclass
class DelayRoots:
    """Characteristic roots of the delayed closed loop at one ``(delay, gain)``.

    Attributes
    ----------
    roots : ndarray, complex
        The rightmost loop roots (zeros of ``1 + G e^{-s tau} H(s)``), rad/s, sorted by decreasing real part
        (a conjugate pair: positive imaginary part first).
    unstable_count : int
        Number of characteristic roots with ``Re s > UNSTABLE_ATOL`` (all loop roots found, plus the
        unstable fixed roots); each root of a conjugate pair counts once.
    fixed : ndarray, complex
        Roots not moved by the loop (uncontrollable or unobservable modes of ``(A, B, C)``).
    gain, delay : float
        ``G`` (-) and ``tau`` (s).
    order : int
        Chebyshev order ``N`` used (0 for ``tau = 0``).
    residual : ndarray
        ``|1 + G e^{-s tau} H(s)|`` at :attr:`roots`.
    all_roots : ndarray, complex
        Every polished loop root inside the trusted disc, sorted like :attr:`roots`.
    unpolished : int
        Roots where Newton did not converge (kept at their discretised value; normally 0).
    """

    roots: np.ndarray
    unstable_count: int
    fixed: np.ndarray
    gain: float
    delay: float
    order: int
    residual: np.ndarray
    all_roots: np.ndarray = field(repr=False)
    unpolished: int = 0

    @property
    def rightmost(self) -> complex:
        """The rightmost loop root."""
        return complex(self.roots[0])

    def to_dict(self) -> dict:
        """JSON-ready: roots as ``{"real", "imag"}`` (rad/s) rightmost first, the unstable count, the fixed roots."""
        def pairs(z):
            return [{"real": float(r.real), "imag": float(r.imag)} for r in z]

        return {"gain": self.gain, "delay_s": self.delay, "roots": pairs(self.roots),
                "unstable_count": int(self.unstable_count), "fixed": pairs(_sort(self.fixed)),
                "order": int(self.order)}


def rightmost_roots(system, gain: float, delay: float, n: int = 10, order: int | None = None) -> DelayRoots:
    """Rightmost characteristic roots of ``x' = A x - G B C x(t - tau)``.

    Parameters
    ----------
    system : loop-like, DelaySystem or (A, B, C)
        The open loop ``H_nom``; see :func:`delay_system`.
    gain : float
        ``G_Y >= 0`` (-).
    delay : float
        ``tau_Y >= 0`` (s).
    n : int
        Number of loop roots to return (a conjugate pair cut by ``n`` is completed), >= 1.
    order : int, optional
        Chebyshev order ``N`` (>= 2); default :func:`chebyshev_order`, raised automatically when one of
        the ``n`` rightmost roots lies outside the trusted disc ``|s| <= (N - 10) / tau``. A given
        ``order`` is used as is.

    Returns
    -------
    DelayRoots

    Raises
    ------
    ValueError
        Negative or non-finite gain or delay, ``n < 1``, ``order < 2``.

    Examples
    --------
    >>> import numpy as np
    >>> r = rightmost_roots(([[-1.0]], [[1.0]], [[1.0]]), gain=2.0, delay=0.5)
    >>> bool(abs(r.rightmost + 1 + 2 * np.exp(-0.5 * r.rightmost)) < 1e-12)
    True
    """
    sys_ = delay_system(system)
    gain, delay = check_gain_delay(gain, delay)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= ROOTS_MAX:
        raise ValueError(f"n: value {n!r} outside the allowed range: an integer in [1, {ROOTS_MAX}]")
    if order is not None and (isinstance(order, bool) or not isinstance(order, (int, np.integer))
                              or not 2 <= order <= ORDER_MAX):
        raise ValueError(f"order: value {order!r} outside the allowed range: an integer in [2, {ORDER_MAX}]")
    if delay > 0 and gain > 0 and order is None:
        # refuse, before any work, a loop whose crossing band lies beyond the trusted disc of the largest order:
        # its unstable roots could not all be found (the answer would be a confident undercount)
        rho = 1.05 * sys_.crossover_bound(gain)
        need = math.ceil(rho * delay) + _ORDER_EXTRA
        if need > ORDER_MAX:
            raise ValueError(f"delay: tau_Y = {delay:g} s at G_Y = {gain:g} needs a Chebyshev order {need} > "
                             f"{ORDER_MAX} (roots up to |s| = {rho:.4g} rad/s); allowed for this loop: tau_Y <= "
                             f"{(ORDER_MAX - _ORDER_EXTRA) / rho:.4g} s")

    rho = 1.05 * max(float(np.max(np.abs(sys_.poles), initial=0.0)), sys_.crossover_bound(gain)) if gain else 0.0
    if delay == 0.0 or gain == 0.0 or rho * delay < _TINY_DELAY:
        # no delay, or one so short against the loop's time scales that the collocation matrix (~2/tau) would
        # swamp the spectrum: the roots are those of the undelayed loop, polished on the delayed equation (the
        # delay's extra roots lie at Re s ~ log(tau)/tau, far in the left half-plane)
        ev = np.linalg.eigvals(sys_.Am - gain * (sys_.Bm @ sys_.Cm))
        ev = np.where(np.abs(ev.imag) <= 1e-12 * np.maximum(1.0, np.abs(ev)), ev.real + 0j, ev)
        unpolished = 0
        if delay > 0.0 and gain > 0.0 and ev.size:
            real = np.abs(ev.imag) == 0
            start = np.concatenate([ev[real], ev[~real & (ev.imag > 0)]])
            s, ok = _newton(sys_, gain, delay, start)
            s = np.where(ok, s, start)
            unpolished = int(np.sum(~ok))
            s = np.where(np.abs(s.imag) <= 1e-12 * np.maximum(1.0, np.abs(s)), s.real + 0j, s)
            s = _dedupe(s)
            ev = np.concatenate([s, s[s.imag > 0].conj()])
        found = _sort(ev)
        used = 0
    else:
        auto = order is None
        N = chebyshev_order(sys_, gain, delay) if auto else int(order)
        while True:
            ev = np.linalg.eigvals(discretised_generator(sys_, gain, delay, N))
            trust = (N - _TRUST_MARGIN) / delay if auto else np.inf
            ev = ev[np.abs(ev) <= max(trust, 0.0)] if auto else ev
            scale = np.maximum(1.0, np.abs(ev))
            real = np.abs(ev.imag) <= 1e-9 * scale
            start = np.concatenate([ev[real].real + 0j, ev[~real & (ev.imag > 0)]])
            s, ok = _newton(sys_, gain, delay, start)
            # a start where Newton did not converge keeps its (trusted, ~1e-8 accurate) discretised value
            s = np.where(ok, s, start)
            unpolished = int(np.sum(~ok))
            s = np.where(np.abs(s.imag) <= 1e-12 * np.maximum(1.0, np.abs(s)), s.real + 0j, s)
            s = _dedupe(s)
            upper = s[s.imag > 0]
            found = _sort(np.concatenate([s, upper.conj()]))
            if not auto or N >= _ORDER_MAX:
                break
            top = found[:n]
            reach = float(np.max(np.abs(top))) * delay if top.size else 0.0
            if found.size >= n and reach <= N - _TRUST_MARGIN:
                break
            N = int(min(_ORDER_MAX, max(math.ceil(1.5 * N), math.ceil(reach) + _TRUST_MARGIN + 2)))
        used = N
        need = math.ceil(1.05 * sys_.crossover_bound(gain) * delay) + _ORDER_EXTRA
        if auto and N >= _ORDER_MAX and (need > N or found.size < n):
            warnings.warn(f"rightmost_roots: the Chebyshev order reached its maximum {_ORDER_MAX}; roots beyond "
                          f"|s| = {(N - _TRUST_MARGIN) / delay:.4g} rad/s are not computed and unstable_count may be "
                          f"low (G = {gain:g}, tau = {delay:g} s)", RuntimeWarning, stacklevel=2)
    k = min(n, found.size)
    if 0 < k < found.size and found[k - 1].imag > 0 and np.isclose(found[k].conj(), found[k - 1]):
        k += 1
    roots = found[:k]
    with np.errstate(over="ignore", invalid="ignore"):
        residual = np.abs(1.0 + gain * np.exp(-roots * delay) * sys_.response(roots))
    unstable = int(np.sum(found.real > UNSTABLE_ATOL) + np.sum(sys_.fixed.real > UNSTABLE_ATOL))
    return DelayRoots(roots=roots, unstable_count=unstable, fixed=sys_.fixed.copy(), gain=gain, delay=delay,
                      order=used, residual=residual, all_roots=found, unpolished=unpolished)
