"""Branches of the stability map on frequency grids, for one case or many (docs/model.md sec. 14).

For every frequency ``w > 0`` the loop ``G exp(-j w tau) H(jw) = -1`` is marginal on the branches
``G_hat(w) = 1/|H(jw)|``, ``tau_hat_k(w) = (phi(w) - pi + 2 pi k)/w`` (``phi`` the unwrapped phase, principal
at the lowest grid frequency). This module holds the one implementation of

* the crossings of a delay by the branches (bracketed where ``floor((phi - pi - tau w)/2 pi)`` changes between
  grid neighbours, plus tangential pairs around extrema of ``phi - tau w`` that the floors miss), solved on the
  continuous branch function;
* the critical gain (the smallest ``G_hat`` over the crossings of a delay);
* the lowest point of the map (the five highest grid peaks of ``|H|`` refined, the highest refined one taken).

Every case has its own grid (rows of ``(n_cases, N)`` arrays, non-decreasing; repeated frequencies are
ignored). The response between grid points comes from an *evaluator* ``ev(x, rows, order) -> (H, L1, L2)``:
``H(j x)`` of the cases ``rows`` and, for ``order`` 1 and 2, ``L1 = H'/H`` and ``L2 = dL1/ds`` at ``s = j x``
(``None`` where the evaluator cannot give them; then a difference quotient or a derivative-free step is used).
All root finding is :func:`rpcsym.core.rootfind.solve_brackets`.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from rpcsym.core.rootfind import solve_brackets

__all__ = ["BranchGrid", "N_PEAKS"]

_TWO_PI = 2.0 * np.pi
#: Number of the highest grid peaks of ``|H|`` refined by :meth:`BranchGrid.peaks`.
N_PEAKS = 5
#: Up to this many delays the crossings are bracketed one delay at a time on the whole grid; above, by a sorted
#: search of the delays on the (interval, branch) pairs (the same brackets; cheaper for many delays).
FEW_DELAYS = 8
#: Largest number of entries of one piece of brackets (and of one block of grid rows): bounds the memory of the
#: crossings whatever the delays, the frequency range and the number of cases (about 100 bytes per entry).
PIECE = 1 << 19


def _ranks(n_each):
    """``0, 1, ..., n-1`` for each ``n`` of ``n_each``, concatenated."""
    n_each = np.asarray(n_each, dtype=np.int64)
    return np.arange(int(n_each.sum()), dtype=np.int64) - np.repeat(np.cumsum(n_each) - n_each, n_each)


def _pieces_of(sizes, budget: int | None = None):
    """``(lo, hi)`` index ranges of ``sizes`` whose sums stay within ``budget`` (default :data:`PIECE`; one item
    larger than the budget is a piece alone)."""
    budget = PIECE if budget is None else budget
    sizes = np.asarray(sizes, dtype=np.int64)
    if sizes.size == 0:
        return []
    total = np.cumsum(sizes)
    bounds, lo = [], 0
    while lo < sizes.size:
        base = total[lo - 1] if lo else 0
        hi = int(np.searchsorted(total, base + budget, side="right"))
        hi = max(hi, lo + 1)
        bounds.append((lo, hi))
        lo = hi
    return bounds


class BranchGrid:
    """The branches of one or many stability maps on their frequency grids.

    Parameters
    ----------
    omega : ndarray, shape (n, N)
        Grid of each case (rad/s), non-decreasing.
    response : ndarray, complex, shape (n, N)
        ``H(j omega)``.
    evaluate : callable
        ``evaluate(x, rows, order) -> (H, L1, L2)``, see the module docstring.
    order : int
        Highest derivative order the evaluator gives (0, 1 or 2); with 1 or more the crossings take Newton steps.
    log_derivative : callable, optional
        ``log_derivative(x, rows) -> L1`` for an evaluator of order 0 (e.g. a loop's ``derivative()``, dearer than
        its response); default a central difference.

    Attributes
    ----------
    phase, gain : ndarray, shape (n, N)
        Unwrapped ``arg H`` (rad) and ``G_hat = 1/|H|``.
    max_step : ndarray, shape (n,)
        Largest phase change between neighbouring grid points (rad).
    """

    def __init__(self, omega, response, evaluate: Callable, order: int = 0, log_derivative: Callable | None = None):
        w = np.asarray(omega, dtype=float)
        H = np.asarray(response, dtype=complex)
        self.omega, self.response, self.evaluate, self.order = w, H, evaluate, int(order)
        self.log_derivative = log_derivative
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.angle(H[:, 1:] / H[:, :-1])
            self.gain = 1.0 / np.abs(H)
        self.distinct = w[:, 1:] > w[:, :-1]
        step = np.where(self.distinct, step, 0.0)
        self.finite = np.all(np.isfinite(step), axis=1)
        step = np.nan_to_num(step)
        self.max_step = np.abs(step).max(axis=1, initial=0.0)
        self.phase = np.angle(H[:, :1]) + np.concatenate([np.zeros((w.shape[0], 1)), np.cumsum(step, axis=1)], axis=1)
        self._slopes = None

    @property
    def cases(self) -> int:
        return self.omega.shape[0]

    # --- the continuous branch function -----------------------------------------------------
    def phase_at(self, x, rows, ref, order: int = 0):
        """Unwrapped phase, ``H``, ``L1``, ``L2`` at ``x`` (rad/s) of cases ``rows``, continuous from grid
        point ``ref``."""
        H, L1, L2 = self.evaluate(x, rows, min(order, self.order))
        ph = self.phase[rows, ref] + np.angle(H / self.response[rows, ref])
        return ph, H, L1, L2

    def log_slope(self, x, rows, order: int = 1):
        """``L1`` and (``order`` 2, when the evaluator gives it) ``L2`` at ``j x``; a central difference in
        ``s`` where the evaluator gives no derivative."""
        if self.order >= 1:
            H, L1, L2 = self.evaluate(x, rows, min(order, self.order))
            return H, L1, L2
        H = self.evaluate(x, rows, 0)[0]
        if self.log_derivative is not None:
            return H, self.log_derivative(x, rows), None
        h = 1e-6 * x
        Hp = self.evaluate(x + h, rows, 0)[0]
        Hm = self.evaluate(x - h, rows, 0)[0]
        return H, (Hp - Hm) / (2j * h) / H, None

    # --- crossings ----------------------------------------------------------------------------
    def crossings(self, taus, prune: float | None = None):
        """Every crossing of every case with the delays ``taus`` (1-D, s).

        Parameters
        ----------
        taus : ndarray, shape (d,)
        prune : float, optional
            Solve only the brackets whose smaller end gain is below ``prune`` times the smallest larger end
            gain of their (case, delay): they alone can hold the critical gain (valid when the grid resolves
            the response).

        Returns
        -------
        case, j, w, G, k : ndarray
            Per crossing: case row, delay index, frequency (rad/s), ``G_hat``, branch index.

        Notes
        -----
        Grid interval ``[w_i, w_i+1]`` holds a crossing of integer ``m`` of ``g = (phi - pi - tau w)/2 pi`` (branch
        ``k = -m``) exactly when ``tau`` lies in the half-open interval between ``tau_m(w_i)`` and ``tau_m(w_i+1)``,
        ``tau_m(w) = (phi(w) - pi - 2 pi m)/w``. The brackets are found one delay at a time on the grid (cost
        ``d x N``) or, when that is dearer, by a sorted search of the delays on the (interval, branch) pairs
        (cost the number of pairs, ``~ (tau_max - tau_min) x sum f``). Memory is bounded: the brackets are made
        in pieces of at most :data:`PIECE` entries (blocks of cases, delays, pairs), and with ``prune`` each
        piece keeps only the brackets that can still hold a critical gain.
        """
        taus = np.asarray(taus, dtype=float).reshape(-1)
        d = taus.size
        order = np.argsort(taus, kind="stable")
        ts = taus[order]
        upper = np.full(self.cases * d, np.inf) if prune is not None else None
        parts = []
        for piece in self._pieces(ts):
            case, js = piece[0], piece[1]
            j = order[js]
            piece = (case, j) + tuple(piece[2:])
            if upper is not None and case.size:
                pair = case * d + j
                np.minimum.at(upper, pair, piece[9])
                keep = piece[8] <= prune * upper[pair]  # a superset of the final choice (upper only falls)
                piece = tuple(v[keep] for v in piece)
            parts.append(piece)
        if parts:
            case, j, a, b, ref, m, fa, fb, glo, ghi = (np.concatenate(v) for v in zip(*parts))
        else:
            case, j, ref = (np.zeros(0, dtype=np.int64) for _ in range(3))
            a, b, m, fa, fb, glo, ghi = (np.zeros(0) for _ in range(7))
        if upper is not None and case.size:
            keep = glo <= prune * upper[case * d + j]
            case, j, a, b, ref, m, fa, fb = (v[keep] for v in (case, j, a, b, ref, m, fa, fb))
        x = self._solve(case, taus[j], a, b, ref, m, fa, fb)
        H = self.evaluate(x, case, 0)[0] if case.size else np.zeros(0, dtype=complex)
        with np.errstate(divide="ignore"):
            return case, j, x, 1.0 / np.abs(H), -m

    # --- the brackets, in pieces of bounded size ----------------------------------------------------
    def _pieces(self, ts):
        """Every bracket (floors and tangential pairs) for the sorted delays ``ts``, as tuples ``(case, js, a, b,
        ref, m, fa, fb, glo, ghi)`` of at most about :data:`PIECE` entries (``js`` indexes ``ts``)."""
        nc, N = self.omega.shape
        block = max(1, PIECE // max(N, 1))
        for r0 in range(0, nc, block):
            rows = np.arange(r0, min(nc, r0 + block))
            c = (self.phase[rows] - np.pi) / _TWO_PI
            wn = self.omega[rows] / _TWO_PI
            if ts.size > FEW_DELAYS:
                count, m_lo = self._pair_counts(rows, ts, c, wn)
                if count.sum() <= ts.size * count.size:  # the sorted search is cheaper than one pass per delay
                    yield from self._sorted_search(rows, ts, c, wn, count, m_lo)
                    yield from self._tangential(rows, ts, np.arange(ts.size))
                    continue
            for j, t in enumerate(ts):
                yield from self._floors_at(float(t), j, rows, c, wn)
                yield from self._tangential(rows, ts[j:j + 1], np.array([j]))

    def _pair_counts(self, rows, ts, c, wn):
        """Number of integers ``m`` with ``tau_m`` in ``[ts[0], ts[-1]]`` at one end of every interval (rows
        ``rows``; ``g`` decreasing in tau), and the lowest one."""
        t0, t1 = ts[0], ts[-1]
        ca, cb, wa, wb = c[:, :-1], c[:, 1:], wn[:, :-1], wn[:, 1:]
        m_lo = np.ceil(np.minimum(ca - t1 * wa, cb - t1 * wb))
        m_hi = np.floor(np.maximum(ca - t0 * wa, cb - t0 * wb))
        count = np.where(self.distinct[rows], np.maximum(m_hi - m_lo + 1, 0), 0).astype(np.int64)
        return count, m_lo

    def _sorted_search(self, rows, ts, c, wn, count, m_lo):
        """Brackets of many delays by a sorted search on the (interval, branch) pairs, in pieces."""
        w, g = self.omega[rows], self.gain[rows]
        r, i = np.nonzero(count)
        n_pairs = count[r, i]
        for lo, hi in _pieces_of(n_pairs):
            rr, ii, n_each = r[lo:hi], i[lo:hi], n_pairs[lo:hi]
            rr, ii = np.repeat(rr, n_each), np.repeat(ii, n_each)
            m = np.repeat(m_lo[r[lo:hi], i[lo:hi]], n_each) + _ranks(n_each)
            ta = (c[rr, ii] - m) / wn[rr, ii]
            tb = (c[rr, ii + 1] - m) / wn[rr, ii + 1]
            first = np.searchsorted(ts, np.minimum(ta, tb), side="right")
            last = np.searchsorted(ts, np.maximum(ta, tb), side="right")
            del ta, tb
            k_all = np.maximum(last - first, 0)
            sel = np.flatnonzero(k_all)
            for lo2, hi2 in _pieces_of(k_all[sel]):
                s2 = sel[lo2:hi2]
                k_each = k_all[s2]
                r2, i2, m2, f2 = (np.repeat(v[s2], k_each) for v in (rr, ii, m, first))
                js = f2 + _ranks(k_each)
                tau = ts[js]
                ga, gb = g[r2, i2], g[r2, i2 + 1]
                yield (rows[r2], js, w[r2, i2], w[r2, i2 + 1], i2, m2,
                       _TWO_PI * (c[r2, i2] - tau * wn[r2, i2] - m2),
                       _TWO_PI * (c[r2, i2 + 1] - tau * wn[r2, i2 + 1] - m2), np.minimum(ga, gb), np.maximum(ga, gb))

    def _floors_at(self, tau: float, j: int, rows, c, wn):
        """Brackets of one delay (rows ``rows``): where ``floor(c - tau wn)`` changes between grid neighbours,
        in pieces."""
        w, g = self.omega[rows], self.gain[rows]
        graw = c - tau * wn
        f = np.floor(graw)
        r, i = np.nonzero((f[:, 1:] != f[:, :-1]) & self.distinct[rows])
        fa, fb = f[r, i], f[r, i + 1]
        n_all = np.abs(fb - fa).astype(np.int64)
        del f
        for lo, hi in _pieces_of(n_all):
            rr, ii, n_each = r[lo:hi], i[lo:hi], n_all[lo:hi]
            low = np.minimum(fa[lo:hi], fb[lo:hi])
            if n_each.size and n_each.max() > 1:
                rr, ii = np.repeat(rr, n_each), np.repeat(ii, n_each)
                m = np.repeat(low, n_each) + 1 + _ranks(n_each)
            else:
                m = low + 1
            ga, gb = g[rr, ii], g[rr, ii + 1]
            yield (rows[rr], np.full(rr.size, j), w[rr, ii], w[rr, ii + 1], ii, m, _TWO_PI * (graw[rr, ii] - m),
                   _TWO_PI * (graw[rr, ii + 1] - m), np.minimum(ga, gb), np.maximum(ga, gb))

    def _tangential(self, rows, ts, jmap):
        """Pairs of crossings inside the two grid intervals around a local extremum of ``g = c - tau wn``
        whose floor does not change on either side, but whose true extremum passes an integer (cases ``rows``,
        sorted delays ``ts``, reported as delay indices ``jmap``), in pieces.

        ``g`` has a local extremum at grid point i exactly when ``tau`` lies strictly between the slopes
        ``dc/dwn`` of the intervals on either side of i (the slopes do not depend on the delay, so the
        candidates are found by a sorted search of the delays)."""
        w = self.omega
        if w.shape[1] < 3:
            return
        if self._slopes is None:
            wn_all = w / _TWO_PI
            dwn = np.diff(wn_all, axis=1)
            with np.errstate(divide="ignore", invalid="ignore"):
                slope = np.diff((self.phase - np.pi) / _TWO_PI, axis=1) / dwn
            okw = (dwn[:, :-1] > 0) & (dwn[:, 1:] > 0)
            self._slopes = (np.where(okw, np.minimum(slope[:, :-1], slope[:, 1:]), np.inf),
                            np.where(okw, np.maximum(slope[:, :-1], slope[:, 1:]), -np.inf))
        lo_s, hi_s = self._slopes[0][rows], self._slopes[1][rows]
        if ts.size == 1:
            r, i = np.nonzero((lo_s < ts[0]) & (ts[0] < hi_s))
            pieces = [(r, i + 1, np.zeros(r.size, dtype=np.int64))]
        else:
            first = np.searchsorted(ts, lo_s, side="right")
            last = np.searchsorted(ts, hi_s, side="left")
            count = np.maximum(last - first, 0)
            r0, i0 = np.nonzero(count)
            n_all = count[r0, i0]
            pieces = ((np.repeat(r0[a:b], n_all[a:b]), np.repeat(i0[a:b] + 1, n_all[a:b]),
                       np.repeat(first[r0[a:b], i0[a:b]], n_all[a:b]) + _ranks(n_all[a:b]))
                      for a, b in _pieces_of(n_all))
        for r, i, js in pieces:
            out = self._tangential_pairs(rows[r], i, js, ts)
            if out is not None:
                yield (out[0], jmap[out[1]]) + out[2:]

    def _tangential_pairs(self, r, i, js, ts):
        """The tangential brackets of the candidates (case ``r``, grid point ``i``, delay ``ts[js]``)."""
        w = self.omega
        if r.size == 0:
            return None
        tau = ts[js]

        def g_at(r, i, tau):  # g = c - tau wn at grid points (r, i)
            return (self.phase[r, i] - np.pi) / _TWO_PI - tau * w[r, i] / _TWO_PI

        y0, y1, y2 = (g_at(r, i + o, tau) for o in (-1, 0, 1))
        f0, f1, f2 = np.floor(y0), np.floor(y1), np.floor(y2)
        keep = (f0 == f1) & (f1 == f2)
        is_max = y1 > y0
        target = np.where(is_max, f1 + 1.0, f1)  # the integer the extremum would have to pass
        slack = np.abs(y1 - y0) + np.abs(y2 - y1)
        keep &= np.abs(target - y1) <= 2 * slack
        r, i, js, tau, is_max, target = (v[keep] for v in (r, i, js, tau, is_max, target))
        if r.size == 0:
            return None
        a, b = w[r, i - 1], w[r, i + 1]
        xe = self._extremum(r, a, b, tau)
        good = np.isfinite(xe)
        r, i, js, tau, is_max, target, xe, a, b = (v[good] for v in (r, i, js, tau, is_max, target, xe, a, b))
        if r.size == 0:
            return None
        ph = self.phase_at(xe, r, i)[0]
        peak = (ph - np.pi - tau * xe) / _TWO_PI
        passes = np.where(is_max, peak >= target, peak < target)
        r, i, js, tau, target, xe, a, b, peak = (v[passes] for v in (r, i, js, tau, target, xe, a, b, peak))
        if r.size == 0:
            return None
        Fe = _TWO_PI * (peak - target)
        Fa = _TWO_PI * (g_at(r, i - 1, tau) - target)
        Fb = _TWO_PI * (g_at(r, i + 1, tau) - target)
        g = self.gain
        three = np.stack([g[r, i - 1], g[r, i], g[r, i + 1]])
        two = lambda v: np.concatenate([v, v])  # noqa: E731
        return (two(r), two(js), np.concatenate([a, xe]), np.concatenate([xe, b]), two(i), two(target),
                np.concatenate([Fa, Fe]), np.concatenate([Fe, Fb]), two(three.min(0)), two(three.max(0)))

    def _extremum(self, cs, a, b, tau):
        """Root of ``d phi/dw - tau`` in ``[a, b]`` per bracket (``nan`` without a sign change)."""
        def F(x, sel):
            _, L1, L2 = self.log_slope(x, cs[sel], order=2)
            s = L1.real - tau[sel]
            return s if L2 is None else (s, -L2.imag)

        return self._root(F, a, b, 1e-15)

    def _root(self, F, a, b, rtol):
        """Roots of ``F`` (a value or a value-derivative pair) in brackets ``[a, b]``; ``nan`` without a sign
        change."""
        a, b = np.array(a, dtype=float), np.array(b, dtype=float)
        idx = np.arange(a.size)
        first = lambda v: v[0] if isinstance(v, tuple) else v  # noqa: E731
        ends = first(F(np.concatenate([a, b]), np.concatenate([idx, idx])))
        fa, fb = ends[:a.size], ends[a.size:]
        ok = np.sign(fa) != np.sign(fb)
        x = np.where(fa == 0, a, np.where(fb == 0, b, np.nan))
        active = ok & (fa != 0) & (fb != 0)
        x[active] = 0.5 * (a[active] + b[active])

        def converged(a_, b_, fx, sel):
            return b_ - a_ <= rtol * b_

        x = solve_brackets(F, a, b, fa, fb, x, active, converged)
        return np.where(ok, x, np.nan)

    def _solve(self, case, tau, a, b, ref, m, fa, fb):
        """Solve ``phi(w) - pi - tau w - 2 pi m = 0`` for w in ``[a, b]``."""
        a, b = np.array(a, dtype=float), np.array(b, dtype=float)
        fa, fb = np.array(fa, dtype=float), np.array(fb, dtype=float)
        base = np.pi + _TWO_PI * m
        newton = self.order >= 1

        def F(x, sel):
            ph, _, L1, _ = self.phase_at(x, case[sel], ref[sel], order=1 if newton else 0)
            val = ph - base[sel] - tau[sel] * x
            return (val, L1.real - tau[sel]) if newton else val

        exact_a, exact_b = fa == 0, fb == 0
        x = np.where(exact_a, a, np.where(exact_b, b, np.where(np.abs(fa) <= np.abs(fb), a, b)))
        active = ~exact_a & ~exact_b & (np.sign(fa) != np.sign(fb))

        def converged(a_, b_, fx, sel):
            return (b_ - a_ <= 4e-16 * b_) | (np.abs(fx) <= 1e-15 * (1.0 + np.abs(base[sel])))

        return solve_brackets(F, a, b, fa, fb, x, active, converged)

    # --- critical gain ------------------------------------------------------------------------
    def critical(self, taus, prune: float | None = None):
        """``gain, freq_hz, branch`` of shape ``(n_cases, d)``: the smallest ``G_hat`` over the crossings of each
        delay (``inf``/``nan`` where there is none)."""
        taus = np.asarray(taus, dtype=float).reshape(-1)
        nc, d = self.cases, taus.size
        gain = np.full(nc * d, np.inf)
        freq = np.full(nc * d, np.nan)
        branch = np.full(nc * d, np.nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            case, j, x, G, k = self.crossings(taus, prune)
        if case.size:
            pair = case * d + j
            order = np.lexsort((G, pair))
            first = np.ones(order.size, dtype=bool)
            first[1:] = pair[order][1:] != pair[order][:-1]
            best = order[first]
            gain[pair[best]] = G[best]
            freq[pair[best]] = x[best] / _TWO_PI
            branch[pair[best]] = k[best]
        return gain.reshape(nc, d), freq.reshape(nc, d), branch.reshape(nc, d)

    # --- the lowest point ---------------------------------------------------------------------
    def peaks(self, n_peaks: int = N_PEAKS):
        """The ``n_peaks`` lowest interior local minima of the grid gain of every case, and its lowest grid point,
        each refined to the stationary point of ``|H|`` between its grid neighbours (never worse than the grid).

        Returns
        -------
        case, x, G, phase, index : ndarray
            Per candidate: case row, frequency (rad/s), ``G_hat``, unwrapped phase, grid index.
        """
        w, g = self.omega, self.gain
        nc, N = w.shape
        rows = np.arange(nc)
        gl = np.where(np.isfinite(g), g, np.inf)
        lowest = np.argmin(gl, axis=1)
        cand_c, cand_i = [rows], [lowest]
        if N >= 3:
            interior = ((gl[:, 1:-1] <= gl[:, :-2]) & (gl[:, 1:-1] <= gl[:, 2:]) & self.distinct[:, :-1]
                        & self.distinct[:, 1:])
            score = np.where(interior, gl[:, 1:-1], np.inf)
            k = min(int(n_peaks), N - 2)
            top = np.argpartition(score, k - 1, axis=1)[:, :k] if k < N - 2 else np.tile(np.arange(N - 2), (nc, 1))
            r = np.repeat(rows, top.shape[1])
            i = top.reshape(-1)
            ok = np.isfinite(score[r, i]) & (i + 1 != lowest[r])
            cand_c.append(r[ok])
            cand_i.append(i[ok] + 1)
        case, idx = np.concatenate(cand_c), np.concatenate(cand_i)
        x = w[case, idx].copy()
        inner = (idx > 0) & (idx < N - 1)
        inner[inner] &= (w[case[inner], idx[inner] - 1] < x[inner]) & (x[inner] < w[case[inner], idx[inner] + 1])
        sel = np.flatnonzero(inner)
        if sel.size:
            cs = case[sel]

            def F(xx, s):  # d/dw log|H(jw)| and its derivative
                _, L1, L2 = self.log_slope(xx, cs[s], order=2)
                return -L1.imag if L2 is None else (-L1.imag, -L2.real)

            a, b = w[cs, idx[sel] - 1], w[cs, idx[sel] + 1]
            with np.errstate(divide="ignore", invalid="ignore"):
                xr = self._root(F, a, b, 1e-15)
            x[sel] = np.where(np.isfinite(xr), xr, x[sel])
        ref = np.where(x >= w[case, idx], idx, np.maximum(idx - 1, 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            ph, H, _, _ = self.phase_at(x, case, ref)
            G = 1.0 / np.abs(H)
        worse = ~(G <= g[case, idx])
        x = np.where(worse, w[case, idx], x)
        G = np.where(worse, g[case, idx], G)
        ph = np.where(worse, self.phase[case, idx], ph)
        return case, x, G, ph, idx

    def lowest_point(self, n_peaks: int = N_PEAKS):
        """``gain, delay_s, freq_hz`` of the lowest point of every map (shape (n_cases,)): the highest refined peak
        of ``|H|`` at the smallest non-negative delay of its frequency."""
        case, x, G, ph, _ = self.peaks(n_peaks)
        order = np.lexsort((G, case))
        first = np.ones(order.size, dtype=bool)
        first[1:] = case[order][1:] != case[order][:-1]
        best = order[first]
        out = np.full((3, self.cases), np.nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[0, case[best]] = G[best]
            out[1, case[best]] = np.mod(ph[best] - np.pi, _TWO_PI) / x[best]
            out[2, case[best]] = x[best] / _TWO_PI
        return out[0], out[1], out[2]
