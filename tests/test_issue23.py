"""Regressions of issue 23 (items 8-14): a crossing above f_max, the report's model label, physical lower bounds,
validated read-back and exports, the minor items. No nominal-physics numbers: every check compares with an
independent computation in the same test."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

import rpcsym
from rpcsym.analysis.stability import stability_map

FAST_PILOT = dict(w_n=216.26, zeta=0.02, k=0.02, tau=0.05, w_f=300)


def _fast_pilot_loop():
    return rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.Pilot(216.26, 0.02, 0.02, 0.05, 300))


def test_crossing_above_the_default_band_is_found():
    """Item 8: the default map reaches the peak above 20 Hz; equal to a map given a wide band explicitly."""
    L = _fast_pilot_loop()
    wide = stability_map(L, f_max_hz=200.0).critical_gain(0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        auto = stability_map(L).critical_gain(0.2)
    assert auto.freq_hz > 20.0
    assert auto.gain == pytest.approx(wide.gain, rel=1e-9) and auto.freq_hz == pytest.approx(wide.freq_hz, rel=1e-9)
    with pytest.warns(RuntimeWarning, match="rises above f_max_hz = 20 Hz"):
        narrow = stability_map(L, f_max_hz=20.0).critical_gain(0.2)
    assert narrow.gain > wide.gain


def test_nominal_map_is_not_extended():
    """A loop whose |H_nom| falls above 20 Hz keeps the 20 Hz edge (and gives no warning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        smap = stability_map(rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.pilot(1)), f_max_hz=20.0)
    assert smap.freq_hz[-1] == pytest.approx(20.0)


def test_report_labels_the_model_of_the_studies():
    """Item 9: ``report --model rigid`` said "statically residualized (Table 3 model) for all studies"."""
    import inspect

    from rpcsym.model.catalog import model_info
    from rpcsym.presentation import report

    cmp = report.modes_comparison()
    for model, other in (("rigid", "residualized"), ("residualized", "rigid")):
        text = report.modes_markdown(cmp, model)
        sections = {s.split("\n", 1)[0]: s for s in text.split("## ")[1:]}
        (mine,) = [t for t in sections if "the model of all studies" in t]
        assert f"({model})" in mine and ("Table 2" in mine) == (model == "rigid")
        assert report._model_description(model)[1:] in model_info(model).description
    source = inspect.getsource(report.write_report)
    assert "statically residualized" not in source and "_model_description(options.model)" in source


def _cli(capsys, *argv):
    from rpcsym.cli.main import main

    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def _model_using(name):
    from rpcsym.model.catalog import available_models, model_module

    return next((m for m in available_models() if name in model_module(m).PARAMETERS), "residualized")


from rpcsym.parameters.registry import SPECS as _SPECS  # noqa: E402

POSITIVE = [s for s in _SPECS if s.lower is not None and s.lower > 0 and not s.integer]


@pytest.mark.parametrize("spec", POSITIVE, ids=[s.name for s in POSITIVE])
def test_physical_lower_bounds_refuse_tiny_values_in_one_line(capsys, spec):
    """Item 10: ``--set omega=1e-300`` (also the flexure frequencies) was a ZeroDivisionError."""
    model = _model_using(spec.name)
    rc, _, err = _cli(capsys, "modes", "--model", model, "--set", f"{spec.name}=1e-300")
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err and spec.name in err, err
    assert spec.range_text() in err
    rc, _, err = _cli(capsys, "modes", "--model", model, "--set", f"{spec.name}={spec.lower!r}", "--json")
    assert "Traceback" not in err and (rc == 0 or (rc == 2 and err.count("\n") == 1)), err


# --- item 11: validated read-back -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A critical-gain CSV and a simulation JSON/CSV written by rpcsym, and the objects they came from."""
    from rpcsym.analysis.simulation import simulate

    d = tmp_path_factory.mktemp("readback")
    L = rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.pilot(1))
    crit = stability_map(L).critical_gain(np.array([0.0, 0.1, 0.3]))
    crit.to_csv(d / "crit.csv")
    sim = simulate(L, 1.0, 0.1, t_end=0.5)
    sim.to_json(d / "sim.json")
    sim.to_csv(d / "sim.csv")
    return d, crit, sim


def test_readback_round_trip(written):
    from rpcsym.analysis.simulation import SimulationResult
    from rpcsym.analysis.stability import CriticalGain

    d, crit, sim = written
    back = CriticalGain.read_csv(d / "crit.csv")
    assert np.array_equal(back.gain, crit.gain) and np.array_equal(back.delay_s, crit.delay_s)
    for reader, name in ((SimulationResult.from_json, "sim.json"), (SimulationResult.read_csv, "sim.csv")):
        s = reader(d / name)
        assert np.array_equal(s.t, sim.t) and np.array_equal(s.y, sim.y) and s.gain == sim.gain


