"""Small synthetic systems shared by the tests (imported as ``from systems import ...``)."""
from __future__ import annotations

import numpy as np


def plant_with_pilot():
    """A lightly damped plant (10 rad/s) behind a pilot-like filter (14 rad/s) and a lag: (A, B, C)."""
    A = np.zeros((5, 5))
    B = np.zeros((5, 1))
    C = np.zeros((1, 5))
    A[0, 1] = 1.0
    A[1, 0], A[1, 1], B[1, 0] = -100.0, -0.4, 100.0
    A[2, 3] = 1.0
    A[3, 2], A[3, 3], A[3, 0] = -196.0, -2 * 0.27 * 14.0, 196.0
    A[4, 4], A[4, 2] = -2.0, 2.0
    C[0, 4], C[0, 2] = 1.0, 0.3
    return A, B, C


def multiset_close(a, b, tol):
    """Every element of a has a distinct partner in b within tol (greedy nearest match)."""
    a, b = list(np.asarray(a)), list(np.asarray(b))
    if len(a) != len(b):
        return False
    for x in a:
        d = [abs(x - y) for y in b]
        k = int(np.argmin(d))
        if d[k] > tol:
            return False
        b.pop(k)
    return True


def uncoupled_bo105():
    """The nominal data before the pitched flexure became nominal (docs/model.md sec. 17): flexure coupling
    R = 0, which switches the coupling off exactly, and the calibration of that model. Regression cases built
    on that model (branch jumps, ties, peak switches, issue-15 grids) keep their geometry with it."""
    import rpcsym

    return rpcsym.bo105().replace(flexure_coupling=0.0, nu_zeta=0.67719, nu_theta=10.7838,
                                  lag_structural_damping=0.015518, lag_hinge_offset=0.1)
