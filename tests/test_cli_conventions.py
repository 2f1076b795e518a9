"""One CLI convention: every ``--json`` parses and uses one key scheme (SI with a unit suffix); ``--out`` by
extension (data or figure, unknown refused before any work); one meaning and default of ``--n``; defaults
shared with the report."""
from __future__ import annotations

import csv
import json
import re

import pytest

from rpcsym.cli.main import build_parser, main

#: Small grids: the commands are run for their output format, not their numbers.
FAST = ["--n", "300"]
COMMANDS = {
    "modes": ["modes", "--json"],
    "trim": ["trim", "--json"],
    "params": ["params", "--json"],
    "margin": ["margin", "--json", *FAST],
    "map": ["map", "--json", *FAST],
    "bode": ["bode", "--json", *FAST],
    "nyquist": ["nyquist", "--json", *FAST],
    "roots": ["roots", "--gain", "2", "--delay", "0.14", "--json"],
    "simulate": ["simulate", "--gain", "2", "--delay", "0.14", "--t-end", "1", "--json"],
    "gradient": ["gradient", "--json", "--param", "lag_damping", *FAST],
    "study": ["study", "lag_damper", "--json", "--n", "100"],
    "models": ["models", "--json"],
}

#: Keys that carry a unit in their name must end in it; these stems name times and frequencies.
TIME_KEY = re.compile(r"(delay|t_end|step|tau|time|elapsed)")
FREQ_KEY = re.compile(r"freq")
#: Old or ambiguous spellings that must not come back.
BANNED = {"delay", "t_end", "step", "damping", "growth_rate", "tau", "freq"}


