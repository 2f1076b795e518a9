"""Stability map: boundary points, critical gains vs an independent Nyquist count and closed forms."""
import sys
import types

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import scipy.optimize  # noqa: E402

import rpcsym  # noqa: E402
from rpcsym.analysis.freqresp import bode_response, nyquist_response  # noqa: E402
from rpcsym.model.loops import loop  # noqa: E402
from rpcsym.model.pilot_models import pilot  # noqa: E402
from rpcsym.analysis.stability import CriticalGain, MapPoint, StabilityMap, stability_map  # noqa: E402

DELAYS = np.array([0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5])


@pytest.fixture(scope="module")
def nominal():
    L = loop(rpcsym.Rotorcraft(), pilot(1))
    return L, stability_map(L)


# --- independent reference: Nyquist encirclement count of the delayed loop ---------------------
def dense_loop_response(L, w):
    """H_nom(jw) from the exported 15-state realisation, one dense solve per frequency."""
    A, B, C, D = L.state_space()
    n = A.shape[0]
    out = np.empty(w.size, dtype=complex)
    for start in range(0, w.size, 4000):
        s = 1j * w[start:start + 4000]
        X = np.linalg.solve(s[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (s.size, n, 1)))
        out[start:start + 4000] = (C @ X)[:, 0, 0] + D[0, 0]
    return out


def pole_patches(L, points=6000):
    """Dense frequency patches around every lightly damped open-loop pole."""
    out = []
    for p in np.linalg.eigvals(L.state_space()[0]):
        if p.imag > 1e-6:
            half = max(20 * abs(p.real), 0.02 * p.imag)
            out.append(np.linspace(max(p.imag - half, 1e-3), p.imag + half, points))
    return out


@pytest.fixture(scope="module")
def nyquist_grid(nominal):
    L, _ = nominal
    # log grid, densified near the lightly damped poles (refined further where needed by the count)
    w = np.unique(np.concatenate([np.geomspace(1e-3, 1e4, 60_000)] + pole_patches(L)))
    return w, dense_loop_response(L, w)


def closed_loop_unstable_roots(L, w, H, gain, delay, response=None):
    """Z = N + P: clockwise encirclements of -1 by G exp(-jw tau) H(jw), w from -inf to inf, plus open-loop
    right-half-plane poles (from the eigenvalues of the loop's state space).

    The grid is refined (dense solves at inserted log-midpoints) until the argument of 1 + L changes by less
    than 0.5 rad between neighbours.
    """
    response = response or (lambda x: dense_loop_response(L, x))
    for _ in range(40):
        F = 1.0 + gain * np.exp(-1j * w * delay) * H
        dphi = np.angle(F[1:] / F[:-1])
        bad = np.nonzero(np.abs(dphi) > 0.5)[0]
        if bad.size == 0:
            break
        new = np.sqrt(w[bad] * w[bad + 1])
        w = np.insert(w, bad + 1, new)
        H = np.insert(H, bad + 1, response(new))
    assert np.abs(dphi).max() < 0.5, "grid too coarse for the winding number"
    assert abs(F[-1] - 1) < 1e-3, "grid does not reach |L| << 1"
    assert abs(F[0].imag) < 1e-3 * abs(F[0]), "grid does not start near w = 0"
    # change of arg F from w = 0 (F real) to w = inf (F = 1); the mirror image w < 0 adds the same
    delta = np.sum(dphi) - np.angle(F[-1]) + np.angle(F[0] * np.sign(F[0].real))
    ccw = 2 * delta / (2 * np.pi)
    assert abs(ccw - round(ccw)) < 1e-6
    P = int(np.sum(np.linalg.eigvals(L.state_space()[0]).real > 1e-9))
    return P - int(round(ccw))


def test_nyquist_count_is_right_on_a_known_case():
    """k exp(-s tau)/(s + 1): stable iff k < sqrt(1 + w^2) where w tan-condition w tau + atan w = pi."""

    class FirstOrder:
        def state_space(self):
            return np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]])

    tau = 0.5
    wc = scipy.optimize.brentq(lambda x: x * tau + np.arctan(x) - np.pi, 0.1, 20)
    kc = np.hypot(1, wc)
    w = np.geomspace(1e-4, 1e5, 200_000)
    H = 1 / (1j * w + 1)
    exact = lambda x: 1 / (1j * x + 1)  # noqa: E731
    assert closed_loop_unstable_roots(FirstOrder(), w, H, 0.99 * kc, tau, exact) == 0
    assert closed_loop_unstable_roots(FirstOrder(), w, H, 1.01 * kc, tau, exact) == 2


