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
