"""Rightmost roots of the delayed loop against closed forms (Lambert W), eigenvalues and the stability map."""
import numpy as np
import pytest
from scipy.special import lambertw

import rpcsym
from rpcsym.analysis.delay_roots import DelaySystem, UNSTABLE_ATOL, delay_system, discretised_generator, rightmost_roots
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot
from rpcsym.analysis.stability import stability_map


def scalar(a):
    """H(s) = 1/(s + a): the closed loop is s + a + G e^{-s tau} = 0."""
    return (np.array([[-a]]), np.array([[1.0]]), np.array([[1.0]]))


def lambert_roots(a, G, tau, kmax=40):
    # s + a + G e^{-s tau} = 0  <=>  (s + a) tau e^{(s + a) tau} = -G tau e^{a tau}
    z = -G * tau * np.exp(a * tau)
    r = np.array([lambertw(z, k) / tau - a for k in range(-kmax, kmax + 1)])
    return r[np.argsort(-r.real)]


def plant_with_pilot(zeta=0.02, wn=10.0, wp=14.0, zp=0.27, tp=0.5):
    """A lightly damped second-order plant followed by a pilot-like arm filter and lag (5 states)."""
    A = np.zeros((5, 5))
    B = np.zeros((5, 1))
    C = np.zeros((1, 5))
    A[0, 1] = 1.0
    A[1, 0], A[1, 1], B[1, 0] = -wn**2, -2 * zeta * wn, wn**2
    A[2, 3] = 1.0
    A[3, 2], A[3, 3], A[3, 0] = -wp**2, -2 * zp * wp, wp**2
    A[4, 4], A[4, 2] = -1 / tp, 1 / tp
    C[0, 4], C[0, 2] = 1.0, 0.3
    return A, B, C


@pytest.fixture(scope="module")
def real_loop():
    return loop(rpcsym.Rotorcraft(), pilot(1))


@pytest.mark.parametrize("a, G, tau", [(1.0, 5.0, 1.0), (0.5, 0.2, 2.0), (2.0, 1.0, 0.3), (-0.3, 0.1, 0.5),
                                       (1.0, 30.0, 0.05)])
def test_scalar_against_lambert_w(a, G, tau):
    res = rightmost_roots(scalar(a), G, tau, n=12)
    exact = lambert_roots(a, G, tau)
    assert np.max(np.abs(exact + a + G * np.exp(-exact * tau))) < 1e-9 * np.max(np.abs(exact))
    # every returned root is a Lambert-W root to 1e-10 (relative to max(1, |s|))
    for s in res.roots:
        err = np.min(np.abs(exact - s))
        assert err <= 1e-10 * max(1.0, abs(s)), (s, err)
    # and none is missing: the 12 rightmost exact roots are the 12 returned (as a set)
    top = exact[:res.roots.size]
    for s in top:
        assert np.min(np.abs(res.roots - s)) <= 1e-10 * max(1.0, abs(s))
    assert res.unstable_count == int(np.sum(exact.real > UNSTABLE_ATOL))
    assert res.residual.max() < 1e-11


def test_conjugate_pairs_sorted():
    res = rightmost_roots(scalar(1.0), 5.0, 1.0, n=7)
    assert res.roots.size == 8  # the pair cut by n = 7 is completed
    re = res.roots.real
    assert np.all(np.diff(re) <= 1e-12)
    np.testing.assert_allclose(res.roots[0::2], res.roots[1::2].conj(), rtol=0, atol=0)
    assert np.all(res.roots[0::2].imag > 0)


def test_zero_delay_is_eigenvalues():
    A, B, C = plant_with_pilot()
    G = 0.3
    res = rightmost_roots((A, B, C), G, 0.0, n=5)
    ev = np.linalg.eigvals(A - G * B @ C)
    assert res.order == 0
    for s in ev:
        assert np.min(np.abs(res.all_roots - s)) < 1e-10 * max(1.0, abs(s))