def test_critical_gain_agrees_with_nyquist_count(nominal, nyquist_grid):
    L, smap = nominal
    w, H = nyquist_grid
    crit = smap.critical_gain(DELAYS)
    assert np.all(np.isfinite(crit.gain))
    open_loop = closed_loop_unstable_roots(L, w, H, 1e-9, 0.0)
    assert open_loop == smap.open_loop_unstable
    for tau, gc in zip(DELAYS, crit.gain):
        # nothing changes from G -> 0 up to just below G_crit (stable when the open loop is stable);
        # a root pair crosses into the right half-plane at G_crit
        assert closed_loop_unstable_roots(L, w, H, gc * (1 - 1e-3), tau) == open_loop, tau
        assert closed_loop_unstable_roots(L, w, H, gc * 0.5, tau) == open_loop, tau
        assert closed_loop_unstable_roots(L, w, H, gc * (1 + 1e-3), tau) == open_loop + 2, tau


def test_boundary_points_satisfy_the_loop_equation(nominal):
    L, smap = nominal
    crit = smap.critical_gain(DELAYS)
    w = 2 * np.pi * crit.freq_hz
    residual = np.abs(crit.gain * np.exp(-1j * w * DELAYS) * L.response(1j * w) + 1)
    assert residual.max() < 1e-9
    g, tau, f = smap.min_gain()
    w = 2 * np.pi * f
    assert abs(g * np.exp(-1j * w * tau) * L.response(1j * w) + 1) < 1e-9
    # and every grid point of every listed branch
    for k, tau_k, gain in smap.branches:
        ok = np.isfinite(tau_k)
        assert np.all((tau_k[ok] >= 0) & (tau_k[ok] <= smap.tau_max_s))
        r = gain[ok] * np.exp(-1j * smap.omega[ok] * tau_k[ok]) * smap.response[ok] + 1
        assert np.abs(r).max() < 1e-9, k


def test_critical_gain_does_not_depend_on_the_grid(nominal):
    L, smap = nominal
    fine = stability_map(L, n=40_000)
    coarse = stability_map(L, n=1500)
    a, b, c = (m.critical_gain(DELAYS) for m in (smap, fine, coarse))
    np.testing.assert_allclose(a.gain, b.gain, rtol=1e-9)
    np.testing.assert_allclose(c.gain, b.gain, rtol=1e-9)
    np.testing.assert_allclose(a.freq_hz, b.freq_hz, rtol=1e-7)
    np.testing.assert_array_equal(a.branch, b.branch)


def test_critical_gain_closed_form():
    """H(s) = 1/(s + 1)^3 (a duck-typed loop): at delay tau, 3 atan(w) + w tau = pi and G = (1 + w^2)^1.5."""

    class Cubic:
        def response(self, s):
            return 1 / (np.asarray(s) + 1) ** 3

    smap = stability_map(Cubic(), f_min_hz=1e-3, f_max_hz=10.0, n=500)
    taus = np.array([0.0, 0.1, 0.5, 1.0, 3.0])
    res = smap.critical_gain(taus)
    for tau, g, f in zip(taus, res.gain, res.freq_hz):
        wc = scipy.optimize.brentq(lambda x: 3 * np.arctan(x) + x * tau - np.pi, 1e-6, 100, xtol=1e-15)
        assert g == pytest.approx((1 + wc**2) ** 1.5, rel=1e-10)
        assert f == pytest.approx(wc / (2 * np.pi), rel=1e-10)
    # at tau = 0 the boundary is the gain margin: G = 8 at w = sqrt(3)
    assert res.gain[0] == pytest.approx(8.0, rel=1e-12)
    # the lowest point: |H| is largest at the lowest frequency of the grid
    g, tau, f = smap.min_gain()
    assert f == pytest.approx(1e-3) and g == pytest.approx(abs(1 + 2j * np.pi * 1e-3) ** 3, rel=1e-12)


