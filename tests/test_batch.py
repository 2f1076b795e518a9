"""Batched runtime (rpcsym.batch) against the single-case runtime, computed independently case by case.

References: Rotorcraft.state_space, Loop.frequency_response (complex Schur back-substitution on the 15-state loop),
StabilityMap.critical_gain / min_gain (own refined grid, Illinois root finder, bounded scalar optimiser) and
rpcsym.modes (QZ eigen-decomposition, linear_sum_assignment naming).
"""
import numpy as np
import pytest

from rpcsym import Rotorcraft, bo105
from rpcsym.analysis.batch import (BatchLoop, BatchMap, batch_modes, batch_state_space, critical_gains, invalid_parameters,
                          parameter_array, pilot_array)
from rpcsym.model.loops import loop
from rpcsym.parameters.registry import NAMES
from rpcsym.model.pilot_models import PILOTS, Pilot
from rpcsym.analysis.stability import stability_map

DELAYS = np.array([0.0, 0.05, 0.1, 0.14, 0.2, 0.25, 0.3, 0.4, 0.5])


def random_cases(n, seed=1):
    rng = np.random.default_rng(seed)
    vals = {"nu_zeta": rng.uniform(0.55, 0.8, n), "lag_structural_damping": rng.uniform(0.005, 0.04, n),
            "lag_damping": rng.uniform(0.0, 0.03, n), "seat_height": rng.uniform(-1.0, 1.0, n),
            "lock_number": rng.uniform(4.5, 6.0, n), "k_pzeta": rng.uniform(-0.3, 0.1, n),
            "cxy": rng.uniform(-0.5, 0.5, n)}
    pilots = np.array([[getattr(PILOTS[1 + i % 3], f) for f in ("mu_p", "t_z", "t_p", "xi", "w_n")]
                       for i in range(n)])
    pilots[:, 4] *= rng.uniform(0.8, 1.2, n)
    return parameter_array(vals), pilots


def single_loop(P, Q, i, residualize=True):
    params = bo105().replace(**dict(zip(NAMES, P[i].tolist())))
    return loop(Rotorcraft(params, residualize), Pilot(*Q[i].tolist()), cxy=float(P[i, NAMES.index("cxy")]))


@pytest.fixture(scope="module")
def cases():
    P, Q = random_cases(12)
    return P, Q, critical_gains(P, Q, DELAYS)


def test_parameter_array_forms():
    p = bo105()
    a = parameter_array(p)
    assert a.shape == (1, len(NAMES)) and a[0, NAMES.index("omega")] == p.omega
    b = parameter_array({"nu_zeta": [0.6, 0.7]})
    assert b.shape == (2, len(NAMES)) and b[1, NAMES.index("nu_zeta")] == 0.7
    assert b[0, NAMES.index("radius")] == p.radius
    c = parameter_array([p, p.replace(nu_zeta=0.65)])
    assert c[1, NAMES.index("nu_zeta")] == 0.65
    with pytest.raises(ValueError, match="did you mean 'nu_zeta'"):
        parameter_array({"nu_zet": [0.6]})
    with pytest.raises(ValueError, match="shape"):
        parameter_array(np.zeros((3, 4)))
    q = pilot_array(2, 3)
    assert q.shape == (3, 5) and q[2, 0] == PILOTS[2].mu_p
    with pytest.raises(ValueError, match="one of 1, 2, 3"):
        pilot_array(4)


def test_invalid_rows_are_reported():
    P = parameter_array({"nu_zeta": [0.7, 1.0, 0.7, 0.7], "lock_number": [5.0, 5.0, -1.0, 5.0],
                         "blade_flap_inertia": [bo105().blade_flap_inertia] * 3 + [1e5]})
    bad, reasons = invalid_parameters(P)
    assert bad.tolist() == [False, True, True, True]
    text = " ".join(reasons)
    assert "nu_zeta" in text and "lock_number" in text and "blade geometry" in text
    with pytest.raises(ValueError, match="invalid case"):
        critical_gains(P, 1, [0.1])
    with pytest.raises(ValueError, match="delay_s"):
        critical_gains(P[:1], 1, [-0.1])


