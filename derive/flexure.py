"""Structural flap-lag coupling of a blade whose root flexure lies outboard of the pitch bearing.

Option ``flap_lag_coupling = "elastic"`` (``derive.models``; physics in docs/model.md sec. 17). The flap and
lag flexibility of the root is split (Ormiston and Hodges' elastic-coupling parameter R): a share R lies
outboard of the pitch bearing and turns with the blade pitch, the share 1 - R lies inboard and does not.
The compliances add,

    C = (1 - R) diag(1/K_b, 1/K_z) + R T(theta) diag(1/K_b, 1/K_z) T(theta)^T,

with the flexure springs ``K_b = nu_b,NR^2 I_beta Omega^2`` and ``K_z = nu_z,NR^2 I_zeta Omega^2`` from the
non-rotating frequencies of the flexure, and the flexure pitch ``theta = theta0 + flexure_pitch_offset``
(trim collective plus the built-in pitch of the flexure). Its inverse, with ``D = K_z - K_b``, ``s = sin
theta``, ``c = cos theta``:

    Delta = 1 + R (1 - R) D^2 s^2 / (K_b K_z)
    K_bb = (K_b + R D s^2) / Delta,   K_zz = (K_z - R D s^2) / Delta,   K_bz = -R D s c / Delta.

The model's own root springs (``K_beta``, ``K_zeta`` of :mod:`derive.symbols`) keep the rotating
frequencies nu_beta and nu_zeta at zero pitch; the option adds the change that the pitch makes,
``K(theta) - K(0) = K(theta) - diag(K_b, K_z)``, to the flap and lag rows of every blade. The spring is
internal to blade and hub: no airframe row changes, and the moment about the feathering axis (the
residualized pitch) is unchanged. Neglected: the perturbation of the flexure rotation by the pitch
perturbation itself (steady flexure bending moment times delta theta, a flap-lag-torsion term).
R = 0 or theta = 0 add exactly nothing.

With ``flap_hinge = offset`` (docs/model.md sec. 16.7) the flexure sits at the coincident hinges and its springs
come from the hinged blade's inertia ``I_h`` about the hinge for both flap and lag.
"""
from __future__ import annotations

import sympy as sp

from .symbols import I_beta, I_zeta, Omega, R_flex, nu_beta_flex, nu_zeta_flex, theta0, theta_flex_offset

__all__ = ["flexure_springs", "coupled_stiffness", "pitch_change_stiffness"]


def flexure_springs(flap_inertia=I_beta, lag_inertia=I_zeta):
    """Flap and lag flexure springs (N m/rad) from the non-rotating frequencies of the flexure.

    ``flap_inertia``, ``lag_inertia``: the blade's inertias about its flap and lag hinges (the centre-spring
    blade's ``I_beta``, ``I_zeta`` by default; option ``flap_hinge = offset``: ``I_h`` for both).
    """
    return nu_beta_flex**2 * flap_inertia * Omega**2, nu_zeta_flex**2 * lag_inertia * Omega**2


def coupled_stiffness(k_b, k_z, theta, coupling):
    """The 2x2 spring matrix on (flap, lag) of the partly pitched flexure (closed form of the module doc)."""
    d = k_z - k_b
    s, c = sp.sin(theta), sp.cos(theta)
    delta = 1 + coupling * (1 - coupling) * d**2 * s**2 / (k_b * k_z)
    return sp.Matrix([[(k_b + coupling * d * s**2) / delta, -coupling * d * s * c / delta],
                      [-coupling * d * s * c / delta, (k_z - coupling * d * s**2) / delta]])


def pitch_change_stiffness(flap_inertia=I_beta, lag_inertia=I_zeta):
    """``K(theta) - K(0)``: the springs the option adds to the flap and lag rows of every blade (N m/rad).

    Every entry is R times an expression finite at R = 0, and vanishes with sin(theta): R = 0 or a zero
    flexure pitch add nothing. The inertias: see :func:`flexure_springs`.
    """
    k_b, k_z = flexure_springs(flap_inertia, lag_inertia)
    d = k_z - k_b
    theta = theta0 + theta_flex_offset
    s, c = sp.sin(theta), sp.cos(theta)
    delta = 1 + R_flex * (1 - R_flex) * d**2 * s**2 / (k_b * k_z)
    # (K_b + R D s^2)/Delta - K_b = R s^2 (D - (1 - R) D^2 / K_z) / Delta, and likewise for K_zz
    dbb = R_flex * s**2 * (d - (1 - R_flex) * d**2 / k_z) / delta
    dzz = -R_flex * s**2 * (d + (1 - R_flex) * d**2 / k_b) / delta
    dbz = -R_flex * d * s * c / delta
    return sp.Matrix([[dbb, dbz], [dbz, dzz]])
