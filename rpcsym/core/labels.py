"""Figure text in one style: the plain notation of the code and the docs (``K_pbeta``, ``tau_Y``, ``m/s^2``)
as matplotlib mathtext, and a symbol with a short meaning for every parameter (strings in, strings out).

Every figure of rpcsym writes its labels through :func:`math_label` (labels built from data, e.g. the
case labels of the studies) or directly in mathtext; none mixes plain ``G_Y`` with ``$G_Y$``.
"""
from __future__ import annotations

import re

__all__ = ["math_label", "parameter_label", "PARAMETER_SYMBOLS"]

#: Plain tokens and their mathtext, longest first where one is a prefix of another.
_TOKENS: tuple[tuple[str, str], ...] = (
    ("G_Y exp(-s tau_Y) H_nom(s)", r"$G_Y\,e^{-s\tau_Y} H_{nom}(s)$"),
    ("G_Y exp(-s tau_Y)", r"$G_Y\,e^{-s\tau_Y}$"),
    ("exp(Re(s) t)", r"$e^{\mathrm{Re}(s)\,t}$"),
    ("C_T/sigma", r"$C_T/\sigma$"),
    ("rho/rho0", r"$\rho/\rho_0$"),
    ("delta_Y", r"$\delta_Y$"),
    ("K_pbeta", r"$K_{p\beta}$"),
    ("K_pzeta", r"$K_{p\zeta}$"),
    ("nu_beta", r"$\nu_\beta$"),
    ("nu_zeta", r"$\nu_\zeta$"),
    ("nu_theta", r"$\nu_\theta$"),
    ("theta0", r"$\theta_0$"),
    ("beta0", r"$\beta_0$"),
    ("G_crit", r"$G_{crit}$"),
    ("G_min", r"$G_{min}$"),
    ("G_1C", r"$G_{1C}$"),
    ("G_1S", r"$G_{1S}$"),
    ("C_XY", r"$C_{XY}$"),
    ("H_nom", r"$H_{nom}$"),
    ("tau_Y", r"$\tau_Y$"),
    ("G_Y", r"$G_Y$"),
    ("a_Y", r"$a_Y$"),
    ("Re(s)", r"$\mathrm{Re}(s)$"),
    ("Omega", r"$\Omega$"),
    ("Ixx", r"$I_{xx}$"),
    ("Iyy", r"$I_{yy}$"),
    ("m/s^2", r"m/s$^2$"),
)
_PATTERN = re.compile("|".join(r"(?<![\w$\\])" + re.escape(t) + r"(?![\w])" if t[-1].isalnum() else
                               r"(?<![\w$\\])" + re.escape(t) for t, _ in _TOKENS))
_MAP = dict(_TOKENS)

#: Symbol (mathtext) and a short meaning of every parameter shown in figures.
PARAMETER_SYMBOLS: dict[str, tuple[str, str]] = {
    "n_blades": (r"$N_b$", "blades"),
    "radius": (r"$R$", "rotor radius"),
    "omega": (r"$\Omega$", "rotor speed"),
    "lock_number": (r"$\gamma$", "Lock number"),
    "nu_beta": (r"$\nu_\beta$", "flap frequency"),
    "nu_zeta": (r"$\nu_\zeta$", "lag frequency"),
    "nu_theta": (r"$\nu_\theta$", "pitch frequency"),
    "lag_damping": (r"$C_\zeta$", "lag damper"),
    "lag_structural_damping": (r"$\xi_\zeta$", "structural lag damping"),
    "seat_height": (r"$h_s$", "seat height"),
    "k_pbeta": (r"$K_{p\beta}$", "pitch-flap coupling"),
    "k_pzeta": (r"$K_{p\zeta}$", "pitch-lag coupling"),
    "beta0": (r"$\beta_0$", "coning"),
    "theta0": (r"$\theta_0$", "collective"),
    "inflow": (r"$\lambda$", "inflow ratio"),
    "ixx": (r"$I_{xx}$", "roll inertia"),
    "iyy": (r"$I_{yy}$", "pitch inertia"),
    "lag_hinge_offset": (r"$e_\zeta/R$", "lag hinge offset"),
    "blade_mass": (r"$m_b$", "blade mass"),
    "blade_flap_inertia": (r"$I_\beta$", "blade flap inertia"),
    "blade_pitch_inertia": (r"$I_\theta$", "blade pitch inertia"),
    "lift_slope": (r"$a$", "lift-curve slope"),
    "profile_drag": (r"$c_d$", "profile drag"),
    "twist": (r"$\theta_{tw}$", "blade twist"),
    "hub_height": (r"$h_R$", "hub height"),
    "ct_sigma": (r"$C_T/\sigma$", "blade loading"),
    "solidity": (r"$\sigma$", "solidity"),
    "precone": (r"$\beta_p$", "precone"),
    "drag_delta0": (r"$\delta_0$", "drag polar, constant"),
    "drag_delta2": (r"$\delta_2$", "drag polar, quadratic"),
    "cxy": (r"$C_{XY}$", "stick cross-coupling"),
    "g1c": (r"$G_{1C}$", "lateral gearing"),
    "g1s": (r"$G_{1S}$", "longitudinal gearing"),
    "mass": (r"$m$", "gross mass"),
    "flexure_coupling": (r"$R$", "flexure coupling"),
    "flexure_flap_frequency": (r"$\nu_{\beta,f}$", "flexure flap frequency"),
    "flexure_lag_frequency": (r"$\nu_{\zeta,f}$", "flexure lag frequency"),
    "flexure_pitch_offset": (r"$\theta_f$", "flexure pitch offset"),
    "flap_hinge_offset": (r"$e_\beta/R$", "flap hinge offset"),
}


def math_label(text: str) -> str:
    """``text`` with the plain notation replaced by mathtext (``"K_pbeta = -0.2"`` -> ``"$K_{p\\beta}$ = -0.2"``).

    Text already inside ``$...$`` is left alone; unknown words are kept as they are.
    """
    parts = str(text).split("$")
    for i in range(0, len(parts), 2):  # outside math only
        parts[i] = _PATTERN.sub(lambda m: _MAP[m.group(0)], parts[i])
    return "$".join(parts)


def parameter_label(name: str) -> str:
    """``"<symbol> <meaning>"`` of a parameter (a parameter without a symbol: its name in words, never the raw
    identifier)."""
    sym = PARAMETER_SYMBOLS.get(name)
    return f"{sym[0]} {sym[1]}" if sym else name.replace("_", " ")
