"""TEMPORARY stand-in for the generated model while derive/ is being written. Will be deleted."""
import numpy as np

from rpcsym.parameters import MATRIX_PARAMETERS

PARAMETERS = MATRIX_PARAMETERS
NP = len(PARAMETERS)


def _one(p):
    d = dict(zip(PARAMETERS, p))
    nz = d["nu_zeta"]
    nb = d["nu_beta"]
    g = d["lock_number"]
    M = np.eye(6)
    M[4, 4] = d["ixx"] / d["blade_flap_inertia"]
    M[5, 5] = d["iyy"] / d["blade_flap_inertia"]
    M[0, 5] = M[5, 0] = 0.3
    M[1, 4] = M[4, 1] = -0.3
    M[3, 4] = M[4, 3] = 0.1
    M[2, 5] = M[5, 2] = -0.1
    C = np.zeros((6, 6))
    C[0, 0] = C[1, 1] = g / 8
    C[2, 2] = C[3, 3] = 0.02 + d["lag_damping"]
    C[0, 1], C[1, 0] = 2.0, -2.0
    C[2, 3], C[3, 2] = 2.0, -2.0
    K = np.zeros((6, 6))
    K[0, 0] = K[1, 1] = nb**2 - 1
    K[2, 2] = K[3, 3] = nz**2 - 1
    K[0, 1], K[1, 0] = g / 8, -g / 8
    K[2, 3], K[3, 2] = 0.01, -0.01
    B = np.zeros((6, 2))
    B[0, 1] = -g / 8
    B[1, 0] = g / 8
    D = np.zeros((1, 6))
    D[0, 4] = d["seat_height"] / d["radius"]
    return M, C, K, B, D


def matrices(p):
    p = np.asarray(p, float)
    if p.ndim == 1:
        return _one(p)
    out = [_one(row) for row in p]
    return tuple(np.stack([o[i] for o in out]) for i in range(5))


def derivatives(p):
    p = np.asarray(p, float)
    base = matrices(p)
    res = [np.zeros(p.shape[:-1] + (NP,) + b.shape[p.ndim - 1:]) for b in base]
    for i in range(NP):
        h = 1e-6 * max(1.0, abs(p[..., i]).max())
        pp, pm = p.copy(), p.copy()
        pp[..., i] += h
        pm[..., i] -= h
        a, b = matrices(pp), matrices(pm)
        for k in range(5):
            res[k][..., i, :, :] = (a[k] - b[k]) / (2 * h)
    return tuple(res)
