"""What can be checked of the report's figures: colour-bar levels, axis limits, legends clear of the data,
tick labels that do not overprint, one text style."""
from __future__ import annotations

import re

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import rpcsym  # noqa: E402
from rpcsym.model.loops import loop  # noqa: E402
from rpcsym.model.pilot_models import pilot  # noqa: E402
from rpcsym.presentation import figures  # noqa: E402

PLAIN_TOKENS = re.compile(r"(?<![\\{_$])\b(G_Y|tau_Y|K_pbeta|K_pzeta|H_nom|G_crit|G_min|nu_beta|nu_zeta|a_Y)\b|m/s\^2")


@pytest.fixture(scope="module")
def nominal_loop():
    return loop(rpcsym.Rotorcraft(), pilot(1))


@pytest.fixture(scope="module")
def smap(nominal_loop):
    from rpcsym.analysis.stability import stability_map

    return stability_map(nominal_loop, n=400, tau_max_s=0.6)


def drawn(fig):
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def outside_math(text: str) -> str:
    return "".join(part for i, part in enumerate(text.split("$")) if i % 2 == 0)


def plain_notation(fig) -> list[str]:
    """Texts of a figure that use the plain code notation outside mathtext."""
    bad = []
    for t in fig.findobj(matplotlib.text.Text):
        s = t.get_text()
        if s and PLAIN_TOKENS.search(outside_math(s)):
            bad.append(s)
    return bad


def overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_count_map_colour_bar_lists_the_counts_that_occur(smap):
    from rpcsym.analysis.root_count import count_map

    cm = count_map(smap, delays=np.linspace(0, 0.6, 60), gains=np.geomspace(0.3, 10, 60))
    fig = figures.count_map_figure(cm, smap.min_gain())
    drawn(fig)
    cbar_ax = fig.axes[-1]
    labels = [t.get_text() for t in cbar_ax.get_yticklabels() if t.get_text()]
    values = sorted(int(v) for v in np.unique(cm.counts))
    assert [int(x) for x in labels] == values
    assert all(v % 2 == 0 for v in values), "roots cross in conjugate pairs: counts are even"
    assert not plain_notation(fig)
    plt.close(fig)


def test_map_figure_limits_and_legend(smap):
    fig = figures.map_figure(smap, unit="ms")
    r = drawn(fig)
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    crit = smap.critical_gain(np.linspace(0, 0.6, 200)).gain
    crit = crit[np.isfinite(crit)]
    low = smap.min_gain()
    assert lo < min(crit.min(), low.gain, 1.0) and hi > crit.max()
    assert hi < 10 * crit.max(), "the gain axis runs far beyond the boundary (was 10^4 for data in 1-10)"
    # the legend does not cover the lowest-point marker
    marker = ax.transData.transform((1e3 * low.delay_s, low.gain))
    box = ax.get_legend().get_window_extent(r)
    assert not (box.x0 <= marker[0] <= box.x1 and box.y0 <= marker[1] <= box.y1)
    assert not plain_notation(fig)
    plt.close(fig)


@pytest.fixture(scope="module")
def couplings():
    from rpcsym import studies as st

    return st.run_study("couplings", n=300, delays_s=np.linspace(0, 0.6, 61))


