"""Analytic sensitivities (rpcsym.gradient) against central finite differences of the same quantities."""
import json
import math

import numpy as np
import pytest
import scipy.optimize

import rpcsym
from rpcsym.cli.main import main as cli_main
from rpcsym.analysis.gradients import (DEFAULT_PARAMETERS, TRIM_OUTPUTS, TRIM_PARAMETERS, gradient, min_point,
                             mode_derivatives, response_derivatives, trim_jacobian)
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot
from rpcsym.analysis.stability import stability_map
from rpcsym.model.hover_trim import apply_trim, trim

RTOL = 1e-5
#: Relative step of the central differences (absolute 1e-5 for a parameter at 0).
STEP = 1e-4
# The base point is trimmed exactly (bo105.toml holds the trim to 6 digits), so that the finite differences
# of the re-trimmed quantities start from the same parameter set as the analytic derivatives.
from systems import uncoupled_bo105  # noqa: E402

P0 = apply_trim(rpcsym.bo105())
#: the uncoupled model's data (R = 0): the geometry of the branch-jump, tie and peak-switch cases below
PU = apply_trim(uncoupled_bo105())
#: Parameters at the lower end of their range: one-sided second-order differences.
AT_LOWER_BOUND = {"lag_damping"}
#: Parameters at the upper end of their range (the flexure coupling R = 1): one-sided, backward.
AT_UPPER_BOUND = {"flexure_coupling"}


def perturbed(params, name, value, retrim=False):
    """The parameter set with ``name = value``, re-trimmed where the parameter acts through the trim."""
    p = params.replace(**{name: value})
    if name in TRIM_PARAMETERS or (retrim and name in ("lock_number", "nu_beta", "twist", "lift_slope")):
        p = apply_trim(p)
    return p


def fd(fun, params, name, retrim=False):
    """Finite-difference derivative of ``fun(params)`` (scalar or array) with respect to one parameter.

    Central differences with steps ``h`` and ``h/2`` combined by Richardson extrapolation (error O(h^4));
    one-sided second-order differences for a parameter at either end of its range.
    """
    x = params[name]
    h = STEP * abs(x) if x else 1e-5
    f = lambda v: np.asarray(fun(perturbed(params, name, v, retrim)))  # noqa: E731
    if name in AT_LOWER_BOUND or name in AT_UPPER_BOUND:
        f0 = f(x)
        sign = 1.0 if name in AT_LOWER_BOUND else -1.0
        d = lambda k: sign * (-3 * f0 + 4 * f(x + sign * k) - f(x + 2 * sign * k)) / (2 * k)  # noqa: E731
    else:
        d = lambda k: (f(x + k) - f(x - k)) / (2 * k)  # noqa: E731
    return (4 * d(h / 2) - d(h)) / 3


def assert_close(analytic, numeric, scale, what):
    """``|a - n| <= RTOL * max(|n|, scale)``: relative, with an absolute floor for derivatives that vanish."""
    err = abs(analytic - numeric)
    assert err <= RTOL * max(abs(numeric), scale), f"{what}: analytic {analytic!r}, finite difference {numeric!r}"


def floor(quantity, params, name):
    """A derivative scale below which the comparison is absolute: 1e-4 of |Q| per unit of the parameter."""
    return 1e-4 * abs(quantity) / max(abs(params[name]), 1e-2)


def loop_of(params, number=1):
    return loop(rpcsym.Rotorcraft(params), pilot(number), cxy=params.cxy)


# --- the trim --------------------------------------------------------------------------------
def test_trim_jacobian_against_finite_differences():
    names = ["ct_sigma", "solidity", "precone", "drag_delta0", "drag_delta2", "lock_number", "nu_beta", "twist",
             "lift_slope", "nu_zeta"]
    J = trim_jacobian(P0, names)

    def outputs(p):
        t = trim(p)
        return np.array([getattr(t, k) for k in TRIM_OUTPUTS])

    y0 = outputs(P0)
    for j, n in enumerate(names):
        num = fd(outputs, P0, n)
        for r, out in enumerate(TRIM_OUTPUTS):
            assert_close(J[r, j], num[r], floor(y0[r], P0, n), f"d {out}/d {n}")
    assert not np.any(J[:, names.index("nu_zeta")])


# --- dH_nom/dp -------------------------------------------------------------------------------
S = 1j * 2 * np.pi * np.array([0.42, 2.19, 12.3])


