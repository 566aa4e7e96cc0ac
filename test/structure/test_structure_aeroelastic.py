"""Load and aeroelastic-matrix spreading (eqs. 132-135) against brute-force integration."""

from __future__ import annotations

import numpy as np
import pytest

from skewwind_ros.structure import (
    global_aero_matrix,
    load_bridge,
    modal_aero_matrices,
    modal_forces,
    modal_model,
    nodal_loads,
)


@pytest.fixture(scope="module")
def curved():
    return modal_model(load_bridge("bjornafjorden_curved_5km"), 12)


def _brute(modal, k, xi):
    """sum_e int_0^L Phi(s)^T k Phi(s) ds with the linear interpolation, by a many-point Gauss rule."""
    br = modal.bridge
    x, w = np.polynomial.legendre.leggauss(xi)
    x = 0.5 * (x + 1)
    w = 0.5 * w
    a, b = modal.phi[br.conn[:, 0]], modal.phi[br.conn[:, 1]]
    out = 0
    for xg, wg in zip(x, w):
        P = a + xg * (b - a)
        out = out + np.einsum("e,eai,eab,ebj->ij", br.L * wg, P, k, P)
    return out


def test_consistent_rule_equals_integral(curved):
    rng = np.random.default_rng(0)
    k = rng.normal(size=(curved.bridge.n_el, 6, 6)) * 1e4
    c = rng.normal(size=(curved.bridge.n_el, 6, 6)) * 1e3
    Kae, Cae = modal_aero_matrices(curved, k, c, rule="consistent")
    np.testing.assert_allclose(Kae, _brute(curved, k, 8), rtol=1e-10, atol=1e-12 * np.abs(Kae).max())
    np.testing.assert_allclose(Cae, _brute(curved, c, 8), rtol=1e-10, atol=1e-12 * np.abs(Cae).max())
    # the same through the global sparse matrix: Phi^T K_AE^G Phi (eq. 132 assembled, then projected)
    KG = global_aero_matrix(curved.bridge, k, rule="consistent")
    P = curved.phi_dof
    np.testing.assert_allclose(P.T @ (KG @ P), Kae, rtol=1e-10, atol=1e-12 * np.abs(Kae).max())


