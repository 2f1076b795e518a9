"""One meaning per flag, the Nyquist verdict, the lowest point inside the delay range, the warning lines, the
Monte-Carlo upper bound and the data out of every command (issue 22). No nominal number is hard-coded: each
result is compared with an independent computation."""
from __future__ import annotations

import csv
import inspect
import json
import math

import numpy as np
import pytest

from rpcsym import Rotorcraft
from rpcsym.cli.main import main
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def nominal_loop():
    return loop(Rotorcraft(), pilot(1))


# --- --n: one meaning, one default ---------------------------------------------------------------------------
def test_python_and_cli_defaults_agree():
    from rpcsym.analysis.freqresp import bode_response, nyquist_response
    from rpcsym.analysis.stability import DEFAULT_DELAY_RANGE_S, DEFAULT_N_FREQ, stability_map
    from rpcsym.cli.cmd_map import add_arguments
    from rpcsym.cli.loop_options import DEFAULT_N_FREQ as CLI_N
    import argparse

    p = argparse.ArgumentParser()
    add_arguments(p)
    ns = p.parse_args([])
    sig = inspect.signature(stability_map).parameters
    assert sig["n"].default == DEFAULT_N_FREQ == CLI_N == ns.n
    assert sig["tau_max_s"].default == DEFAULT_DELAY_RANGE_S == ns.tau_max_s
    for fn in (bode_response, nyquist_response):
        assert inspect.signature(fn).parameters["n"].default == CLI_N


