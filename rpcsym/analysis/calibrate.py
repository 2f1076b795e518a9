"""Identification of the BO105 parameters that public data leaves open, against the paper's Table 3 (docs/model.md sec. 10).

What is identified, and why only this
-------------------------------------
Public data fix the rotor (radius, speed, blade mass and flap inertia, Lock number, flap frequency,
lift slope, drag polar, twist), the airframe inertias and the hub height. They do not fix the lag
dynamics of the equivalent rigid blade nor the blade pitch stiffness. The calibration identifies four
values, each inside a stated physically plausible range (docs/model.md sec. 9):

========================  ============  ==================================================================
parameter                 range         why this range
========================  ============  ==================================================================
nu_zeta                   0.60 - 0.75   soft-inplane hingeless rotor; docs/model.md sec. 8 "about 0.67"
lag_hinge_offset          0.03 - 0.20   equivalent lag hinge of the hingeless blade: from the hub's outer
                                        radius (0.15 m = 0.03 R) to the equivalent flap hinge region; the
                                        paper's two damper figures imply 0.055-0.08 (docs/model.md sec. 9)
lag_structural_damping    0.0 - 0.04    fraction of critical of the rotating lag mode (composite blade,
                                        hub structural damping; docs/model.md sec. 10)
nu_theta                  2.0 - 15.0    torsion + control chain frequency referred to the *estimated*
                                        blade pitch inertia I_theta = 0.15 kg m^2; only the stiffness
                                        K_theta = I_theta Omega^2 nu_theta^2 enters the static relation, and
                                        the range spans K_theta = 1.2 to 67 kN m/rad per blade
========================  ============  ==================================================================

Targets: every entry of Table 3 (residualized model): the two real roots, and frequency and damping of
the four oscillatory modes, each residual divided by its test tolerance (frequency 2 %, lag regressive
damping 0.3 points, other dampings 10 % relative, real roots 5 %), and the paper's two lag damper figures
(:data:`DAMPER_TARGETS`: lag regressive damping 4.59 % at C_b/(I_beta Omega) = 1.35e-2 and 6.98 % at 2.70e-2,
tolerances 0.5 and 0.7 points), bounded least squares. The lag regressive damping, the figure the PAO
boundary hinges on, is weighted 5 times more, the damper figures 3 times. The damper figures fix the lag inertia outboard of the hinge
(the damper's effect per unit C_b is 1/I_zeta), which Table 3 alone hardly constrains. The whole of
Table 2 (rigid control chain, same data, no refit) is *validation* of the residualization.

The seat height does not enter the modes; it is a documented estimate (see the data file).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from rpcsym.core.outputs import write_text_atomic
from rpcsym.parameters.registry import TRIM_OUTPUTS
from rpcsym.parameters.values import Params, bo105
from rpcsym.parameters.reference import ReferenceMode, table
from rpcsym.model.rotorcraft import Rotorcraft

__all__ = ["CALIBRATED", "DAMPER_TARGETS", "CalibrationResult", "calibrate", "compare_with_table", "damper_residuals",
           "residuals", "mode_residuals"]

#: identified parameters and their plausible ranges (docs/model.md sec. 9 says why each range)
CALIBRATED: dict[str, tuple[float, float]] = {
    "nu_zeta": (0.60, 0.75),
    "lag_hinge_offset": (0.03, 0.20),
    "lag_structural_damping": (0.0, 0.04),
    "nu_theta": (2.0, 15.0),
}

#: the paper's lag damper figures (Table 3 model): lag_damping C_b / (I_beta Omega) -> lag regressive damping
#: (fraction of critical), with the tolerance of each target (docs/model.md sec. 9)
DAMPER_TARGETS: tuple[tuple[float, float, float], ...] = ((1.35e-2, 0.0459, 0.005), (2.70e-2, 0.0698, 0.007))

#: tolerance scales of the residuals (docs/model.md sec. 10, test tolerances)
FREQ_TOL = 0.02
LAG_REGRESSIVE_DAMPING_TOL = 0.003
DAMPING_REL_TOL = 0.10
REAL_ROOT_TOL = 0.05
#: the lag regressive damping sets the PAO boundary: its residual is weighted this much more in the fit
LAG_REGRESSIVE_WEIGHT = 5.0
#: the damper figures are the only public data on the lag inertia (they set lag_hinge_offset): weighted this
#: much more than a Table 3 entry, so that both land within their tolerances (docs/model.md sec. 9)
DAMPER_WEIGHT = 3.0


@dataclass
class ComparisonRow:
    """One mode of ours beside the reference."""

    name: str
    ours: complex | None
    ref: ReferenceMode

    @property
    def freq_error(self) -> float:
        """Relative error of the frequency (of |lambda| for a real root)."""
        if self.ours is None:
            return float("nan")
        if self.ref.freq_hz is None:
            return abs(self.ours.real - self.ref.real) / abs(self.ref.real)
        return (abs(self.ours.imag) / (2 * np.pi) - self.ref.freq_hz) / self.ref.freq_hz

    @property
    def damping(self) -> float:
        if self.ours is None:
            return float("nan")
        return -self.ours.real / abs(self.ours)


@dataclass
class CalibrationResult:
    """Identified values, residuals and the side-by-side tables."""

    params: Params
    values: dict[str, float]
    residuals: dict[str, float]
    table3: list[ComparisonRow] = field(default_factory=list)
    table2: list[ComparisonRow] = field(default_factory=list)
    success: bool = True

    def report(self) -> str:
        """Human-readable report: identified values with ranges, residuals, both tables."""
        lines = ["Identified parameters (plausible range):"]
        for name, value in self.values.items():
            lo, hi = CALIBRATED[name]
            lines.append(f"  {name:24s} {value:10.5f}   [{lo}, {hi}]")
        lines.append("Residuals against Table 3, in units of the test tolerance (|r| <= 1 passes):")
        for key, val in self.residuals.items():
            flag = "" if abs(val) <= 1 else "   <-- outside tolerance"
            lines.append(f"  {key:28s} {val:+8.3f}{flag}")
        for title, rows in (("Table 3 (residualized pitch)", self.table3), ("Table 2 (rigid chain)", self.table2)):
            lines.append(title + ":")
            lines.append(format_rows(rows))
        return "\n".join(lines)


def format_rows(rows: list[ComparisonRow]) -> str:
    """Side-by-side table text of ours vs the reference."""
    head = (f"  {'mode':18s} {'ours (rad/s)':>22s} {'ref (rad/s)':>22s} {'Hz':>7s} {'ref Hz':>7s}"
            f" {'zeta %':>7s} {'ref %':>7s}")
    out = [head]
    for r in rows:
        if r.ours is None:
            out.append(f"  {r.name:18s} {'(missing)':>22s}")
            continue
        o = r.ours
        ours = f"{o.real:9.4f} {o.imag:+9.4f}i" if abs(o.imag) > 0 else f"{o.real:9.4f}{'':11s}"
        ref = (f"{r.ref.real:9.4f} {r.ref.imag:+9.4f}i" if r.ref.imag else f"{r.ref.real:9.4f}{'':11s}")
        hz = f"{abs(o.imag) / 2 / np.pi:7.3f}" if o.imag else f"{'-':>7s}"
        rhz = f"{r.ref.freq_hz:7.3f}" if r.ref.freq_hz else f"{'-':>7s}"
        z = f"{100 * r.damping:7.2f}" if o.imag else f"{'-':>7s}"
        rz = f"{100 * r.ref.damping:7.2f}" if r.ref.damping else f"{'-':>7s}"
        out.append(f"  {r.name:18s} {ours:>22s} {ref:>22s} {hz} {rhz} {z} {rz}")
    return "\n".join(out)


def compare_with_table(params: Params, model: str = "residualized") -> list[ComparisonRow]:
    """Our modes (by the paper's labels) beside Table 3 (``model="residualized"``) or Table 2 (``"rigid"``)."""
    modes = Rotorcraft(params, model=model).modes()
    rows = []
    for name, ref in table(model).items():
        mode = modes.get_label(name)
        rows.append(ComparisonRow(name, None if mode is None else complex(mode.eigenvalue), ref))
    return rows


def residuals(params: Params, model: str = "residualized") -> dict[str, float]:
    """Scaled residuals of our modes against Table 3 (or Table 2): ``(ours - ref) / tolerance``.

    Frequencies are relative, the lag regressive damping absolute (ratio), the other dampings and the
    real roots relative. A missing mode gives a residual of 10 for each of its entries.
    """
    return mode_residuals(Rotorcraft(params, model=model).modes(), model)


def mode_residuals(modes, model: str | bool = "residualized") -> dict[str, float]:
    """:func:`residuals` of a set of modes already computed (``rpcsym.model.modes.ModeSet``, found by the
    paper's labels): against Table 3 for ``"residualized"`` (or ``True``), Table 2 for ``"rigid"`` (``False``)."""
    out = {}
    for name, ref in table(model).items():
        mode = modes.get_label(name)
        lam = None if mode is None else complex(mode.eigenvalue)
        if ref.freq_hz is None:
            out[f"{name}.real"] = 10.0 if lam is None or abs(lam.imag) > 0 else (
                (lam.real - ref.real) / abs(ref.real) / REAL_ROOT_TOL)
            continue
        if lam is None:
            out[f"{name}.freq"] = out[f"{name}.damping"] = 10.0
            continue
        out[f"{name}.freq"] = (abs(lam.imag) / (2 * np.pi) - ref.freq_hz) / ref.freq_hz / FREQ_TOL
        zeta = -lam.real / abs(lam)
        if name == "lag_regressive":
            out[f"{name}.damping"] = (zeta - ref.damping) / LAG_REGRESSIVE_DAMPING_TOL
        else:
            out[f"{name}.damping"] = (zeta - ref.damping) / ref.damping / DAMPING_REL_TOL
    return out


def damper_residuals(params: Params, model: str = "residualized") -> dict[str, float]:
    """Residuals of the lag regressive damping at the paper's two lag dampers (:data:`DAMPER_TARGETS`), in units
    of their tolerances: ``(ours - paper) / tolerance`` (10 where no root carries the lag regressive label)."""
    out = {}
    for damper, target, tol in DAMPER_TARGETS:
        mode = Rotorcraft(params.replace(lag_damping=damper), model=model).modes().get_label("lag_regressive")
        key = f"lag_damper_{damper:.3g}.lag_regressive.damping"
        if mode is None:
            out[key] = 10.0
            continue
        lam = complex(mode.eigenvalue)
        out[key] = (-lam.real / abs(lam) - target) / tol
    return out


def calibrate(base: Params | None = None, x0: dict[str, float] | None = None) -> CalibrationResult:
    """Fit :data:`CALIBRATED` to Table 3 and the paper's two lag damper figures (bounded least squares).

    Parameters
    ----------
    base : Params, optional
        Starting parameter set (default the nominal BO105 data file).
    x0 : dict, optional
        Starting values (default those of ``base``, clipped into the ranges).

    Returns
    -------
    CalibrationResult
    """
    base = bo105() if base is None else base
    names = list(CALIBRATED)
    lo = np.array([CALIBRATED[n][0] for n in names])
    hi = np.array([CALIBRATED[n][1] for n in names])
    start = np.array([(x0 or {}).get(n, base[n]) for n in names], dtype=float)
    start = np.clip(start, lo + 1e-9, hi - 1e-9)

    def fun(x):
        p = base.replace(**dict(zip(names, x)))
        r = residuals(p)
        r["lag_regressive.damping"] *= LAG_REGRESSIVE_WEIGHT
        r.update({k: DAMPER_WEIGHT * v for k, v in damper_residuals(p).items()})
        return np.array(list(r.values()))

    best = None
    # a few deterministic starts: the fit is small but not convex
    for frac in (0.5, 0.25, 0.75):
        x_start = start if best is None else lo + frac * (hi - lo)
        sol = least_squares(fun, x_start, bounds=(lo, hi), x_scale=(hi - lo), xtol=1e-10, ftol=1e-10,
                            gtol=1e-10)
        if best is None or sol.cost < best.cost:
            best = sol
    values = dict(zip(names, (float(v) for v in best.x)))
    fitted = base.replace(**values)
    return CalibrationResult(fitted, values, {**residuals(fitted, "residualized"), **damper_residuals(fitted)},
                             compare_with_table(fitted, "residualized"), compare_with_table(fitted, "rigid"),
                             bool(best.success))


def write_data_file(result: CalibrationResult, path, source=None) -> list[str]:
    """Write the identified and trim values into a data file (TOML lines ``name = { value = ... }``).

    Parameters
    ----------
    result : CalibrationResult
    path : path
        The file written.
    source : path or str, optional
        The data file whose text is updated (default ``path`` itself, updated in place); only the ``value``
        field of its existing entries is changed, comments and sources are kept.

    Returns
    -------
    list of str
        The names that were updated.
    """
    import re
    from pathlib import Path

    path = Path(path)
    text = Path(source if source is not None else path).read_text(encoding="utf-8")
    names = list(CALIBRATED) + list(TRIM_OUTPUTS)
    done = []
    for name in names:
        value = result.params[name]
        pattern = re.compile(rf"^({re.escape(name)} = {{ value = )([^,]+)(,.*)$", re.M)
        text, n = pattern.subn(lambda m: f"{m.group(1)}{value:.6g}{m.group(3)}", text)
        if n:
            done.append(name)
    write_text_atomic(path, text)  # no link followed, never truncated (rpcsym.core.outputs)
    return done