def test_generic_discretisation_agrees():
    """Against the generic infinitesimal-generator collocation of x' = A x + A_1 x(t - tau) (size n (N+1))."""
    A, B, C = plant_with_pilot()
    G, tau, N = 0.2, 0.15, 30
    A1 = -G * B @ C
    n = A.shape[0]
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.r_[2.0, np.ones(N - 1), 2.0] * (-1.0) ** np.arange(N + 1)
    D = np.outer(c, 1 / c) / (x[:, None] - x[None, :] + np.eye(N + 1))
    D -= np.diag(D.sum(1))
    D *= 2 / tau
    M = np.kron(D, np.eye(n))
    M[:n, :] = 0
    M[:n, :n] = A
    M[:n, N * n:] = A1
    ev = np.linalg.eigvals(M)
    ev = ev[np.abs(ev) * tau <= N - 10]  # its trusted disc (outside it: spurious eigenvalues)
    ev = ev[np.argsort(-ev.real)][:7]
    res = rightmost_roots((A, B, C), G, tau, n=7)
    assert ev.size == 7
    for s in ev:
        assert np.min(np.abs(res.roots - s)) < 1e-6 * max(1.0, abs(s))


def test_fixed_modes_separated():
    """An unobservable integrator and an uncontrollable mode are fixed roots; the loop roots do not change."""
    A, B, C = plant_with_pilot()
    n = A.shape[0]
    Ab = np.zeros((n + 2, n + 2))
    Ab[:n, :n] = A
    Ab[n, 0] = 1.0           # integrates x_0, never seen by C: unobservable, eigenvalue 0
    Ab[n + 1, n + 1] = 0.25  # unstable, not driven by B nor seen by C
    Bb = np.vstack([B, [[0.0], [0.0]]])
    Cb = np.hstack([C, [[0.0, 0.0]]])
    ref = rightmost_roots((A, B, C), 0.2, 0.1, n=6)
    res = rightmost_roots((Ab, Bb, Cb), 0.2, 0.1, n=6)
    np.testing.assert_allclose(res.roots, ref.roots, rtol=1e-10)
    np.testing.assert_allclose(np.sort(res.fixed.real), [0.0, 0.25], atol=1e-12)
    assert res.unstable_count == ref.unstable_count + 1
    assert delay_system((Ab, Bb, Cb)).order == n


def test_real_loop_roots_are_roots(real_loop):
    res = rightmost_roots(real_loop, 2.5, 0.14, n=10)
    H = real_loop.response(res.roots)
    f = 1 + 2.5 * np.exp(-0.14 * res.roots) * H
    assert np.max(np.abs(f)) < 1e-9
    # the generator matrix has the documented size n_min + N
    sys_ = delay_system(real_loop)
    assert discretised_generator(sys_, 2.5, 0.14, res.order).shape == (sys_.order + res.order,) * 2


class SyntheticLoop:
    """A loop-like object (``state_space`` and ``response``) around plain matrices."""

    def __init__(self, A, B, C):
        self.A, self.B, self.C = A, B, C
        self._sys = DelaySystem(A, B, C)

    def state_space(self):
        return self.A, self.B, self.C, np.zeros((1, 1))

    def response(self, s):
        return self._sys.response(s)


def _crossing_checks(lp, taus, require_stable_below, eps=0.02):
    from rpcsym.analysis.root_count import crossing_directions, unstable_count

    smap = stability_map(lp)
    for tau in taus:
        crit = smap.critical_gain(tau)
        G = float(crit.gain)
        w = 2 * np.pi * float(crit.freq_hz)
        assert np.isfinite(G)
        on = rightmost_roots(lp, G, tau, n=40)
        k = np.argmin(np.abs(on.roots - 1j * w))
        assert abs(on.roots[k] - 1j * w) < 1e-7 * w  # the marginal pair at the map's frequency
        d = crossing_directions(lp, w, tau)
        jump = int(2 * np.sign(d.d_real_d_gain))
        below, above = rightmost_roots(lp, (1 - eps) * G, tau, n=2), rightmost_roots(lp, (1 + eps) * G, tau, n=2)
        assert above.unstable_count - below.unstable_count == jump
        assert unstable_count(lp, tau, (1 + eps) * G) - unstable_count(lp, tau, (1 - eps) * G) == jump
        if require_stable_below:
            # the rightmost real part crosses zero on the boundary curve
            assert abs(on.rightmost.real) < 1e-7 * abs(on.rightmost)
            assert below.rightmost.real < 0 < above.rightmost.real
            assert below.unstable_count == 0 and above.unstable_count == 2