def test_response_derivatives_against_finite_differences():
    d = response_derivatives(loop_of(P0), S)
    assert set(d) == set(DEFAULT_PARAMETERS)
    H0 = loop_of(P0).response(S)
    for n in DEFAULT_PARAMETERS:
        num = fd(lambda p: loop_of(p).response(S), P0, n)
        for k in range(S.size):
            scale = floor(abs(H0[k]), P0, n)
            assert abs(d[n][k] - num[k]) <= RTOL * max(abs(num[k]), scale), (n, k, d[n][k], num[k])


def test_response_derivative_gearing_closed_form():
    # cxy = 0: H_nom is proportional to g1c, independent of g1s; cxy enters as G_1S H_YS
    lp = loop_of(P0)
    d = response_derivatives(lp, S, ["g1c", "g1s", "cxy"])
    H = lp.response(S)
    np.testing.assert_allclose(d["g1c"], H / P0.g1c, rtol=1e-12)
    assert not np.any(d["g1s"])
    hys = rpcsym.vehicle_response(lp.vehicle, S)[1]
    np.testing.assert_allclose(d["cxy"], -pilot(1).response(S) * math.radians(P0.g1s) * hys / 9.81, rtol=1e-10)


# --- critical gain at a fixed delay ----------------------------------------------------------
def crit(p, delay, number=1):
    return stability_map(loop_of(p, number)).critical_gain(delay)


@pytest.mark.parametrize("delay, branch", [(0.1, 1.0), (0.3, 2.0)])
def test_critical_gain_against_finite_differences(delay, branch):
    """Two delays with the critical crossing on different branches (0.42 Hz body/pilot, 2.0 Hz lag)."""
    g = gradient(P0, delay=delay, modes=False)
    assert g.critical["status"] == "ok"
    assert g.critical["branch"] == branch
    c0 = crit(P0, delay)
    assert g.critical["gain"] == pytest.approx(c0.gain, rel=1e-12)
    for n in DEFAULT_PARAMETERS:
        num = fd(lambda p: crit(p, delay).gain, P0, n)
        assert_close(g.d_critical_gain[n], float(num), floor(c0.gain, P0, n), f"dG_crit/d{n} at {delay} s")
        numf = fd(lambda p: crit(p, delay).freq_hz, P0, n)
        assert_close(g.d_critical_freq_hz[n], float(numf), floor(c0.freq_hz, P0, n), f"df_crit/d{n}")


def test_critical_gain_gearing_closed_form():
    # G_crit = 1/|H_nom| with H_nom proportional to g1c (cxy = 0): p/G dG/dp = -1, the frequency does not move
    g = gradient(P0, delay=0.1, parameters=["g1c", "g1s"], modes=False)
    assert g.normalised("critical")["g1c"] == pytest.approx(-1.0, rel=1e-12)
    assert g.d_critical_freq_hz["g1c"] == pytest.approx(0.0, abs=1e-12)
    assert g.d_critical_gain["g1s"] == 0.0


def test_critical_gain_other_pilot_and_rigid_chain():
    p = P0.replace(cxy=0.3)
    lp = loop(rpcsym.Rotorcraft(p, residualize=False), pilot(2), cxy=0.3)
    names = ["nu_zeta", "cxy", "g1s", "omega", "ct_sigma"]
    g = gradient(lp, delay=0.25, parameters=names, modes=False)
    assert g.critical["status"] == "ok"

    def G(q):
        lq = loop(rpcsym.Rotorcraft(q, residualize=False), pilot(2), cxy=q.cxy)
        return stability_map(lq).critical_gain(0.25).gain

    for n in names:
        assert_close(g.d_critical_gain[n], float(fd(G, p, n)), floor(g.critical["gain"], p, n), n)


# --- the lowest point of the map -------------------------------------------------------------
def low(p):
    gain, delay, freq, status, _, _ = min_point(loop_of(p))
    assert status == "ok"
    return np.array([gain, delay, freq])


def test_min_point_refinement_agrees_with_the_map():
    ref = stability_map(loop_of(P0)).min_gain()
    gain, delay, freq = low(P0)
    assert gain == pytest.approx(ref.gain, rel=1e-12)
    assert delay == pytest.approx(ref.delay_s, rel=1e-6)
    assert freq == pytest.approx(ref.freq_hz, rel=1e-6)
    # the refined peak is a stationary point of |H_nom| (independent check by a bounded optimiser)
    lp = loop_of(P0)
    w = 2 * np.pi * freq
    res = scipy.optimize.minimize_scalar(lambda x: -abs(lp.response(1j * x)), bounds=(0.99 * w, 1.01 * w),
                                         method="bounded", options={"xatol": 1e-12})
    assert res.x == pytest.approx(w, rel=1e-6)


