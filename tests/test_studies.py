"""The sensitivity studies (rpcsym.studies) and ``rpcsym study``: every study runs and yields finite curves."""
import csv
import json
import math

import numpy as np
import pytest

import rpcsym
from rpcsym.parameters import atmosphere
from rpcsym.cli.main import main
from rpcsym.studies.cases import STUDIES, get_study, run_study, study_names
from rpcsym.model.hover_trim import apply_trim

# coarse grids: enough to resolve the phase of H_nom over 0.1-20 Hz, fast
N_FREQ = 300
DELAYS = np.linspace(0.0, 0.6, 25)
G = 9.81
#: Table 1 (docs/model.md sec. 13): mu_P (%/g), T_z (s), T_p (s), xi (-), w_n (rad/s)
TABLE1 = {1: (216.26, 0.02, 0.51, 0.2687, 14.12), 2: (88.67, 0.05, 0.49, 0.2311, 19.05),
          3: (83.88, 0.03, 0.26, 0.3966, 16.14)}


@pytest.fixture(scope="module")
def results():
    return {name: run_study(name, n=N_FREQ, delays_s=DELAYS) for name in study_names()}


def test_all_sections_present():
    assert [s.section for s in STUDIES] == [f"15.{i}" for i in range(1, 13)]  # docs/model.md sec. 15
    assert len(set(study_names())) == 12
    for s in STUDIES:
        assert len(s.cases) >= 3, s.name
        assert len({c.label for c in s.cases}) == len(s.cases), s.name


@pytest.mark.parametrize("name", study_names())
def test_study_runs_finite(results, name):
    res = results[name]
    assert len(res.results) == len(get_study(name).cases)
    for r in res.results:
        assert math.isfinite(r.window_min_gain) and r.window_min_gain > 0, r.label
        assert 0.1 <= r.window_min_freq_hz <= 20.0, r.label
        assert np.all(np.isfinite(r.h_nom)) and r.h_nom.shape == r.f_hz.shape and r.f_hz.size >= N_FREQ
        assert np.all(np.diff(r.f_hz) > 0) and r.f_hz[0] == pytest.approx(0.1) and r.f_hz[-1] == pytest.approx(20.0)
        # with a delay every branch family reaches the -pi crossing inside 0.1-20 Hz: finite critical gains
        later = r.delays_s >= 0.05
        assert np.all(np.isfinite(r.critical_gain[later])), r.label
        assert np.all(r.critical_gain[np.isfinite(r.critical_gain)] > 0)
        # the minimum of the map is the lower bound of the boundary
        assert np.nanmin(r.critical_gain) >= r.window_min_gain * (1 - 1e-9)
        # (both are refined by different root finders: agree to 1e-6)
        assert r.global_min[0] <= r.window_min_gain * (1 + 1e-6)
        assert DELAYS[0] <= r.window_min_delay_s <= DELAYS[-1]
        # the window minimum lies on the boundary
        assert float(r.stability_map.critical_gain(r.window_min_delay_s).gain) == pytest.approx(r.window_min_gain, rel=1e-9)
        assert r.branches and all(np.any(np.isfinite(t)) for t, g, f in r.branches)
    rows = res.summary()
    assert rows[0]["gain_ratio"] == 1.0 and rows[0]["delay_change_s"] == 0.0 and rows[0]["trend"] == "same"
    assert all(math.isfinite(row["gain_ratio"]) for row in rows)


def _h_nom_dense(params, pilot_no, cxy, g1c, g1s, f_hz):
    """H_nom from a dense solve of the state space (independent of rpcsym.transfer / rpcsym.loop)."""
    A, B, C, D = rpcsym.Rotorcraft(params).state_space()
    s = 2j * np.pi * f_hz
    x = np.linalg.solve(s * np.eye(A.shape[0]) - A, B)
    h_yc, h_ys = (C @ x + D)[0]
    mu, tz, tp, xi, wn = TABLE1[pilot_no]
    hpp = -mu * (s * tz + 1) / ((s * tp + 1) * ((s / wn) ** 2 + 2 * xi * s / wn + 1))
    g1c_rad, g1s_rad = math.radians(g1c), math.radians(g1s)
    return -hpp * (g1c_rad * h_yc + cxy * g1s_rad * h_ys) / G