def test_rightmost_real_part_crosses_zero_on_boundary_synthetic():
    _crossing_checks(SyntheticLoop(*plant_with_pilot()), (0.0, 0.05, 0.14, 0.3, 0.6), True)


def test_boundary_crossing_real_loop(real_loop):
    stable = bool(np.all(delay_system(real_loop).open_loop_poles.real <= UNSTABLE_ATOL))
    # a narrow band: other branches may pass close by (they intersect)
    _crossing_checks(real_loop, (0.05, 0.14, 0.3), require_stable_below=stable, eps=1e-4)


def test_synthetic_boundary_crossing():
    A, B, C = plant_with_pilot()
    sys_ = DelaySystem(A, B, C)
    w = 9.7
    H = complex(sys_.response(1j * w))
    G = 1 / abs(H)
    tau = np.mod(np.angle(H) - np.pi, 2 * np.pi) / w
    res = rightmost_roots(sys_, G, tau, n=4)
    k = np.argmin(np.abs(res.roots - 1j * w))
    assert abs(res.roots[k] - 1j * w) < 1e-9 * w


@pytest.mark.parametrize("kw, msg", [(dict(gain=-1.0, delay=0.1), "gain"), (dict(gain=1.0, delay=-0.1), "delay"),
                                     (dict(gain=np.nan, delay=0.1), "gain"), (dict(gain=1, delay=0.1, n=0), "n"),
                                     (dict(gain=1, delay=0.1, order=1), "order")])
def test_bad_input(kw, msg):
    with pytest.raises(ValueError, match=msg):
        rightmost_roots(scalar(1.0), **kw)


def test_bad_systems():
    with pytest.raises(ValueError, match="D"):
        DelaySystem([[-1.0]], [[1.0]], [[1.0]], [[0.5]])
    with pytest.raises(ValueError, match="B"):
        DelaySystem(np.eye(2), np.ones((2, 2)), np.ones((1, 2)))
    with pytest.raises(ValueError, match="system"):
        delay_system("not a loop")
    with pytest.raises(ValueError, match="zero"):
        DelaySystem([[-1.0]], [[0.0]], [[1.0]])


def test_cli_roots_json(real_loop, capsys):
    import json

    from rpcsym.cli.main import main

    assert main(["roots", "--pilot", "1", "--gain", "2.5", "--delay", "0.14", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = rightmost_roots(real_loop, 2.5, 0.14, n=10)
    assert out["unstable_count"] == ref.unstable_count
    assert out["delay_s"] == 0.14 and "delay" not in out
    got = np.array([r["real_rad_s"] + 1j * r["imag_rad_s"] for r in out["roots"]])
    np.testing.assert_allclose(got, ref.roots, rtol=1e-12)
    assert np.all(np.diff(got.real) <= 1e-12)  # rightmost first
    assert main(["roots", "--pilot", "2", "--gain", "1", "--delay", "0.1", "--set", "nu_zeta=0.75", "--n-roots", "3"]) == 0
    text = capsys.readouterr().out
    assert "unstable closed-loop roots:" in text and "imag (rad/s)" in text


@pytest.mark.parametrize("argv", [["--gain", "-1", "--delay", "0.1"], ["--gain", "1", "--delay", "-0.1"],
                                  ["--gain", "1", "--delay", "0.1", "--pilot", "4"],
                                  ["--gain", "1", "--delay", "0.1", "--set", "nu_zeta=abc"]])
def test_cli_roots_errors(argv, capsys):
    from rpcsym.cli.main import main

    assert main(["roots"] + argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_cli_roots_map(tmp_path, capsys):
    from rpcsym.cli.main import main

    out = tmp_path / "count_map.png"
    assert main(["roots", "--pilot", "1", "--gain", "2.5", "--delay", "0.14", "--n-roots", "2", "--map", str(out)]) == 0
    assert out.stat().st_size > 10_000
    capsys.readouterr()