def test_min_gain_and_delay_against_finite_differences():
    g = gradient(P0, modes=False)
    assert g.min_gain["status"] == "ok"
    y0 = low(P0)
    for n in DEFAULT_PARAMETERS:
        num = fd(low, P0, n)
        assert_close(g.d_min_gain[n], num[0], floor(y0[0], P0, n), f"dG_min/d{n}")
        assert_close(g.d_min_delay[n], num[1], floor(y0[1], P0, n), f"dtau_min/d{n}")
        assert_close(g.d_min_freq_hz[n], num[2], floor(y0[2], P0, n), f"df_min/d{n}")


def test_retrim_lock_number_through_the_trim():
    names = ["lock_number", "nu_beta", "twist", "lift_slope"]
    frozen = gradient(P0, parameters=names, modes=False)
    g = gradient(P0, parameters=names, retrim=True, modes=False)
    for n in names:
        num = fd(lambda p: low(p)[0], P0, n, retrim=True)
        assert_close(g.d_min_gain[n], float(num), floor(g.min_gain["gain"], P0, n), f"retrim dG_min/d{n}")
        assert g.d_min_gain[n] != pytest.approx(frozen.d_min_gain[n], rel=1e-6)


# --- modes -----------------------------------------------------------------------------------
def test_mode_derivatives_against_finite_differences():
    v = rpcsym.Rotorcraft(P0)
    ms = v.modes()
    d = mode_derivatives(v)
    assert "roll_attitude" not in d and "lag_regressive" in d
    for name in d:
        m0 = ms.by_name(name)

        def q(p, name=name):
            m = rpcsym.Rotorcraft(p).modes().by_name(name)
            return np.array([m.real, m.imag, m.freq_hz, m.damping])

        for n in DEFAULT_PARAMETERS:
            num = fd(q, P0, n)
            a = [d[name]["d_real"][n], d[name]["d_imag"][n], d[name]["d_freq_hz"][n], d[name]["d_damping"][n]]
            ref = [abs(m0.eigenvalue), abs(m0.eigenvalue), abs(m0.eigenvalue) / (2 * np.pi), 1.0]
            for k, what in enumerate(("real", "imag", "freq_hz", "damping")):
                assert_close(a[k], num[k], floor(ref[k], P0, n), f"{name} d{what}/d{n}")


def test_lag_damper_raises_the_lag_regressive_damping():
    d = mode_derivatives(rpcsym.Rotorcraft(P0), ["lag_damping", "g1c"])
    assert d["lag_regressive"]["d_damping"]["lag_damping"] > 0
    assert d["lag_regressive"]["d_damping"]["g1c"] == 0.0


# --- where the derivative does not exist -----------------------------------------------------
def test_branch_jump_detected():
    """Near 0.19 s the critical crossing jumps from 0.35 Hz (branch 1) to the lag branch (2, 2.26 Hz): the lag branch
    turns (a minimum of its delay) with a gain below G_crit, so a pair of crossings is born there."""
    lp = loop_of(PU)

    def tau_hat(w):  # branch 2 near 2.26 Hz: the principal value is the one in [0, 2 pi / w)
        return float(np.mod(np.angle(lp.response(1j * w)) - np.pi, 2 * np.pi) / w)

    def stationary(w):  # d tau_hat / dw = 0  <=>  d arg H / dw = tau_hat
        return float((lp.derivative(1j * w) / lp.response(1j * w)).real) - tau_hat(w)

    w_turn = scipy.optimize.brentq(stationary, 2 * np.pi * 2.255, 2 * np.pi * 2.275, xtol=1e-14)
    tau_b = tau_hat(w_turn)
    assert 0.190 < tau_b < 0.191
    assert 1 / abs(lp.response(1j * w_turn)) < crit(PU, tau_b - 1e-6).gain  # the newborn pair is below G_crit

    names = ["nu_zeta", "ixx", "g1c"]
    g = gradient(PU, delay=tau_b, parameters=names, modes=False)
    assert g.critical["status"] == "branch_jump"
    assert "jumps" in g.critical["message"]
    assert all(math.isnan(v) for v in g.d_critical_gain.values())
    assert g.critical["nearest_jump_s"] == pytest.approx(tau_b, abs=1e-12)
    # the finite difference across the jump is no derivative at all: G_crit is discontinuous in nu_zeta there
    x = PU.nu_zeta
    h = 1e-7 * x
    up = crit(PU.replace(nu_zeta=x + h), tau_b)
    dn = crit(PU.replace(nu_zeta=x - h), tau_b)
    assert {up.branch, dn.branch} == {1.0, 2.0}
    assert abs(up.gain - dn.gain) > 0.1
    # short of the jump the derivative is returned (and it is right: see the finite-difference tests), with the
    # distance to the jump
    before = gradient(PU, delay=tau_b - 1e-3, parameters=names, modes=False)
    assert before.critical["status"] == "ok" and before.critical["branch"] == 1.0
    assert before.critical["nearest_jump_s"] == pytest.approx(tau_b, rel=1e-6)  # an estimate, error O(1e-3^2)
    num = fd(lambda p: crit(p, tau_b - 1e-3).gain, PU, "nu_zeta")
    assert_close(before.d_critical_gain["nu_zeta"], float(num), 0.0, "dG_crit/dnu_zeta short of the jump")
    after = gradient(PU, delay=tau_b + 1e-3, parameters=names, modes=False)
    assert after.critical["status"] == "ok" and after.critical["branch"] == 2.0
    num = fd(lambda p: crit(p, tau_b + 1e-3).gain, PU, "nu_zeta")
    assert_close(after.d_critical_gain["nu_zeta"], float(num), 0.0, "dG_crit/dnu_zeta past the jump")


