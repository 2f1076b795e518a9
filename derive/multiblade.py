"""Multiblade (Coleman) transform: one code path for the symbolic and the numeric transform.

Blade k sits at psi_k = psi + 2 pi (k - 1)/N_b. For N_b >= 3 blades and cyclic coordinates only,

    beta_k = beta_1c cos psi_k + beta_1s sin psi_k      (collective and differential modes dropped)

and a sum over the blades of a trigonometric polynomial of degree < N_b equals N_b times its average
over psi. The average of a trigonometric polynomial of degree <= 3 is exact from the four samples
psi = 0, pi/2, pi, 3 pi/2 (there cos and sin are 0 or +-1, so no radicals appear). `derive.assemble`
verifies numerically that no harmonic of degree >= 3 survives, so the result holds for any N_b >= 3.
"""
from __future__ import annotations

import numpy as np
import sympy as sp

from .blade import STATE_SYMBOLS
from .symbols import Omega, psi

#: multiblade coordinate symbols: name -> (value, rate, acceleration), rates in seconds
MBC_SYMBOLS = {
    name: sp.symbols(f"{name}_0 {name}_1 {name}_2", real=True)
    for name in ("beta_1c", "beta_1s", "zeta_1c", "zeta_1s")
}

_SAMPLES = (0, sp.pi / 2, sp.pi, 3 * sp.pi / 2)


def cyclic_substitution(blade: str, cyc: str, sin: str, angle=psi):
    """Substitution of one blade coordinate (value, rate, acceleration) by its cyclic components.

    ``x = xc cos psi + xs sin psi`` with psi = Omega t, differentiated twice in time.
    """
    x0, x1, x2 = STATE_SYMBOLS[blade]
    c0, c1, c2 = MBC_SYMBOLS[cyc]
    s0, s1, s2 = MBC_SYMBOLS[sin]
    c, s = sp.cos(angle), sp.sin(angle)
    return {
        x0: c * c0 + s * s0,
        x1: c * c1 + s * s1 + Omega * (-s * c0 + c * s0),
        x2: c * c2 + s * s2 + 2 * Omega * (-s * c1 + c * s1) - Omega**2 * (c * c0 + s * s0),
    }


def average_over_azimuth(expr):
    """Exact average over psi of a trigonometric polynomial of degree <= 3 in psi."""
    return sum(expr.xreplace({psi: v}) for v in _SAMPLES) / len(_SAMPLES)


def coleman_matrix(psi_value, n_blades: int, lib=np):
    """Cyclic part of the transform: rows blade k, columns (cos psi_k, sin psi_k).

    One code path for both uses: ``lib=numpy`` (default) gives an ndarray, ``lib=sympy`` a Matrix.

    Parameters
    ----------
    psi_value : float or sympy expression
        Azimuth of blade 1 (rad).
    n_blades : int
        Number of blades, >= 3.
    lib : module
        ``numpy`` or ``sympy``.
    """
    if n_blades < 3:
        raise ValueError(f"n_blades must be >= 3 for the cyclic multiblade transform, got {n_blades}")
    rows = []
    for k in range(n_blades):
        psik = psi_value + 2 * lib.pi * k / n_blades
        rows.append([lib.cos(psik), lib.sin(psik)])
    return sp.Matrix(rows) if lib is sp else np.array(rows, dtype=float)


def coleman_inverse(psi_value, n_blades: int, lib=np):
    """Inverse for the cyclic components: (2/N) sum_k x_k (cos psi_k, sin psi_k)."""
    T = coleman_matrix(psi_value, n_blades, lib)
    return (T.T * sp.Rational(2, n_blades)) if lib is sp else 2.0 / n_blades * T.T
