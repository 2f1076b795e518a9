"""Tests of rpcsym.modes: naming from modal content, whirl rule, root structures, MAC tracking.

The constructed systems use the multiblade (Coleman) form of an isolated rotating oscillator. For one
blade ``beta_k'' + c beta_k' + nu^2 beta_k = 0`` (``' = d/dpsi``) with
``beta_k = b_c cos psi_k + b_s sin psi_k``::

    beta_k'  = (b_c' + b_s) cos + (b_s' - b_c) sin
    beta_k'' = (b_c'' + 2 b_s' - b_c) cos + (b_s'' - 2 b_c' - b_s) sin

so the fixed-frame pair obeys ``M = I``, ``C = [[c, 2], [-2, c]]``, ``K = [[nu^2 - 1, c], [-c, nu^2 - 1]]``.
Its roots are the rotating roots shifted by +/- 1/rev: ``-c/2 + i (1 + w_d)`` (progressive) and
``-c/2 + i |1 - w_d|`` (regressive), ``w_d = sqrt(nu^2 - c^2/4)``; the test of those closed forms also
checks the signs of the matrices above.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rpcsym import Rotorcraft, bo105
from rpcsym.model.modes import (DOFS, MODE_NAMES, _zero_basis, mac, modes_from_matrices, modes_from_state_matrix,
                          track_modes)
from rpcsym.parameters.registry import MATRIX_PARAMETERS
from rpcsym.model.rotorcraft import STATES, generated_module
from systems import multiset_close

OMEGA = 44.4


def cyclic_pair(nu: float, c: float) -> tuple[np.ndarray, np.ndarray]:
    """C and K of the multiblade form of a rotating oscillator (module docstring)."""
    return np.array([[c, 2.0], [-2.0, c]]), np.array([[nu**2 - 1, c], [-c, nu**2 - 1]])


def decoupled(nu_b=1.117, c_b=0.3, nu_z=0.67, c_z=0.02, m_roll=6.0, c_roll=1.5, m_pitch=20.0, c_pitch=1.0):
    """Flap pair, lag pair, free roll and pitch with viscous damping (no stiffness), uncoupled."""
    M = np.eye(6)
    C = np.zeros((6, 6))
    K = np.zeros((6, 6))
    C[:2, :2], K[:2, :2] = cyclic_pair(nu_b, c_b)
    C[2:4, 2:4], K[2:4, 2:4] = cyclic_pair(nu_z, c_z)
    M[4, 4], C[4, 4] = m_roll, c_roll
    M[5, 5], C[5, 5] = m_pitch, c_pitch
    return M, C, K


def expected_decoupled(nu_b=1.117, c_b=0.3, nu_z=0.67, c_z=0.02, m_roll=6.0, c_roll=1.5, m_pitch=20.0,
                       c_pitch=1.0, omega=OMEGA) -> dict[str, complex]:
    """Closed-form eigenvalues (rad/s) of :func:`decoupled`, by name."""
    out = {}
    for grp, nu, c in (("flap", nu_b, c_b), ("lag", nu_z, c_z)):
        wd = math.sqrt(nu**2 - c**2 / 4)
        out[f"{grp}_progressive"] = omega * complex(-c / 2, 1 + wd)
        out[f"{grp}_regressive"] = omega * complex(-c / 2, abs(1 - wd))
    out["roll_subsidence"] = complex(-omega * c_roll / m_roll, 0)
    out["pitch_subsidence"] = complex(-omega * c_pitch / m_pitch, 0)
    out["roll_attitude"] = 0j
    out["pitch_attitude"] = 0j
    return out


def is_placeholder(residualize: bool) -> bool:
    mod = generated_module(residualize)
    return getattr(mod.matrices, "__module__", "").endswith("_placeholder")


CASES = [
    # (nu_beta, c_beta, nu_zeta, c_zeta, roll: m, c, pitch: m, c)
    dict(),                                                   # BO105-like: flap nu > 1, soft in-plane lag
    dict(nu_b=0.8, nu_z=1.4),                                 # flap nu < 1, stiff in-plane lag
    dict(nu_b=1.05, c_b=0.05, nu_z=0.3, c_z=0.1),             # lag frequencies between the flap ones
    dict(nu_b=1.6, c_b=0.5, nu_z=0.9, c_z=0.03),              # flap regressive above lag regressive
    dict(nu_b=0.5, c_b=0.2, nu_z=1.2, c_z=0.05, m_roll=20.0, c_roll=1.0, m_pitch=6.0, c_pitch=2.0),
]


# ------------------------------------------------------------------------------------------------
# constructed systems with known modes


@pytest.mark.parametrize("case", CASES)
def test_decoupled_names_and_closed_form(case):
    ms = modes_from_matrices(*decoupled(**case), OMEGA)
    expected = expected_decoupled(**case)
    assert ms.names == MODE_NAMES
    for name, lam in expected.items():
        got = ms.by_name(name).eigenvalue
        assert abs(got - lam) <= 1e-8 * OMEGA, (name, got, lam)
    # participation: each rotor mode lives entirely in its own pair, body modes in their axis
    for name in MODE_NAMES:
        group = name.split("_")[0]
        assert ms.by_name(name).share(group) == pytest.approx(1.0, abs=1e-10), name


@pytest.mark.parametrize("case", CASES)
def test_whirl_direction_by_time_history(case):
    """Independent check of the whirl rule: follow the tip-path-plane tilt angle of each named rotor
    mode in time; its rate minus Omega (the rotating-frame frequency) is > 0 for progressive modes."""
    ms = modes_from_matrices(*decoupled(**case), OMEGA)
    for grp, (ic, is_) in (("flap", (0, 1)), ("lag", (2, 3))):
        for kind in ("regressive", "progressive"):
            m = ms.by_name(f"{grp}_{kind}")
            t = np.linspace(0.0, 0.02, 201)
            z = np.exp(1j * m.imag * t)  # decay removed: the angle does not depend on it
            bc, bs = (m.q[ic] * z).real, (m.q[is_] * z).real
            phi = np.unwrap(np.arctan2(bs, bc))
            rate = np.polyfit(t, phi, 1)[0]
            assert abs(abs(rate) - m.imag) < 1e-6 * m.imag       # a pure whirl at the modal frequency
            rotating = rate - OMEGA
            assert (rotating > 0) == (kind == "progressive"), (grp, kind, rate)
            # the rotating-frame frequency is the blade's own (damped) frequency
            nu = case.get("nu_b" if grp == "flap" else "nu_z", 1.117 if grp == "flap" else 0.67)
            c = case.get("c_b" if grp == "flap" else "c_z", 0.3 if grp == "flap" else 0.02)
            assert abs(rotating) == pytest.approx(OMEGA * math.sqrt(nu**2 - c**2 / 4), rel=1e-8)


@pytest.mark.parametrize("nu", [0.5, 0.8, 1.2, 1.6])
def test_isolated_pair_undamped_frequencies(nu):
    """The brief's form (undamped): regressive |1 - nu|, progressive 1 + nu per rev, for nu < 1 and > 1."""
    M, C, K = decoupled(nu_b=nu, c_b=0.0, nu_z=0.67 if nu > 1 else 1.3, c_z=0.0)
    ms = modes_from_matrices(M, C, K, OMEGA)
    assert ms.by_name("flap_regressive").imag == pytest.approx(abs(1 - nu) * OMEGA, rel=1e-9)
    assert ms.by_name("flap_progressive").imag == pytest.approx((1 + nu) * OMEGA, rel=1e-9)
    assert ms.by_name("flap_regressive").damping == pytest.approx(0.0, abs=1e-9)
    # regressive whirls with the rotor for nu < 1, against it for nu > 1
    w = ms.by_name("flap_regressive").whirl["flap"]
    assert w == pytest.approx(1.0 if nu < 1 else 0.0, abs=1e-9)
    assert ms.by_name("flap_progressive").whirl["flap"] == pytest.approx(1.0, abs=1e-9)


