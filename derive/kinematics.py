"""Frames and the position of every blade point, expanded in the perturbation size.

Frames (all right-handed, see docs/model.md):

* inertial N and hub frames: x aft, y right, z up; the rotor turns counter-clockwise seen from above;
* airframe B: roll ``ax`` about the forward axis (right side down), then pitch ``ay`` about y (nose up),
  about the centre of mass; the hub is ``h_hub`` above the centre of mass along the body z axis;
* shaft frame S of a blade at azimuth psi = Omega t: x_S radial, y_S in the direction of rotation, z_S up;
* flap: rotation about -y_S by beta = beta0 + b at the rotor centre (centre-spring flap);
* lag: rotation about -z (of the flapped frame) by z at the lag hinge, a distance e outboard along the
  flapped blade; blade frame x_b radial, y_b toward the leading edge, z_b normal.

The blade is a rigid line: a point at radius r lies at ``hub + R_flap r x`` inboard of the lag hinge and at
``hub + R_flap (e x + (r - e) R_lag x)`` outboard of it.

Option ``flap_hinge = offset`` (docs/model.md sec. 16.7): flap and lag hinges coincide at ``e_beta =
flap_hinge_offset R``; a point at r < e_beta is fixed to the hub (``hub + r x_S``), a point at r > e_beta lies
at ``hub + e_beta x_S + R_flap (r - e_beta) R_lag x``.

Option ``airframe = roll_pitch_translation``: the rotation point (the helicopter's centre of mass in trim)
also translates by ``R (xt X + yt Y)`` in the inertial frame (xt, yt non-dimensional).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .symbols import Omega, R, ax, ay, b, beta0, e, eps, h_hub, h_seat, r, t, xt, yt, z


def rot_x(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


X = sp.Matrix([1, 0, 0])
Y = sp.Matrix([0, 1, 0])
Z = sp.Matrix([0, 0, 1])


def taylor(expr, order: int):
    """Coefficients ``[c0, c1, ..., c_order]`` of ``expr`` in powers of ``eps`` (at eps = 0)."""
    out = []
    d = expr
    fact = 1
    for k in range(order + 1):
        if k:
            d = d.diff(eps)
            fact *= k
        out.append((d.subs(eps, 0) / fact).applyfunc(sp.expand) if hasattr(d, "applyfunc")
                   else sp.expand(d.subs(eps, 0) / fact))
    return out


#: airframe attitude (body to inertial), perturbation angles scaled by eps
R_body = rot_x(-eps * ax) * rot_y(eps * ay)
#: shaft azimuth
R_shaft = rot_z(Omega * t)
#: flap and lag rotations
R_flap = rot_y(-(beta0 + eps * b))
R_lag = rot_z(-eps * z)


@dataclass(frozen=True)
class Segment:
    """A radial segment of the blade: position, velocity-frame and feathering-axis data.

    Attributes
    ----------
    position : list of sympy Matrix
        Taylor coefficients (eps^0, eps^1, eps^2) of the inertial position of the point at radius r.
    frame : list of sympy Matrix
        Taylor coefficients (eps^0, eps^1) of the blade-section frame (columns x_b, y_b, z_b).
    arm : list of sympy Matrix
        Taylor coefficients (eps^0, eps^1) of the position relative to the hub.
    hub_arm : list of sympy Matrix
        Taylor coefficients (eps^0, eps^1) of the position relative to the hub in the hub frame (axes fixed
        to the airframe, not rotating with the rotor); computed on request (``hub_arm=True``).
    """

    position: list
    frame: list
    arm: list
    hub_arm: list | None = None


def translation():
    """Inertial displacement of the rotation point (option ``airframe = roll_pitch_translation``)."""
    return eps * R * (xt * X + yt * Y)


def _segment(local, translate: bool = False):
    """Segment data for a point at ``hub + R_body R_shaft R_flap local`` (local in the flapped frame)."""
    hub = R_body * (h_hub * Z)
    rel = R_body * R_shaft * R_flap * local
    pos = hub + rel
    if translate:
        pos = pos + translation()
    return pos, rel


def _hub_arm(local, wanted: bool):
    return taylor(R_shaft * R_flap * local, 1) if wanted else None


def inboard_segment(translate: bool = False, hub_arm: bool = False) -> Segment:
    """Points r < e: they flap with the blade but do not lag."""
    pos, rel = _segment(r * X, translate)
    frame = R_body * R_shaft * R_flap
    return Segment(taylor(pos, 2), taylor(frame, 1), taylor(rel, 1), _hub_arm(r * X, hub_arm))


def outboard_segment(translate: bool = False, hub_arm: bool = False) -> Segment:
    """Points r > e: outboard of the lag hinge."""
    local = e * X + (r - e) * (R_lag * X)
    pos, rel = _segment(local, translate)
    frame = R_body * R_shaft * R_flap * R_lag
    return Segment(taylor(pos, 2), taylor(frame, 1), taylor(rel, 1), _hub_arm(local, hub_arm))


def _shaft_segment(local_shaft, translate: bool = False):
    """Position and arm for a point at ``hub + R_body R_shaft local_shaft`` (local in the shaft frame)."""
    hub = R_body * (h_hub * Z)
    rel = R_body * R_shaft * local_shaft
    pos = hub + rel
    if translate:
        pos = pos + translation()
    return pos, rel


def hub_fixed_segment(translate: bool = False, hub_arm: bool = False) -> Segment:
    """Option ``flap_hinge = offset``: points r < e_beta, inboard of the flap hinge, fixed to the hub."""
    local = r * X
    pos, rel = _shaft_segment(local, translate)
    frame = R_body * R_shaft
    return Segment(taylor(pos, 2), taylor(frame, 1), taylor(rel, 1),
                   taylor(R_shaft * local, 1) if hub_arm else None)


def offset_hinge_segment(e_beta, translate: bool = False, hub_arm: bool = False, along=None) -> Segment:
    """Option ``flap_hinge = offset``: points r > e_beta, outboard of the coincident flap and lag hinges at
    ``e_beta``: flap about -y_S at the hinge, then lag about the flapped normal.

    ``along``: the point's distance from the hinge, ``r - e_beta`` by default (derive.blade passes a symbol
    for it, so the expansions are polynomials in it)."""
    along = r - e_beta if along is None else along
    local = e_beta * X + R_flap * (along * (R_lag * X))
    pos, rel = _shaft_segment(local, translate)
    frame = R_body * R_shaft * R_flap * R_lag
    return Segment(taylor(pos, 2), taylor(frame, 1), taylor(rel, 1),
                   taylor(R_shaft * local, 1) if hub_arm else None)


def feathering_axis():
    """Taylor coefficients (eps^0, eps^1) of the feathering (pitch bearing) axis: radial in the hub plane."""
    return taylor(R_body * R_shaft * X, 1)


def shaft_axis():
    """Taylor coefficients (eps^0, eps^1) of the shaft axis (inflow direction, fixed in the hub frame)."""
    return taylor(R_body * Z, 1)


def seat_lateral_acceleration(translate: bool = False):
    """Linear part of the lateral (y, positive right) acceleration of the seat, from the airframe motion."""
    pos = R_body * (h_seat * Z)
    if translate:
        pos = pos + translation()
    p1 = taylor(pos, 1)[1]
    return sp.expand(p1.diff(t, 2)[1])


def rotor_first_moment_offset():
    """First-order displacement (hub frame, per unit mass) of the blade points relative to the hub:
    ``(inboard, outboard)`` Taylor eps^1 coefficients, functions of psi = Omega t, b and z.

    Summed over the blades with their mass it is the shift of the rotor's centre of mass relative to the
    airframe (the recoil of option ``seat_output = roll+recoil``).
    """
    inner = taylor(R_shaft * R_flap * (r * X), 1)[1]
    outer = taylor(R_shaft * R_flap * (e * X + (r - e) * (R_lag * X)), 1)[1]
    return inner, outer


#: all degree-of-freedom functions appearing in the kinematics
DOF_FUNCTIONS = (b, z, ax, ay, xt, yt)