def test_state_space_matches_rotorcraft():
    P, _ = random_cases(5)
    for residualize in (True, False):
        A, B, C, D = batch_state_space(P, residualize)
        for i in range(P.shape[0]):
            params = bo105().replace(**dict(zip(NAMES, P[i].tolist())))
            ref = Rotorcraft(params, residualize).state_space()
            for got, want in zip((A[i], B[i], C[i], D[i]), ref):
                np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_frequency_response_matches_loop():
    P, Q = random_cases(8, seed=3)
    w = 2 * np.pi * np.geomspace(0.1, 20.0, 300)
    for residualize in (True, False):
        H = BatchLoop(P, Q, model="residualized" if residualize else "rigid").frequency_response(w, delay=0.1)
        for i in range(P.shape[0]):
            ref = single_loop(P, Q, i, residualize).frequency_response(w, delay=0.1)
            assert np.max(np.abs(H[i] - ref) / np.abs(ref)) < 1e-9


def test_critical_gain_matches_single_case(cases):
    P, Q, res = cases
    assert res.gain.shape == (P.shape[0], DELAYS.size)
    for i in range(P.shape[0]):
        smap = stability_map(single_loop(P, Q, i))
        ref = smap.critical_gain(DELAYS)
        fin = np.isfinite(ref.gain)
        assert np.array_equal(fin, np.isfinite(res.gain[i]))
        np.testing.assert_allclose(res.gain[i][fin], ref.gain[fin], rtol=1e-6)
        np.testing.assert_allclose(res.freq_hz[i][fin], ref.freq_hz[fin], rtol=1e-6)
        np.testing.assert_array_equal(res.branch[i][fin], ref.branch[fin])
        low = smap.min_gain()
        assert res.min_gain[i] == pytest.approx(low.gain, rel=1e-9)
        assert res.min_freq_hz[i] == pytest.approx(low.freq_hz, rel=1e-5)
        assert res.min_delay_s[i] == pytest.approx(low.delay_s, rel=1e-5)
        assert res.open_loop_unstable[i] == bool(single_loop(P, Q, i).unstable_poles().size)


def test_boundary_points_satisfy_the_loop_equation(cases):
    """G exp(-j w tau) H_nom(jw) = -1 at every critical point (H from the single-case loop)."""
    P, Q, res = cases
    for i in range(P.shape[0]):
        L = single_loop(P, Q, i)
        w = 2 * np.pi * res.freq_hz[i]
        r = res.gain[i] * np.exp(-1j * w * DELAYS) * L.response(1j * w) + 1
        assert np.abs(r).max() < 1e-8


def test_dense_delays_coarse_grid():
    """Many delays (turning points of the branches included) on a coarse grid of 150 points: the crossings are
    solved on the continuous branch function, so the result agrees with the refined single-case map."""
    P, Q = random_cases(3, seed=7)
    delays = np.linspace(0.0, 0.6, 241)
    res = critical_gains(P, Q, delays, n=150)
    fine = critical_gains(P, Q, delays, n=2000)
    for i in range(P.shape[0]):
        ref = stability_map(single_loop(P, Q, i)).critical_gain(delays)
        np.testing.assert_allclose(res.gain[i], ref.gain, rtol=1e-6)
        np.testing.assert_allclose(fine.gain[i], ref.gain, rtol=1e-6)


def test_frequency_range_is_respected():
    P, Q = random_cases(2, seed=5)
    res = critical_gains(P, Q, DELAYS, f_min_hz=1.0, f_max_hz=4.0)
    for i in range(2):
        ref = stability_map(single_loop(P, Q, i), f_min_hz=1.0, f_max_hz=4.0).critical_gain(DELAYS)
        fin = np.isfinite(ref.gain)
        np.testing.assert_array_equal(np.isfinite(res.gain[i]), fin)
        np.testing.assert_allclose(res.gain[i][fin], ref.gain[fin], rtol=1e-6)
        assert np.all((res.freq_hz[i][fin] >= 1.0) & (res.freq_hz[i][fin] <= 4.0))


def test_chunks_and_workers_do_not_change_the_result(cases):
    P, Q, res = cases
    other = critical_gains(P, Q, DELAYS, chunk_size=5, workers=2)
    for k in res.FIELDS:
        a, b = getattr(other, k), getattr(res, k)
        if a.dtype.kind in "fc":
            # batched LAPACK calls may round differently with the batch layout (a few ulp)
            np.testing.assert_array_equal(np.isfinite(a), np.isfinite(b))
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)
        else:
            np.testing.assert_array_equal(a, b)


