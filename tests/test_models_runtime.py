"""Run-time model selection (rpcsym.model.catalog, Rotorcraft(model=...), --model, rpcsym models) and a model
with more coordinates than 6 (the fake 8-coordinate model of tests/fake_models.py) through every layer."""
from __future__ import annotations

import json

import numpy as np
import pytest

import fake_models
import rpcsym
from rpcsym import Rotorcraft, bo105
from rpcsym.analysis.batch import BatchLoop, batch_modes, parameter_array
from rpcsym.model.catalog import available_models, resolve_model
from rpcsym.parameters.registry import NAMES
from test_cli_basic import run_cli


@pytest.fixture
def fake(monkeypatch):
    fake_models.install(monkeypatch)
    return fake_models.NAME


def test_builtin_models_and_the_older_switch():
    assert set(available_models()) >= {"rigid", "residualized"}
    assert Rotorcraft().model == "residualized"
    assert Rotorcraft(residualize=False).model == "rigid"
    assert Rotorcraft(model="rigid").residualize is False
    for name in ("rigid", "residualized"):
        a, b = Rotorcraft(model=name), Rotorcraft(residualize=(name == "residualized"))
        for x, y in zip((a.M, a.C, a.K, a.B, a.D), (b.M, b.C, b.K, b.B, b.D)):
            np.testing.assert_array_equal(x, y)
    with pytest.raises(ValueError, match="contradicts"):
        Rotorcraft(model="rigid", residualize=True)
    with pytest.raises(ValueError, match=r"unknown model 'rigd'; did you mean 'rigid'\?"):
        Rotorcraft(model="rigd")
    # names of earlier releases say what became of them
    with pytest.raises(ValueError, match=r"unknown model 'recoil': retired, .*'seat_roll_only'"):
        Rotorcraft(model="recoil")
    with pytest.raises(ValueError, match=r"unknown model 'residualized_flexure': retired, .*'residualized_uncoupled'"):
        Rotorcraft(model="residualized_flexure")
    assert resolve_model(None) == "residualized"


def test_params_vector_by_name():
    p = bo105()
    names = ("omega", "nu_zeta", "radius")
    np.testing.assert_array_equal(p.vector(names), [p.omega, p.nu_zeta, p.radius])
    np.testing.assert_array_equal(p.vector(Rotorcraft().parameters)[:len(p.matrix_vector())], p.matrix_vector())
    assert Rotorcraft().parameters[len(p.matrix_vector()):] == ("mass", "flexure_coupling", "flexure_flap_frequency",
                                                              "flexure_lag_frequency", "flexure_pitch_offset",
                                                              "precone")
    with pytest.raises(ValueError, match="did you mean 'nu_zeta'"):
        p.vector(["nu_zta"])