@pytest.mark.parametrize("name", ["pilots", "cross_coupling", "ct_sigma", "lock"])
def test_case_wiring(results, name):
    """Each case's H_nom is the one of its parameters, pilot and gearings (Eq. 6 / Eq. 10)."""
    res = results[name]
    for r in res.results:
        c = r.case
        cxy = r.params.cxy if c.cxy is None else c.cxy
        g1c = r.params.g1c if c.g1c is None else c.g1c
        g1s = r.params.g1s if c.g1s is None else c.g1s
        for i in (0, r.f_hz.size // 2, r.f_hz.size - 1):
            ref = _h_nom_dense(r.params, c.pilot, cxy, g1c, g1s, r.f_hz[i])
            assert abs(r.h_nom[i] - ref) <= 1e-9 * abs(ref), (r.label, i)


def test_case_parameters():
    base = rpcsym.bo105()
    lock = {c.label: c.params(base) for c in get_study("lock").cases}
    vals = sorted(p.lock_number for p in lock.values())
    g0 = base.lock_number
    expected = sorted([g0, g0 * 0.9, g0 * 1.1, g0 * 288.15 / 248.15,
                       g0 * atmosphere.density(4572.0) / atmosphere.RHO0])
    assert np.allclose(vals, expected, rtol=1e-12)
    # ISA-40 is denser (higher Lock number), 15000 ft thinner (ISA table ratios 1.1612 and 0.6292)
    assert max(vals) == pytest.approx(g0 * 1.1612, rel=1e-4) and min(vals) == pytest.approx(g0 * 0.6292, rel=1e-4)

    cc = get_study("coning_collective").cases
    for c in cc[1:]:
        p = c.params(base)
        changed = [n for n in p if p[n] != base[n]]
        assert len(changed) == 1 and changed[0] in ("beta0", "theta0")
        assert abs(abs(p[changed[0]] - base[changed[0]]) - math.radians(0.5)) < 1e-15

    for c in get_study("ct_sigma").cases[1:]:
        p = c.params(base)
        assert p.ct_sigma in (0.060, 0.070)
        assert p == apply_trim(base, p.ct_sigma)
        assert p.theta0 != base.theta0 and p.beta0 != base.beta0 and p.inflow != base.inflow

    kp = {c.label: c.params(base) for c in get_study("couplings").cases}
    assert any(abs(p.k_pbeta - math.tan(math.radians(26))) < 1e-15 for p in kp.values())
    assert {round(p.k_pzeta, 12) for p in kp.values()} == {0.0, 0.2, -0.2}

    nz = sorted(c.params(base).nu_zeta for c in get_study("nu_zeta").cases)
    assert np.allclose(nz, sorted([base.nu_zeta, 0.95 * base.nu_zeta, 1.05 * base.nu_zeta, 1.005]))
    nt = sorted(c.params(base).nu_theta for c in get_study("nu_theta").cases)
    assert np.allclose(nt, [0.8 * base.nu_theta, base.nu_theta, 1.2 * base.nu_theta])

    x = get_study("cross_coupling").cases
    assert [c.cxy for c in x] == [0.0, 0.3, -0.3] and all(c.g1c == -0.09 and c.g1s == 0.09 for c in x)


def _low_frequency_acceleration(vehicle, s_rad: float = 1e-3):
    """q'' per unit input at a small real Laplace variable: the quasi-steady acceleration response (per rad)."""
    a, b, _, _ = vehicle.state_space()
    n = a.shape[0] // 2
    x = np.linalg.solve(s_rad * np.eye(a.shape[0]) - a, b)
    return s_rad * x[n:]  # q'' = s q' (the lower half of the state is q')


def test_stick_pull_pitches_the_nose_up():
    """The C_XY convention end to end (docs/model.md sec. 2, sec. 15.12): a stick pull (delta_X > 0) through
    the cross-coupling study's G_1S gives theta_1s > 0, which tilts the disc aft (beta_1c < 0 with the body
    held) and pitches the nose up; the right stick (delta_Y > 0) through G_1C rolls right."""
    study_case = get_study("cross_coupling").cases[1]  # C_XY = +0.3: right stick with a pull
    theta_1s_per_pull = math.radians(study_case.g1s)
    theta_1c_per_right = math.radians(study_case.g1c)
    assert theta_1s_per_pull > 0 and theta_1c_per_right < 0
    v = rpcsym.Rotorcraft()
    acc = _low_frequency_acceleration(v)
    i_roll, i_pitch = v.states.index("alpha_x"), v.states.index("alpha_y")
    assert acc[i_pitch, 1] * theta_1s_per_pull > 0, "a pull must pitch the nose up"
    assert acc[i_roll, 0] * theta_1c_per_right > 0, "a right stick must roll right (right side down)"
    rotor = [v.states.index(n) for n in ("beta_1c", "beta_1s", "zeta_1c", "zeta_1s")]
    x = np.linalg.solve(v.K[np.ix_(rotor, rotor)], v.B[rotor])  # quasi-steady rotor with the airframe held
    assert x[0, 1] < 0, "theta_1s > 0 must tilt the disc aft (beta_1c < 0)"


def test_relative_changes_follow_base():
    base = rpcsym.bo105().replace(ixx=2000.0)
    ps = [c.params(base).ixx for c in get_study("inertia").cases]
    assert sorted(set(ps)) == pytest.approx([1800.0, 2000.0, 2200.0])


def test_export(results, tmp_path):
    res = results["lag_damper"]
    doc = json.loads(res.to_json(tmp_path / "x.json"))
    assert json.loads((tmp_path / "x.json").read_text()) == doc
    assert doc["study"]["name"] == "lag_damper" and len(doc["cases"]) == 3
    assert len(doc["cases"][0]["bode"]["f_hz"]) == res.nominal.f_hz.size
    assert len(doc["cases"][1]["critical_gain"]["gain"]) == DELAYS.size
    paths = res.write_csv(tmp_path)
    assert {p.name for p in paths} == {"lag_damper_critical_gain.csv", "lag_damper_bode.csv",
                                       "lag_damper_branches.csv"}
    rows = list(csv.reader((tmp_path / "lag_damper_critical_gain.csv").open()))
    assert len(rows) == 1 + DELAYS.size and len(rows[0]) == 1 + 3
    rows = list(csv.reader((tmp_path / "lag_damper_bode.csv").open()))
    assert rows[0] == ["case", "f_hz", "magnitude_db", "phase_deg"]
    assert len(rows) == 1 + sum(r.f_hz.size for r in res.results)
    nom = [r for r in rows[1:] if r[0] == res.nominal.label]
    mag = np.array([float(r[2]) for r in nom])
    assert np.allclose(mag, 20 * np.log10(np.abs(res.nominal.h_nom)), rtol=1e-7)
    assert "| case |" in res.summary_table()


def test_plot(results):
    fig = results["nu_zeta"].plot()
    ax_map, ax_mag, ax_ph = fig.axes
    assert ax_map.get_yscale() == "log"
    assert "s" in ax_map.get_xlabel() and "G_Y" in ax_map.get_ylabel()
    assert "Hz" in ax_ph.get_xlabel() and "dB" in ax_mag.get_ylabel() and "deg" in ax_ph.get_ylabel()
    nominal = [ln for ln in ax_mag.get_lines() if ln.get_color() == "black"]
    assert nominal and max(ln.get_linewidth() for ln in nominal) > max(
        ln.get_linewidth() for ln in ax_mag.get_lines() if ln.get_color() != "black")
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_unknown_study():
    with pytest.raises(ValueError, match="valid: pilots, inertia"):
        get_study("nope")


def _one_line_error(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def test_cli_unknown_study(capsys):
    err = _one_line_error(capsys, ["study", "nope"])
    assert "cross_coupling" in err and "pilots" in err


def test_cli_unwritable_output(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    err = _one_line_error(capsys, ["study", "lag_damper", "--n", "100", "--out", str(blocker / "sub")])
    assert "not writable" in err


def test_cli_study_writes(capsys, tmp_path):
    assert main(["study", "lag_damper", "--n", str(N_FREQ), "--out", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["label"] for r in out["lag_damper"]] == [c.label for c in get_study("lag_damper").cases]
    for name in ("study_lag_damper.png", "lag_damper.json", "lag_damper_bode.csv"):
        assert (tmp_path / name).stat().st_size > 0


class _Oscillator:
    """A 2-input, 1-output vehicle stand-in: one very lightly damped mode at 12 Hz (damping 1e-5)."""

    def state_space(self):
        w0, z = 2 * np.pi * 12.0, 1e-5
        A = np.array([[0.0, 1.0], [-w0**2, -2 * z * w0]])
        B = np.array([[0.0, 0.0], [1.0, 0.5]])
        C = np.array([[0.0, 1.0]])
        return A, B, C, np.zeros((1, 2))


def test_study_grid_resolves_sharp_resonance():
    from rpcsym.model.loops import loop
    from rpcsym.model.pilot_models import pilot
    from rpcsym.studies.cases import study_grid

    lp = loop(_Oscillator(), pilot(1), g1c=-0.05, g1s=-0.05)
    f, poles = study_grid(lp, 0.1, 20.0, 200)
    assert np.all(np.diff(f) > 0) and f[0] == pytest.approx(0.1) and f[-1] == pytest.approx(20.0)
    h = lp.response(2j * np.pi * f)
    # the mode turns the phase by pi within ~1e-4 Hz: a plain 200-point log grid jumps over it
    assert np.max(np.abs(np.angle(h[1:] / h[:-1]))) < 0.2
    plain = np.geomspace(0.1, 20.0, 200)
    hp = lp.response(2j * np.pi * plain)
    assert np.max(np.abs(np.angle(hp[1:] / hp[:-1]))) > 1.0