def keys(obj, path=""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield k, f"{path}.{k}"
            yield from keys(v, f"{path}.{k}")
    elif isinstance(obj, list):
        for v in obj[:3]:
            yield from keys(v, path + "[]")


def run(capsys, argv):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_json_parses_and_uses_the_key_scheme(name, capsys):
    rc, out, err = run(capsys, COMMANDS[name])
    assert rc == 0, err
    doc = json.loads(out)
    bad = []
    for k, where in keys(doc):
        if name == "params" and where.startswith(".parameters[]."):
            continue  # parameter records: name/value/unit columns, the unit is a field
        if name in ("study",) and where.count(".") > 2:
            continue  # case definitions (parameter names as keys)
        if k in BANNED:
            bad.append(f"{where}: banned spelling {k!r}")
        elif TIME_KEY.search(k) and not (k.endswith("_s") or k.endswith("_ms")):
            bad.append(f"{where}: a time without the unit suffix _s")
        elif FREQ_KEY.search(k) and not k.endswith("_hz"):
            bad.append(f"{where}: a frequency without the unit suffix _hz")
    assert not bad, "\n".join(bad)


def test_modes_json_has_damping_ratio_and_content(capsys):
    rc, out, _ = run(capsys, ["modes", "--json"])
    m = json.loads(out)["modes"][0]
    assert {"damping_ratio", "participation", "content"} <= set(m) and "damping_percent" not in m


@pytest.mark.parametrize("cmd", [["bode"], ["nyquist"], ["map"], ["simulate", "--gain", "1", "--delay", "0.1"]])
@pytest.mark.parametrize("bad", ["x.txt", "x", "x.jpeg"])
def test_unknown_out_extension_is_refused_before_any_work(cmd, bad, tmp_path, capsys, monkeypatch):
    import rpcsym.cli.loop_options as lo

    def no_work(*a, **k):  # the loop is never built: the check comes first
        raise AssertionError("work started before the --out check")

    monkeypatch.setattr(lo, "loop_from_args", no_work)
    for mod in ("cmd_bode", "cmd_nyquist", "cmd_map", "cmd_simulate"):
        monkeypatch.setattr(f"rpcsym.cli.{mod}.loop_from_args", no_work)
    rc, out, err = run(capsys, cmd + ["--out", str(tmp_path / bad)])
    assert rc == 2
    assert err.count("\n") == 1 and "unknown extension" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("cmd", [["bode"], ["nyquist"], ["map"]])
def test_out_data_by_extension(cmd, tmp_path, capsys):
    csv_path, json_path, png = tmp_path / "d.csv", tmp_path / "d.json", tmp_path / "f.png"
    for p in (csv_path, json_path, png):
        rc, _, err = run(capsys, cmd + [*FAST, "--out", str(p)])
        assert rc == 0, err
    with csv_path.open() as fh:
        head = next(csv.reader(fh))
    assert head[0] == "freq_hz"
    doc = json.loads(json_path.read_text())
    assert len(doc["freq_hz"]) >= 300
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bode_json_matches_the_loop(capsys):
    import numpy as np

    from rpcsym.model.loops import loop
    from rpcsym.model.pilot_models import pilot
    from rpcsym import Rotorcraft

    rc, out, _ = run(capsys, ["bode", "--json", *FAST])
    d = json.loads(out)
    f = np.array(d["freq_hz"])
    H = loop(Rotorcraft(), pilot(1)).response(2j * np.pi * f)
    np.testing.assert_allclose(np.array(d["real"]) + 1j * np.array(d["imag"]), H, rtol=1e-12)
    np.testing.assert_allclose(d["magnitude_db"], 20 * np.log10(np.abs(H)), rtol=1e-12)


def _default(cmd: str, dest: str):
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    p = sub.choices[cmd]
    return next(a for a in p._actions if a.dest == dest).default


def test_n_means_frequencies_with_one_default():
    from rpcsym.presentation.report import ReportOptions
    from rpcsym.studies.cases import DEFAULT_N_FREQ

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    with_n = {}
    for name, p in sub.choices.items():
        for a in p._actions:
            if "--n" in a.option_strings:
                with_n[name] = a.default
    assert set(with_n) >= {"bode", "nyquist", "margin", "map", "gradient", "study"}
    assert "roots" not in with_n  # roots has --n-roots
    assert set(with_n.values()) == {DEFAULT_N_FREQ} == {ReportOptions().n_freq}


def test_defaults_shared_with_the_report():
    from rpcsym.presentation.report import GRADIENT_DELAY_S, ReportOptions
    from rpcsym.studies.plotting import SIMULATOR_POINT

    assert _default("gradient", "delay") is None  # None = the library default, GRADIENT_DELAY_S
    from rpcsym.analysis.gradients import DEFAULT_DELAY

    assert DEFAULT_DELAY == GRADIENT_DELAY_S == SIMULATOR_POINT[0] == 0.14
    assert _default("map", "tau_max_s") == ReportOptions().delays_s[-1] == 0.6


def test_tables_one_style(capsys):
    """Every human table has a header line and a dashed rule under it (the one formatter)."""
    for argv in (["trim"], ["modes"], ["study", "lag_damper", "--n", "100"], ["margin", *FAST],
                 ["params"]):
        rc, out, _ = run(capsys, argv)
        assert rc == 0
        lines = out.splitlines()
        rule = next(i for i, line in enumerate(lines) if line and set(line) <= {"-", " "})
        assert lines[rule - 1].strip(), argv
        assert "|" not in out, f"{argv}: Markdown in a terminal table"


def test_params_fits_a_terminal(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    rc, out, _ = run(capsys, ["params"])
    assert rc == 0
    assert max(len(line) for line in out.splitlines()) <= 100
    rc, out, _ = run(capsys, ["params", "--json"])
    assert all(r["source"] for r in json.loads(out)["parameters"])  # the full data stay in --json


def test_calibrate_out_leaves_the_package_alone(tmp_path, capsys, monkeypatch):
    """``calibrate --out FILE`` writes a copy; the package data file is not touched without --write."""
    from importlib import resources

    import rpcsym.analysis.calibrate as cal
    from rpcsym.parameters.values import Params, bo105

    package = resources.files("rpcsym.data").joinpath("bo105.toml")
    before = package.read_bytes()

    class Fake:  # the calibration itself is tested elsewhere (slow); here only where the file goes
        params = bo105().replace(nu_zeta=0.6812345)
        values = {"nu_zeta": 0.6812345}
        residuals = {"lag_regressive": 0.0}
        success = True

        def report(self):
            return "fake calibration"

    monkeypatch.setattr(cal, "calibrate", lambda base: Fake())
    out = tmp_path / "bo105_calibrated.toml"
    rc, text, err = run(capsys, ["calibrate", "--out", str(out)])
    assert rc == 0, err
    assert package.read_bytes() == before
    assert Params.from_toml(out).nu_zeta == pytest.approx(0.681234, rel=1e-6)
    rc, _, err = run(capsys, ["calibrate", "--out", str(tmp_path / "x.json")])
    assert rc == 2 and ".toml" in err


def test_montecarlo_example_spec_is_shipped():
    from rpcsym.analysis.montecarlo import load_spec

    spec = load_spec("example")
    assert spec.to_dict()["distributions"]
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "montecarlo_bo105.toml"
    assert load_spec(example).to_dict() == spec.to_dict()


def test_report_jobs_checked(tmp_path, capsys):
    rc, _, err = run(capsys, ["report", "--out", str(tmp_path / "r"), "--jobs", "-1", "--quick"])
    assert rc == 2 and "--jobs" in err and err.count("\n") == 1
