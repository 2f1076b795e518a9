"""One blade in the rotating frame: linearised generalised forces by virtual work.

For a blade at azimuth psi the virtual work of inertial and aerodynamic loads on every point gives the
generalised forces of its flap ``b`` and lag ``z`` perturbations, of the airframe angles ``ax`` and ``ay``
(the blade's share of the hub loads), and the moment about the feathering axis that the pitch bearing
carries. Root springs and lag dampers act on ``b`` and ``z`` only (they are internal to hub and blade).

All results are linear in the plain symbols of :data:`STATE_SYMBOLS` (value, rate and acceleration of
each coordinate, in seconds) and in the pitch perturbation ``dtheta``, with coefficients that are
trigonometric polynomials in ``psi``.

Load-stage options (``derive.models``): ``airframe = roll_pitch_translation`` adds the airframe translations
``xt``, ``yt`` (generalised forces: the blade's share of the hub force, times R); ``inflow = pitt_peters``
adds the cyclic inflow perturbation lambda_1c (r/R) cos psi + lambda_1s (r/R) sin psi (fixed in the hub
frame, lambda = d nu/d psi) to the air velocity, and the blade's contribution to the Pitt-Peters forcing:
``tau_0``, ``tau_c``, ``tau_s`` = integral of the aerodynamic force along the shaft times the inflow shape
(1, x/R, y/R at the section's hub-frame position), per blade, in N m / m (divide by rho pi R^4 Omega^2).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import sympy as sp

from . import kinematics as kin
from .aero import linearised_section_forces, section_pitch
from .symbols import (C_lag, C_lag_offset, K_beta, K_beta_offset, K_zeta, K_zeta_offset, Omega, R, ax, ay, b,
                      dtheta, e, e_beta, eps, lam, m_line, nc, ns, psi, r, r0, t, xt, yt, z)

#: coordinate name -> (value, rate, acceleration) plain symbols
STATE_SYMBOLS = {
    name: sp.symbols(f"{name}_0 {name}_1 {name}_2", real=True)
    for name in ("b", "z", "ax", "ay", "xt", "yt", "nc", "ns")
}
_FUNCS = {"b": b, "z": z, "ax": ax, "ay": ay, "xt": xt, "yt": yt, "nc": nc, "ns": ns}
#: the mechanical coordinates of the default model (virtual displacements)
DEFAULT_DOFS = ("b", "z", "ax", "ay")


def to_plain(expr):
    """Replace the coordinate functions of time and their derivatives by plain symbols; Omega t -> psi."""
    reps = {}
    for name, f in _FUNCS.items():
        s0, s1, s2 = STATE_SYMBOLS[name]
        reps[f.diff(t, 2)] = s2
    expr = expr.xreplace(reps)
    reps = {f.diff(t): STATE_SYMBOLS[n][1] for n, f in _FUNCS.items()}
    expr = expr.xreplace(reps)
    reps = {f: STATE_SYMBOLS[n][0] for n, f in _FUNCS.items()}
    expr = expr.xreplace(reps)
    expr = expr.xreplace({sp.cos(Omega * t): sp.cos(psi), sp.sin(Omega * t): sp.sin(psi)})
    if t in expr.free_symbols:
        raise AssertionError("time left in a linearised load after the azimuth substitution")
    return expr


def integrate_radially(expr, lower, upper):
    """Integral over r of a polynomial in r (term by term, exact)."""
    expr = sp.expand(expr)
    terms = sp.collect(expr, r, evaluate=False)
    total = sp.Integer(0)
    for power, coeff in terms.items():
        n = sp.degree(power, r) if power != 1 else 0
        total += coeff * (upper ** (n + 1) - lower ** (n + 1)) / (n + 1)
    return total


def _dot(u, v):
    return sp.expand((u.T * v)[0, 0])


def _cross(u, v):
    return u.cross(v)


@dataclass
class BladeLoads:
    """Linearised generalised forces of one blade (N m per rad, symbols of :data:`STATE_SYMBOLS`).

    Attributes
    ----------
    linear : dict
        ``{'b', 'z', 'ax', 'ay', 'theta'}`` -> first-order generalised force (``theta``: the moment about
        the feathering axis).
    trim : dict
        The same at zeroth order (steady loads of the trimmed blade); ``yaw``: the blade's steady
        aerodynamic moment about the shaft axis.
    parts : dict
        ``name -> {'inertial', 'aero'}``: the two contributions to ``linear`` (springs and dampers
        excluded).
    """

    linear: dict
    trim: dict
    parts: dict


def _segment_loads(seg: kin.Segment, mass_limits, aero_limits, feather, shaft, dofs=DEFAULT_DOFS,
                   inflow: bool = False):
    """Zeroth- and first-order generalised forces contributed by one radial segment."""
    p0, p1, p2 = seg.position
    v0, v1 = p0.diff(t), p1.diff(t)
    a0, a1 = v0.diff(t), v1.diff(t)
    F0, F1 = seg.frame
    arm0, arm1 = seg.arm
    # air velocity relative to the point: inflow along the shaft axis, fixed in the hub frame
    w0 = -lam * Omega * R * shaft[0] - v0
    w1 = -lam * Omega * R * shaft[1] - v1
    if inflow:
        # cyclic inflow lambda_1c x/R + lambda_1s y/R at the section (hub frame), lambda = d nu / d psi:
        # lambda Omega R = R d nu/dt
        h0 = seg.hub_arm[0]
        w1 = w1 - R * (h0[0] / R * nc.diff(t) + h0[1] / R * ns.diff(t)) * shaft[0]
    wb0 = F0.T * w0
    wb1 = F0.T * w1 + F1.T * w0
    u_t = (-wb0[1], -wb1[1])
    u_p = (-wb0[2], -wb1[2])
    (fy0, fz0), (fy1, fz1) = linearised_section_forces(u_t, u_p, (section_pitch(r), dtheta))
    yb0, zb0 = F0[:, 1], F0[:, 2]
    yb1, zb1 = F1[:, 1], F1[:, 2]
    f0 = yb0 * fy0 + zb0 * fz0
    f1 = yb0 * fy1 + zb0 * fz1 + yb1 * fy0 + zb1 * fz0
    # virtual displacements of the coordinates and of the pitch-bearing rotation
    jac = {name: (p1.diff(_FUNCS[name]), p2.diff(_FUNCS[name])) for name in dofs}
    jac["theta"] = (_cross(feather[0], arm0), _cross(feather[0], arm1) + _cross(feather[1], arm0))
    lin, trim, parts = {}, {}, {}
    # steady aerodynamic moment of the blade about the shaft axis (rotor torque share)
    trim["yaw"] = integrate_radially(to_plain(_dot(f0, _cross(shaft[0], arm0))), *aero_limits)
    for name, (j1, j2) in jac.items():
        inertial_lin = -(_dot(a1, j1) + _dot(a0, j2))
        inertial_trim = -_dot(a0, j1)
        aero_lin = _dot(f1, j1) + _dot(f0, j2)
        aero_trim = _dot(f0, j1)
        parts[name] = {"inertial": integrate_radially(m_line * to_plain(inertial_lin), *mass_limits),
                       "aero": integrate_radially(to_plain(aero_lin), *aero_limits)}
        lin[name] = parts[name]["inertial"] + parts[name]["aero"]
        trim[name] = (integrate_radially(m_line * to_plain(inertial_trim), *mass_limits)
                      + integrate_radially(to_plain(aero_trim), *aero_limits))
    if inflow:
        # Pitt-Peters forcing: force along the shaft axis times the inflow shapes 1, x/R, y/R (hub frame)
        fz0 = _dot(shaft[0], f0)
        fz1 = _dot(shaft[0], f1) + _dot(shaft[1], f0)
        h0, h1 = seg.hub_arm
        shapes = {"tau_0": (sp.Integer(1), sp.Integer(0)), "tau_c": (h0[0] / R, h1[0] / R),
                  "tau_s": (h0[1] / R, h1[1] / R)}
        for name, (phi0, phi1) in shapes.items():
            lin[name] = integrate_radially(to_plain(sp.expand(fz1 * phi0 + fz0 * phi1)), *aero_limits)
            trim[name] = integrate_radially(to_plain(sp.expand(fz0 * phi0)), *aero_limits)
    return lin, trim, parts


def blade_loads(options=None, verbose: bool = False) -> BladeLoads:
    """Derive the linearised generalised forces of one blade at azimuth psi.

    ``options``: the ``"loads"``-stage model options (``derive.models``); ``None`` or ``{}``: the defaults.

    Mass is uniform from r0 to R (see :mod:`derive.symbols`); aerodynamic loads act from the rotor centre
    to the tip (the lift of the innermost strip is negligible and this keeps the classical gamma/8 flap
    damping of the centre-spring blade).
    """
    t_start = time.perf_counter()
    options = {} if options is None else dict(options)
    translate = options.get("airframe", "roll_pitch") == "roll_pitch_translation"
    inflow = options.get("inflow", "uniform") == "pitt_peters"
    dofs = DEFAULT_DOFS + (("xt", "yt") if translate else ())
    feather = kin.feathering_axis()
    shaft = kin.shaft_axis()
    offset = options.get("flap_hinge", "centre_spring") == "offset"
    if offset:
        # coincident flap and lag hinges at e_beta; the hub-fixed stub r < e_beta carries its mass (it moves
        # with the airframe) but no lift (docs/model.md sec. 16.7)
        inner = _segment_loads(kin.hub_fixed_segment(translate, inflow), (r0, e_beta), (0, 0), feather, shaft,
                               dofs, inflow)
        outer = _segment_loads(kin.offset_hinge_segment(e_beta, translate, inflow), (e_beta, R), (e_beta, R),
                               feather, shaft, dofs, inflow)
        springs = (K_beta_offset, K_zeta_offset, C_lag_offset)
    else:
        inner = _segment_loads(kin.inboard_segment(translate, inflow), (r0, e), (0, e), feather, shaft, dofs,
                               inflow)
        outer = _segment_loads(kin.outboard_segment(translate, inflow), (e, R), (e, R), feather, shaft, dofs,
                               inflow)
        springs = (K_beta, K_zeta, C_lag)
    lin = {k: inner[0][k] + outer[0][k] for k in inner[0]}
    parts = {k: {p: inner[2][k][p] + outer[2][k][p] for p in ("inertial", "aero")} for k in inner[2]}
    trim = {k: inner[1][k] + outer[1][k] for k in inner[1]}
    trim["yaw"] = sp.simplify(trim["yaw"])
    b0, b1, _ = STATE_SYMBOLS["b"]
    z0, z1, _ = STATE_SYMBOLS["z"]
    k_b, k_z, c_z = springs
    lin["b"] += -k_b * b0
    lin["z"] += -k_z * z0 - c_z * z1
    if verbose:
        print(f"  blade loads derived in {time.perf_counter() - t_start:.1f} s")
    return BladeLoads(lin, trim, parts)