def test_study_figure_gain_axis_brackets_the_boundaries(couplings):
    fig = couplings.plot()
    r = drawn(fig)
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    curves = np.concatenate([np.asarray(c.critical_gain)[np.isfinite(c.critical_gain)] for c in couplings.results])
    assert lo < curves.min() and hi > curves.max()
    assert hi < 3 * curves.max(), "the grey branches must not stretch the axis (was 10^2)"
    # no empty band: the legend's top is close under the axes' x label
    legend = fig.legends[0].get_window_extent(r)
    axes_box = ax.get_tightbbox(r)
    gap_in = (axes_box.y0 - legend.y1) / fig.dpi
    assert -0.05 < gap_in < 0.4
    # the K_pzeta minimum markers do not share the simulator star's colour
    star = [ln for ln in ax.get_lines() if ln.get_marker() == "*"]
    assert len(star) == 1
    others = [ln.get_color() for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert matplotlib.colors.to_rgba(star[0].get_color()) not in [matplotlib.colors.to_rgba(c) for c in others]
    assert not plain_notation(fig)
    plt.close(fig)


def test_summary_figure_ticks_do_not_overprint(couplings):
    from rpcsym import studies as st

    results = [couplings, st.run_study("lock", n=300, delays_s=np.linspace(0, 0.6, 61))]
    fig = figures.summary_figure(results)
    r = drawn(fig)
    ax = fig.axes[0]
    boxes = [t.get_window_extent(r) for t in ax.get_xticklabels() if t.get_text() and t.get_visible()
             and ax.get_xlim()[0] <= t.get_position()[0] <= ax.get_xlim()[1]]
    assert len(boxes) >= 2
    for a, b in zip(boxes, boxes[1:]):
        assert not overlaps(a, b)
    # every row label is whole and inside the figure
    for t in ax.get_yticklabels():
        assert not t.get_text().endswith("...")
        assert t.get_window_extent(r).x0 >= 0
    plt.close(fig)


def test_simulation_figure_same_scale_and_legend_clear(nominal_loop):
    from rpcsym.analysis.delay_roots import rightmost_roots
    from rpcsym.analysis.simulation import simulate

    cases = []
    for g in (2.5, 3.0):
        sim = simulate(nominal_loop, g, 0.23, t_end=4.0)
        cases.append({"sim": sim, "label": f"G_Y = {g}", "root": rightmost_roots(nominal_loop, g, 0.23, n=2).rightmost})
    fig = figures.simulation_figure(cases)
    r = drawn(fig)
    top = fig.axes[:2]  # row 0: seat acceleration, left and right
    assert top[0].get_ylim() == top[1].get_ylim(), "left and right use one y-scale"
    legend = fig.legends[0].get_window_extent(r)
    for ax in fig.axes:
        assert not overlaps(legend, ax.get_window_extent(r)), "the legend covers a response"
    assert not plain_notation(fig)
    plt.close(fig)


def test_probability_contours_only_resolvable_levels():
    from rpcsym.core.plotting import probability_contours, resolvable_levels

    assert 0.001 not in resolvable_levels(500) and 0.01 not in resolvable_levels(500)
    assert 0.05 in resolvable_levels(500) and 0.01 in resolvable_levels(2000)
    fig, ax = plt.subplots()
    x, y = np.meshgrid(np.linspace(0, 1, 30), np.linspace(0, 1, 30))
    levels = probability_contours(ax, x, y, x * y, 500)
    assert levels and min(levels) >= 0.05
    texts = [t for t in ax.texts]
    black = matplotlib.colors.to_rgba("black")
    assert texts and all(matplotlib.colors.to_rgba(t.get_color()) == black and t.get_path_effects() for t in texts)
    plt.close(fig)


def test_tornado_uses_symbols_not_code_names(nominal_loop):
    from rpcsym.analysis.gradients import gradient

    g = gradient(nominal_loop, parameters=["ixx", "g1c", "nu_beta", "lag_damping"], modes=False, n=300)
    fig = figures.tornado_figure(g, top=4)
    drawn(fig)
    labels = [t.get_text() for t in fig.axes[0].get_yticklabels()]
    assert labels and not any(name in outside_math(lab) for lab in labels for name in ("ixx", "g1c", "nu_beta"))
    assert any("$I_{xx}$" in lab for lab in labels)
    assert not plain_notation(fig)
    plt.close(fig)


def test_math_label():
    from rpcsym.core.labels import math_label

    assert math_label("K_pbeta = -0.2") == r"$K_{p\beta}$ = -0.2"
    assert math_label("seat acceleration (m/s^2)") == r"seat acceleration (m/s$^2$)"
    assert math_label(r"already $G_Y$ math") == r"already $G_Y$ math"
    assert math_label("Lock number -10 %") == "Lock number -10 %"


def test_figure_writer_workers_write_the_same_bytes(couplings, tmp_path):
    """Figures rendered in worker processes are byte for byte those rendered in place."""
    from rpcsym.presentation.report import FigureWriter

    with FigureWriter(workers=1) as w:
        w.save(couplings.plot(), tmp_path / "worker.png", dpi=50)
    with FigureWriter(workers=0) as w:
        w.save(couplings.plot(), tmp_path / "here.png", dpi=50)
    assert (tmp_path / "worker.png").read_bytes() == (tmp_path / "here.png").read_bytes()


def test_study_cache_reuses_equal_cases_only():
    from rpcsym import studies as st

    cache: dict = {}
    grid = dict(n=200, delays_s=np.linspace(0, 0.6, 31))
    a = st.run_study("lag_damper", cache=cache, **grid)
    n_after_first = len(cache)
    b = st.run_study("omega", cache=cache, **grid)
    assert len(cache) == n_after_first + 2  # the nominal case came from the cache, the two others are new
    ref = st.run_study("omega", **grid)
    for x, y in zip(b.results, ref.results):
        assert x.label == y.label
        np.testing.assert_array_equal(x.critical_gain, y.critical_gain)
        assert (x.window_min_gain, x.window_min_delay_s) == (y.window_min_gain, y.window_min_delay_s)
    assert a.nominal.stability_map is b.nominal.stability_map


# --- issue 22: the paper beside our figures, legends off the data, no raw names ---------------------------------
def test_study_figure_draws_the_paper_beside_ours(couplings):
    from matplotlib.patches import Rectangle

    from rpcsym.studies.plotting import PAPER_LAG_PEAK_HZ, PAPER_MINIMUM

    fig = couplings.plot()
    drawn(fig)
    ax_map, ax_mag = fig.axes[0], fig.axes[1]
    boxes = [p for p in ax_map.patches if isinstance(p, Rectangle) and "paper" in (p.get_label() or "")]
    assert len(boxes) == 1
    b = boxes[0]
    assert (b.get_x(), b.get_x() + b.get_width()) == pytest.approx(PAPER_MINIMUM["delay_s"])
    assert (b.get_y(), b.get_y() + b.get_height()) == pytest.approx(PAPER_MINIMUM["gain"])
    lo, hi = ax_map.get_ylim()
    assert lo <= PAPER_MINIMUM["gain"][0], "the paper's minimum is inside the gain axis"
    bands = [p for p in ax_mag.patches if "paper" in (p.get_label() or "")]
    assert len(bands) == 1
    band = bands[0]
    xs = ([band.get_x(), band.get_x() + band.get_width()] if isinstance(band, Rectangle)
          else np.asarray(band.get_xy())[:, 0])  # axvspan: a Rectangle (matplotlib >= 3.9) or a Polygon
    assert min(xs) == pytest.approx(PAPER_LAG_PEAK_HZ[0]) and max(xs) == pytest.approx(PAPER_LAG_PEAK_HZ[1])
    labels = fig.legends[0].get_texts()
    assert sum("paper" in t.get_text() for t in labels) == 2
    plt.close(fig)


def test_trim_legend_does_not_hide_the_reference_markers():
    from rpcsym.model.hover_trim import trim, trim_sweep
    from rpcsym.parameters.values import bo105

    p = bo105()
    fig = figures.trim_figure(trim_sweep(p), trim(p))
    r = drawn(fig)
    for ax in fig.axes:
        legend = ax.get_legend().get_window_extent(r)
        for ln in ax.get_lines():
            if ln.get_linestyle() in ("None", "none", "") and ln.get_marker() not in ("None", "none", ""):
                for xy in np.column_stack([ln.get_xdata(), ln.get_ydata()]):
                    x, y = ax.transData.transform(xy)
                    assert not (legend.x0 <= x <= legend.x1 and legend.y0 <= y <= legend.y1), ln.get_label()
    plt.close(fig)


def test_every_parameter_label_is_words_or_symbols():
    from rpcsym.core.labels import parameter_label
    from rpcsym.parameters.registry import SPECS

    raw = [s.name for s in SPECS if "_" in outside_math(parameter_label(s.name))]
    assert not raw, f"labels with a raw code name: {raw}"


def test_nyquist_figure_legend_off_the_curve(nominal_loop):
    from rpcsym.analysis.freqresp import nyquist_response

    resp = nyquist_response(nominal_loop, 2.35, 0.221, n=400)
    fig, ax = plt.subplots(figsize=(6.5, 6))
    resp.plot(ax=ax)
    fig.tight_layout()
    r = drawn(fig)
    assert not overlaps(ax.get_legend().get_window_extent(r), ax.get_window_extent(r))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(lab.startswith("closest to -1") for lab in labels)
    plt.close(fig)


def test_roots_map_legend_off_the_data_and_in_mathtext(tmp_path, capsys, monkeypatch):
    from rpcsym.cli import cmd_roots

    seen = {}

    def keep(fig, path, dpi=150):
        seen["fig"] = fig
        return path

    monkeypatch.setattr("rpcsym.presentation.figures.save", keep)
    out = tmp_path / "r.png"
    from rpcsym.cli.main import main

    assert main(["roots", "--gain", "2", "--delay", "0.14", "--map", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    fig = seen["fig"]
    r = drawn(fig)
    ax = fig.axes[0]
    assert not overlaps(ax.get_legend().get_window_extent(r), ax.get_window_extent(r))
    assert not plain_notation(fig)
    plt.close(fig)


def test_map_figure_marks_the_lowest_point_inside_its_delays(nominal_loop):
    from rpcsym.analysis.stability import stability_map

    short = stability_map(nominal_loop, n=400, tau_max_s=0.1)  # shorter than the delay of the whole map's minimum
    fig = figures.map_figure(short, unit="ms")
    drawn(fig)
    ax = fig.axes[0]
    marks = [ln for ln in ax.get_lines() if ln.get_marker() == "o" and "lowest point" in (ln.get_label() or "")]
    assert len(marks) == 1
    win = short.window_min_gain()
    x, y = marks[0].get_xdata()[0], marks[0].get_ydata()[0]
    assert 0 <= x <= 100 + 1e-9 and x == pytest.approx(1e3 * win.delay_s) and y == pytest.approx(win.gain)
    if short.min_gain().delay_s > 0.1:
        assert "lies beyond" in marks[0].get_label()
    plt.close(fig)
