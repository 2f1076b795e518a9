"""Blade pitch: rigid control chain, or static residualisation of the pitch equation.

The pitch of the blade at the feathering bearing is ``theta_rigid + phi`` with the kinematic part

    theta_rigid = theta_con - K_pbeta beta - K_pzeta zeta,   theta_con = theta_1c cos psi + theta_1s sin psi,

and the elastic deflection ``phi`` of the torsion/control chain of stiffness K_theta = I_theta Omega^2
nu_theta^2. The pitch equation ``I_theta phi'' + ... + K_theta phi = Q_theta`` (Q_theta: moment of all loads
outboard of the bearing about the feathering axis) is residualised statically: its inertia and damping
terms are dropped and ``K_theta phi = Q_theta`` is solved. Q_theta depends on phi itself through the
aerodynamic loads (Q_theta = Q_q + Q_tt (theta_rigid + phi)), hence

    dtheta = theta_rigid + phi = (K_theta theta_rigid + Q_q) / (K_theta - Q_tt),

which tends to theta_rigid exactly as nu_theta -> infinity.

Which parts of Q_q are kept (see docs/model.md, "pitching-moment terms"):

* ``"displacement"`` (default): the terms driven by the blade and airframe *displacements* only: steady
  flap load times lag, steady in-plane load times flap (the geometric couplings of a bent blade), and the
  perturbation loads on the coned blade that depend on displacements. This is the static part of Q_theta.
* ``"full"``: also the terms driven by rates and accelerations (e.g. the coned blade's lag inertia
  -I beta0 zeta''), i.e. quasi-static in the pitch DOF but dynamic in the loads.
"""
from __future__ import annotations

import sympy as sp

from .blade import STATE_SYMBOLS
from .symbols import K_pbeta, K_pzeta, K_theta, dtheta, psi, theta_1c, theta_1s

TERM_SETS = ("displacement", "full")


def rigid_pitch():
    """The pitch perturbation of a rigid control chain (kinematic couplings only)."""
    b0 = STATE_SYMBOLS["b"][0]
    z0 = STATE_SYMBOLS["z"][0]
    theta_con = theta_1c * sp.cos(psi) + theta_1s * sp.sin(psi)
    return theta_con - K_pbeta * b0 - K_pzeta * z0


def driving_moment(q_theta, terms: str = "displacement"):
    """Split Q_theta into the part kept in the static relation and the pitch self-coupling Q_tt."""
    if terms not in TERM_SETS:
        raise ValueError(f"terms must be one of {TERM_SETS}, got {terms!r}")
    q_theta = sp.expand(q_theta)
    q_tt = q_theta.coeff(dtheta)
    rest = q_theta - q_tt * dtheta
    if terms == "displacement":
        drop = {STATE_SYMBOLS[n][k]: 0 for n in STATE_SYMBOLS for k in (1, 2)}
        rest = rest.xreplace(drop)
    return rest, q_tt


def residualised_pitch(q_theta, terms: str = "displacement"):
    """The statically residualised pitch perturbation (see the module docstring)."""
    q_q, q_tt = driving_moment(q_theta, terms)
    return (K_theta * rigid_pitch() + q_q) / (K_theta - q_tt)