@pytest.mark.parametrize("cmd", [["bode"], ["nyquist", "--gain", "2", "--delay", "0.2"]])
def test_n_is_the_grid_and_the_refinement_is_counted(cmd, capsys):
    rc, out, err = run(capsys, *cmd, "--n", "100", "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["n_grid"] == 100
    assert len(d["freq_hz"]) == d["n_grid"] + d["n_refined"] and d["n_refined"] >= 0


def test_map_counts_its_grid(nominal_loop):
    from rpcsym.analysis.stability import stability_map

    m = stability_map(nominal_loop, f_min_hz=0.1, n=300)
    assert m.n_grid == 300 and m.freq_hz.size == m.n_grid + m.n_refined


# --- the lowest point inside the delay range -----------------------------------------------------------------
def _dense_window_min(smap, tmax):
    """Independent: G_crit on a dense delay grid, the best point refined by a bounded minimiser."""
    from scipy.optimize import minimize_scalar

    d = np.linspace(0.0, tmax, 1201)
    g = smap.critical_gain(d).gain
    i = int(np.nanargmin(np.where(np.isfinite(g), g, np.nan)))
    lo, hi = d[max(i - 1, 0)], d[min(i + 1, d.size - 1)]
    r = minimize_scalar(lambda t: float(smap.critical_gain(t).gain), bounds=(lo, hi), method="bounded",
                        options={"xatol": 1e-9})
    return min(float(g[i]), float(r.fun))


@pytest.mark.parametrize("tmax", [0.6, 0.15, 0.05])
def test_window_min_gain_is_the_lowest_critical_gain_in_the_range(nominal_loop, tmax):
    from rpcsym.analysis.stability import stability_map

    smap = stability_map(nominal_loop, n=800, tau_max_s=tmax)
    win = smap.window_min_gain()
    assert 0.0 <= win.delay_s <= tmax * (1 + 1e-12)
    assert win.gain >= smap.min_gain().gain * (1 - 1e-12)
    assert win.gain == pytest.approx(_dense_window_min(smap, tmax), rel=1e-6)
    assert float(smap.critical_gain(win.delay_s).gain) == pytest.approx(win.gain, rel=1e-6)
    if smap.min_gain().delay_s <= tmax:
        assert win == smap.min_gain()


def test_margin_prints_the_lowest_point_in_the_range(capsys):
    rc, out, err = run(capsys, "margin", "--n", "300", "--tau-max", "0.1", "--delay", "0.05")
    assert rc == 0, err
    line = next(ln for ln in out.splitlines() if ln.startswith("lowest point in 0-100 ms"))
    assert "ms" in line
    rc, out, _ = run(capsys, "margin", "--n", "300", "--tau-max", "0.1", "--delay", "0.05", "--json")
    d = json.loads(out)
    assert d["window_min_delay_s"] <= 0.1 and d["tau_max_s"] == 0.1
    if d["min_gain"]["delay_s"] > 0.1:
        rc, text, _ = run(capsys, "margin", "--n", "300", "--tau-max", "0.1", "--delay", "0.05")
        assert "lies beyond the range" in text


# --- the Nyquist verdict ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("gain, delay", [(1.0, 0.1), (2.0, 0.3), (3.0, 0.22), (5.0, 0.0), (2.4, 0.221)])
def test_nyquist_verdict_counts_the_unstable_roots(nominal_loop, gain, delay):
    from rpcsym.analysis.delay_roots import rightmost_roots
    from rpcsym.analysis.freqresp import nyquist_response

    v = nyquist_response(nominal_loop, gain, delay).verdict
    assert v.closed
    assert v.closed_loop_unstable == v.encirclements + v.open_loop_unstable
    # independent: the characteristic roots of the delayed loop (Chebyshev collocation)
    assert v.closed_loop_unstable == rightmost_roots(nominal_loop, gain, delay).unstable_count


def test_nyquist_is_refined_near_the_critical_point(nominal_loop):
    from rpcsym.analysis.freqresp import nyquist_response
    from rpcsym.analysis.nyquist_verdict import NEAR_STEP

    r = nyquist_response(nominal_loop, 2.35, 0.221, n=300)
    L = r.response
    d = np.abs(1 + L)
    near = np.minimum(d[1:], d[:-1])
    sel = near < 1.0
    assert np.all(np.abs(np.diff(L))[sel] <= NEAR_STEP * near[sel] * (1 + 1e-9))
    # the closest approach is the continuous minimum: a fine independent scan around it finds nothing closer
    w0 = 2 * np.pi * r.verdict.closest_freq_hz
    w = np.linspace(0.98 * w0, 1.02 * w0, 20001)
    scan = np.abs(1 + 2.35 * nominal_loop.frequency_response(w, delay=0.221))
    assert r.verdict.closest_distance <= scan.min() * (1 + 1e-9)
    assert r.verdict.closest_distance == pytest.approx(scan.min(), rel=1e-5)


def test_nyquist_margins_agree_with_python_control(nominal_loop):
    control = pytest.importorskip("control")
    from rpcsym.analysis.freqresp import nyquist_response

    v = nyquist_response(nominal_loop, 1.0, 0.0, f_min_hz=0.01, f_max_hz=100.0).verdict
    gm, pm, _, wg, wp, _ = control.stability_margins(nominal_loop.to_control())
    assert v.gain_margin == pytest.approx(gm, rel=1e-6)
    assert 2 * math.pi * v.gain_margin_freq_hz == pytest.approx(wg, rel=1e-6)
    if math.isfinite(v.phase_margin_deg):
        assert v.phase_margin_deg == pytest.approx(pm, abs=1e-4)
        assert 2 * math.pi * v.phase_margin_freq_hz == pytest.approx(wp, rel=1e-6)


def test_nyquist_cli_prints_the_verdict(capsys):
    rc, out, err = run(capsys, "nyquist", "--gain", "2", "--delay", "0.2", "--n", "300")
    assert rc == 0, err
    assert "Z = N + P =" in out and "gain margin" in out and "phase margin" in out
    rc, out, _ = run(capsys, "nyquist", "--gain", "2", "--delay", "0.2", "--n", "300", "--json")
    v = json.loads(out)["verdict"]
    assert v["closed_loop_unstable"] == v["encirclements"] + v["open_loop_unstable"]


# --- warnings, errors ------------------------------------------------------------------------------------------
def test_warning_lines():
    from rpcsym.cli.loop_warnings import nominal_gain_warning, open_loop_warning, warn_map

    assert open_loop_warning(0) is None and "2 pole(s)" in open_loop_warning(2)
    assert nominal_gain_warning(1.2, 0.2) is None and "G_Y = 0.4 < 1" in nominal_gain_warning(0.4, 0.15)

    class Map:  # a stub: open loop stable, lowest point below 1
        open_loop_unstable = 0

        def min_gain(self):
            from rpcsym.analysis.stability import MapPoint

            return MapPoint(0.5, 0.1, 2.0)

    import io

    f = io.StringIO()
    assert len(warn_map("margin", Map(), file=f)) == 1
    assert f.getvalue().count("\n") == 1 and f.getvalue().startswith("rpcsym margin: warning: the nominal loop")


def test_unstable_nominal_loop_is_warned_in_one_line(capsys):
    # a stiffer stick gearing (G_1C ten times the nominal) puts the lowest point below G_Y = 1
    from rpcsym.analysis.stability import stability_map
    from rpcsym.parameters.values import bo105

    p = bo105()
    g1c = 10 * p.g1c if hasattr(p, "g1c") else None
    if g1c is None:
        pytest.skip("no g1c parameter")
    rc, out, err = run(capsys, "margin", "--n", "300", "--delay", "0.1", "--set", f"g1c={g1c}")
    assert rc == 0, err
    smap = stability_map(loop(Rotorcraft(p.replace(g1c=g1c)), pilot(1), g1c=g1c), n=300)
    lines = [ln for ln in err.splitlines() if "warning" in ln]
    assert (len(lines) == 1) == (smap.min_gain().gain < 1)


def test_errors_keep_the_subcommand(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["roots", "--gain", "2"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.startswith("rpcsym roots: error:") and err.count("\n") == 1
    with pytest.raises(SystemExit):
        main(["--bogus"])
    assert capsys.readouterr().err.startswith("rpcsym: error:")


# --- Monte-Carlo: an upper bound instead of 0 +- 0 ---------------------------------------------------------------
@pytest.mark.parametrize("k, n", [(0, 1), (0, 30), (3, 30), (10, 1000), (29, 30)])
def test_upper_bound_is_clopper_pearson(k, n):
    from scipy.stats import binom

    from rpcsym.analysis.montecarlo import upper_bound_95

    u = upper_bound_95(k, n)
    assert binom.cdf(k, n, u) == pytest.approx(0.05, abs=1e-9)
    if k == 0:
        assert u == pytest.approx(1 - 0.05 ** (1 / n), rel=1e-12) and u <= 3.0 / n


def test_montecarlo_table_prints_the_bound_for_no_unstable_sample():
    from rpcsym.cli.cmd_montecarlo import _probability_text

    assert _probability_text({"p": 0.0, "stderr": 0.0, "p_upper_95": 0.0950}).startswith("< 0.095")
    assert "+-" in _probability_text({"p": 0.1, "stderr": 0.03, "p_upper_95": 0.2})


# --- data out ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("cmd, key", [
    (["modes"], "modes"),
    (["margin", "--n", "200", "--delay", "0.1", "0.2"], "critical"),
    (["roots", "--gain", "2", "--delay", "0.14", "--n-roots", "4"], "roots"),
    (["gradient", "--n", "200", "--param", "lag_damping", "--param", "nu_zeta"], None),
])
def test_out_csv_and_json_hold_what_json_prints(cmd, key, capsys, tmp_path):
    rc, out, err = run(capsys, *cmd, "--json")
    assert rc == 0, err
    doc = json.loads(out)
    j, c = tmp_path / "d.json", tmp_path / "d.csv"
    assert run(capsys, *cmd, "--out", str(j))[0] == 0
    assert run(capsys, *cmd, "--out", str(c))[0] == 0
    assert json.loads(j.read_text()) == doc
    with c.open() as fh:
        rows = list(csv.DictReader(fh))
    if key is None:  # gradient: one row per parameter
        assert [r["parameter"] for r in rows] == list(doc["values"])
        for r in rows:
            assert float(r["d_min_gain"]) == pytest.approx(doc["d_min_gain"][r["parameter"]], rel=1e-12)
        return
    recs = doc[key]
    assert len([r for r in rows if r.get("fixed", "0") == "0"]) == len(recs)
    first = next(k for k, v in recs[0].items() if isinstance(v, float))
    assert float(rows[0][first]) == pytest.approx(recs[0][first], rel=1e-12)


def test_data_only_out_refuses_a_figure_before_any_work(capsys, tmp_path):
    rc, _, err = run(capsys, "modes", "--out", str(tmp_path / "m.png"))
    assert rc == 2 and "unknown extension" in err and not (tmp_path / "m.png").exists()


# --- which kernel runs -------------------------------------------------------------------------------------------
def test_models_says_which_kernel_runs(capsys):
    from rpcsym.cli.kernel_info import cache_folder

    rc, out, err = run(capsys, "models", "--json")
    assert rc == 0, err
    for m in json.loads(out)["models"]:
        assert m["kernel"] in ("native", "python") and m["kernel_reason"]
        assert (m["native_cache"] == str(cache_folder())) == (m["kernel"] == "native")
    rc, text, _ = run(capsys, "models")
    assert text.count("  kernel:     ") == len(json.loads(out)["models"])


def test_rpcsym_native_0_turns_the_compiled_kernel_off():
    import os
    import subprocess
    import sys

    env = dict(os.environ, RPCSYM_NATIVE="0", MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-m", "rpcsym.cli.main", "models", "--json"], env=env, check=True,
                         capture_output=True, text=True, timeout=600).stdout
    models = json.loads(out)["models"]
    assert models and all(m["kernel"] == "python" and "RPCSYM_NATIVE" in m["kernel_reason"] for m in models)


# --- help: the ceilings once, and per command only those that apply ----------------------------------------------
def test_ceilings_block_once_and_only_what_applies(capsys):
    from rpcsym.cli.main import COMMAND_CEILINGS, build_parser
    from rpcsym.core.limits import ROOTS_MAX, SAMPLES_MAX

    parser = build_parser()
    top = " ".join(parser.format_help().split())
    assert top.count("Ceilings") == 1 and f"{ROOTS_MAX} roots" in top and f"{SAMPLES_MAX} Monte-" in top
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        text = " ".join(p.format_help().split())
        if name not in COMMAND_CEILINGS:
            assert "Ceilings" not in text, name
            continue
        assert text.count("Ceilings") == 1
        assert (f"{ROOTS_MAX} roots" in text) == ("roots" in COMMAND_CEILINGS[name])
        assert (f"{SAMPLES_MAX} Monte-" in text) == ("samples" in COMMAND_CEILINGS[name])


def test_report_progress_bar_only_on_a_terminal(capsys):
    """``rpcsym report ... 2>log``: no tqdm frames (carriage returns) into a file (as ``study all``)."""
    from rpcsym.presentation import report

    with report._progress(3, False) as bar:  # stderr is captured here: not a terminal
        bar.update()
    assert bar.disable
    assert "\r" not in capsys.readouterr().err
