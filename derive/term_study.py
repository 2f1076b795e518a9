"""Which pitching moments does the static residualization keep?  ``python -m derive.term_study``

Every value of the model option ``pitch_terms`` (``derive.residualize.TERM_SETS``, docs/model.md sec. 16.1)
is a residualized model of the declaration framework: a declared model where one exists (its generated
code), otherwise the option set derived now by ``derive.assemble.build`` and evaluated with ``lambdify``.
For each, the four calibrated parameters are fitted to Table 3 exactly as ``rpcsym calibrate`` does, and the
residuals against Table 3 and (rigid chain, no refit) Table 2 are printed. docs/model.md quotes the result.

This is a study on top of the runtime; the generation (``python -m derive``) never imports it.
"""
from __future__ import annotations

import argparse
import importlib
from typing import Callable

import numpy as np

from . import models as declared
from .residualize import TERM_SETS

#: table labels of the term sets
LABELS = {
    "displacement": "displacement (default)",
    "full": "full (also rates, accelerations)",
    "aerodynamic": "aerodynamic only",
    "aerodynamic_displacement": "aerodynamic displacement",
    "lag_displacement": "lag displacement only",
    "displacement_rates": "displacement + rates",
}


def spec(terms: str) -> declared.ModelSpec:
    """The residualized model with ``pitch_terms = terms``: the declared one if any, else an undeclared spec."""
    options = declared.resolve({"pitch": "residualized", "pitch_terms": terms})
    for m in declared.MODELS:
        if m.resolved() == options:
            return m
    return declared.ModelSpec(f"residualized_{terms}", f"residualized pitch, pitch_terms = {terms}",
                              {"pitch": "residualized", "pitch_terms": terms})


def matrices_function(model: declared.ModelSpec) -> Callable:
    """``f(params) -> (M, C, K, B, D)`` of a 6-DOF model: generated code if it exists, else lambdify."""
    try:
        mod = importlib.import_module(f"rpcsym.generated.{model.name}")
    except ImportError:
        mod = None
    if mod is not None and getattr(mod, "OPTIONS", None) == model.resolved():
        return lambda params: mod.matrices(params.vector(mod.PARAMETERS))
    import sympy as sp

    from .assemble import build
    from .codegen import model_parameters
    from .symbols import P

    m = build(model)
    names = model_parameters(m)
    f = sp.lambdify([P[n] for n in names], [m.M, m.C, m.K, m.B, m.D], "numpy")
    return lambda params: tuple(np.array(x, dtype=float) for x in f(*params.vector(names)))


def table_residuals(params, matrices, residualized: bool) -> dict[str, float]:
    """Residuals of the modes of ``matrices(params)`` against Table 3 (``residualized``) or Table 2, in units of
    the test tolerances (the residuals of ``rpcsym calibrate``, :func:`rpcsym.analysis.calibrate.mode_residuals`)."""
    from rpcsym.analysis.calibrate import mode_residuals
    from rpcsym.model.modes import modes_from_matrices

    M, C, K = matrices(params)[:3]
    return mode_residuals(modes_from_matrices(M, C, K, params.omega), residualized)


def fit(terms: str, base=None):
    """Calibrate the four identified parameters to Table 3 for one ``pitch_terms`` value."""
    from scipy.optimize import least_squares

    import rpcsym
    from rpcsym.analysis.calibrate import CALIBRATED, LAG_REGRESSIVE_WEIGHT

    matrices = matrices_function(spec(terms))
    rigid = matrices_function(declared.get("rigid"))
    base = rpcsym.bo105() if base is None else base
    names = list(CALIBRATED)
    lo = np.array([CALIBRATED[n][0] for n in names])
    hi = np.array([CALIBRATED[n][1] for n in names])

    def fun(x):
        r = table_residuals(base.replace(**dict(zip(names, x))), matrices, True)
        r["lag_regressive.damping"] *= LAG_REGRESSIVE_WEIGHT
        return np.array(list(r.values()))

    best = None
    for frac in (0.5, 0.25, 0.75):
        sol = least_squares(fun, lo + frac * (hi - lo), bounds=(lo, hi), x_scale=hi - lo, xtol=1e-8, ftol=1e-8)
        if best is None or sol.cost < best.cost:
            best = sol
    params = base.replace(**dict(zip(names, best.x)))
    return params, table_residuals(params, matrices, True), table_residuals(params, rigid, False)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m derive.term_study", description=__doc__)
    parser.add_argument("--sets", nargs="*", default=list(TERM_SETS), choices=list(TERM_SETS),
                        help="pitch_terms values to study")
    args = parser.parse_args(argv)
    print("| moment terms kept | nu_zeta | e/R | zeta_s | nu_theta | Table 3 within tol. | worst T3 (x tol.) "
          "| T3 lag reg. damping % | Table 2 within tol. | T2 lag reg. damping % |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    from rpcsym.parameters.reference import table

    for name in args.sets:
        params, r3, r2 = fit(name)
        worst = max(r3, key=lambda k: abs(r3[k]))
        ok3 = sum(abs(v) <= 1 for v in r3.values())
        ok2 = sum(abs(v) <= 1 for v in r2.values())
        lr3 = 100 * (table(True)["lag_regressive"].damping + 0.003 * r3["lag_regressive.damping"])
        lr2 = 100 * (table(False)["lag_regressive"].damping + 0.003 * r2["lag_regressive.damping"])
        print(f"| {LABELS[name]} | {params.nu_zeta:.4f} | {params.lag_hinge_offset:.3f} | "
              f"{params.lag_structural_damping:.4f} | {params.nu_theta:.2f} | {ok3}/{len(r3)} | "
              f"{worst} {r3[worst]:+.1f} | {lr3:.2f} | {ok2}/{len(r2)} | {lr2:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
