"""First-order form of the implicit second-order model, for one case or a batch (docs/model.md sec. 14).

The model is ``M q'' + C q' + K q = B u`` with ``' = d/dpsi``, ``psi = Omega t``, and the output
``y = R Omega^2 D q''`` (seat acceleration). In seconds, with ``x = [q, dq/dt]``::

    dx/dt = [[0, I], [-Omega^2 M^-1 K, -Omega M^-1 C]] x + [[0], [Omega^2 M^-1 B]] u,
    y     = R D (d^2q/dt^2).

A *cyclic* coordinate (its column of ``K`` is zero) enters only through its rate; its integrator drives
nothing and can be dropped (``keep``) without changing the transfer function (the dropped zero roots carry
no residue). Every function takes a leading batch axis (a single case is a batch of one).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["first_order", "kept_positions"]


def kept_positions(states: Sequence[str], cyclic: Sequence[str], K: np.ndarray, tol: float = 1e-13) -> np.ndarray:
    """Indices of the coordinates whose position stays in the state: all but the cyclic ones whose ``K``
    column is zero in every case of the batch (relative to the largest entry of ``K``).

    Parameters
    ----------
    states : sequence of str
        Names of the coordinates, in row order.
    cyclic : sequence of str
        Names of the coordinates declared cyclic (structurally zero ``K`` column).
    K : ndarray, shape (..., n, n)
    """
    K = np.asarray(K, dtype=float)
    scale = max(float(np.abs(K).max(initial=0.0)), 1.0)
    cols = np.abs(K).reshape(-1, K.shape[-2], K.shape[-1]).max(axis=(0, 1))
    drop = [i for i, name in enumerate(states) if name in cyclic and cols[i] <= tol * scale]
    return np.array([i for i in range(len(states)) if i not in drop], dtype=np.intp)


def first_order(M, C, K, B, D, omega, radius, keep: np.ndarray | None = None):
    """State space in seconds: ``A, B, C, D`` of shapes ``(..., m, m)``, ``(..., m, k)``, ``(..., 1, m)``,
    ``(..., 1, k)`` with ``m = len(keep) + n``.

    Parameters
    ----------
    M, C, K : ndarray, shape (..., n, n)
    B : ndarray, shape (..., n, k)
    D : ndarray, shape (..., 1, n)
    omega, radius : float or ndarray of shape (...)
        Rotor speed (rad/s) and radius (m) per case.
    keep : ndarray of int, optional
        Coordinates whose positions are states (default all): ``x = [q[keep], dq/dt]``.
    """
    M, C, K, B, D = (np.asarray(v, dtype=float) for v in (M, C, K, B, D))
    batch = M.shape[:-2]
    n = M.shape[-1]
    keep = np.arange(n) if keep is None else np.asarray(keep, dtype=np.intp)
    npos = keep.size
    om = np.asarray(omega, dtype=float).reshape(batch + (1, 1))
    rad = np.asarray(radius, dtype=float).reshape(batch + (1, 1))
    # one factorisation of M for every right-hand side
    X = np.linalg.solve(M, np.concatenate((K, C, B), axis=-1))
    MK, MC, MB = X[..., :n], X[..., n:2 * n], X[..., 2 * n:]
    m = npos + n
    A = np.zeros(batch + (m, m))
    A[..., np.arange(npos), npos + keep] = 1.0
    A[..., npos:, :npos] = -om**2 * MK[..., keep]
    A[..., npos:, npos:] = -om * MC
    Bs = np.zeros(batch + (m, B.shape[-1]))
    Bs[..., npos:, :] = om**2 * MB
    Cs = rad * D @ A[..., npos:, :]
    Ds = rad * D @ Bs[..., npos:, :]
    return A, Bs, Cs, Ds