def test_lumped_rule_is_nodal_quadrature(curved):
    rng = np.random.default_rng(1)
    k = rng.normal(size=(curved.bridge.n_el, 6, 6))
    Kl, _ = modal_aero_matrices(curved, k, rule="lumped")
    br = curved.bridge
    a, b = curved.phi[br.conn[:, 0]], curved.phi[br.conn[:, 1]]
    ref = (np.einsum("e,eai,eab,ebj->ij", br.L / 2, a, k, a)
           + np.einsum("e,eai,eab,ebj->ij", br.L / 2, b, k, b))
    np.testing.assert_allclose(Kl, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    with pytest.raises(ValueError, match="rule"):
        modal_aero_matrices(curved, k, rule="simpson")


def test_frequency_batched_and_complex(curved):
    rng = np.random.default_rng(2)
    n = curved.bridge.n_el
    k = rng.normal(size=(4, n, 6, 6)) + 1j * rng.normal(size=(4, n, 6, 6))
    K4, _ = modal_aero_matrices(curved, k)
    for i in range(4):
        Ki, _ = modal_aero_matrices(curved, k[i])
        np.testing.assert_allclose(K4[i], Ki, rtol=1e-12, atol=1e-12 * np.abs(Ki).max())
    Km, _ = modal_aero_matrices(curved, k[0], rule="midpoint")
    np.testing.assert_allclose(Km, modal_aero_matrices(curved, k[0])[0])  # midpoint is the default
    with pytest.raises(ValueError, match="K_AE_el"):
        modal_aero_matrices(curved, np.zeros((n - 1, 6, 6)))
    bad = np.zeros((n, 6, 6))
    bad[3, 1, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        modal_aero_matrices(curved, bad)


def test_modal_forces_and_nodal_loads(curved):
    br = curved.bridge
    rng = np.random.default_rng(3)
    f = rng.normal(size=(7, br.n_el, 6))
    F = nodal_loads(br, f)
    # load conservation: the nodal loads sum to the element resultants sum_e L f
    np.testing.assert_allclose(F.sum(axis=1), np.einsum("e,tea->ta", br.L, f), rtol=1e-12)
    # generalised forces = Phi^T (consistent nodal loads)
    Q = modal_forces(curved, f)
    np.testing.assert_allclose(Q, F.reshape(7, -1) @ curved.phi_dof, rtol=1e-10, atol=1e-12 * np.abs(Q).max())
    # and equal the work integral int Phi^T f ds of the constant load against linearly interpolated modes
    ref = np.einsum("e,eai,tea->ti", br.L, curved.phi_mid, f)
    np.testing.assert_allclose(Q, ref, rtol=1e-10, atol=1e-12 * np.abs(Q).max())
    with pytest.raises(ValueError, match="f_el"):
        modal_forces(curved, np.zeros((br.n_el, 5)))


@pytest.mark.parametrize("approach", ["3d", "2d"])
def test_theory_matrices_are_the_jacobian_of_the_nonlinear_loads(approach):
    """Inhomogeneous skew wind on the curved bridge: modal K_AE / C_AE (midpoint rule) equal minus the
    numerical Jacobian of the theory's non-linear element loads (eqs. 52-54 / 104-105), load rule applied."""
    from skewwind_ros import theory as th
    from skewwind_ros.structure.aeroelastic import wind_element_matrices

    mm = modal_model(load_bridge(), 8)
    br = mm.bridge
    U = np.linspace(22.0, 34.0, br.n_el)
    beta_G = np.deg2rad(np.linspace(-20.0, 25.0, br.n_el))
    wm = wind_element_matrices(br, U, beta_G, approach=approach)
    Kae, Cae = modal_aero_matrices(mm, wm.K_AE, wm.C_AE, rule="midpoint")
    T_GwGs = np.swapaxes(wm.T_GsGw, 1, 2)
    T_LsGw = th.T_LsGw(br.T_LsGs, T_GwGs)
    T6 = th.block6(wm.T_GsGw)
    if approach == "3d":
        coeffs = th.load_coefficients("bjornafjorden_box")
    else:
        coeffs = th.load_normal_coefficients("bjornafjorden_box")

    if approach == "2d":
        T_LsLnw0 = th.lnw_from_wind(U[:, None] * T_LsGw[:, :, 0])[3]
        T6_GwLnw = th.block6(np.swapaxes(T_LsGw, 1, 2) @ T_LsLnw0)

    def Q(dq, dqd):
        D = np.einsum("eji,ej->ei", T6, np.einsum("eaj,j->ea", mm.phi_mid, dq))  # Gs -> Gw
        Dd = np.einsum("eji,ej->ei", T6, np.einsum("eaj,j->ea", mm.phi_mid, dqd))
        a0 = np.zeros((br.n_el, 3))
        if approach == "3d":
            f_Gw = th.forces_3d(coeffs, T_LsGw, U, a0, br.B, Delta_Gw=D, Delta_dot_Gw=Dd)
        else:
            f_Lnw = th.forces_2d(coeffs, T_LsGw, U, a0, br.B, br.H, Delta_Gw=D, Delta_dot_Gw=Dd)
            f_Gw = np.einsum("eij,ej->ei", T6_GwLnw, f_Lnw)
        return modal_forces(mm, np.einsum("eij,ej->ei", T6, f_Gw))

    nm = mm.n_modes
    eps_q, eps_v = 1e-4, 1e-3
    Jk = np.empty((nm, nm))
    Jc = np.empty((nm, nm))
    z = np.zeros(nm)
    scale_q = 1 / np.abs(mm.phi_dof).max(axis=0)  # unit max modal displacement
    for j in range(nm):
        e = np.zeros(nm)
        e[j] = eps_q * scale_q[j]
        Jk[:, j] = (Q(e, z) - Q(-e, z)) / (2 * e[j])
        e[j] = eps_v * scale_q[j]
        Jc[:, j] = (Q(z, e) - Q(z, -e)) / (2 * e[j])
    np.testing.assert_allclose(-Jk, Kae, rtol=2e-4, atol=2e-4 * np.abs(Kae).max())
    np.testing.assert_allclose(-Jc, Cae, rtol=2e-4, atol=2e-4 * np.abs(Cae).max())


def test_load_projection_is_the_one_home_of_the_modal_forces(curved):
    """The integrator's step, modal_forces and the explicit matrix G = L phi_mid give the same generalised
    forces (the step and modal_forces bit for bit: one formula, project_loads; G to round-off)."""
    from skewwind_ros.structure import ModalIntegrator
    from skewwind_ros.structure.aeroelastic import load_projection, modal_load_matrix, project_loads

    br = curved.bridge
    rng = np.random.default_rng(4)
    f = rng.normal(size=(br.n_el, 6)) * 1e3
    Phi, L = load_projection(curved)
    assert Phi.shape == (br.n_el * 6, curved.n_modes) and Phi.flags.c_contiguous
    np.testing.assert_array_equal(Phi.reshape(br.n_el, 6, -1), curved.phi_mid)
    Q = modal_forces(curved, f)
    assert np.array_equal(project_loads(Phi, L, f), Q)
    G = modal_load_matrix(curved)
    np.testing.assert_allclose(f.ravel() @ G, Q, rtol=0, atol=1e-13 * np.abs(Q).max())
    a, b = ModalIntegrator(curved, 0.05), ModalIntegrator(curved, 0.05)
    for _ in range(3):
        sa, sb = a.step(f), b.step(Q)
    assert np.array_equal(sa.q, sb.q) and np.array_equal(sa.qdd, sb.qdd)
    c = ModalIntegrator(curved, 0.05, projection_dtype=np.float32)  # the float32 projection still works
    np.testing.assert_allclose(c.step(f).qdd, ModalIntegrator(curved, 0.05).step(f).qdd, rtol=1e-5,
                               atol=1e-6 * np.abs(Q).max())