def _crit_variants(text):
    head, *rows = text.splitlines()
    yield "ragged", "\n".join([head] + [rows[0] + ",1"] + rows[1:]) + "\n"
    yield "truncated mid-row", text[: len(head) + 1 + len(rows[0]) // 2]
    yield "bom", "\ufeff" + text
    yield "nan gain", "\n".join([head, "0.1,nan,1.0,0"]) + "\n"
    yield "negative gain", "\n".join([head, "0.1,-2.0,1.0,0"]) + "\n"
    yield "delay of a day", "\n".join([head, "86400,2.0,1.0,0"]) + "\n"
    yield "words", "\n".join([head, "0.1,two,1.0,0"]) + "\n"
    yield "no header", ""
    yield "columns missing", "a,b\n1,2\n"


def test_critical_gain_read_csv_refuses_bad_files_in_one_line(written, tmp_path):
    from rpcsym.analysis.stability import CriticalGain

    d, crit, _ = written
    text = (d / "crit.csv").read_text(encoding="utf-8")
    for name, bad in _crit_variants(text):
        p = tmp_path / "bad.csv"
        p.write_text(bad, encoding="utf-8")
        if name == "bom":  # a byte-order mark is accepted (spreadsheet exports)
            assert np.array_equal(CriticalGain.read_csv(p).gain, crit.gain)
            continue
        with pytest.raises(ValueError) as info:
            CriticalGain.read_csv(p)
        assert "\n" not in str(info.value) and str(p) in str(info.value), name


@pytest.mark.parametrize("doc", ["[1,2]", "{}", "[" * 100000 + "]" * 100000, '"text"',
                                 "samples_y_short", "nan_gain", "negative_gain", "string_t", "step_zero"])
def test_simulation_from_json_refuses_bad_files_in_one_line(written, tmp_path, doc):
    import json

    from rpcsym.analysis.simulation import SimulationResult

    d, _, sim = written
    good = json.loads((d / "sim.json").read_text())
    edits = {"samples_y_short": ("y", good["y"][:3]), "nan_gain": ("gain", float("nan")),
             "negative_gain": ("gain", -1.0), "string_t": ("t_s", "many"), "step_zero": ("step_s", 0.0)}
    if doc in edits:
        k, v = edits[doc]
        good[k] = v
        doc = json.dumps(good)
    p = tmp_path / "bad.json"
    p.write_text(doc)
    with pytest.raises(ValueError) as info:
        SimulationResult.from_json(p)
    assert "\n" not in str(info.value)


def test_readers_refuse_a_fifo_without_waiting(tmp_path):
    import os

    from rpcsym.analysis.simulation import SimulationResult
    from rpcsym.analysis.stability import CriticalGain

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for reader in (SimulationResult.from_json, SimulationResult.read_csv, CriticalGain.read_csv):
        with pytest.raises(ValueError, match="not a regular file"):
            reader(fifo)


def test_montecarlo_result_from_dict_checks_ranges(tmp_path):
    from rpcsym.analysis.montecarlo import MonteCarloResult, parse_spec, run_montecarlo

    spec = parse_spec({"seed": 1, "analysis": {"chunk_size": 10, "n_freq": 60, "delay_points": 3, "gain_points": 5}})
    res = run_montecarlo(spec, 10, workers=1)
    good = res.to_dict()
    back = MonteCarloResult.from_dict(good)
    assert np.array_equal(back.probability, res.probability, equal_nan=True)
    for key, value in (("samples", "many"), ("probability", (np.asarray(res.probability) * 0 + 5.0).tolist()),
                       ("valid", True), ("min_gain", [-1.0] * res.valid), ("gains", [1.0])):
        bad = dict(good, **{key: value})
        with pytest.raises(ValueError) as info:
            MonteCarloResult.from_dict(bad)
        assert "\n" not in str(info.value) and (key in str(info.value) or "shape" in str(info.value)), key
    with pytest.raises(ValueError, match="expected an object"):
        MonteCarloResult.from_dict([1, 2])


# --- item 12: montecarlo --resume ----------------------------------------------------------------------------
SPEC = "seed = 1\n[analysis]\nchunk_size = 10\nn_freq = 60\ndelay_points = 3\ngain_points = 5\n"


@pytest.fixture()
def mc_run(tmp_path):
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(SPEC)
    out = tmp_path / "o"
    from rpcsym.analysis.montecarlo import load_spec, run_montecarlo

    spec = load_spec(spec_file)
    first = run_montecarlo(spec, 20, out=out, workers=1)
    return spec_file, out, first


@pytest.mark.parametrize("manifest", ["[1,2,3]", "[" * 100000 + "]" * 100000, "fifo", "{", '"x"'])
def test_resume_with_a_bad_manifest_is_one_line(capsys, mc_run, manifest):
    import os

    spec_file, out, _ = mc_run
    path = out / "manifest.json"
    path.unlink()
    if manifest == "fifo":
        os.mkfifo(path)
    else:
        path.write_text(manifest)
    rc, _, err = _cli(capsys, "montecarlo", "--spec", spec_file, "--samples", 20, "--out", out, "--resume",
                      "--workers", 1, "--no-progress")
    assert rc == 2 and err.count("\n") == 1 and "manifest.json" in err, err


def test_forged_chunk_is_recomputed_with_a_warning(mc_run):
    """A well-formed chunk that is not the one this run wrote (its digest is in the manifest) is recomputed."""
    from rpcsym.analysis.montecarlo import load_spec, run_montecarlo

    spec_file, out, first = mc_run
    chunk = out / "chunk_00001.npz"
    with np.load(chunk) as z:
        d = {k: z[k] for k in z.files}
    d["min_gain"] = d["min_gain"] * 0 + 1e-3  # every sample unstable at any gain: a forged P(unstable)
    d["gain"] = d["gain"] * 0 + 1e-3
    np.savez(chunk, **d)
    (out / "chunk_00000.npz").unlink()
    os_fifo = out / "chunk_00000.npz"
    import os

    os.mkfifo(os_fifo)  # a FIFO as a chunk: refused (recomputed), never waited on
    with pytest.warns(RuntimeWarning, match="chunk_00001.npz is not the chunk recorded"):
        again = run_montecarlo(load_spec(spec_file), 20, out=out, workers=1, resume=True)
    assert again.chunks_computed == 2
    np.testing.assert_array_equal(again.probability, first.probability)
    np.testing.assert_array_equal(again.min_gain, first.min_gain)


# --- item 13: exports ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("delay", [1e300, None, "0.1", True, 0.1 + 0j, float("nan"), -0.1, 6.0])
def test_to_control_and_to_frd_refuse_bad_delays_in_one_line(delay):
    pytest.importorskip("control")
    L = rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.pilot(1))
    for export in (lambda: L.to_control(delay=delay, pade=8), lambda: L.to_frd([1.0, 2.0], delay=delay),
                   lambda: L.to_scipy(delay=delay, pade=4)):
        with pytest.raises(ValueError) as info:
            export()
        assert "delay" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("omega", [[1e308], [np.nan], [1 + 1j], [[1.0, 2.0], [3.0, 4.0]], None, "10", [True],
                                   [0.0], [-1.0]])