def test_branch_switch_tie_reported():
    """Near 0.65 s the critical crossing moves continuously from branch 2 (1.26 Hz) to branch 3 (2.23 Hz): at the
    tie G_crit has a kink; no derivative, the one-sided derivatives of both crossings instead."""
    smap = stability_map(loop_of(PU))

    def gap(tau):
        c = smap.crossings(tau)
        return math.log(c.gain[c.branch == 2.0].min() / c.gain[c.branch == 3.0].min())

    tau = scipy.optimize.brentq(gap, 0.64, 0.66, xtol=1e-15)
    names = ["nu_zeta", "ixx"]
    g = gradient(PU, delay=tau, parameters=names, modes=False)
    assert g.critical["status"] == "branch_switch" and "switches" in g.critical["message"]
    assert all(math.isnan(v) for v in g.d_critical_gain.values())
    comp = g.critical["competing"]
    assert sorted(c["branch"] for c in comp) == [2.0, 3.0]
    # G_crit = min(G_2, G_3): the forward difference follows the crossing that falls faster, the backward one
    # the other
    x = PU.nu_zeta
    h = 1e-7 * x
    g0 = crit(PU, tau).gain
    right = (crit(PU.replace(nu_zeta=x + h), tau).gain - g0) / h
    left = (g0 - crit(PU.replace(nu_zeta=x - h), tau).gain) / h
    d = sorted(c["d_gain"]["nu_zeta"] for c in comp)
    assert abs(d[1] - d[0]) > 0.1 * abs(d[1])
    assert right == pytest.approx(d[0], rel=1e-4)
    assert left == pytest.approx(d[1], rel=1e-4)
    # off the tie, on either side, one derivative again
    for dt, branch in ((-1e-3, 2.0), (1e-3, 3.0)):
        off = gradient(PU, delay=tau + dt, parameters=names, modes=False)
        assert off.critical["status"] == "ok" and off.critical["branch"] == branch


def test_peak_switch_detected():
    """Two peaks of |H_nom| (1.90 and 2.19 Hz) of equal height: the lowest point of the map jumps between them."""

    def two_peaks(c):
        lp = loop_of(PU.replace(lag_structural_damping=c))
        smap = stability_map(lp)
        g, w = smap.gain, smap.omega
        out = []
        for lo, hi in ((1.8, 2.0), (2.1, 2.3)):  # Hz: the two peaks, found by a bounded optimiser
            sel = (smap.freq_hz > lo) & (smap.freq_hz < hi)
            j = np.flatnonzero(sel)[np.argmin(g[sel])]
            res = scipy.optimize.minimize_scalar(lambda x: -abs(lp.response(1j * x)), bounds=(w[j - 1], w[j + 1]),
                                                 method="bounded", options={"xatol": 1e-13 * w[j]})
            out.append(-1 / res.fun)
        return out

    c_tie = scipy.optimize.brentq(lambda c: math.log(two_peaks(c)[0] / two_peaks(c)[1]), PU.lag_structural_damping,
                                  0.03, xtol=1e-15)
    p = PU.replace(lag_structural_damping=c_tie)
    g = gradient(p, parameters=["lag_structural_damping", "nu_zeta"], modes=False)
    assert g.min_gain["status"] == "peak_switch" and "jumps" in g.min_gain["message"]
    assert math.isnan(g.d_min_gain["lag_structural_damping"]) and math.isnan(g.d_min_delay["nu_zeta"])
    # the kink: the one-sided differences differ by far more than their error
    h = 1e-6 * c_tie
    G = [min(two_peaks(c)) for c in (c_tie - h, c_tie, c_tie + h)]
    left, right = (G[1] - G[0]) / h, (G[2] - G[1]) / h
    assert abs(left - right) > 0.1 * max(abs(left), abs(right))
    # away from the tie: a derivative again
    assert gradient(PU, parameters=["nu_zeta"], modes=False).min_gain["status"] == "ok"


