"""The two forms of the residualized pitch's displacement-driven moment (option ``pitch_moment``, docs/model.md sec. 7).

``structural`` (nominal, model ``residualized``) takes the steady flap moment of the flexure from its spring,
``loads`` (model ``residualized_loads``) from the trim loads it balances. Their difference is the trim flap
equation's residual times the lag: equal matrices at a consistent trim, different parameter derivatives.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import rpcsym
from rpcsym.model.hover_trim import apply_trim

MATRICES = ("M", "C", "K", "B", "D")
#: parameters the trim flap equation's residual depends on (it is the flap equation of sec. 5)
TRIM_COUPLED = ("theta0", "beta0", "lock_number", "inflow", "nu_beta", "twist", "precone")
#: parameters it does not depend on
TRIM_FREE = ("ixx", "iyy", "seat_height", "lag_damping", "nu_zeta", "k_pzeta")


def _pair(p):
    return rpcsym.Rotorcraft(p), rpcsym.Rotorcraft(p, model="residualized_loads")


def _close(a, b, rtol=1e-10):
    scale = max(1.0, float(np.max(np.abs(a))), float(np.max(np.abs(b))))
    return float(np.max(np.abs(a - b))) <= rtol * scale


@pytest.mark.parametrize("ct_sigma", [0.065, 0.060, 0.070])
def test_forms_agree_at_a_consistent_trim(ct_sigma):
    s, l = _pair(apply_trim(rpcsym.bo105().replace(ct_sigma=ct_sigma)))
    for name in MATRICES:
        assert _close(getattr(s, name), getattr(l, name), 1e-12), name


def test_forms_agree_at_the_data_file_trim():
    """The data file stores the trim with 6 significant digits: the flap residual is ~1e-7, so are the
    differences."""
    s, l = _pair(rpcsym.bo105())
    for name in MATRICES:
        assert _close(getattr(s, name), getattr(l, name), 1e-6), name


def test_forms_differ_when_the_trim_is_frozen():
    """A change of theta0 alone breaks the flap equilibrium: the lag column of the pitch relation differs."""
    p = rpcsym.bo105()
    s, l = _pair(p.replace(theta0=p.theta0 + math.radians(0.5)))
    assert not _close(s.K, l.K, 1e-6)


def test_forms_differ_only_in_the_trim_coupled_derivatives():
    s, l = _pair(rpcsym.bo105())
    for name in TRIM_FREE:
        ds, dl = s.derivatives(name), l.derivatives(name)
        for m in MATRICES:
            assert _close(ds[m], dl[m], 1e-9), (name, m)
    for name in TRIM_COUPLED:
        ds, dl = s.derivatives(name), l.derivatives(name)
        assert not _close(ds["K"], dl["K"], 1e-6), name


def test_structural_moment_is_the_spring_moment():
    """The structural lag column does not follow theta0 through the lift: with theta0 +0.5 deg (trim frozen) the
    loads form's K changes by more than the structural form's, and the residual of the frozen trim flap
    equation is what separates them (finite difference of K against the analytic derivative, both forms)."""
    p = rpcsym.bo105()
    h = 1e-6
    for model in ("residualized", "residualized_loads"):
        v0 = rpcsym.Rotorcraft(p, model=model)
        v1 = rpcsym.Rotorcraft(p.replace(theta0=p.theta0 + h), model=model)
        np.testing.assert_allclose((v1.K - v0.K) / h, v0.derivatives("theta0")["K"], rtol=1e-4, atol=1e-6)


def _lag_regressive(p, model="residualized"):
    mode = rpcsym.Rotorcraft(p, model=model).modes().get_label("lag_regressive")
    return mode.damping


def test_trend_directions_of_the_paper():
    """docs/model.md sec. 17: more coning lowers the lag regressive damping (Coriolis), more collective raises it
    (aerodynamic damping), a lower Lock number lowers it; each alone, trim frozen. The loads form reverses the
    first two (the reason for the structural form)."""
    p = rpcsym.bo105()
    deg = math.radians(0.5)
    z = _lag_regressive(p)
    assert _lag_regressive(p.replace(beta0=p.beta0 + deg)) < z
    assert _lag_regressive(p.replace(theta0=p.theta0 + deg)) > z
    assert _lag_regressive(p.replace(lock_number=0.9 * p.lock_number)) < z
    zl = _lag_regressive(p, "residualized_loads")
    assert _lag_regressive(p.replace(beta0=p.beta0 + deg), "residualized_loads") > zl
    assert _lag_regressive(p.replace(theta0=p.theta0 + deg), "residualized_loads") < zl


def test_precone_enters_through_the_spring_moment():
    """K_beta (beta0 - precone): a precone with beta0 frozen acts as the coning it subtracts."""
    p = rpcsym.bo105()
    d_pre = rpcsym.Rotorcraft(p).derivatives("precone")["K"]
    assert np.max(np.abs(d_pre)) > 0
    loads = rpcsym.Rotorcraft(p, model="residualized_loads")
    assert "precone" not in loads.parameters


def test_option_applies_to_the_term_sets_that_keep_the_lag_displacement():
    """derive.models declares pitch_moment for exactly the term sets whose driving moment keeps the lag
    displacement of both parts (derive.residualize.STRUCTURAL_TERM_SETS)."""
    pytest.importorskip("sympy")
    from derive.models import OPTIONS
    from derive.residualize import STRUCTURAL_TERM_SETS

    assert set(OPTIONS["pitch_moment"].applies["pitch_terms"]) == set(STRUCTURAL_TERM_SETS)
