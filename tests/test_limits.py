"""Physical limits with known closed forms, on the generated code (no sympy needed)."""
from __future__ import annotations

import numpy as np
import pytest

import rpcsym
from rpcsym.generated import residualized, rigid

MODULES = {"rigid": rigid, "residualized": residualized}


def conservative(**changes):
    """No aerodynamics and no damping."""
    return rpcsym.bo105().replace(lock_number=0.0, lag_damping=0.0, lag_structural_damping=0.0, **changes)


def eig_rad_s(M, C, K, omega):
    n = M.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -omega**2 * np.linalg.solve(M, K)
    A[n:, n:] = -omega * np.linalg.solve(M, C)
    return np.linalg.eigvals(A)


@pytest.mark.parametrize("variant", ["rigid", "residualized"])
def test_conservative_structure(variant):
    M, C, K, B, D = MODULES[variant].matrices(conservative().vector(MODULES[variant].PARAMETERS))
    for name, X in (("M", M), ("K", K)):
        np.testing.assert_allclose(X, X.T, atol=1e-12 * np.abs(X).max(), err_msg=f"{name} not symmetric")
    np.testing.assert_allclose(C, -C.T, atol=1e-12 * np.abs(C).max(), err_msg="C not skew-symmetric")


@pytest.mark.parametrize("variant", ["rigid", "residualized"])
def test_conservative_spectrum_symmetric_about_imaginary_axis(variant):
    p = conservative()
    lam = eig_rad_s(*MODULES[variant].matrices(p.vector(MODULES[variant].PARAMETERS))[:3], p.omega)
    scale = np.abs(lam).max()
    lam = lam[np.abs(lam) > 1e-7 * scale]
    # every root has its mirror -conj(lambda)
    for x in lam:
        assert np.min(np.abs(lam + np.conj(x))) < 1e-9 * scale


def test_conservative_fixed_body_roots_are_imaginary():
    p = conservative()
    M, C, K, B, D = rigid.matrices(p.vector(rigid.PARAMETERS))
    lam = eig_rad_s(M[:4, :4], C[:4, :4], K[:4, :4], p.omega)
    assert np.abs(lam.real).max() < 1e-9 * np.abs(lam).max()


def test_cyclic_roots_at_one_minus_and_plus_nu():
    """beta0 = 0, no aerodynamics, very heavy airframe: |1 - nu| and 1 + nu per rev for flap and lag."""
    p = conservative(beta0=0.0, ixx=1e12, iyy=1e12, flexure_coupling=0.0)  # uncoupled root springs
    M, C, K, B, D = rigid.matrices(p.vector(rigid.PARAMETERS))
    expected = np.sort([abs(1 - p.nu_beta), 1 + p.nu_beta, abs(1 - p.nu_zeta), 1 + p.nu_zeta])
    lam = eig_rad_s(M, C, K, p.omega)
    freqs = np.sort(np.abs(lam.imag[lam.imag > 1e-6])) / p.omega
    np.testing.assert_allclose(freqs, expected, rtol=1e-7)  # airframe 1e9 times heavier than nominal
    lam = eig_rad_s(M[:4, :4], C[:4, :4], K[:4, :4], p.omega)  # airframe held exactly
    freqs = np.sort(np.abs(lam.imag[lam.imag > 1e-6])) / p.omega
    np.testing.assert_allclose(freqs, expected, rtol=1e-13)


@pytest.mark.parametrize("coupling", [1.0, 0.6])
def test_cyclic_roots_with_the_pitched_flexure(coupling):
    """As above with the flexure's structural flap-lag coupling (docs/model.md sec. 16.6): the rotating
    frequencies are those of the per-blade 2x2 problem I q'' + (K_uncoupled + K(theta) - K(0)) q = 0, with the
    flexure springs K_b = nu_b,NR^2 I_beta Omega^2, K_z = nu_z,NR^2 I_zeta Omega^2 and the series-compliance
    inverse of the partly pitched flexure written out here in numpy; the fixed-frame roots are |1 - nu_i|
    and 1 + nu_i."""
    p = conservative(beta0=0.0, ixx=1e12, iyy=1e12, flexure_coupling=coupling)
    M, C, K, B, D = rigid.matrices(p.vector(rigid.PARAMETERS))
    lam = eig_rad_s(M[:4, :4], C[:4, :4], K[:4, :4], p.omega)
    freqs = np.sort(np.abs(lam.imag[lam.imag > 1e-6])) / p.omega
    i_b, om = p.blade_flap_inertia, p.omega
    i_z = M[2, 2] * i_b  # lag inertia about the lag hinge (the lag row is scaled by I_beta)
    kb, kz = p.flexure_flap_frequency**2 * i_b * om**2, p.flexure_lag_frequency**2 * i_z * om**2
    th, r = p.theta0 + p.flexure_pitch_offset, coupling
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    comp = (1 - r) * np.diag([1 / kb, 1 / kz]) + r * rot @ np.diag([1 / kb, 1 / kz]) @ rot.T
    k_blade = np.diag([p.nu_beta**2 * i_b, p.nu_zeta**2 * i_z]) * om**2 + np.linalg.inv(comp) - np.diag([kb, kz])
    mass = np.diag([i_b, i_z]) * om**2
    nu = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(mass, k_blade)).real))
    expected = np.sort(np.concatenate([np.abs(1 - nu), 1 + nu]))
    assert abs(nu[0] - p.nu_zeta) > 1e-4  # the coupling moves the frequencies (the test could fail)
    np.testing.assert_allclose(freqs, expected, rtol=1e-10)