def test_no_crossing_reported():
    # 5-6 Hz holds no crossing of 0.1 s (the critical one is at 0.42 Hz) and no peak of |H_nom|
    g = gradient(P0, delay=0.1, parameters=["nu_zeta"], modes=False, f_min_hz=5.0, f_max_hz=6.0, n=50)
    assert g.critical["status"] == "none" and math.isinf(g.critical["gain"])
    assert math.isnan(g.d_critical_gain["nu_zeta"])
    assert g.min_gain["status"] == "edge" and math.isnan(g.d_min_gain["nu_zeta"])


def test_bad_input():
    with pytest.raises(ValueError, match="nu_zet"):
        gradient(parameters=["nu_zet"])
    with pytest.raises(ValueError, match="n_blades"):
        gradient(parameters=["n_blades"])
    with pytest.raises(ValueError, match="delay"):
        gradient(delay=-0.1)
    with pytest.raises(ValueError, match="pilot"):
        gradient(loop_of(P0), pilot=1)


# --- interface -------------------------------------------------------------------------------
def test_top_level_function_is_the_module_function():
    import rpcsym
    import rpcsym.analysis.gradients as module

    a = rpcsym.gradient(P0, delay=0.1, parameters=["nu_zeta"], modes=False)
    b = gradient(P0, delay=0.1, parameters=["nu_zeta"], modes=False)
    assert rpcsym.gradient is module.gradient
    assert isinstance(a, module.Gradient) and a.d_min_gain == b.d_min_gain


def test_ranked_and_json_shape():
    g = gradient(P0, delay=0.1)
    d = g.to_dict()
    for key in ("critical_gain", "d_critical_gain", "min_gain", "d_min_gain", "d_min_delay_s", "modes"):
        assert key in d
    assert set(d["modes"]["lag_regressive"]) >= {"d_damping", "d_freq_hz"}
    json.dumps(d, allow_nan=True)
    rows = g.ranked("min")
    norm = [abs(r["normalised"]) for r in rows if not math.isnan(r["normalised"])]
    assert norm == sorted(norm, reverse=True)
    assert any(r["name"] == "lag_damping" for r in rows)  # value 0: ranked per unit, at the end
    assert math.isnan(rows[-1]["normalised"]) or not any(math.isnan(r["normalised"]) for r in rows)


def test_cli_json_table_and_plot(tmp_path, capsys):
    out = tmp_path / "tornado.png"
    assert cli_main(["gradient", "--pilot", "1", "--delay", "0.3", "--set", "nu_zeta=0.7", "--json",
                     "--out", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    g = gradient(rpcsym.bo105().replace(nu_zeta=0.7), delay=0.3, modes=False)
    assert d["critical_gain"] == pytest.approx(g.critical["gain"], rel=1e-12)
    assert d["d_min_gain"]["lag_damping"] == pytest.approx(g.d_min_gain["lag_damping"], rel=1e-12)
    assert out.stat().st_size > 1000
    assert cli_main(["gradient", "--pilot", "1"]) == 0
    text = capsys.readouterr().out
    assert "p/G dG/dp" in text and "nu_beta" in text
    # the lowest point at the edge of the range: not differentiable, ranked by G_crit instead
    assert cli_main(["gradient", "--f-min", "0.2", "--f-max", "1.5", "--param", "omega", "--param", "nu_zeta",
                     "--out", str(tmp_path / "edge.png")]) == 0
    text = capsys.readouterr().out
    assert "[edge]" in text and "ranked by G_crit" in text
    assert cli_main(["gradient", "--pilot", "4"]) == 2
    assert cli_main(["gradient", "--delay", "-1"]) == 2
    assert cli_main(["gradient", "--param", "nu_zet"]) == 2