def random_coupling(rng, eps):
    X = rng.standard_normal((6, 6))
    return eps * (X + X.T) / 2


@pytest.mark.parametrize("case", CASES)
def test_weak_coupling_keeps_names(case):
    """Small symmetric couplings between the blocks move the roots a little and keep every name."""
    rng = np.random.default_rng(7)
    M, C, K = decoupled(**case)
    eps = 2e-3
    ms = modes_from_matrices(M + random_coupling(rng, eps) * (1 - np.eye(6)), C + random_coupling(rng, eps),
                             K + random_coupling(rng, eps) * (1 - np.eye(6)) * np.r_[1, 1, 1, 1, 0, 0], OMEGA)
    assert ms.names == MODE_NAMES
    for name, lam in expected_decoupled(**case).items():
        assert abs(ms.by_name(name).eigenvalue - lam) < 0.01 * (OMEGA + abs(lam)), name
        assert ms.by_name(name).share(name.split("_")[0]) > 0.9, name


def test_every_eigenvalue_listed_once():
    rng = np.random.default_rng(3)
    M, C, K = decoupled()
    C = C + random_coupling(rng, 0.05)
    K = K + random_coupling(rng, 0.05) * np.r_[1, 1, 1, 1, 0, 0]  # no attitude stiffness: zero roots stay
    ms = modes_from_matrices(M, C, K, OMEGA)
    n = 6
    # the state matrix in seconds, written independently: d/dt = Omega d/dpsi
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-OMEGA**2 * np.linalg.inv(M) @ K, -OMEGA * np.linalg.inv(M) @ C]])
    assert len(ms.eigenvalues) == 12
    assert multiset_close(ms.eigenvalues, np.linalg.eigvals(A), 1e-8 * OMEGA)
    for m in ms:
        assert m.imag >= 0
        x = m.eigenvector
        assert np.linalg.norm(A @ x - m.eigenvalue * x) <= 1e-8 * OMEGA * np.linalg.norm(x), m.name
        assert sum(m.participation.values()) == pytest.approx(1.0, abs=1e-12)
        assert list(m.participation) == list(STATES) == list(DOFS)