def test_modes_match_rpcsym_modes():
    P, _ = random_cases(6, seed=11)
    for residualize in (True, False):
        bm = batch_modes(P, residualize)
        for i in range(P.shape[0]):
            params = bo105().replace(**dict(zip(NAMES, P[i].tolist())))
            ms = Rotorcraft(params, residualize).modes()
            ref = np.sort_complex(Rotorcraft(params, residualize).eigenvalues())
            got = np.sort_complex(bm.eigenvalues[i])
            assert np.max(np.abs(got - ref)) < 1e-8 * np.abs(ref).max()
            for name in ("lag_regressive", "flap_regressive", "lag_progressive", "flap_progressive",
                         "roll_subsidence", "pitch_subsidence"):
                m = ms.get(name)
                if m is None:
                    assert np.isnan(bm.named[name][i])
                    continue
                assert abs(bm.named[name][i] - m.eigenvalue) < 1e-8 * abs(m.eigenvalue)
            for name in ("lag_regressive", "flap_regressive", "lag_progressive", "flap_progressive",
                         "roll_subsidence", "pitch_subsidence"):
                m = ms.get_label(name)
                if m is None:
                    assert np.isnan(bm.labelled[name][i])
                    continue
                assert abs(bm.labelled[name][i] - m.eigenvalue) < 1e-8 * abs(m.eigenvalue)
            lr = ms.get_label("lag_regressive")
            assert bm.freq_hz("lag_regressive", label=True)[i] == pytest.approx(lr.freq_hz, rel=1e-9)
            assert bm.damping("lag_regressive", label=True)[i] == pytest.approx(lr.damping, rel=1e-7)
            osc = [m for m in ms if m.kind == "oscillatory"]
            least = min(osc, key=lambda m: m.damping)
            assert abs(bm.least_damped[i] - least.eigenvalue) < 1e-8 * abs(least.eigenvalue)
    with pytest.raises(ValueError, match="mode name"):
        bm.freq_hz("lag_wobble")


def test_nominal_lag_regressive_frequency():
    """The nominal lag regressive mode (docs/model.md sec. 14: the PAO at about 2.2-2.3 Hz) through the batch."""
    bm = batch_modes(bo105())
    ref = Rotorcraft().modes().by_name("lag_regressive")
    assert bm.freq_hz("lag_regressive")[0] == pytest.approx(ref.freq_hz, rel=1e-10)


def test_batch_map_grid_resolves_poles():
    P, Q = random_cases(4, seed=2)
    smap = BatchMap(BatchLoop(P, Q), n=100)
    assert not smap.unresolved.any()
    step = np.abs(np.diff(smap.phase, axis=1))
    assert step.max() < 0.5 * np.pi


def test_fallback_path_matches(monkeypatch):
    """Cases the fast path does not vouch for are recomputed one by one: force it for every case."""
    import rpcsym.core.modal as modal

    P, Q = random_cases(3, seed=13)
    fast = critical_gains(P, Q, DELAYS)
    monkeypatch.setattr(modal, "MAX_VINV", 0.0)
    slow = critical_gains(P, Q, DELAYS)
    assert slow.fallback.all() and not fast.fallback.any()
    np.testing.assert_allclose(slow.gain, fast.gain, rtol=1e-6)
    np.testing.assert_allclose(slow.min_gain, fast.min_gain, rtol=1e-9)


def test_no_loop_has_no_boundary():
    """Both gearings zero: H_nom = 0, the loop never closes (G_crit = inf at every delay)."""
    res = critical_gains({"g1c": [0.0, -0.05], "cxy": [0.0, 0.0]}, 1, [0.1, 0.3])
    assert np.all(np.isinf(res.gain[0])) and np.isinf(res.min_gain[0])
    assert np.all(np.isfinite(res.gain[1]))


def test_open_loop_unstable_flag():
    """Air-resonance-unstable vehicles (no lag damping, strong pitch-flap and pitch-lag couplings) are flagged,
    as by Loop.unstable_poles (Schur form of the 15-state loop)."""
    P = parameter_array({"lag_structural_damping": [0.0, 0.0, 0.015], "k_pzeta": [0.274, 0.0, 0.0],
                         "k_pbeta": [0.905, 0.0, 0.0], "nu_zeta": [0.4267, 0.7, 0.7],
                         "lock_number": [7.16, 5.0, 5.0]})
    L = BatchLoop(P, 1)
    ref = [bool(single_loop(P, pilot_array(1, 3), i).unstable_poles().size) for i in range(3)]
    assert L.open_loop_unstable.tolist() == ref and ref[0] and not ref[2]