def test_min_gain_is_the_lowest_point(nominal):
    L, smap = nominal
    g, tau, f = smap.min_gain()
    assert isinstance(smap.min_gain(), MapPoint)
    # independent peak search of |H_nom| (dense solve, golden section on a fine bracket)
    w = np.geomspace(2 * np.pi * 0.1, 2 * np.pi * 20.0, 20_000)
    w = np.unique(np.concatenate([w] + [x[(x >= w[0]) & (x <= w[-1])] for x in pole_patches(L)]))
    H = dense_loop_response(L, w)
    i = int(np.argmax(np.abs(H)))
    res = scipy.optimize.minimize_scalar(lambda x: -abs(dense_loop_response(L, np.array([x]))[0]),
                                         bracket=(w[i - 1], w[i], w[i + 1]), method="golden", tol=1e-12)
    assert g == pytest.approx(1 / -res.fun, rel=1e-10)
    assert f == pytest.approx(res.x / (2 * np.pi), rel=1e-6)
    assert 0 <= tau < 1 / f
    # the critical gain curve touches it there and stays above it elsewhere
    crit = smap.critical_gain(tau)
    assert isinstance(crit, CriticalGain)
    assert crit.gain == pytest.approx(g, rel=1e-9)
    scan = smap.critical_gain(np.linspace(0, 1, 401))
    assert np.nanmin(scan.gain) >= g * (1 - 1e-12)


def test_critical_gain_shapes_and_no_crossing():
    class Cubic:
        def response(self, s):
            return 1 / (np.asarray(s) + 1) ** 3

    smap = stability_map(Cubic(), f_min_hz=1.0, f_max_hz=2.0, n=50)
    res = smap.critical_gain(np.zeros((2, 3)))
    assert res.gain.shape == (2, 3) and res.freq_hz.shape == (2, 3)
    assert np.all(np.isinf(res.gain)) and np.all(np.isnan(res.freq_hz))  # crossing at 0.28 Hz: outside
    gain, freq = smap.critical_gain(0.0)
    assert gain == np.inf


@pytest.mark.parametrize("kw, field", [
    (dict(f_min_hz=-1.0), "f_min_hz"), (dict(f_min_hz=0.0), "f_min_hz"), (dict(f_max_hz=0.05), "f_max_hz"),
    (dict(f_min_hz=5.0, f_max_hz=5.0), "f_max_hz"), (dict(n=1), "n"), (dict(n=2.5), "n"),
    (dict(f_max_hz=float("inf")), "f_max_hz"), (dict(tau_max_s=0.0), "tau_max_s"),
])
def test_bad_map_input(nominal, kw, field):
    L, _ = nominal
    with pytest.raises(ValueError, match=field):
        stability_map(L, **kw)
    if "tau_max_s" not in kw:
        with pytest.raises(ValueError, match=field):
            bode_response(L, **kw)


def test_bad_delays(nominal):
    _, smap = nominal
    for bad in (-0.1, [0.1, np.nan], 1j):
        with pytest.raises(ValueError, match="delay"):
            smap.critical_gain(bad)


def test_unstable_count_delegates(nominal, monkeypatch):
    _, smap = nominal
    calls = []
    fake = types.ModuleType("rpcsym.analysis.root_count")
    fake.unstable_count = lambda m, d, g: calls.append((m, d, g)) or 7
    monkeypatch.setitem(sys.modules, "rpcsym.analysis.root_count", fake)
    assert smap.unstable_count(0.1, 2.0) == 7
    assert calls == [(smap, 0.1, 2.0)]


