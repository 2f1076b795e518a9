"""Hover trim (rpcsym.trim) and the ISA atmosphere (rpcsym.atmosphere)."""
import math

import numpy as np
import pytest

import rpcsym
import rpcsym.model.hover_trim as trim_mod
from rpcsym.parameters import atmosphere
from rpcsym.model.hover_trim import CT_SIGMA_MAX, apply_trim, coning_residual, trim, trim_sweep


@pytest.mark.parametrize("cts", [0.04, 0.06, 0.065, 0.07, 0.10])
def test_trim_satisfies_momentum_and_bem(cts):
    p = rpcsym.bo105()
    t = trim(p, cts)
    sigma, a = p.solidity, p.lift_slope
    assert t.ct == pytest.approx(cts * sigma, rel=1e-14)
    # momentum theory, hover, no tip loss
    assert abs(t.inflow - math.sqrt(t.ct / 2)) < 1e-12
    # blade-element thrust integrated numerically over x in [0, 1] with the linear twist (independent of
    # the closed form: Gauss-Legendre on dC_T = (sigma a / 2)(theta(x) x^2 - lambda x) dx)
    x, w = np.polynomial.legendre.leggauss(8)
    x, w = 0.5 * (x + 1), 0.5 * w
    theta = t.theta0 + p.twist * (x - 0.75)
    ct_bem = 0.5 * sigma * a * np.sum(w * (theta * x**2 - t.inflow * x))
    assert abs(ct_bem - t.ct) < 1e-12
    # coning: aerodynamic flap moment integrated numerically (U_T = x cos(beta0), U_P = lambda cos(beta0)
    # of the coned blade), centre-spring balance
    c = math.cos(t.beta0)
    m_aero = 0.5 * p.lock_number * np.sum(w * x * ((x * c) ** 2 * theta - (t.inflow * c) * (x * c)))
    lhs = math.sin(t.beta0) * math.cos(t.beta0) + (p.nu_beta**2 - 1) * (t.beta0 - p.precone)
    assert abs(lhs - m_aero) < 1e-12
    assert abs(coning_residual(t.beta0, t.theta0, t.inflow, p)) < 1e-14
    assert t.profile_drag == pytest.approx(p.drag_delta0 + p.drag_delta2 * t.ct**2, rel=1e-14)


def test_model_md_section7_check():
    # docs/model.md sec. 8: momentum theory at C_T/sigma 0.070 gives lambda 0.049 and theta_0.75 8.2 deg. Both are
    # quoted to 2 significant digits, so the tolerance is half a unit of the last quoted digit:
    # lambda within 0.0005 (exact: sqrt(0.0049/2) = 0.04950), theta within 0.05 deg.
    t = trim(rpcsym.bo105(), 0.070)
    assert abs(t.inflow - 0.049) <= 0.0005 + 1e-12
    assert abs(t.theta0_deg - 8.2) <= 0.05
    # beta0 2.2 deg of the public momentum-theory check (docs/model.md sec. 8) depends on the (unpublished) precone; with precone 0 the centre-spring balance
    # gives about 2.0 deg: check only that it is positive and of that order.
    assert 1.5 < t.beta0_deg < 2.5


def test_apply_trim_consistent():
    p = rpcsym.bo105()
    q = apply_trim(p, 0.060)
    t = trim(p, 0.060)
    assert q.ct_sigma == 0.060
    for name in ("beta0", "theta0", "inflow", "profile_drag"):
        assert q[name] == getattr(t, name)
    for name in p:
        if name not in ("beta0", "theta0", "inflow", "profile_drag", "ct_sigma"):
            assert q[name] == p[name], name
    # trimming the trimmed set at its own ct_sigma is idempotent
    assert apply_trim(q) == q


def test_bo105_data_file_is_trimmed():
    # rpcsym/data/bo105.toml stores the trim at ct_sigma = 0.065 rounded to about 5 digits
    # (beta0 depends on lock_number, nu_beta and precone: changing those in the data file needs a re-trim)
    p = rpcsym.bo105()
    t = trim(p)
    hint = "bo105.toml trim entries are not the hover trim of its own parameters: write rpcsym.model.hover_trim.apply_trim"
    assert abs(p.inflow - t.inflow) < 1e-6, hint
    assert abs(p.theta0 - t.theta0) < 1e-5, hint
    assert abs(p.profile_drag - t.profile_drag) < 1e-6, hint
    assert abs(p.beta0 - t.beta0) < 2e-4, hint


def test_trim_trends():
    s = trim_sweep()
    assert s["ct_sigma"][0] == 0.04 and s["ct_sigma"][-1] == pytest.approx(0.10)
    for k in ("inflow", "theta0", "beta0", "profile_drag"):
        assert np.all(np.diff(s[k]) > 0), k


def test_precone_shifts_coning():
    # With a stiff spring the coning approaches the precone; a precone raises beta0.
    p = rpcsym.bo105()
    assert trim(p.replace(precone=0.03)).beta0 > trim(p).beta0
    stiff = p.replace(nu_beta=10.0, precone=0.03)
    assert abs(trim(stiff).beta0 - 0.03) < 1e-3


@pytest.mark.parametrize("bad", [0.0, -0.01, CT_SIGMA_MAX * 1.01, float("nan"), "x"])
def test_no_trim_solution(bad):
    with pytest.raises(ValueError, match="ct_sigma"):
        trim(rpcsym.bo105(), bad)


def test_no_coning_root():
    # nu_beta < 1 with zero precone and a big Lock number: the centre-spring balance has no root in range
    p = rpcsym.bo105().replace(nu_beta=0.3, lock_number=40.0)
    with pytest.raises(ValueError, match="coning"):
        trim(p)


def test_top_level_trim_is_the_module_function():
    import rpcsym

    assert rpcsym.trim is trim_mod.trim
    assert rpcsym.trim(ct_sigma=0.07) == trim(ct_sigma=0.07)


def test_isa_density():
    # standard values: sea level 1.2250 kg/m^3; 15000 ft (4572 m) 0.7708 kg/m^3 (ISA tables)
    assert atmosphere.density() == pytest.approx(1.2250, abs=1e-4)
    assert atmosphere.density(15000 * atmosphere.FT) == pytest.approx(0.7708, abs=2e-4)
    # ISA - 40 K at sea level: ideal gas at the standard pressure
    assert atmosphere.density(0.0, -40.0) == pytest.approx(101325.0 / (287.05287 * 248.15), rel=1e-12)
    assert atmosphere.lock_number_at(5.08, 0.0, -40.0) == pytest.approx(5.08 * 288.15 / 248.15, rel=1e-12)
    with pytest.raises(ValueError, match="altitude"):
        atmosphere.density(20000.0)
    with pytest.raises(ValueError, match="delta_t"):
        atmosphere.density(0.0, -300.0)


def test_cli_trim(capsys, tmp_path):
    import json

    from rpcsym.cli.main import main

    assert main(["trim", "--set", "ct_sigma=0.07", "--json", "--out", str(tmp_path / "trim.png")]) == 0
    doc = json.loads(capsys.readouterr().out)
    t = trim(rpcsym.bo105(), 0.07)
    assert doc["theta0_rad"] == t.theta0 and doc["beta0_rad"] == t.beta0 and doc["ct_sigma"] == 0.07
    assert (tmp_path / "trim.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["trim"]) == 0
    assert "theta0" in capsys.readouterr().out
    # no trim beyond the stated maximum: one line, exit 2
    assert main(["trim", "--set", "ct_sigma=0.18"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "ct_sigma" in err
