"""Assemble the 6-DOF air-resonance system  M q'' + C q' + K q = B u,  y = R Omega^2 D q''.

Rows are the virtual-work equations of q = [beta_1c, beta_1s, zeta_1c, zeta_1s, alpha_x, alpha_y] summed
over the N_b blades (the cyclic rows are the blade equations projected on cos psi_k and sin psi_k), all
divided by the same reference (N_b/2) I_beta Omega^2, and derivatives are taken with respect to the
azimuth psi = Omega t. Because every row is a virtual-work (Lagrange) equation of the same system with the
same scaling, the conservative limit has M and K symmetric and C skew-symmetric.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import sympy as sp

from . import kinematics as kin
from .blade import STATE_SYMBOLS, blade_loads
from .multiblade import MBC_SYMBOLS, average_over_azimuth, cyclic_substitution
from .residualize import residualised_pitch, rigid_pitch
from .symbols import (I_beta, I_xx, I_yy, INPUT_SYMBOLS, N_b, Omega, R, dtheta, psi)

#: generalised-coordinate symbols of q, in order: (value, rate, acceleration)
Q_SYMBOLS = (MBC_SYMBOLS["beta_1c"], MBC_SYMBOLS["beta_1s"], MBC_SYMBOLS["zeta_1c"], MBC_SYMBOLS["zeta_1s"],
             STATE_SYMBOLS["ax"], STATE_SYMBOLS["ay"])

VARIANTS = ("rigid", "residualized")


@dataclass
class Model:
    """The symbolic matrices of one variant (non-dimensional, psi derivatives)."""

    variant: str
    M: sp.Matrix
    C: sp.Matrix
    K: sp.Matrix
    B: sp.Matrix
    D: sp.Matrix
    per_blade: dict


_LOADS_CACHE = {}


def loads():
    """Blade loads (cached: the derivation is shared by both variants)."""
    if "loads" not in _LOADS_CACHE:
        _LOADS_CACHE["loads"] = blade_loads()
    return _LOADS_CACHE["loads"]


def per_blade_equations(variant: str, terms: str = "displacement"):
    """Per-blade generalised forces with the pitch perturbation substituted (rotating frame)."""
    lin = loads().linear
    if variant == "rigid":
        pitch = rigid_pitch()
    elif variant == "residualized":
        pitch = residualised_pitch(lin["theta"], terms)
    else:
        raise ValueError(f"variant must be one of {VARIANTS}")
    return {k: lin[k].xreplace({dtheta: pitch}) for k in ("b", "z", "ax", "ay")}, pitch


def _row_coefficients(expr):
    """-(coefficients) of the q symbols and +coefficients of the inputs of one averaged row."""
    expr = sp.expand(expr)
    m = [-expr.coeff(q[2]) for q in Q_SYMBOLS]
    c = [-expr.coeff(q[1]) for q in Q_SYMBOLS]
    k = [-expr.coeff(q[0]) for q in Q_SYMBOLS]
    bb = [expr.coeff(u) for u in INPUT_SYMBOLS]
    return m, c, k, bb


def build(variant: str, terms: str = "displacement", verbose: bool = False) -> Model:
    """Derive M, C, K, B, D of one variant."""
    t0 = time.perf_counter()
    eqs, pitch = per_blade_equations(variant, terms)
    subs = {}
    subs.update(cyclic_substitution("b", "beta_1c", "beta_1s"))
    subs.update(cyclic_substitution("z", "zeta_1c", "zeta_1s"))
    projected = []
    c, s = sp.cos(psi), sp.sin(psi)
    for blade_dof in ("b", "z"):
        e = eqs[blade_dof].xreplace(subs)
        projected.append(N_b * average_over_azimuth(e * c))
        projected.append(N_b * average_over_azimuth(e * s))
    for body_dof in ("ax", "ay"):
        projected.append(N_b * average_over_azimuth(eqs[body_dof].xreplace(subs)))
    # anti-torque: the tail rotor holds the airframe in yaw with a moment fixed in the airframe that
    # balances the steady rotor torque Q (Q < 0: drag opposes the rotation). Its virtual work for the
    # roll/pitch Euler angles is Q alpha_y in the roll row (and nothing in the pitch row); it cancels the
    # tilt of the rotor torque vector with the airframe, which would otherwise couple pitch into roll.
    rotor_torque = N_b * average_over_azimuth(loads().trim["yaw"])
    projected[4] += rotor_torque * STATE_SYMBOLS["ay"][0]
    # airframe inertia
    projected[4] += -I_xx * STATE_SYMBOLS["ax"][2]
    projected[5] += -I_yy * STATE_SYMBOLS["ay"][2]
    ref = N_b / 2 * I_beta * Omega**2
    n = len(Q_SYMBOLS)
    M, C, K = sp.zeros(n, n), sp.zeros(n, n), sp.zeros(n, n)
    B = sp.zeros(n, len(INPUT_SYMBOLS))
    for i, row in enumerate(projected):
        m, cc, k, bb = _row_coefficients(row)
        for j in range(n):
            M[i, j] = m[j] * Omega**2 / ref
            C[i, j] = cc[j] * Omega / ref
            K[i, j] = k[j] / ref
        for j in range(len(INPUT_SYMBOLS)):
            B[i, j] = bb[j] / ref
    simplify = lambda x: sp.factor_terms(sp.expand(x))  # noqa: E731
    M, C, K, B = (mat.applyfunc(simplify) for mat in (M, C, K, B))
    # lateral seat acceleration y = coeff * d2(ax)/dt2 = R Omega^2 D q''
    acc = kin.seat_lateral_acceleration()
    y_coeff = sp.expand(acc).coeff(kin.ax.diff(kin.t, 2))
    D = sp.zeros(1, n)
    D[0, 4] = sp.simplify(y_coeff / R)
    if verbose:
        print(f"  {variant}: assembled in {time.perf_counter() - t0:.1f} s")
    return Model(variant, M, C, K, B, D, {"equations": eqs, "pitch": pitch})