def test_bode_and_nyquist_responses(nominal):
    L, smap = nominal
    b = bode_response(L, n=300)
    np.testing.assert_allclose(b.response, L.response(2j * np.pi * b.freq_hz), rtol=1e-14)
    np.testing.assert_allclose(b.magnitude_db, 20 * np.log10(np.abs(b.response)), rtol=1e-14)
    assert np.abs(np.diff(b.phase_deg)).max() < 180
    r = b.response[1:] / b.response[:-1]  # refined: lightly damped peaks resolved
    assert np.hypot(np.log(np.abs(r)), np.angle(r)).max() <= 0.5
    assert b.freq_hz[0] == pytest.approx(0.1) and b.freq_hz[-1] == pytest.approx(20.0)
    assert np.all(np.diff(b.freq_hz) > 0)
    nq = nyquist_response(L, gain=2.0, delay=0.3, n=400)
    r = nq.response[1:] / nq.response[:-1]
    assert np.hypot(np.log(np.abs(r)), np.angle(r)).max() <= 0.5
    np.testing.assert_allclose(nq.response, 2.0 * L.frequency_response(2 * np.pi * nq.freq_hz, delay=0.3),
                               rtol=1e-13)
    f = np.array([0.5, 2.0, 7.0])
    nq = nyquist_response(L, gain=3.0, delay=0.2, f_hz=f)
    np.testing.assert_allclose(nq.response, 3.0 * np.exp(-2j * np.pi * f * 0.2) * L.response(2j * np.pi * f),
                               rtol=1e-14)
    with pytest.raises(ValueError, match="gain"):
        nyquist_response(L, gain=0.0)
    with pytest.raises(ValueError, match="delay"):
        nyquist_response(L, delay=-1.0)
    with pytest.raises(ValueError, match="f_hz"):
        bode_response(L, f_hz=[1.0, -2.0])


def test_plots(nominal):
    import matplotlib.pyplot as plt

    L, smap = nominal
    ax = smap.plot(label="pilot 1", emphasise=True)
    assert ax.get_yscale() == "log"
    assert "ms" in ax.get_xlabel() and "G_Y" in ax.get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["pilot 1"]
    ax = smap.plot(unit="s", tau_max_s=0.5)
    assert ax.get_xlim() == (0.0, 0.5)
    ax = smap.plot(label="boundary", envelope=True)
    env = [ln for ln in ax.get_lines() if ln.get_label() == "boundary"]
    assert len(env) == 1
    x, y = env[0].get_data()
    np.testing.assert_allclose(y, smap.critical_gain(x / 1e3).gain, rtol=1e-12)
    with pytest.raises(ValueError, match="unit"):
        smap.plot(unit="min")
    axes = bode_response(L, n=200).plot()
    assert "Hz" in axes[1].get_xlabel()
    ax = nyquist_response(L, gain=2.0, delay=0.1, n=500).plot()
    assert "Re" in ax.get_xlabel()
    plt.close("all")
    assert isinstance(smap, StabilityMap)