def test_frequency_and_damping_definitions():
    ms = modes_from_matrices(*decoupled(), OMEGA)
    for m in ms:
        lam = m.eigenvalue
        if m.kind == "oscillatory":
            assert m.freq_hz == pytest.approx(abs(lam.imag) / (2 * math.pi), rel=1e-12)
            assert m.damping == pytest.approx(-lam.real / abs(lam), rel=1e-12)
        elif m.kind == "real":
            assert m.freq_hz == 0.0 and m.damping == (1.0 if lam.real < 0 else -1.0)
        else:
            assert m.freq_hz == 0.0 and m.damping == 0.0 and abs(lam) <= 1e-5 * OMEGA
    assert ms.by_name("roll_subsidence").kind == "real"
    assert ms.by_name("roll_attitude").kind == "zero"


def test_zero_root_basis_is_rotated_to_single_dofs():
    """Whatever basis LAPACK returns for a double zero root, the attitude vectors are pure roll/pitch."""
    rng = np.random.default_rng(1)
    e = np.zeros((12, 2))
    e[4, 0] = e[5, 1] = 1.0
    R = rng.standard_normal((2, 2)) + 1j * rng.standard_normal((2, 2))
    basis = _zero_basis(e @ R, 6)
    got = sorted(int(np.argmax(np.abs(v))) for v in basis)
    assert got == [4, 5]
    for v in basis:
        assert np.sort(np.abs(v))[-2] < 1e-12


def test_undamped_airframe_defective_zero_roots():
    """No body damping: double zero roots with a single eigenvector each (Jordan blocks). Named
    honestly, no crash: attitudes plus `<axis>_zero`."""
    M, C, K = decoupled(c_roll=0.0, c_pitch=0.0)
    ms = modes_from_matrices(M, C, K, OMEGA)
    assert len(ms.eigenvalues) == 12
    assert len(set(ms.names)) == len(ms)
    assert {"roll_attitude", "pitch_attitude", "roll_zero", "pitch_zero"} <= set(ms.names)
    assert ms.by_name("roll_attitude").share("roll") == pytest.approx(1.0)
    assert ms.by_name("pitch_attitude").share("pitch") == pytest.approx(1.0)
    assert "roll_subsidence" not in ms and "pitch_subsidence" not in ms


def test_oscillatory_body_mode_is_named_honestly():
    """A gyroscopic roll-pitch coupling turns the two subsidences into one oscillatory body pair."""
    M, C, K = decoupled()
    C[4, 5], C[5, 4] = 30.0, -30.0
    ms = modes_from_matrices(M, C, K, OMEGA)
    assert len(ms.eigenvalues) == 12
    assert "body_oscillatory" in ms
    assert ms.by_name("body_oscillatory").share("body") > 0.99
    assert "roll_subsidence" not in ms and "pitch_subsidence" not in ms
    for name in ("flap_regressive", "flap_progressive", "lag_regressive", "lag_progressive"):
        assert ms.by_name(name).share(name.split("_")[0]) > 0.99


def test_real_rotor_roots_do_not_take_body_names():
    """A non-rotating, over-damped 'flap' block gives four real flap roots: the subsidence names go to
    the body roots, the flap roots are `flap_real`, `flap_real_2`, ..."""
    M, C, K = decoupled()
    C[:2, :2] = np.diag([10.0, 12.0])
    K[:2, :2] = np.diag([1.0, 1.5])
    ms = modes_from_matrices(M, C, K, OMEGA)
    assert len(ms.eigenvalues) == 12
    assert ms.by_name("roll_subsidence").share("roll") > 0.99
    assert ms.by_name("pitch_subsidence").share("pitch") > 0.99
    flap_real = [n for n in ms.names if n.startswith("flap_real")]
    assert sorted(flap_real) == ["flap_real", "flap_real_2", "flap_real_3", "flap_real_4"]
    assert "flap_regressive" not in ms and "flap_progressive" not in ms


def test_modeset_api():
    ms = modes_from_matrices(*decoupled(), OMEGA)
    assert list(ms) == [ms[i] for i in range(len(ms))]
    assert ms["lag_regressive"] is ms.by_name("lag_regressive")
    with pytest.raises(KeyError, match="lag_regressive"):
        ms.by_name("lag_regresive")
    d = ms.to_dict()
    assert [m["name"] for m in d["modes"]] == list(ms.names)
    assert all(set(m) == {"name", "label", "kind", "real", "imag", "freq_hz", "damping_ratio", "damping_percent",
                          "content", "participation"} for m in d["modes"])
    assert [m["label"] for m in d["modes"]] == [m.label or None for m in ms]
    assert all(m["damping_ratio"] == mode.damping and m["participation"] == mode.participation
               for m, mode in zip(d["modes"], ms))
    table = ms.table()
    assert all(n in table for n in ms.names)
    r = ms.renamed({"lag_regressive": "x"})
    assert "x" in r and "lag_regressive" not in r
    with pytest.raises(ValueError, match="unique"):
        ms.renamed({"lag_regressive": "flap_progressive"})