def test_isolated_flapping_blade_closed_form():
    """Centre-spring blade, body fixed, no coning, no trim loads: beta'' + (gamma/8) beta' + nu^2 beta = 0.

    Rotating-frame roots -gamma/16 +- i sqrt(nu^2 - (gamma/16)^2) per rev; in the fixed frame the cyclic
    roots are shifted by +-1 per rev in frequency.
    """
    p = rpcsym.bo105().replace(beta0=0.0, theta0=0.0, inflow=0.0, profile_drag=0.0, twist=0.0,
                               flexure_pitch_offset=0.0)  # untwisted blade: the flexure lies in the hub plane
    M, C, K, B, D = rigid.matrices(p.vector(rigid.PARAMETERS))
    lam = eig_rad_s(M[:2, :2], C[:2, :2], K[:2, :2], p.omega) / p.omega
    g = p.lock_number
    wr = np.sqrt(p.nu_beta**2 - (g / 16) ** 2)
    expected = np.array([complex(-g / 16, s * (wr + d)) for s in (1, -1) for d in (1, -1)])
    for x in expected:
        assert np.min(np.abs(lam - x)) < 1e-10


def test_residualized_tends_to_rigid_for_stiff_chain():
    p = rpcsym.bo105().replace(nu_theta=1e5, k_pbeta=0.1, k_pzeta=-0.2)
    for a, b in zip(residualized.matrices(p.vector(residualized.PARAMETERS)), rigid.matrices(p.vector(rigid.PARAMETERS))):
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-8)


def test_seat_output_row():
    """Roll-only seat: D = h_seat / R on the roll acceleration; an airframe infinitely heavier than the rotor
    recoils by nothing, so the nominal output (with the recoil) tends to it."""
    from rpcsym.generated import seat_roll_only

    p = rpcsym.bo105()
    D = seat_roll_only.matrices(p.vector(seat_roll_only.PARAMETERS))[4]
    expected = np.zeros((1, 6))
    expected[0, 4] = p.seat_height / p.radius
    np.testing.assert_allclose(D, expected, atol=1e-15)
    heavy = p.replace(mass=4e12 * p.mass)  # (the registry's ceiling is 1e16 kg)
    np.testing.assert_allclose(rigid.matrices(heavy.vector(rigid.PARAMETERS))[4], expected, atol=1e-14)
    assert abs(rigid.matrices(p.vector(rigid.PARAMETERS))[4][0, 2]) > 0.05 * abs(expected[0, 4])


def test_no_attitude_stiffness_in_hover():
    """Hover, no airframe aerodynamics: the airframe angles themselves meet no stiffness."""
    K = residualized.matrices(rpcsym.bo105().vector(residualized.PARAMETERS))[2]
    np.testing.assert_allclose(K[:, 4:], 0.0, atol=1e-14)


def test_cyclic_pitch_drives_flap_as_in_hover_theory():
    """Rigid chain, body fixed, nu = 1 limit: steady theta_1c gives beta_1s = theta_1c (disc follows pitch 90 deg
    later, counter-clockwise rotor: right roll needs theta_1c < 0)."""
    p = rpcsym.bo105().replace(nu_beta=1.0, beta0=0.0, theta0=0.0, inflow=0.0, profile_drag=0.0, twist=0.0,
                               flexure_pitch_offset=0.0, ixx=1e12, iyy=1e12)
    M, C, K, B, D = rigid.matrices(p.vector(rigid.PARAMETERS))
    q = np.linalg.solve(K[:4, :4] + 1e-30, B[:4, 0])
    np.testing.assert_allclose(q[:2], [0.0, 1.0], atol=1e-12)
