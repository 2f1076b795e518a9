"""Quasi-steady strip-theory aerodynamics and its linearisation.

Per unit span, in the blade-section frame (y_b toward the leading edge, z_b normal), with the air
velocity relative to the section ``w`` resolved as ``U_T = -w . y_b`` (toward the leading edge) and
``U_P = -w . z_b`` (down through the disc), small inflow angles and no stall, no radial flow
(Johnson, Helicopter Theory, ch. 5):

    F_z =  (rho a c / 2) (U_T^2 theta - U_P U_T)
    F_y = -(rho a c / 2) (U_P U_T theta - U_P^2) - (rho c c_d / 2) U_T^2

No aerodynamic pitching moment (aerodynamic centre on the feathering axis, symmetric section).
"""
from __future__ import annotations

import sympy as sp

from .symbols import R, rho_a_c, rho_c_cd, theta0, theta_tw


def section_pitch(radius):
    """Trim pitch of the section at ``radius``: theta0 at 0.75 R plus linear twist."""
    return theta0 + theta_tw * (radius / R - sp.Rational(3, 4))


def section_forces(u_t, u_p, theta):
    """Section forces (F_y, F_z) per unit span (N/m), small-angle strip theory."""
    f_z = rho_a_c / 2 * (u_t**2 * theta - u_p * u_t)
    f_y = -rho_a_c / 2 * (u_p * u_t * theta - u_p**2) - rho_c_cd / 2 * u_t**2
    return f_y, f_z


def linearised_section_forces(u_t, u_p, theta):
    """Taylor coefficients in eps of the section forces.

    Parameters
    ----------
    u_t, u_p, theta : tuple
        (value at trim, first-order perturbation) of U_T, U_P and the pitch.

    Returns
    -------
    (F_y0, F_z0), (F_y1, F_z1)
    """
    eps = sp.Dummy("eps")
    ut = u_t[0] + eps * u_t[1]
    up = u_p[0] + eps * u_p[1]
    th = theta[0] + eps * theta[1]
    fy, fz = section_forces(ut, up, th)
    zero = tuple(sp.expand(f.subs(eps, 0)) for f in (fy, fz))
    first = tuple(sp.expand(f.diff(eps).subs(eps, 0)) for f in (fy, fz))
    return zero, first