def test_fake_model_vehicle_modes_and_derivatives(fake):
    v = Rotorcraft(model=fake)
    ref = Rotorcraft()
    assert v.model == fake and v.states == fake_models.STATES and len(v.states) == 8
    A, B, C, D = v.state_space()
    assert A.shape == (16, 16) and B.shape == (16, 2) and C.shape == (1, 16)
    ms = v.modes()
    assert len(ms.eigenvalues) == 16 and len(set(ms.names)) == len(ms)
    np.testing.assert_allclose(np.sort_complex(ms.eigenvalues), np.sort_complex(v.eigenvalues()), atol=1e-8 * 44)
    # the two inflow integrators (nu enters only through its rate) and the two inflow decays are named honestly
    inflow = [m for m in ms if m.largest == "inflow_cyclic"]
    assert all(m.name.startswith("inflow_cyclic_") for m in inflow), ms.table()
    assert sum(2 if m.kind == "oscillatory" else 1 for m in inflow) == 4, ms.table()  # 4 roots of 2 coordinates
    assert sum(m.kind == "zero" for m in inflow) == 2
    decays = [m.real for m in inflow if m.kind != "zero"]  # tau nu'' + nu' ~ 0: -Omega / tau, whirl-split
    np.testing.assert_allclose(decays, -v.params.omega / fake_models.TAU, rtol=0.05)
    # the rotor and body modes keep their names; lag regressive barely moves
    assert {"lag_regressive", "lag_progressive", "flap_progressive", "roll_attitude", "pitch_attitude"} <= set(ms.names)
    assert ms["lag_regressive"].freq_hz == pytest.approx(ref.modes()["lag_regressive"].freq_hz, rel=0.02)
    # analytic derivatives by name: zero for a parameter the model does not take, the 6-DOF block otherwise
    assert "hub_height" not in v.parameters
    assert all(not np.any(d) for d in v.derivatives("hub_height").values())
    d8, d6 = v.derivatives("lock_number"), Rotorcraft(bo105().replace(hub_height=0.0)).derivatives("lock_number")
    np.testing.assert_allclose(d8["C"][:6, :6], d6["C"], rtol=1e-12, atol=1e-15)
    h = 1e-6 * v.params.lock_number
    fd = (Rotorcraft(v.params.replace(lock_number=v.params.lock_number + h), fake).C
          - Rotorcraft(v.params.replace(lock_number=v.params.lock_number - h), fake).C) / (2 * h)
    np.testing.assert_allclose(d8["C"], fd, atol=1e-7)


def test_fake_model_batch_matches_single_cases(fake):
    rng = np.random.default_rng(3)
    P = parameter_array({"nu_zeta": rng.uniform(0.6, 0.75, 4), "lag_damping": rng.uniform(0.0, 0.03, 4)})
    L = BatchLoop(P, 1, model=fake)
    assert L.reduced and L.poles.shape == (4, 12)  # the 4 cyclic coordinates dropped: 4 + 8 states
    w = np.linspace(2.0, 120.0, 40)
    H = L.frequency_response(w, delay=0.1)
    bm = batch_modes(P, fake)
    assert bm.eigenvalues.shape == (4, 16)
    for i in range(4):
        params = bo105().replace(nu_zeta=float(P[i, NAMES.index("nu_zeta")]),
                                 lag_damping=float(P[i, NAMES.index("lag_damping")]))
        v = Rotorcraft(params, fake)
        ref = rpcsym.loop(v, rpcsym.pilot(1), cxy=params.cxy).frequency_response(w, delay=0.1)
        np.testing.assert_allclose(H[i], ref, rtol=1e-8)
        ms = v.modes()
        for name, lam in bm.named.items():
            m = ms.get(name)
            assert (np.isnan(lam[i]) if m is None else abs(lam[i] - m.eigenvalue) < 1e-8 * abs(m.eigenvalue)), name


def test_fake_model_gradient_against_finite_differences(fake):
    from rpcsym.analysis.gradients import gradient
    from rpcsym.analysis.stability import stability_map

    p = bo105()
    g = gradient(p, delay=0.2, parameters=["nu_zeta", "hub_height"], modes=False, model=fake)
    assert g.d_critical_gain["hub_height"] == 0.0

    def gcrit(x):
        lp = rpcsym.loop(Rotorcraft(p.replace(nu_zeta=x), fake), rpcsym.pilot(1), cxy=p.cxy)
        return float(stability_map(lp).critical_gain(0.2).gain)

    h = 1e-5
    fd = (gcrit(p.nu_zeta + h) - gcrit(p.nu_zeta - h)) / (2 * h)
    assert g.d_critical_gain["nu_zeta"] == pytest.approx(fd, rel=1e-4)


