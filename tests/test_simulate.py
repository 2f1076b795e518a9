"""Time simulation of the delayed loop against closed forms and the rightmost characteristic root."""
import numpy as np
import pytest
import scipy.linalg

import rpcsym
from rpcsym.analysis.delay_roots import rightmost_roots
from rpcsym.model.loops import loop
from rpcsym.model.pilot_models import pilot
from rpcsym.analysis.simulation import SimulationResult, simulate
from systems import plant_with_pilot


@pytest.fixture(scope="module")
def real_loop():
    return loop(rpcsym.Rotorcraft(), pilot(1))


def test_method_of_steps_closed_form():
    """x' = -a x - G x(t - tau), zero history, x(0) = 1: exact on [0, 2 tau]; error O(h^2)."""
    a, G, tau = 0.7, 1.3, 0.4
    S = (np.array([[-a]]), np.array([[1.0]]), np.array([[1.0]]))
    errs = []
    for h in (0.01, 0.005):
        r = simulate(S, G, tau, t_end=2 * tau, step=h, x0=[1.0], pulse=None)
        t = r.t
        exact = np.where(t <= tau, np.exp(-a * t), np.exp(-a * t) - G * (t - tau) * np.exp(-a * (t - tau)))
        errs.append(np.max(np.abs(r.y - exact)))
        assert r.step == pytest.approx(tau / round(tau / h), rel=1e-14)
    assert errs[0] < 1e-5
    assert 3.5 < errs[0] / errs[1] < 4.5  # second order


def test_zero_delay_is_matrix_exponential():
    A, B, C = plant_with_pilot()
    G = 0.3
    x0 = np.array([1.0, 0.0, 0.2, 0.0, -0.1])
    r = simulate((A, B, C), G, 0.0, t_end=2.0, step=0.01, x0=x0, pulse=None)
    Acl = A - G * B @ C
    for k in (17, 100, 200):
        np.testing.assert_allclose(r.x[k], scipy.linalg.expm(Acl * r.t[k]) @ x0, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r.u, -G * r.y, rtol=1e-12)


@pytest.mark.parametrize("G, tau, t_end", [(0.2, 0.1, 25.0), (0.1, 0.3, 20.0)])
def test_growth_rate_matches_rightmost_root_synthetic(G, tau, t_end):
    S = plant_with_pilot()
    roots = rightmost_roots(S, G, tau, n=4)
    sigma = roots.rightmost.real
    assert abs(sigma) > 0.2 and roots.roots[2].real < sigma - 1.5  # a clearly dominant pair
    r = simulate(S, G, tau, t_end=t_end)
    assert r.growth_rate() == pytest.approx(sigma, rel=0.02)
    assert np.sign(r.growth_rate()) == (1 if G == 0.2 else -1)  # growth above the boundary, decay below


def test_growth_rate_real_loop(real_loop):
    """Above and below the boundary of the real loop: growth/decay rate of the rightmost root within 2 %."""
    from rpcsym.analysis.stability import stability_map

    tau = 0.14
    G_crit = float(stability_map(real_loop).critical_gain(tau).gain)
    for G in (1.3 * G_crit, 0.7 * G_crit):
        roots = rightmost_roots(real_loop, G, tau, n=4)
        sigma = roots.rightmost.real
        gap = sigma - max(z.real for z in roots.roots if abs(z - roots.rightmost) > 1e-6 and
                          abs(z - roots.rightmost.conjugate()) > 1e-6)
        t_end = min(120.0, 12.0 / gap, 300.0 / abs(sigma))  # others decayed by e^-6 at half-time; no overflow
        r = simulate(real_loop, G, tau, t_end=t_end)
        assert r.growth_rate() == pytest.approx(sigma, rel=0.02)
        assert r.seat_acceleration is not None and np.all(np.isfinite(r.seat_acceleration))