def test_to_frd_refuses_bad_frequencies_in_one_line(omega):
    pytest.importorskip("control")
    L = rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.pilot(1))
    with pytest.raises(ValueError) as info:
        L.to_frd(omega)
    assert "omega" in str(info.value) and "\n" not in str(info.value)


def test_exports_agree_with_the_loop_where_valid():
    control = pytest.importorskip("control")
    L = rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.pilot(1))
    w = np.array([1.0, 10.0, 60.0])
    fr = L.to_frd(w, delay=0.1)
    ref = L.frequency_response(w, 0.1)
    got = np.asarray(fr.frdata if hasattr(fr, "frdata") else fr.fresp).reshape(-1)
    assert np.allclose(got, ref, rtol=1e-12)
    sys = L.to_control(delay=0.0)
    assert np.allclose(np.asarray(control.evalfr(sys, 10j)).reshape(()), L.response(10j), rtol=1e-9)


# --- item 14: minor ------------------------------------------------------------------------------------------
def test_file_value_outside_plausible_warns(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text("[parameters]\nnu_zeta = { value = 0.9, plausible = [0.6, 0.8] }\n")
    with pytest.warns(UserWarning, match="parameters.nu_zeta.value: value 0.9 is outside its plausible range"):
        params = rpcsym.Params.from_toml(p)
    assert params.nu_zeta == 0.9
    p.write_text("[parameters]\nnu_zeta = { value = 0.7, plausible = [0.6, 0.8] }\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rpcsym.Params.from_toml(p)


def test_params_file_fifo_is_refused(tmp_path):
    import os

    fifo = tmp_path / "p.toml"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="not a regular file"):
        rpcsym.Params.from_toml(fifo)


@pytest.mark.slow
def test_map_at_the_frequency_ceiling_is_accepted():
    """The --n ceiling of map/study (FREQ_POINTS_MAX) works at the default delay range and band: the branch-point
    ceiling no longer refuses it."""
    from rpcsym.core.limits import FREQ_POINTS_MAX

    smap = stability_map(rpcsym.loop(rpcsym.Rotorcraft(), rpcsym.pilot(1)), n=FREQ_POINTS_MAX, tau_max_s=0.6)
    table = smap.branch_table(0.6)
    assert len(table) > 0