def test_cli_models_and_model_option(fake, capsys):
    rc, out, err = run_cli(capsys, "models", "--json")
    assert rc == 0 and err == ""
    doc = json.loads(out)
    assert doc["default"] == "residualized"
    got = {m["name"]: m for m in doc["models"]}
    assert got[fake]["states"] == list(fake_models.STATES) and got[fake]["cyclic"] == list(fake_models.CYCLIC)
    assert got["rigid"]["options"]["pitch"] == "rigid" and len(got["residualized"]["parameters"]) == 31
    assert len(got["residualized_uncoupled"]["parameters"]) == 26
    rc, out, _ = run_cli(capsys, "models")
    assert rc == 0 and all(n in out for n in got)
    rc, out, err = run_cli(capsys, "modes", "--model", fake, "--json")
    assert rc == 0 and err == ""
    names = [m["name"] for m in json.loads(out)["modes"]]
    assert names == list(Rotorcraft(model=fake).modes().names)
    rc, out, err = run_cli(capsys, "margin", "--model", fake, "--delay", "0.2", "--json")
    assert rc == 0
    lp = rpcsym.loop(Rotorcraft(model=fake), rpcsym.pilot(1), cxy=0.0)
    from rpcsym.analysis.stability import stability_map

    assert json.loads(out)["critical"][0]["gain"] == pytest.approx(float(stability_map(lp).critical_gain(0.2).gain),
                                                                   rel=1e-6)


def test_cli_unknown_model_one_line_exit_2(fake, capsys):
    for cmd in (["modes"], ["margin"], ["study", "lock"], ["report", "--quick"]):
        rc, out, err = run_cli(capsys, *cmd, "--model", "fak8")
        assert rc == 2 and out == "", cmd
        assert err.count("\n") == 1 and "did you mean 'fake8'?" in err and "rigid, residualized, " in err, err
        assert err.rstrip().endswith("fake8)"), err


def test_cli_unused_parameter_warns_once(fake, capsys):
    from rpcsym.cli import common

    common._WARNED.clear()
    rc, out, err = run_cli(capsys, "modes", "--model", fake, "--set", "hub_height=1.0", "--json")
    assert rc == 0 and json.loads(out)
    assert err == f"rpcsym: warning: --set hub_height: model '{fake}' does not use this parameter; it has no effect\n"
    rc, _, err = run_cli(capsys, "modes", "--model", fake, "--set", "hub_height=1.0", "--json")
    assert rc == 0 and err == ""  # once per process
    rc, _, err = run_cli(capsys, "modes", "--set", "hub_height=1.0", "--json")
    assert rc == 0 and err == ""  # the default model uses it


def test_rigid_pitch_is_an_alias(capsys):
    rc, a, _ = run_cli(capsys, "modes", "--rigid-pitch", "--json")
    rc2, b, _ = run_cli(capsys, "modes", "--model", "rigid", "--json")
    assert rc == rc2 == 0 and a == b
    from rpcsym.cli.records import mode_records

    assert json.loads(a)["modes"] == mode_records(Rotorcraft(model="rigid").modes().to_dict())


@pytest.mark.parametrize("order", [("--rigid-pitch", "--model", "detailed"), ("--model", "detailed", "--rigid-pitch")])
def test_rigid_pitch_with_another_model_is_refused_in_either_order(capsys, order):
    rc, out, err = run_cli(capsys, "modes", *order)
    assert rc == 2 and out == ""
    assert err.startswith("rpcsym modes: error: --rigid-pitch conflicts with --model detailed") and err.count("\n") == 1
    rc, _, err = run_cli(capsys, "modes", "--rigid-pitch", "--model", "rigid", "--json")
    assert rc == 0  # the same model twice is no conflict


def test_montecarlo_spec_model(fake):
    from rpcsym.analysis.montecarlo import parse_spec

    assert parse_spec({}).model == "residualized"
    assert parse_spec({"residualize": False}).model == "rigid"
    assert parse_spec({"model": fake}).model == fake
    with pytest.raises(ValueError, match="did you mean 'fake8'"):
        parse_spec({"model": "fake"})
    with pytest.raises(ValueError, match="contradicts"):
        parse_spec({"model": "rigid", "residualize": True})