def test_seat_acceleration_is_vehicle_output(real_loop):
    """a_Y = C_v x_v + D_v u with the vehicle's own state space and the loop's gearing."""
    r = simulate(real_loop, 1.0, 0.1, t_end=0.5)
    Av, Bv, Cv, Dv = real_loop.vehicle.state_space()
    n = Av.shape[0]
    gear = np.array([np.radians(real_loop.g1c), real_loop.cxy * np.radians(real_loop.g1s)])
    np.testing.assert_allclose(r.seat_acceleration, r.x[:, :n] @ Cv[0] + (Dv[0] @ gear) * r.u, rtol=1e-12,
                               atol=1e-12)
    # the pilot's stick is the first-order-hold-free output of the loop
    A, B, C, D = real_loop.state_space()
    np.testing.assert_allclose(r.stick, -(r.x @ C[0]), rtol=1e-12)


def test_plot(real_loop, tmp_path):
    from rpcsym.presentation.figures import save

    r = simulate(real_loop, 2.5, 0.14, t_end=2.0)
    assert isinstance(r, SimulationResult)
    fig = r.plot()
    axes = fig.get_axes()
    assert "seat acceleration" in axes[0].get_ylabel() and "time" in axes[1].get_xlabel()
    save(fig, tmp_path / "sim.png")
    assert (tmp_path / "sim.png").stat().st_size > 10_000


@pytest.mark.parametrize("kw, field", [(dict(gain=-1.0), "gain"), (dict(delay=-0.1), "delay"),
                                       (dict(t_end=0.0), "t_end"), (dict(step=0.0), "step"),
                                       (dict(x0=[1.0, 2.0]), "x0"), (dict(pulse=None), "disturbance"),
                                       (dict(t_end=500.0, step=1e-5), "step"), (dict(t_end=1e5), "t_end")])
def test_bad_input(kw, field):
    args = dict(gain=0.2, delay=0.1, t_end=1.0)
    args.update(kw)
    S = plant_with_pilot()
    with pytest.raises(ValueError, match=field):
        simulate(S, **args)


def test_cli_simulate(tmp_path, capsys, real_loop):
    import json

    from rpcsym.cli.main import main

    out = tmp_path / "sim.png"
    assert main(["simulate", "--pilot", "1", "--gain", "2.5", "--delay", "0.14", "--out", str(out), "--t-end", "3",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert out.stat().st_size > 10_000
    ref = rightmost_roots(real_loop, 2.5, 0.14, n=2)
    assert data["rightmost_root"]["real_rad_s"] == pytest.approx(ref.rightmost.real, rel=1e-12)
    assert data["unstable_count"] == ref.unstable_count
    assert data["t_end_s"] == 3.0 and data["step_s"] > 0 and data["delay_s"] == 0.14
    assert data["t_s"][-1] == pytest.approx(3.0, abs=data["step_s"])
    assert len(data["t_s"]) == len(data["seat_acceleration_m_s2"]) == len(data["stick_pct"])
    assert main(["simulate", "--pilot", "1", "--gain", "1", "--delay", "0.1", "--out", str(out),
                 "--t-end", "-1"]) == 2
    assert "--t-end" in capsys.readouterr().err


def test_cli_simulate_data_out_and_no_out(tmp_path, capsys):
    """--out FILE.csv writes data that reads back; --out is optional (the README's example); an unknown
    extension is refused before any work."""
    from rpcsym.analysis.simulation import SimulationResult
    from rpcsym.cli.main import main

    csv_out = tmp_path / "sim.csv"
    assert main(["simulate", "--gain", "2", "--delay", "0.1", "--t-end", "1", "--out", str(csv_out)]) == 0
    back = SimulationResult.read_csv(csv_out)
    with csv_out.open() as fh:
        head = fh.readline().strip().split(",")
    from rpcsym import Rotorcraft
    from rpcsym.model.loops import loop
    from rpcsym.model.pilot_models import pilot

    names = list(loop(Rotorcraft(), pilot(1)).state_names)
    assert head[head.index("y") + 1:head.index("gain")] == names  # the states by name (beta_1c, ...)
    assert names[0] == "beta_1c" and back.x.shape[1] == len(names)
    assert back.gain == 2.0 and back.delay == 0.1 and back.t[-1] == pytest.approx(1.0, abs=back.step)
    capsys.readouterr()
    assert main(["simulate", "--gain", "2", "--delay", "0.1", "--t-end", "1"]) == 0
    assert "1/s" in capsys.readouterr().out
    assert main(["simulate", "--gain", "2", "--delay", "0.1", "--out", str(tmp_path / "x.txt")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown extension" in err and not (tmp_path / "x.txt").exists()
