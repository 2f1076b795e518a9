"""Results out and back: to_dict / to_json / CSV of maps, modes, simulations, Monte-Carlo; Params.to_toml."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import rpcsym
from rpcsym.analysis.simulation import SimulationResult, simulate
from rpcsym.analysis.stability import CriticalGain, stability_map
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot
from rpcsym.parameters.values import Params, bo105


@pytest.fixture(scope="module")
def nominal_loop():
    return loop(rpcsym.Rotorcraft(), pilot(1))


@pytest.fixture(scope="module")
def smap(nominal_loop):
    return stability_map(nominal_loop, n=300, tau_max_s=0.6)


def test_params_to_toml_round_trips(tmp_path):
    p = bo105().replace(nu_zeta=0.7123456789012345, lag_damping=0.0135)
    path = tmp_path / "p.toml"
    text = p.to_toml(path)
    assert path.read_text(encoding="utf-8") == text
    q = Params.from_toml(path)
    assert q == p
    assert q.to_dict() == p.to_dict()  # bit for bit
    for name in p:
        assert q.info(name).source == p.info(name).source
        assert q.info(name).status == p.info(name).status
        assert q.info(name).plausible == p.info(name).plausible


def test_params_to_toml_quotes_awkward_sources(tmp_path):
    from rpcsym.parameters.values import ParameterInfo

    p = bo105()
    info = dict(p._info)
    info["radius"] = ParameterInfo("radius", p.radius, "m", "rotor radius", 'a "quoted" \\ source', "user")
    p2 = Params(p.to_dict(), info)
    q = Params.from_toml(_write(tmp_path, p2))
    assert q.info("radius").source == 'a "quoted" \\ source'


def _write(tmp_path, p):
    path = tmp_path / "x.toml"
    p.to_toml(path)
    return path


def test_stability_map_to_dict_and_csv(smap, tmp_path):
    d = smap.to_dict()
    json.dumps(d, allow_nan=False)  # strict JSON
    assert len(d["freq_hz"]) == smap.freq_hz.size
    low = smap.min_gain()
    assert d["min_gain"] == {"gain": low.gain, "delay_s": low.delay_s, "freq_hz": low.freq_hz}
    ks = [b["k"] for b in d["branches"]]
    assert ks == [int(k) for k in smap.branch_indices()]
    k0 = d["branches"][0]
    tau = smap.branch(k0["k"])[0]
    inside = (tau >= 0) & (tau <= smap.tau_max_s)
    assert [x is not None for x in k0["delay_s"]] == list(inside)
    path = tmp_path / "map.csv"
    smap.to_csv(path)
    with path.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["freq_hz", "gain", "phase_deg"]
    assert len(rows) == smap.freq_hz.size + 1
    assert float(rows[1][1]) == smap.gain[0]  # repr-exact


def test_critical_gain_csv_round_trip(smap, tmp_path):
    crit = smap.critical_gain(np.linspace(0, 0.6, 25))
    path = tmp_path / "crit.csv"
    crit.to_csv(path)
    back = CriticalGain.read_csv(path)
    for k in ("delay_s", "gain", "freq_hz", "branch"):
        np.testing.assert_array_equal(getattr(back, k), getattr(crit, k))
    d = crit.to_dict()
    assert d["gain"] == [float(g) if math.isfinite(g) else None for g in crit.gain]


def test_simulation_round_trips(nominal_loop, tmp_path):
    sim = simulate(nominal_loop, 1.0, 0.1, t_end=1.0)
    for writer, reader, name in ((sim.to_json, SimulationResult.from_json, "s.json"),
                                 (sim.to_csv, SimulationResult.read_csv, "s.csv")):
        writer(tmp_path / name)
        back = reader(tmp_path / name)
        for k in ("t", "x", "y", "u", "seat_acceleration"):
            np.testing.assert_array_equal(getattr(back, k), getattr(sim, k), err_msg=f"{name}: {k}")
        assert (back.gain, back.delay, back.step) == (sim.gain, sim.delay, sim.step)
        assert back.growth_rate() == sim.growth_rate()
    d = sim.to_dict()
    assert {"t_s", "delay_s", "step_s", "stick_pct", "seat_acceleration_m_s2"} <= set(d)


def test_modeset_json_and_csv(tmp_path):
    ms = rpcsym.Rotorcraft().modes()
    ms.to_json(tmp_path / "m.json")
    doc = json.loads((tmp_path / "m.json").read_text())
    lag = next(m for m in doc["modes"] if m["name"] == "lag_regressive")
    ref = ms.by_name("lag_regressive")
    assert lag["damping_ratio"] == ref.damping
    assert lag["damping_percent"] == pytest.approx(100 * ref.damping, rel=1e-15)
    assert lag["participation"] == pytest.approx(ref.participation, rel=1e-15)
    assert sum(lag["participation"].values()) == pytest.approx(1.0, rel=1e-12)
    ms.to_csv(tmp_path / "m.csv")
    with (tmp_path / "m.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["name"] for r in rows] == list(ms.names)
    assert float(rows[0]["p_beta_1c"]) == ms[0].participation["beta_1c"]


def test_montecarlo_result_round_trip(tmp_path):
    from rpcsym.analysis.montecarlo import MonteCarloResult, parse_spec, run_montecarlo

    doc = {"seed": 3, "analysis": {"delay_points": 5, "gain_points": 7, "n_freq": 200, "chunk_size": 8},
           "pilot": {"population": "table1", "nominal": 1}}
    res = run_montecarlo(parse_spec(doc), 8, workers=1, progress=False)
    res.to_json(tmp_path / "mc.json")
    back = MonteCarloResult.from_json(tmp_path / "mc.json")
    for k in ("delays_s", "gains", "probability", "min_gain", "gain", "values", "nominal_gain"):
        np.testing.assert_array_equal(getattr(back, k), getattr(res, k), err_msg=k)
    assert back.summary()["p_unstable_at_gain_1"] == res.summary()["p_unstable_at_gain_1"]
    res.to_csv(tmp_path / "p.csv")
    with (tmp_path / "p.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == res.delays_s.size * res.gains.size
    assert float(rows[1]["p_unstable"]) == res.probability[0, 1]
    res.samples_csv(tmp_path / "s.csv")
    with (tmp_path / "s.csv").open() as fh:
        head = next(csv.reader(fh))
    assert head == list(res.columns) + ["min_gain", "open_loop_unstable"]