# --- command line ------------------------------------------------------------------------------
def test_cli_margin_json_matches_api(nominal, capsys):
    import json

    from rpcsym.cli.main import main

    L, smap = nominal
    assert main(["margin", "--pilot", "1", "--delay", "0.1", "0.25", "--n", "4000", "--json"]) == 0  # the fixture's grid
    out = json.loads(capsys.readouterr().out)
    g, tau, f = smap.min_gain()
    assert out["min_gain"] == pytest.approx({"gain": g, "delay_s": tau, "freq_hz": f}, rel=1e-9)
    crit = smap.critical_gain([0.1, 0.25])
    assert [c["delay_s"] for c in out["critical"]] == [0.1, 0.25]
    np.testing.assert_allclose([c["gain"] for c in out["critical"]], crit.gain, rtol=1e-9)
    # --cxy and --set cxy= are the same loop (Eq. 10)
    assert main(["margin", "--pilot", "2", "--cxy", "0.3", "--delay", "0.2", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert main(["margin", "--pilot", "2", "--set", "cxy=0.3", "--delay", "0.2", "--json"]) == 0
    b = json.loads(capsys.readouterr().out)
    assert a == b
    expected = stability_map(loop(rpcsym.Rotorcraft(), pilot(2), cxy=0.3)).critical_gain(0.2).gain
    assert a["critical"][0]["gain"] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("argv", [
    ["margin", "--pilot", "4"], ["margin", "--pilot", "0"], ["margin", "--f-min", "-1"],
    ["margin", "--f-min", "5", "--f-max", "2"], ["margin", "--delay", "-0.1"], ["margin", "--n", "1"],
    ["map", "--pilot", "7", "--out", "x.png"], ["bode", "--f-max", "0.05", "--out", "x.png"],
    ["nyquist", "--gain", "0", "--out", "x.png"], ["nyquist", "--delay", "-1", "--out", "x.png"],
])
def test_cli_bad_input_exit_2(argv, capsys, tmp_path, monkeypatch):
    from rpcsym.cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()


def test_cli_figures(tmp_path, capsys):
    from rpcsym.cli.main import main

    for argv in (["map", "--pilot", "1", "--n", "800"], ["bode", "--pilot", "3", "--db"],
                 ["nyquist", "--pilot", "1", "--gain", "200", "--delay", "0.2", "--n", "3000"]):
        out = tmp_path / f"{argv[0]}.png"
        assert main(argv + ["--out", str(out)]) == 0
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert str(out) in capsys.readouterr().out


def test_lightly_damped_mode_between_grid_points():
    """H = w0^2/(s^2 + 2 zeta w0 s + w0^2), zeta = 1e-5: the resonance (width 2e-4 rad/s) falls between
    the points of a 300-point grid; the refined map still finds the peak and the right branches."""
    zeta, w0 = 1e-5, 2 * np.pi * 3.0

    class Resonance:
        def response(self, s):
            s = np.asarray(s)
            return w0**2 / (s * s + 2 * zeta * w0 * s + w0**2)

    with pytest.warns(RuntimeWarning):
        StabilityMap(Resonance(), np.geomspace(1.0, 10.0, 300), refine=False)
    smap = stability_map(Resonance(), f_min_hz=1.0, f_max_hz=10.0, n=300)
    g, tau, f = smap.min_gain()
    assert g == pytest.approx(2 * zeta * np.sqrt(1 - zeta**2), rel=1e-8)
    assert 2 * np.pi * f == pytest.approx(w0 * np.sqrt(1 - 2 * zeta**2), rel=1e-8)
    assert abs(g * np.exp(-2j * np.pi * f * tau) * Resonance().response(2j * np.pi * f) + 1) < 1e-9
    # arg H = -atan2(2 zeta w0 w, w0^2 - w^2) in (-pi, 0); near the resonance the loop condition is
    # arg H = w tau - pi - 2 pi m with w0 tau - 2 pi m in (0, pi): solve it with the closed-form phase
    for delay in (0.01, 0.05, 0.1, 0.45):
        m = np.floor(w0 * delay / (2 * np.pi))
        assert 0 < w0 * delay - 2 * np.pi * m < np.pi
        def cond(x):
            return -np.arctan2(2 * zeta * w0 * x, w0**2 - x**2) - (x * delay - np.pi - 2 * np.pi * m)

        wc = scipy.optimize.brentq(cond, w0 * (1 - 1e-2), w0 * (1 + 1e-2), xtol=1e-15, rtol=1e-15)
        res = smap.critical_gain(delay)
        assert res.gain == pytest.approx(1 / abs(Resonance().response(1j * wc)), rel=1e-9)
        assert 2 * np.pi * res.freq_hz == pytest.approx(wc, rel=1e-12)
        w = 2 * np.pi * res.freq_hz
        assert abs(res.gain * np.exp(-1j * w * delay) * Resonance().response(1j * w) + 1) < 1e-9


def test_tangential_pair_of_crossings_is_found():
    """H = (s^2 + 0.3 s + 9)/(s^2 + 0.24 s + 36): the phase rises by pi near 3 rad/s, so branch k = 1 has a
    local maximum of its delay; just below that delay two crossings lie inside one pair of grid intervals
    (no change of floor on the grid) and must still be found."""

    class ZeroPole:
        def response(self, s):
            s = np.asarray(s)
            return (s * s + 0.3 * s + 9) / (s * s + 0.24 * s + 36)

    def tau_1(x):  # branch k = 1 from the closed-form (continuous) phase
        phase = np.arctan2(0.3 * x, 9 - x * x) - np.arctan2(0.24 * x, 36 - x * x)
        return (phase - np.pi + 2 * np.pi) / x

    smap = stability_map(ZeroPole(), f_min_hz=0.1, f_max_hz=3.0, n=200)
    top = scipy.optimize.minimize_scalar(lambda x: -tau_1(x), bounds=(3.1, 3.4), method="bounded",
                                         options={"xatol": 1e-12})
    w_turn, tau_turn = top.x, -top.fun
    delay = tau_turn - 1e-7
    roots = [scipy.optimize.brentq(lambda x: tau_1(x) - delay, lo, hi, xtol=1e-15)
             for lo, hi in ((w_turn - 0.05, w_turn), (w_turn, w_turn + 0.05))]
    # the pair is inside the two grid intervals around one grid point
    j = np.searchsorted(smap.omega, w_turn)
    assert smap.omega[j - 2] < roots[0] and roots[1] < smap.omega[j + 1]
    found = smap.crossings(delay)
    w_found = 2 * np.pi * found.freq_hz
    for r in roots:
        k = np.argmin(np.abs(w_found - r))
        assert w_found[k] == pytest.approx(r, rel=1e-9)
        assert found.branch[k] == 1
        assert found.gain[k] == pytest.approx(1 / abs(ZeroPole().response(1j * r)), rel=1e-9)
    residual = found.gain * np.exp(-1j * w_found * delay) * ZeroPole().response(1j * w_found) + 1
    assert np.abs(residual).max() < 1e-9
    # just above the turning delay the pair is gone
    above = 2 * np.pi * smap.crossings(tau_turn + 1e-7).freq_hz
    assert not np.any(np.abs(above - w_turn) < 0.05)
    with pytest.raises(ValueError, match="one delay"):
        smap.crossings([0.1, 0.2])


class _TwoPeaks:
    """A loop whose |H| has two peaks of nearly equal height: a broad one and a sharp one."""

    def response(self, s):
        s = np.asarray(s, dtype=complex)
        broad = 100.0 / (s**2 + 4.0 * s + 100.0)
        sharp = 8.0 / (s**2 + 0.28 * s + 196.0)
        return broad + sharp


def test_min_gain_finds_the_highest_of_nearly_equal_peaks():
    """On a coarse grid the sharp (higher) peak is sampled well off its top, so the grid's lowest gain lies at
    the broad peak; min_gain must still return the true lowest point, at the sharp peak."""
    from rpcsym.analysis.stability import stability_map as smap

    m = smap(_TwoPeaks(), f_min_hz=0.5, f_max_hz=5.0, n=60, refine=False)
    assert m.freq_hz[np.argmin(m.gain)] < 1.6  # the grid alone points at the broad peak
    w = np.linspace(2 * np.pi * 0.5, 2 * np.pi * 5.0, 400_001)
    dense = 1.0 / np.abs(_TwoPeaks().response(1j * w))
    assert m.min_gain().gain == pytest.approx(dense.min(), rel=1e-6)
    assert m.min_gain().freq_hz == pytest.approx(w[np.argmin(dense)] / (2 * np.pi), rel=1e-4)
    assert m.min_gain().freq_hz > 2.2


class _TwoPeaksBatch:
    """:class:`_TwoPeaks` as a batch of two identical cases (duck-typed :class:`rpcsym.BatchLoop`)."""

    def __init__(self, n=2):
        self.n = n
        lam = np.array([-2 + np.sqrt(96) * 1j, -2 - np.sqrt(96) * 1j, -0.14 + np.sqrt(196 - 0.0196) * 1j,
                        -0.14 - np.sqrt(196 - 0.0196) * 1j])
        self.poles = np.tile(lam, (n, 1))
        self.zeros = np.full((n, 1), complex(np.nan, np.nan))
        self.pilots = np.tile([216.26, 0.02, 0.51, 0.2687, 14.12], (n, 1))

    def response(self, s):
        s = np.broadcast_to(np.asarray(s, dtype=complex), (self.n, np.shape(s)[-1]))
        return _TwoPeaks().response(s)

    def evaluate(self, s, rows=slice(None), order=0):
        H = _TwoPeaks().response(s)
        if not order:
            return H
        h = 1e-6 * np.abs(s)
        L1 = (_TwoPeaks().response(s + h) - _TwoPeaks().response(s - h)) / (2 * h) / H
        return H, L1, None


def test_min_gain_sharp_peak_on_the_batched_path():
    """The five-peak rule on the batched path (rpcsym.core.branches, shared with StabilityMap): a sharp peak
    sampled off its top is still found."""
    from rpcsym.analysis.batch import BatchMap

    bm = BatchMap(_TwoPeaksBatch(), f_min_hz=0.5, f_max_hz=5.0, n=60)
    w = np.linspace(2 * np.pi * 0.5, 2 * np.pi * 5.0, 400_001)
    dense = 1.0 / np.abs(_TwoPeaks().response(1j * w))
    G, delay, f = bm.min_gain()
    np.testing.assert_allclose(G, dense.min(), rtol=1e-6)
    np.testing.assert_allclose(f, w[np.argmin(dense)] / (2 * np.pi), rtol=1e-4)


def test_batched_min_gain_agrees_with_single_case_issue_15():
    """Issue 15 item 4: a wide-spread case where the batched min_gain used to miss the peak (5.575 at 2.21 Hz,
    above its own G_crit(0.1 s) = 5.571) while the single case found 5.565 at 4.54 Hz."""
    import rpcsym
    from rpcsym.analysis.batch import critical_gains

    from systems import uncoupled_bo105

    p = uncoupled_bo105().replace(nu_zeta=3.87908, lag_structural_damping=0.011954, lock_number=1.487179,
                               ixx=184.69363, nu_theta=21.514632, hub_height=0.696905)
    res = critical_gains(p, delay_s=[0.1], model="residualized_uncoupled")
    single = rpcsym.stability_map(rpcsym.loop(rpcsym.Rotorcraft(p, model="residualized_uncoupled"), rpcsym.pilot(1)))
    low = single.min_gain()
    assert res.min_gain[0] == pytest.approx(low.gain, rel=1e-9)
    assert res.min_freq_hz[0] == pytest.approx(low.freq_hz, rel=1e-6)
    assert res.min_gain[0] <= res.gain[0, 0]
    assert low.freq_hz == pytest.approx(4.5445, rel=1e-3)


@pytest.mark.parametrize("changes, g_crit, f_hz", [
    ({"ixx": 80000.0}, 40.2564, 0.08512),
    ({"blade_mass": 0.344, "blade_flap_inertia": 2.76}, 70.9300, 0.06361),
])
def test_grid_chosen_from_the_system_issue_15(changes, g_crit, f_hz):
    """Issue 15 item 4: crossings below 0.1 Hz (a slow airframe mode). The grid chosen from the system finds them
    on both paths (a fixed 0.1 Hz edge gave 592 and 1082); the delayed-loop roots confirm the boundary."""
    import rpcsym
    from rpcsym.analysis.batch import critical_gains

    from systems import uncoupled_bo105

    p = uncoupled_bo105().replace(**changes)  # the cases were found on the uncoupled model
    lp = rpcsym.loop(rpcsym.Rotorcraft(p, model="residualized_uncoupled"), rpcsym.pilot(1))
    cg = rpcsym.stability_map(lp).critical_gain(0.1)
    assert cg.gain == pytest.approx(g_crit, rel=1e-4) and cg.freq_hz == pytest.approx(f_hz, rel=1e-3)
    narrow = rpcsym.stability_map(lp, f_min_hz=0.1)
    assert float(narrow.critical_gain(0.1).gain) > 10 * g_crit  # the old answer, and the map says it is bounded
    assert narrow.bounded_by_grid and not rpcsym.stability_map(lp).bounded_by_grid
    res = critical_gains(p, delay_s=[0.1], model="residualized_uncoupled")
    assert res.gain[0, 0] == pytest.approx(cg.gain, rel=1e-9)
    below = rpcsym.rightmost_roots(lp, 0.99 * cg.gain, 0.1, n=2).roots
    above = rpcsym.rightmost_roots(lp, 1.01 * cg.gain, 0.1, n=2).roots
    assert below.real.max() < 0 < above.real.max()
    assert np.abs(above[above.real > 0].imag).max() == pytest.approx(2 * np.pi * f_hz, rel=0.02)


def test_numerically_infinite_zeros_do_not_hide_slow_poles():
    """A pencil eigenvalue of 1e12 rad/s (an infinite zero left finite by rounding) is dropped: the grid still
    reaches a decade below the slowest pole."""
    from rpcsym.core.grids import lower_edge, poles_and_zeros

    A = np.diag([-0.2, -50.0])
    B = np.array([[1.0], [1.0]])
    C = np.array([[1.0, 1.0]])
    D = np.array([[0.0]])
    poles, zeros = poles_and_zeros(A, B, C, D)
    fake_infinite = np.array([2e12 + 0j])
    features = np.concatenate([poles, zeros, fake_infinite])
    # kept, the huge value sets the scale and hides the slow pole: the edge stays at 0.1 Hz
    assert lower_edge(features[None, :], 2 * np.pi * 0.1)[0] == pytest.approx(2 * np.pi * 0.1)
    assert np.all(np.abs(zeros) < 1e8 * 50)
    assert lower_edge(np.concatenate([poles, zeros])[None, :], 2 * np.pi * 0.1)[0] == pytest.approx(0.02)
