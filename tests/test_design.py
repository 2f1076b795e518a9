"""Design for margin (rpcsym.analysis.design): every check against an independent computation in the same test
(a dense delay grid of G_crit refined by a scalar minimiser, bisection, finite differences, other starting points),
never against nominal figures (the nominal physics changes)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import rpcsym
from rpcsym.analysis.design import ACTIVE_TOL, design, margin_points
from rpcsym.analysis.stability import stability_map
from rpcsym.cli.main import main
from rpcsym.core.export import read_csv
from rpcsym.model.hover_trim import apply_trim
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot

TAU_MAX = 0.6
PILOTS = (1, 2, 3)


def lowest_gcrit(params, pilots=PILOTS, tau_max=TAU_MAX, model="residualized") -> float:
    """min over pilots and delays in [0, tau_max] of G_crit(tau): a dense delay grid of critical_gain, the grid
    minimum refined by a bounded scalar minimiser (independent of the design's local-minimum machinery)."""
    v = rpcsym.Rotorcraft(params, model=model)
    best = math.inf
    for p in pilots:
        m = stability_map(loop(v, pilot(p), cxy=params.cxy), n=2000)
        taus = np.linspace(0.0, tau_max, 1201)
        g = np.asarray(m.critical_gain(taus).gain)
        i = int(np.argmin(g))
        gi = float(g[i])
        if 0 < i < taus.size - 1:
            res = minimize_scalar(lambda t: float(m.critical_gain(t).gain), bounds=(taus[i - 1], taus[i + 1]),
                                  method="bounded", options={"xatol": 1e-11})
            gi = min(gi, float(res.fun))
        best = min(best, gi)
    return best


@pytest.fixture(scope="module")
def nominal():
    return rpcsym.bo105()


@pytest.fixture(scope="module")
def target(nominal):
    """A target above the nominal margin (so that a change is needed), whatever the nominal physics."""
    return 1.15 * lowest_gcrit(nominal)


@pytest.fixture(scope="module")
def lag_design(nominal, target):
    return design(nominal, {"lag_damping": (0.0, 0.05)}, target=target)


# ----------------------------------------------------------------------------------------------
# the local minima of the boundary


def test_local_minima_give_the_lowest_critical_gain(nominal):
    for pts, pl in ((margin_points(nominal, p), p) for p in PILOTS):
        assert pts, "no local minimum found"
        assert min(q.gain for q in pts) == pytest.approx(lowest_gcrit(nominal, (pl,)), rel=1e-7)
        for q in pts:
            assert 0.0 <= q.delay_s <= TAU_MAX + 1e-12
            assert q.kind in ("peak", "tau_min", "tau_max", "edge")


def test_local_minima_are_on_the_boundary(nominal):
    """Each local minimum is a point of a branch: G_crit at its delay is at most its gain, and a local minimum of
    G_crit(tau) is reproduced by critical_gain when it is the lowest point there."""
    v = rpcsym.Rotorcraft(nominal)
    for p in PILOTS:
        m = stability_map(loop(v, pilot(p)), n=2000)
        for q in margin_points(nominal, p):
            cg = float(m.critical_gain(q.delay_s).gain)
            assert cg <= q.gain * (1 + 1e-9)
            h = 1.0 / abs(complex(loop(v, pilot(p)).response(2j * np.pi * q.freq_hz)))
            assert h == pytest.approx(q.gain, rel=1e-12)


def test_window_start_and_end_minima(nominal):
    """A window [tau_min, tau_max] cut inside the nominal map: its ends are local minima where G_crit falls
    towards them, at exactly the ends' delays, and their gains are critical gains there."""
    v = rpcsym.Rotorcraft(nominal)
    m = stability_map(loop(v, pilot(1)), n=2000)
    low = m.min_gain()
    window = (low.delay_s + 0.02, low.delay_s + 0.05)   # G_crit rises after the lowest point: start is a minimum
    pts = margin_points(nominal, 1, delay_range=window)
    ends = [q for q in pts if q.kind == "tau_min"]
    assert ends and min(q.gain for q in pts) == pytest.approx(float(m.critical_gain(window[0]).gain), rel=1e-9)
    assert ends[0].delay_s == window[0]


VARS_FD = ("lag_damping", "k_pzeta", "k_pbeta", "nu_theta", "ct_sigma", "g1c")


def test_local_minimum_gradients_against_finite_differences(nominal):
    # an interior point of every range (the nominal damper is at its lower limit 0); ct_sigma acts through the trim
    base = apply_trim(nominal.replace(lag_damping=0.005, k_pzeta=-0.02, k_pbeta=0.02))
    pts = margin_points(base, PILOTS, parameters=VARS_FD)
    for name in VARS_FD:
        x = float(base[name])
        h = 1e-5 * max(abs(x), 1e-2)

        def at(v):
            p = base.replace(**{name: v})
            return margin_points(apply_trim(p) if name == "ct_sigma" else p, PILOTS)

        plus, minus = at(x + h), at(x - h)
        for q in pts:
            if q.gain > 50:          # far from any target; only the low ones matter
                continue

            def match(lst):
                return min((r for r in lst if r.pilot == q.pilot and r.kind == q.kind),
                           key=lambda r: abs(r.freq_hz - q.freq_hz))

            fd = (match(plus).gain - match(minus).gain) / (2 * h)
            scale = max(abs(fd), 1e-3 * q.gain / max(abs(x), 1e-2))
            assert abs(q.d_gain[name] - fd) <= 2e-4 * scale, (name, q, fd)


# ----------------------------------------------------------------------------------------------
# the design


def test_lag_damper_alone_equals_a_bisection(nominal, target, lag_design):
    r = lag_design
    assert r.feasible and r.success
    d_bis = brentq(lambda d: lowest_gcrit(nominal.replace(lag_damping=d)) - target, 0.0, 0.05, xtol=1e-12)
    assert r.design["lag_damping"] == pytest.approx(d_bis, rel=1e-4)
    assert r.best_margin == pytest.approx(target, rel=1e-6)
    assert len(r.active) == 1 and abs(r.active[0]["margin"]) <= ACTIVE_TOL


def test_multiplier_is_the_price_of_margin(nominal, target, lag_design):
    """The multiplier of the active constraint is d(objective)/d(G_target): re-solve at G_target +- h."""
    h = 1e-3 * target
    up = design(nominal, {"lag_damping": (0.0, 0.05)}, target=target + h)
    dn = design(nominal, {"lag_damping": (0.0, 0.05)}, target=target - h)
    fd = (up.objective_value - dn.objective_value) / (2 * h)
    assert lag_design.active[0]["multiplier"] == pytest.approx(fd, rel=1e-3)
    # and for one variable, the objective is the squared change over the bound range
    assert lag_design.objective_value == pytest.approx((lag_design.design["lag_damping"] / 0.05) ** 2, rel=1e-12)


def test_constraint_gradients_at_the_solution_against_finite_differences(nominal, target):
    names = ("lag_damping", "k_pzeta")
    r = design(nominal, {"lag_damping": (0.0, 0.05), "k_pzeta": (-0.3, 0.0)}, target=target, pilots=(1, 3))
    assert r.feasible and r.active
    sol = nominal.replace(**r.design)
    for c in r.active:
        for name in names:
            x = r.design[name]
            h = 1e-6

            def g(v):
                pts = margin_points(sol.replace(**{name: v}), c["pilot"])
                return min((q for q in pts if q.kind == c["kind"]), key=lambda q: abs(q.freq_hz - c["freq_hz"])).gain

            fd = (g(x + h) - g(x - h)) / (2 * h)
            assert c["d_gain"][name] == pytest.approx(fd, rel=1e-5, abs=1e-6 * abs(c["gain"]))


def test_three_starting_points_agree(nominal, target):
    spec = {"lag_damping": (0.0, 0.05), "k_pzeta": (-0.3, 0.0), "k_pbeta": (-0.3, 0.3)}
    starts = [None, {"lag_damping": 0.04, "k_pzeta": -0.2}, {"lag_damping": 0.02, "k_pbeta": -0.1}]
    answers = [design(nominal, spec, target=target, start=s) for s in starts]
    for a in answers:
        assert a.feasible and a.success
    for a in answers[1:]:
        for n in spec:
            lo, hi = spec[n]
            assert abs(a.design[n] - answers[0].design[n]) <= 1e-3 * (hi - lo), n
    # the combination costs no more than either variable alone
    alone = design(nominal, {"lag_damping": (0.0, 0.05)}, target=target)
    assert answers[0].objective_value <= alone.objective_value + 1e-12


def test_minimise_one_variable(nominal, target, lag_design):
    """min:lag_damping with the pitch-lag coupling free needs no more damper than the damper alone, and the coupling
    then sits where the margin is met (active constraint) or at its bound."""
    r = design(nominal, {"lag_damping": (0.0, 0.05), "k_pzeta": (-0.3, 0.0)}, target=target,
               objective="min:lag_damping")
    assert r.feasible
    assert r.design["lag_damping"] <= lag_design.design["lag_damping"] + 1e-9
    assert r.active or r.design["k_pzeta"] in (-0.3, 0.0)
    assert lowest_gcrit(nominal.replace(**r.design)) >= target * (1 - 1e-6)


def test_already_feasible_changes_nothing(nominal):
    r = design(nominal, {"lag_damping": (0.0, 0.05), "k_pzeta": (-0.3, 0.0)}, target=0.5 * lowest_gcrit(nominal))
    assert r.feasible and r.success and not r.active
    assert r.change == {"lag_damping": 0.0, "k_pzeta": 0.0}


def test_infeasible_target_gives_the_best_margin_reachable(nominal):
    upper = 1e-3
    reachable = lowest_gcrit(nominal.replace(lag_damping=upper))   # the margin grows with the damper here
    r = design(nominal, {"lag_damping": (0.0, upper)}, target=1.5 * reachable)
    assert not r.feasible and not r.success
    assert r.design["lag_damping"] == pytest.approx(upper, rel=1e-6)
    assert r.best_margin == pytest.approx(reachable, rel=1e-6)
    assert "cannot be met" in r.message and "\n" not in r.message


def test_results_out(tmp_path, lag_design):
    r = lag_design
    r.to_json(tmp_path / "d.json")
    d = json.loads((tmp_path / "d.json").read_text())
    assert d["design"]["lag_damping"] == pytest.approx(r.design["lag_damping"], rel=1e-12)
    assert d["constraints"][d["active"][0]]["active"] is True
    assert set(d["margins_before"]) == {"1", "2", "3"}
    r.to_csv(tmp_path / "h.csv")
    cols = read_csv(tmp_path / "h.csv")
    assert cols["lag_damping"][-1] == pytest.approx(r.design["lag_damping"], rel=1e-9)
    assert cols["iteration"][0] == 0 and cols["lag_damping"][0] == 0.0
    assert np.all(np.diff(cols["iteration"]) == 1)


def test_figure(lag_design):
    import matplotlib

    matplotlib.use("Agg")
    fig = lag_design.plot()
    assert len(fig.axes) == len(lag_design.pilots) + 2
    top = fig.axes[0]
    assert top.get_yscale() == "log" and "ms" in top.get_xlabel()
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("before" in t for t in labels) and any("after" in t for t in labels)
    import matplotlib.pyplot as plt

    plt.close(fig)


# ----------------------------------------------------------------------------------------------
# bad specifications


@pytest.mark.parametrize("kwargs, words", [
    ({"variables": {"lag_dampin": (0, 0.05)}}, "lag_damping"),
    ({"variables": {"lag_damping": (0.05, 0.0)}}, "reversed"),
    ({"variables": {"lag_damping": (0.01, 0.05)}}, "outside its bounds"),
    ({"variables": {"lag_damping": (-1.0, 0.05)}}, "lower bound"),
    ({"variables": {"n_blades": (3, 5)}}, "integer"),
    ({"variables": {"flap_hinge_offset": (0.0, 0.2)}}, "does not use"),
    ({"variables": {}}, "at least one"),
    ({"variables": {"lag_damping": 0.05}}, "lower, upper"),
    ({"target": 0.0}, "target"),
    ({"target": math.nan}, "target"),
    ({"pilots": (1, 4)}, "pilot"),
    ({"pilots": (1, 1)}, "repeated"),
    ({"delay_range": (0.3, 0.1)}, "tau_max"),
    ({"delay_range": -0.1}, "tau_max"),
    ({"objective": "min:k_pzeta"}, "design variables"),
    ({"objective": "smallest"}, "objective"),
    ({"weights": {"lag_damping": 0.0}}, "weights"),
    ({"start": {"lag_damping": 0.1}}, "outside its bounds"),
])
def test_bad_specs_are_refused(kwargs, words):
    kw = {"variables": {"lag_damping": (0.0, 0.05)}, **kwargs}
    with pytest.raises(ValueError) as exc:
        design(**kw)
    assert words in str(exc.value) and "\n" not in str(exc.value)


# ----------------------------------------------------------------------------------------------
# the command line


def test_cli_json_matches_the_api(capsys, target, lag_design):
    rc = main(["design", "--var", "lag_damping=0:0.05", "--target", repr(target), "--json", "--quiet"])
    out = capsys.readouterr()
    assert rc == 0
    d = json.loads(out.out)
    assert d["design"]["lag_damping"] == pytest.approx(lag_design.design["lag_damping"], rel=1e-9)
    assert out.err == ""


def test_cli_progress_lines_and_table(capsys, target):
    rc = main(["design", "--var", "lag_damping=0:0.05", "--target", repr(target), "--pilot", "1"])
    out = capsys.readouterr()
    assert rc == 0
    lines = [ln for ln in out.err.splitlines() if ln.startswith("design: iteration")]
    assert len(lines) >= 2
    assert "active constraints" in out.out and "lag_damping" in out.out


def test_cli_infeasible_is_one_line_and_exit_2(capsys, nominal):
    target = 1.5 * lowest_gcrit(nominal.replace(lag_damping=1e-3))
    rc = main(["design", "--var", "lag_damping=0:0.001", "--target", repr(target), "--quiet"])
    out = capsys.readouterr()
    assert rc == 2 and out.out == ""
    assert len(out.err.strip().splitlines()) == 1 and "best margin reachable" in out.err


@pytest.mark.parametrize("argv, words", [
    (["--var", "lag_damping=0.05:0"], "reversed"),
    (["--var", "lag_damping"], "NAME=LO:HI"),
    (["--var", "lag_damping=0"], "NAME=LO:HI"),
    (["--var", "lag_damping=a:1"], "not a number"),
    (["--var", "nosuch=0:1"], "unknown"),
    (["--var", "lag_damping=0:0.05", "--weight", "k_pzeta=2"], "design variables"),
    (["--var", "lag_damping=0:0.05", "--out", "x.txt"], "--out"),
])
def test_cli_bad_specs(capsys, argv, words):
    rc = main(["design", "--quiet", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and words in err, err


# ----------------------------------------------------------------------------------------------
# the report section and the JSON key scheme


def test_report_section(tmp_path, nominal, target, lag_design):
    from rpcsym.presentation.design_section import design_section

    lines = design_section(tmp_path, nominal, target=target, dpi=60)
    text = "\n".join(lines)
    assert lines[0] == "## Design for margin"
    for stem in ("design_lag_damping", "design_k_pzeta", "design_combination"):
        assert (tmp_path / f"{stem}.json").is_file() and f"({stem}.json)" in text
    assert (tmp_path / "design_combination.png").stat().st_size > 0
    assert (tmp_path / "design_combination.csv").is_file()
    lag = json.loads((tmp_path / "design_lag_damping.json").read_text())
    assert lag["design"]["lag_damping"] == pytest.approx(lag_design.design["lag_damping"], rel=1e-9)
    combo = json.loads((tmp_path / "design_combination.json").read_text())
    assert combo["objective_value"] <= lag["objective_value"] + 1e-12   # the combination costs no more


def test_json_keys_carry_their_units(lag_design):
    import re

    time_key, freq_key = re.compile(r"(delay|t_end|step|tau|time|elapsed)"), re.compile(r"freq")

    def keys(obj):
        if isinstance(obj, dict):
            for k, v in obj.items():
                yield k
                yield from keys(v)
        elif isinstance(obj, list):
            for v in obj:
                yield from keys(v)

    bad = [k for k in keys(lag_design.to_dict())
           if (time_key.search(k) and not k.endswith("_s")) or (freq_key.search(k) and not k.endswith("_hz"))]
    assert not bad


# ----------------------------------------------------------------------------------------------
# the full-loop path and a model with more coordinates


def test_full_loop_path_equals_the_shared_modal_path(monkeypatch, nominal, target, lag_design):
    """With the shared modal form refused, every design evaluation builds full loops and stability maps: the same
    design."""
    from rpcsym.analysis import margin_minima

    monkeypatch.setattr(margin_minima.VehicleModal, "MODAL_TOL", -1.0)
    r = design(nominal, {"lag_damping": (0.0, 0.05)}, target=target)
    assert r.design["lag_damping"] == pytest.approx(lag_design.design["lag_damping"], rel=1e-8)
    for p in PILOTS:
        assert r.margins_after[p]["gain"] == pytest.approx(lag_design.margins_after[p]["gain"], rel=1e-9)


def test_eight_coordinate_model(monkeypatch):
    import fake_models

    fake_models.install(monkeypatch)
    params = rpcsym.bo105()
    pts = margin_points(params, (1, 3), model=fake_models.NAME, parameters=["lag_damping"])
    for p in (1, 3):
        assert min(q.gain for q in pts if q.pilot == p) == pytest.approx(
            lowest_gcrit(params, (p,), model=fake_models.NAME), rel=1e-7)
    t = 1.1 * min(q.gain for q in pts)
    r = design(params, {"lag_damping": (0.0, 0.05)}, target=t, pilots=(1, 3), model=fake_models.NAME)
    assert r.feasible and r.best_margin == pytest.approx(t, rel=1e-6)
    assert lowest_gcrit(params.replace(**r.design), (1, 3), model=fake_models.NAME) == pytest.approx(t, rel=1e-6)


# ----------------------------------------------------------------------------------------------
# the optional population constraint (common random numbers)


def test_population_probability_gradient_and_common_random_numbers():
    from rpcsym.analysis.design_population import population_from_spec
    from rpcsym.analysis.margin_minima import DesignEvaluator

    pop = population_from_spec({"samples": 16, "seed": 7})
    again = population_from_spec({"samples": 16, "seed": 7})
    assert [p.w_n for p in pop.pilots] == [p.w_n for p in again.pilots]   # the same pilots every time
    ev = DesignEvaluator(rpcsym.bo105(), "residualized", ("lag_damping", "k_pzeta"), None, (1,), 0.0, TAU_MAX,
                         None, 20.0, 2000)
    x = np.array([0.002, -0.01])
    g = pop.gradient(ev, ev.at(x))
    for i in range(2):
        h = 1e-6
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        fd = (pop.evaluate(ev, ev.at(xp))["p"] - pop.evaluate(ev, ev.at(xm))["p"]) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-5, abs=1e-9)
    d = pop.evaluate(ev, ev.at(x))
    assert 0.0 < d["p"] < 1.0 and 0.0 <= d["fraction"] <= 1.0


def test_population_constraint_is_met_and_costs_more(nominal):
    from rpcsym.analysis.design_population import population_from_spec
    from rpcsym.analysis.margin_minima import DesignEvaluator

    spec = {"samples": 16, "seed": 7}
    pop = population_from_spec(spec)
    ev = DesignEvaluator(nominal, "residualized", ("lag_damping",), None, (1,), 0.0, TAU_MAX, None, 20.0, 2000)
    p0 = pop.evaluate(ev, ev.at(np.array([0.0])))["p"]
    low_target = 0.5 * lowest_gcrit(nominal, (1,))     # met by the nominal: only the population constraint acts
    r = design(nominal, {"lag_damping": (0.0, 0.05)}, target=low_target, pilots=(1,),
               population={**spec, "p_max": 0.5 * p0})
    assert r.feasible and r.population["active"] and not r.active
    assert r.population["p_after"] == pytest.approx(0.5 * p0, rel=1e-6)
    assert r.population["p_before"] == pytest.approx(p0, rel=1e-12)
    assert r.design["lag_damping"] > 0


@pytest.mark.parametrize("population, words", [
    ({"samples": 0}, "samples"), ({"p_max": 0.0}, "p_max"), ({"p_max": 1.5}, "p_max"), ({"pilots": 3}, "unknown"),
    ("lots", "mapping"),
])
def test_bad_population_specs(population, words):
    with pytest.raises(ValueError) as exc:
        design(variables={"lag_damping": (0.0, 0.05)}, population=population)
    assert words in str(exc.value)


def test_report_cases_hold_any_nominal():
    from rpcsym.presentation.design_section import design_cases

    for changes in ({}, {"lag_damping": 0.08, "k_pzeta": 0.1}, {"k_pzeta": -0.4, "k_pbeta": 0.5}):
        params = rpcsym.bo105().replace(**changes)
        for _, _, variables in design_cases(params):
            for name, (lo, hi) in variables.items():
                assert lo < hi and lo <= params[name] <= hi