def test_modeset_pickles():
    """Mode sets travel to worker processes (studies run in parallel)."""
    import pickle

    ms = modes_from_matrices(*decoupled(), OMEGA)
    back = pickle.loads(pickle.dumps(ms))
    assert back.names == ms.names
    assert np.array_equal(back.eigenvalues, ms.eigenvalues)
    assert np.array_equal(back["lag_regressive"].eigenvector, ms["lag_regressive"].eigenvector)


def test_bad_input():
    with pytest.raises(ValueError, match="6x6"):
        modes_from_matrices(np.eye(4), np.eye(4), np.eye(4), OMEGA)
    with pytest.raises(ValueError, match="omega"):
        modes_from_matrices(*decoupled(), 0.0)
    M, C, K = decoupled()
    C[0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        modes_from_matrices(M, C, K, OMEGA)
    with pytest.raises(ValueError, match="weights"):
        modes_from_state_matrix(np.zeros((12, 12)), OMEGA, np.ones(5))


# ------------------------------------------------------------------------------------------------
# a coupled spectrum built from prescribed modes: Table 3 eigenvalues, strongly mixed shapes


def cyc(fwd: complex, bwd: complex) -> np.ndarray:
    """(x_c, x_s) with forward-whirl amplitude |x_c + i x_s| = |fwd| and backward |x_c - i x_s| = |bwd|."""
    return fwd * np.array([1, -1j]) / 2 + bwd * np.array([1, 1j]) / 2


TABLE3 = {
    "pitch_subsidence": -3.2759, "roll_subsidence": -11.2243, "flap_regressive": -8.5157 + 8.2144j,
    "lag_regressive": -0.3068 + 13.9703j, "lag_progressive": -0.9277 + 77.5087j,
    "flap_progressive": -14.5416 + 88.2133j,
}


def prescribed_shapes(rng=None, mix=1.0):
    """q-vectors of the designed modes; the off-group content is scaled by ``mix`` (random if rng)."""
    r = (lambda: mix * rng.uniform(0.2, 1.0) * np.exp(2j * np.pi * rng.uniform())) if rng else (lambda: mix)
    shapes = {
        # flap regressive: backward flap whirl (nu_beta > 1) with a large body content
        "flap_regressive": np.r_[cyc(0.15 * r(), 1.0), cyc(0.2 * r(), 0.1 * r()), 0.45 * r(), 0.3j * r()],
        # lag regressive: forward lag whirl (soft in-plane) with flap and body content
        "lag_regressive": np.r_[cyc(0.3 * r(), 0.1 * r()), cyc(1.0, 0.25 * r()), 0.3 * r(), 0.15 * r()],
        "lag_progressive": np.r_[cyc(0.3 * r(), 0.05 * r()), cyc(1.0, 0.2 * r()), 0.05 * r(), 0.05 * r()],
        "flap_progressive": np.r_[cyc(1.0, 0.2 * r()), cyc(0.3 * r(), 0.05 * r()), 0.1 * r(), 0.1 * r()],
        "roll_subsidence": np.r_[0.4 * mix, 0.3 * mix, 0.05 * mix, -0.05 * mix, 1.0, 0.3 * mix],
        "pitch_subsidence": np.r_[-0.3 * mix, 0.4 * mix, 0.05 * mix, 0.05 * mix, 0.3 * mix, 1.0],
        "roll_attitude": np.r_[0, 0, 0, 0, 1.0, 0],
        "pitch_attitude": np.r_[0, 0, 0, 0, 0, 1.0],
    }
    return shapes


def state_matrix_from_modes(shapes: dict, eigenvalues: dict) -> np.ndarray:
    """A = X L X^-1 with X = [Q; Q L]: a real second-order state matrix with exactly these modes."""
    cols, lams = [], []
    for name, q in shapes.items():
        lam = complex(eigenvalues.get(name, 0.0))
        q = np.asarray(q, dtype=complex)
        cols.append(q), lams.append(lam)
        if lam.imag != 0:
            cols.append(q.conj()), lams.append(lam.conjugate())
    Q = np.array(cols).T
    L = np.diag(lams)
    X = np.vstack([Q, Q @ L])
    A = X @ L @ np.linalg.inv(X)
    assert np.abs(A.imag).max() < 1e-9 * np.abs(A).max()
    assert np.allclose(A[:6, :6], 0, atol=1e-9) and np.allclose(A[:6, 6:], np.eye(6), atol=1e-9)
    return A.real


def test_table3_spectrum_with_mixed_shapes_is_named_by_content():
    shapes = prescribed_shapes()
    A = state_matrix_from_modes(shapes, TABLE3)
    ms = modes_from_state_matrix(A, OMEGA, np.ones(6))
    assert ms.names == MODE_NAMES
    for name, q in shapes.items():
        m = ms.by_name(name)
        assert abs(m.eigenvalue - complex(TABLE3.get(name, 0.0))) < 1e-8 * OMEGA, name
        assert mac(m.q, q) == pytest.approx(1.0, abs=1e-8), name
    # the flap regressive mode here has more body than flap energy: still named flap_regressive
    fr = ms.by_name("flap_regressive")
    assert fr.share("body") > 0.15 and fr.share("flap") > fr.share("lag")


@pytest.mark.parametrize("seed", range(20))
def test_random_mixing_keeps_names(seed):
    """Random phases and off-group amplitudes (up to 30-100 % of the main component)."""
    rng = np.random.default_rng(seed)
    shapes = prescribed_shapes(rng)
    ms = modes_from_state_matrix(state_matrix_from_modes(shapes, TABLE3), OMEGA, np.ones(6))
    assert ms.names == MODE_NAMES
    for name, q in shapes.items():
        assert mac(ms.by_name(name).q, q) == pytest.approx(1.0, abs=1e-6), name


# ------------------------------------------------------------------------------------------------
# the vehicle (meaningful on the real generated model; the placeholder has no subsidences)


def rotor_flap_fraction(m) -> float:
    return m.share("flap") / (m.share("flap") + m.share("lag"))


def body_roll_fraction(m) -> float:
    return m.share("roll") / m.share("body")


@pytest.mark.parametrize("residualize", [True, False])
def test_vehicle_modes_unique_complete_consistent(residualize):
    v = Rotorcraft(residualize=residualize)
    ms = v.modes()
    assert len(set(ms.names)) == len(ms)
    assert multiset_close(ms.eigenvalues, v.eigenvalues(), 1e-8 * OMEGA)
    # same names from the raw matrices (the generic path)
    assert modes_from_matrices(v.M, v.C, v.K, v.params.omega).names == ms.names
    omega = v.params.omega
    for m in ms:
        if m.name in ("flap_progressive", "lag_progressive"):
            assert m.imag > omega and m.whirl[m.name.split("_")[0]] > 0.5, m.name
    # the paper's labels are consistent with the participation relative to the partner mode (strong coupling
    # allowed); the names say the largest content (test_names_say_the_largest_content)
    for a, b in (("flap_regressive", "lag_regressive"), ("flap_progressive", "lag_progressive")):
        if ms.get_label(a) and ms.get_label(b):
            assert rotor_flap_fraction(ms.by_label(a)) > rotor_flap_fraction(ms.by_label(b)), (a, b)
    for a, b in (("roll_subsidence", "pitch_subsidence"), ("roll_attitude", "pitch_attitude")):
        if ms.get_label(a) and ms.get_label(b):
            assert body_roll_fraction(ms.by_label(a)) > body_roll_fraction(ms.by_label(b)), (a, b)
    assert ms.by_name("roll_attitude").share("roll") > 0.99
    assert ms.by_name("pitch_attitude").share("pitch") > 0.99
    if is_placeholder(residualize):
        pytest.skip("placeholder generated model: no subsidence roots (undamped airframe)")
    # the reference root structure (docs/model.md sec. 10, Tables 2 and 3: two real subsidences, four rotor pairs)
    assert ms.labels == MODE_NAMES, "root structure differs from Tables 2/3 (docs/model.md sec. 10):\n" + ms.table()


@pytest.mark.parametrize("residualize", [True, False])
def test_vehicle_names_agree_with_reference_by_proximity(residualize):
    """The content-based name of each mode is also the model mode nearest the published eigenvalue
    (Tables 2 and 3), among modes of the same kind."""
    if is_placeholder(residualize):
        pytest.skip("placeholder generated model")
    from rpcsym.parameters.reference import table

    ms = Rotorcraft(residualize=residualize).modes()
    for name, ref in table(residualize).items():
        if ms.get_label(name) is None:
            continue  # a different root structure: test_vehicle_modes_unique_complete_consistent fails
        lam_ref = complex(ref.real, ref.imag)
        kind = ms.by_label(name).kind
        same = [m for m in ms if m.kind == kind]
        nearest = min(same, key=lambda m: abs(m.eigenvalue - lam_ref))
        assert nearest.label == name, (name, nearest.label, nearest.eigenvalue, lam_ref)


# ------------------------------------------------------------------------------------------------
# tracking


def test_mac():
    a = np.array([1.0, -1j, 0, 0, 0, 0])
    assert mac(a, 3j * a) == pytest.approx(1.0)
    assert mac(a, np.conj(a)) == pytest.approx(0.0)  # forward vs backward whirl
    assert mac(a, np.zeros(6)) == 0.0


@pytest.mark.parametrize("n", [21, 6])
def test_tracking_through_a_frequency_crossing_keeps_arbitrary_labels(n):
    """nu_zeta 1.05 -> 1.25 while nu_beta 1.25 -> 1.05: the lag and flap progressive roots cross
    (stiff in-plane, equal damping: on one horizontal line). Near the crossing each root is nearer the
    other's previous position than its own, so eigenvalue proximity alone would make them bounce;
    the MAC follows the shapes. Labels given to the first step follow the closed-form roots,
    whatever they are; the later steps carry scrambled labels so that their own naming cannot help."""
    t = np.linspace(0.0, 1.0, n)
    cases = [dict(nu_z=1.05 + 0.2 * x, nu_b=1.25 - 0.2 * x, c_z=0.02, c_b=0.02) for x in t]
    sets = [modes_from_matrices(*decoupled(**c), OMEGA) for c in cases]
    fp = [s.by_name("flap_progressive").imag for s in sets]
    lp = [s.by_name("lag_progressive").imag for s in sets]
    assert (lp[0] - fp[0]) * (lp[-1] - fp[-1]) < 0  # the crossing happens
    labels = {nm: f"mode{k}" for k, nm in enumerate(reversed(MODE_NAMES))}
    rng = np.random.default_rng(0)
    scrambled = [s.renamed(dict(zip(MODE_NAMES, rng.permutation([f"x{k}" for k in range(8)])))) for s in sets[1:]]
    tracks = track_modes([sets[0].renamed(labels)] + scrambled)
    for name, label in labels.items():
        expected = np.array([expected_decoupled(**c)[name] for c in cases])
        assert np.allclose(tracks[label], expected, atol=1e-8 * OMEGA), name
    for s in tracks.modesets:
        assert set(s.names) == set(labels.values())


def test_tracking_through_zero_regressive_frequency():
    """A heavily damped flap pair: the rotating damped frequency w_d = sqrt(nu^2 - c^2/4) passes
    through 1/rev as nu_beta grows, so the regressive root passes through zero frequency and its
    Im > 0 member changes whirl direction (with the rotor before, against after). The track is
    the same mode throughout (closed form -c/2 + i |1 - w_d| per rev), and so is the name."""
    c = 0.6
    nus = np.linspace(1.0, 1.15, 16)
    sets = [modes_from_matrices(*decoupled(nu_b=nu, c_b=c), OMEGA) for nu in nus]
    whirl = [s.by_name("flap_regressive").whirl["flap"] for s in sets]
    assert whirl[0] > 0.99 and whirl[-1] < 0.01  # the flip happens
    tracks = track_modes([sets[0].renamed({"flap_regressive": "A"})] + sets[1:])
    expected = [expected_decoupled(nu_b=nu, c_b=c)["flap_regressive"] for nu in nus]
    assert np.allclose(tracks["A"], expected, atol=1e-8 * OMEGA)
    assert all(s.names == MODE_NAMES for s in sets)


def test_tracking_accepts_vehicles_and_reports_lost_modes():
    v = Rotorcraft()
    tracks = track_modes([v, v.replace(nu_zeta=0.68)])
    assert set(tracks) == set(v.modes().names)
    assert all(len(a) == 2 and np.all(np.isfinite(a)) for a in tracks.values())
    assert np.all(tracks.freq_hz("lag_regressive") > 0)
    # a root-structure change in a fine sweep: a gyroscopic roll-pitch coupling makes the two
    # subsidences coalesce into one oscillatory body pair: both real tracks end, a new one starts
    M, C, K = decoupled()
    sets = []
    for g in np.linspace(0.0, 30.0, 61):
        C2 = C.copy()
        C2[4, 5], C2[5, 4] = g, -g
        sets.append(modes_from_matrices(M, C2, K, OMEGA))
    assert "body_oscillatory" in sets[-1] and "roll_subsidence" not in sets[-1]
    tr = track_modes(sets)
    assert set(tr) == set(MODE_NAMES) | {"body_oscillatory"}
    born = int(np.argmax(np.isfinite(tr["body_oscillatory"])))
    assert 0 < born and np.all(np.isfinite(tr["body_oscillatory"][born:]))
    for n in ("roll_subsidence", "pitch_subsidence"):
        assert np.all(np.isfinite(tr[n][:born])) and np.all(np.isnan(tr[n][born:]))
    for n in set(MODE_NAMES) - {"roll_subsidence", "pitch_subsidence"}:
        assert np.all(np.isfinite(tr[n])), n
    # the subsidences just before the merge are real and close together (coalescence)
    a, b = tr["roll_subsidence"][born - 1], tr["pitch_subsidence"][born - 1]
    assert abs(a - b) < 0.5 * abs(a)
    with pytest.raises(ValueError):
        track_modes([])


def _sweep_values(name: str, nominal: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Two sweeps outward from the nominal value: up to +10 % and down to -10 % (absolute ranges for
    the parameters with nominal 0)."""
    absolute = {"lag_damping": (0.0, 0.027), "k_pbeta": (-0.1, 0.1), "k_pzeta": (-0.1, 0.1),
                "flexure_coupling": (0.6, 1.0)}  # R = 1 nominal, its plausible range [0.6, 1]
    if name in absolute or nominal == 0.0:
        lo, hi = absolute.get(name, (-0.01, 0.01))
        return np.linspace(nominal, hi, n), np.linspace(nominal, lo, n)
    return nominal * np.linspace(1.0, 1.1, n), nominal * np.linspace(1.0, 0.9, n)


SWEPT = [p for p in MATRIX_PARAMETERS if p != "n_blades"]  # integer: no +/-10 % sweep
SWEPT += ["flexure_coupling", "flexure_flap_frequency", "flexure_lag_frequency", "flexure_pitch_offset"]
ROTOR_NAMES = ("flap_regressive", "lag_regressive", "lag_progressive", "flap_progressive")


def _structure(ms) -> tuple[int, int, int]:
    return tuple(sum(m.kind == k for m in ms) for k in ("oscillatory", "real", "zero"))


def _body_names_unambiguous(ms) -> bool:
    """Both subsidences present and clearly told apart by their airframe motion: the odds
    ``r / (1 - r)`` of the roll fraction ``r`` are at least 4 times larger for the roll subsidence
    (both may be pitch-dominated in energy: Iyy is 3.5 Ixx)."""
    if "roll_subsidence" not in ms or "pitch_subsidence" not in ms:
        return False
    ra, rb = body_roll_fraction(ms["roll_subsidence"]), body_roll_fraction(ms["pitch_subsidence"])
    return ra * (1 - rb) >= 4 * rb * (1 - ra)


@pytest.mark.parametrize("residualize", [True, False])
def test_tracking_keeps_names_through_parameter_sweeps(residualize):
    """Every matrix parameter from nominal to +10 % and to -10 % (10 steps each). At every step
    before the root structure (numbers of oscillatory, real and zero roots) first differs from the
    nominal one (a pair turning into two real roots is physics, e.g. nu_beta -> 1 over-damps the
    flap regressive mode; naming beyond is the documented left-over rule):
    (a) each rotor mode and each attitude root has the same tracked name as its content name, and so
    do the subsidences whenever the content names are unambiguous (see _body_names_unambiguous), except
    where a root named after its airframe content at nominal (``pitch_real``, ``roll_oscillatory``) turns
    rotor- or subsidence-named along the sweep (a content crossing: e.g. nu_beta - 6 % on the nominal
    model; the tracker keeps the nominal name by continuity);
    (b) each rotor mode moves continuously: its new eigenvalue is nearer its own previous one than
    any other rotor mode's; (c) no rotor mode is lost."""
    base = bo105()
    mod = generated_module(residualize)
    failures = []
    for name in SWEPT:
        for values in _sweep_values(name, base[name], 11):
            P = np.array([base.replace(**{name: float(x)}).vector(mod.PARAMETERS) for x in values])
            M, C, K, _, _ = mod.matrices(P)
            omegas = P[:, mod.PARAMETERS.index("omega")]
            sets = [modes_from_matrices(M[k], C[k], K[k], omegas[k]) for k in range(len(values))]
            tracks = track_modes(sets)
            stable = 1
            while stable < len(sets) and _structure(sets[stable]) == _structure(sets[0]):
                stable += 1
            for k in range(stable):
                own, tracked = sets[k], tracks.modesets[k]
                checked = ROTOR_NAMES + ("roll_attitude", "pitch_attitude")
                if _body_names_unambiguous(own):
                    checked += ("roll_subsidence", "pitch_subsidence")
                by_vec = {id(m.eigenvector): m.name for m in tracked}  # same Mode data, relabelled
                for m in own:
                    tracked_name = by_vec[id(m.eigenvector)]
                    if tracked_name not in checked and tracked_name.endswith(("_real", "_oscillatory")):
                        # a content crossing along the sweep: the root whose largest content was the airframe at
                        # nominal (named <group>_<kind>) becomes rotor-dominated; the tracker keeps the nominal
                        # root's name by continuity, which (b) checks
                        continue
                    if m.name in checked and tracked_name != m.name:
                        failures.append((name, float(values[k]), "name", m.name, tracked_name))
            rotor = [tn for tn in ROTOR_NAMES if tn in tracks]
            for tn in rotor:
                lam = tracks[tn][:stable]
                if not np.all(np.isfinite(lam)):
                    failures.append((name, "lost", tn))
                    continue
                for k in range(stable - 1):
                    own_jump = abs(lam[k + 1] - lam[k])
                    others = [abs(lam[k + 1] - tracks[o][k]) for o in rotor if o != tn and np.isfinite(tracks[o][k])]
                    if others and own_jump >= min(others):
                        failures.append((name, float(values[k + 1]), "jump", tn, lam[k], lam[k + 1]))
    assert not failures, failures[:10]


# ------------------------------------------------------------------------------------------------
# names say the largest content; labels are the paper's names (issue 13, docs/model.md "Mode names")

def _named_group(name: str) -> str:
    base = name.rsplit("_", 1)[0] if name.rsplit("_", 1)[-1].isdigit() else name
    for kind in ("_subsidence", "_attitude", "_regressive", "_progressive", "_oscillatory", "_real", "_zero"):
        if base.endswith(kind):
            return base[: -len(kind)]
    raise AssertionError(f"unexpected mode name {name!r}")


@pytest.mark.parametrize("model", ["residualized", "rigid"])
def test_names_say_the_largest_content(model):
    rng = np.random.default_rng(7)
    p0 = Rotorcraft().params
    vehicles = [Rotorcraft(model=model)] + [
        Rotorcraft(p0.replace(nu_zeta=float(rng.uniform(0.55, 0.8)), lock_number=float(rng.uniform(4.5, 6.5)),
                              ixx=float(p0.ixx * rng.uniform(0.5, 3.0)), iyy=float(p0.iyy * rng.uniform(0.5, 3.0)),
                              seat_height=float(rng.uniform(-1, 1))), model=model) for _ in range(12)]
    for v in vehicles:
        for m in v.modes():
            g = _named_group(m.name)
            if g == "body":
                assert m.largest in ("roll", "pitch") and min(m.share("roll"), m.share("pitch")) >= 0.25 * m.share("body")
            else:
                assert m.largest == g, (m.name, m.content)


def test_nominal_paper_labels_and_content_names():
    """The nominal BO105: the paper's roll_subsidence is a pitch / longitudinal-flap root and its flap_regressive
    the coupled roll / lateral-flap oscillation; both names are shown (table, JSON)."""
    ms = Rotorcraft().modes()
    assert ms.labels == MODE_NAMES
    rs, fr = ms.by_label("roll_subsidence"), ms.by_label("flap_regressive")
    assert rs.name == "pitch_real" and rs.share("pitch") > 0.5 and rs.share("beta_1c") > 0.3 and rs.share("roll") < 0.1
    assert fr.name == "roll_oscillatory" and fr.share("roll") > 0.75 and fr.share("beta_1s") > 0.1
    for name in ("pitch_subsidence", "lag_regressive", "lag_progressive", "flap_progressive"):
        assert ms.by_label(name).name == name
    d = {m["label"]: m for m in ms.to_dict()["modes"]}
    assert d["roll_subsidence"]["name"] == "pitch_real" and d["roll_subsidence"]["content"]["pitch"] > 0.5
    table = ms.table()
    rows = [line.split()[:2] for line in table.splitlines()]
    assert ["roll_oscillatory", "flap_regressive"] in rows and ["pitch_real", "roll_subsidence"] in rows


def test_heavy_airframe_continuation_of_the_paper_names():
    """Evidence for docs/model.md "Mode names": scale both airframe inertias from 2.6x down to 1x. At 2.6x the
    paper's structure holds with pure content (a real roll subsidence, roll > 0.9; a complex flap regressive
    pair); near 2.2x the flap regressive pair has split into two real roots (four real non-zero roots); by 2.05x
    one of them has merged with the roll subsidence into the oscillatory pair that the paper calls
    flap_regressive, and the other is the real root it calls roll_subsidence."""
    p = Rotorcraft().params

    def real_roots(k):
        ms = Rotorcraft(p.replace(ixx=p.ixx * k, iyy=p.iyy * k)).modes()
        return ms, sorted(m.real for m in ms if m.kind == "real")

    ms, r = real_roots(2.6)
    assert len(r) == 2 and ms["roll_subsidence"].share("roll") > 0.9 and ms["flap_regressive"].kind == "oscillatory"
    assert ms["flap_regressive"].imag < 2.0  # close to the real axis: about to split
    _, r = real_roots(2.2)
    assert len(r) == 4
    ms, r = real_roots(2.05)
    assert len(r) == 2
    pair = ms.by_label("flap_regressive")
    assert pair.kind == "oscillatory" and pair.share("roll") > 0.8  # the former roll subsidence, now a pair


def test_translation_coordinates_get_honest_names():
    """An 8-coordinate system (the 6-DOF decoupled one plus two damped airframe translations, cyclic): the six
    reference modes keep their names and closed-form values; the translations are `translation_real` (their
    decay -Omega c / m) and `translation_zero` (their integrators)."""
    from rpcsym.core.mode_naming import coordinate_groups

    states = DOFS + ("x_hub", "y_hub")
    cyclic = ("alpha_x", "alpha_y", "x_hub", "y_hub")
    assert coordinate_groups(states, cyclic).groups[6:] == ("translation", "translation")
    M6, C6, K6 = decoupled()
    M, C, K = np.eye(8), np.zeros((8, 8)), np.zeros((8, 8))
    M[:6, :6], C[:6, :6], K[:6, :6] = M6, C6, K6
    M[6, 6] = M[7, 7] = 10.0
    C[6, 6], C[7, 7] = 0.5, 0.8
    ms = modes_from_matrices(M, C, K, OMEGA, states=states, cyclic=cyclic)
    assert len(ms.eigenvalues) == 16 and len(set(ms.names)) == len(ms)
    for name, lam in expected_decoupled().items():
        assert abs(ms[name].eigenvalue - lam) < 1e-8 * OMEGA, name
    reals = sorted(m.real for m in ms if m.name.startswith("translation_real"))
    np.testing.assert_allclose(reals, sorted([-OMEGA * 0.8 / 10, -OMEGA * 0.5 / 10]), rtol=1e-9)
    assert sum(m.name.startswith("translation_zero") for m in ms) == 2
