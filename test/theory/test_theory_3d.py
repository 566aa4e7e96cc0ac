"""3D approach: linearised matrices = central-difference Jacobians of the non-linear forces; limits."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from theory_helpers import assert_close_rel, jacobian, random_normal, random_table

from skewwind_ros import theory as th

SET = settings(max_examples=30, deadline=None)
beta_s = st.floats(-np.pi, np.pi, exclude_min=True)
theta_s = st.floats(np.deg2rad(-30.0), np.deg2rad(30.0))
U, B = 32.0, 25.0


def _frame(b, t):
    """An element frame with mean yaw b and inclination t and no roll (T_LsGw = T_LsLw(b, t))."""
    return th.T_LsLw(b, t)[None]


@SET
@given(st.integers(0, 10_000), beta_s, theta_s)
def test_A_b_is_the_jacobian_of_the_nonlinear_forces(seed, b, t):
    tab = random_table(seed)
    T = _frame(b, t)
    C, Cb, Ct = th.coefficients_to_Gw(*tab.partials(b, t), b, t)
    A = th.buffeting_matrix_3d(C, Cb, Ct, b, t, U, B)
    J = jacobian(lambda a: th.forces_3d(tab, T, U, a[None], B)[0], np.zeros(3), 1e-3)
    assert_close_rel(J, A, 1e-6, "A_b,Gw (eq. 51)")


@SET
@given(st.integers(0, 10_000), beta_s, theta_s)
def test_motion_matrices_are_jacobians_of_the_nonlinear_forces(seed, b, t):
    tab = random_table(seed)
    T = _frame(b, t)
    C, Cb, Ct = th.coefficients_to_Gw(*tab.partials(b, t), b, t)
    A_D, A_Dd = th.motion_matrices_3d(C, Cb, Ct, b, t, U, B)
    zero = np.zeros((1, 3))
    J = jacobian(lambda d: th.forces_3d(tab, T, U, zero, B, Delta_Gw=d[None])[0], np.zeros(6), 1e-5)
    assert_close_rel(J, A_D, 1e-6, "A_Delta,Gw (eqs. 61-62)")
    J = jacobian(lambda d: th.forces_3d(tab, T, U, zero, B, Delta_dot_Gw=d[None])[0], np.zeros(6), 1e-3)
    assert_close_rel(J, A_Dd, 1e-6, "A_Deltadot,Gw (eqs. 63-64)")
    # the linearised moving frame (eq. 29) has the same first-order terms
    J = jacobian(lambda d: th.forces_3d(tab, T, U, zero, B, Delta_Gw=d[None], exact_rotation=False)[0],
                 np.zeros(6), 1e-5)
    assert_close_rel(J, A_D, 1e-6, "A_Delta,Gw with eq. 29")


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.lists(st.floats(-60, 60), min_size=3, max_size=3),
       st.floats(-np.pi, np.pi), st.floats(-0.2, 0.2))
def test_element_matrices_on_sloped_rolled_elements_are_jacobians(seed, d, bG, tG):
    """General element frames (sloped: Y_v not in the xy-plane), true Gw, linearised matrices in Gw."""
    d = np.array([d[0], d[1], d[2] * 0.3])
    if np.linalg.norm(d[:2]) < 1.0:
        return
    tab = random_table(seed)
    T = th.T_LsGw(th.element_frames(np.zeros(3), d), th.T_GwGs(bG, tG))[None]
    if abs(th.mean_angles(T)[1][0]) > np.deg2rad(40):
        return
    em = th.element_matrices_3d(tab, T, U, B)
    J = jacobian(lambda a: th.forces_3d(tab, T, U, a[None], B)[0], np.zeros(3), 1e-3)
    assert_close_rel(J, em.A_b[0], 1e-6, "A_b (true Gw)")
    zero = np.zeros((1, 3))
    J = jacobian(lambda x: th.forces_3d(tab, T, U, zero, B, Delta_Gw=x[None])[0], np.zeros(6), 1e-5)
    assert_close_rel(J, em.A_Delta[0], 1e-6, "A_Delta (true Gw)")
    J = jacobian(lambda x: th.forces_3d(tab, T, U, zero, B, Delta_dot_Gw=x[None])[0], np.zeros(6), 1e-3)
    assert_close_rel(J, em.A_Deltadot[0], 1e-6, "A_Deltadot (true Gw)")
    assert np.allclose(em.f_mean, th.forces_3d(tab, T, U, zero[None], B, buffeting=False)[0])


def test_vectorised_over_elements_and_time_equals_per_element():
    tab = random_table(11)
    rng = np.random.default_rng(0)
    b = rng.uniform(-np.pi, np.pi, 7)
    t = rng.uniform(-0.4, 0.4, 7)
    T = th.T_LsLw(b, t)
    a = rng.normal(size=(5, 7, 3)) * 3
    D = rng.normal(size=(5, 7, 6)) * 0.01
    Dd = rng.normal(size=(5, 7, 6)) * 0.5
    Uv = rng.uniform(10, 40, 7)
    f = th.forces_3d(tab, T, Uv, a, B, Delta_Gw=D, Delta_dot_Gw=Dd)
    assert f.shape == (5, 7, 6)
    for k in range(5):
        for e in range(7):
            fe = th.forces_3d(tab, T[e:e + 1], Uv[e], a[k, e][None], B, Delta_Gw=D[k, e][None],
                              Delta_dot_Gw=Dd[k, e][None])
            assert np.allclose(f[k, e], fe[0])
    C, Cb, Ct = th.coefficients_to_Gw(*tab.partials(b, t), b, t)
    A = th.buffeting_matrix_3d(C, Cb, Ct, b, t, Uv, B)
    assert A.shape == (7, 6, 3)
    assert np.allclose(A[3], th.buffeting_matrix_3d(C[3], Cb[3], Ct[3], b[3], t[3], Uv[3], B))


def test_davenport_reduction_at_normal_wind():
    """beta = theta = 0, section symmetric in beta: drag/lift/moment x u/w block = classical quasi-steady."""
    nc = random_normal(7)
    cr = th.CosineRuleCoefficients(nc, B, 4.0)  # symmetric in beta by construction
    C, Cb, Ct = th.coefficients_to_Gw(*cr.partials(0.0, 0.0), 0.0, 0.0)
    A = th.buffeting_matrix_3d(C, Cb, Ct, 0.0, 0.0, U, B)
    CD, CL, CM = C[0], C[2], C[4]  # drag along X_u (by B), lift along Z_w, moment about Y_v (nose up)
    dD, dL, dM = Ct[0], Ct[2], Ct[4]
    dav = 0.5 * 1.25 * U * np.array([[2 * B * CD, B * (dD - CL)], [2 * B * CL, B * (dL + CD)],
                                     [2 * B**2 * CM, B**2 * dM]])
    assert np.allclose(A[np.ix_([0, 2, 4], [0, 2])], dav, rtol=1e-12)
    # and the normal-wind data map as expected: C_Xu = H/B C_D, C_Zw = C_L, C_rYv = C_M
    Cn, Dn = nc.partials(0.0)
    assert np.allclose([CD, CL, CM], [4.0 / B * Cn[0], Cn[2], Cn[4]])
    assert np.allclose([dD, dL, dM], [4.0 / B * Dn[0], Dn[2], Dn[4]])


def test_mean_and_total_forces_consistency_and_zero_turbulence():
    tab = random_table(2)
    T = th.T_LsLw(np.array([0.3, -2.0]), np.array([0.1, -0.2]))
    zero = np.zeros((2, 3))
    assert np.allclose(th.forces_3d(tab, T, U, zero, B), 0.0, atol=1e-9)
    assert np.allclose(th.forces_3d(tab, T, U, zero, B, buffeting=False), th.mean_forces_3d(tab, T, U, B))


def test_aeroelastic_matrices_are_jacobians_in_Gs():
    """K_AE = -dF_Gs/dDelta_Gs and C_AE = -dF_Gs/dDeltadot_Gs (eqs. 131-135) for a sloped, skewed element."""
    tab = random_table(9)
    L = 25.0
    T_LsGs = th.element_frames(np.zeros(3), np.array([20.0, 8.0, 1.5]))
    T_GwGs = th.T_GwGs(0.4, 0.05)
    T = th.T_LsGw(T_LsGs, T_GwGs)[None]
    em = th.element_matrices_3d(tab, T, U, B)
    K, Cae = th.aeroelastic_matrices(em.A_Delta, em.A_Deltadot, T_GwGs.T, L)
    G6 = th.block6(T_GwGs)
    zero = np.zeros((1, 3))

    def F_Gs(d_Gs, rate=False):
        kw = {"Delta_dot_Gw" if rate else "Delta_Gw": (G6 @ d_Gs)[None]}
        return L * th.block6(T_GwGs.T) @ th.forces_3d(tab, T, U, zero, B, **kw)[0]

    assert_close_rel(-jacobian(F_Gs, np.zeros(6), 1e-5), K[0], 1e-6, "K_AE")
    assert_close_rel(-jacobian(lambda v: F_Gs(v, True), np.zeros(6), 1e-3), Cae[0], 1e-6, "C_AE")


def test_forces_in_another_frame_equal_the_rotated_Gw_forces():
    """Forces3D with T_GwX (motion in and forces out in X, e.g. the twin's Gs) equals the Gw computation with
    the motion rotated to Gw and the forces rotated back (eq. 4 block form), to round-off."""
    from skewwind_ros.theory.forces_3d import Forces3D

    tab = random_table(5)
    rng = np.random.default_rng(4)
    T = th.T_LsLw(rng.uniform(-np.pi, np.pi, 6), rng.uniform(-0.3, 0.3, 6))
    TX = th.T_GwGs(rng.uniform(-np.pi, np.pi, 6), rng.uniform(-0.1, 0.1, 6))  # Gs -> Gw per element
    Uv = rng.uniform(10, 40, 6)
    T6, T6t = th.block6(TX), np.swapaxes(th.block6(TX), -1, -2)
    for exact in (True, False):
        fx = Forces3D(tab, T, Uv, B, exact_rotation=exact, T_GwX=TX)
        fw = Forces3D(tab, T, Uv, B, exact_rotation=exact)
        a = rng.normal(size=(3, 6, 3)) * 3
        D = rng.normal(size=(3, 6, 6)) * 0.01
        Dd = rng.normal(size=(3, 6, 6)) * 0.5
        ref = np.einsum("eij,tej->tei", T6t, fw(a, np.einsum("eij,tej->tei", T6, D),
                                                 np.einsum("eij,tej->tei", T6, Dd)))
        assert_close_rel(fx(a, D, Dd), ref, 1e-12)
        assert_close_rel(fx(a, Delta_Gw=D), np.einsum("eij,tej->tei", T6t, fw(
            a, Delta_Gw=np.einsum("eij,tej->tei", T6, D))), 1e-12)
        assert_close_rel(fx.mean, np.einsum("eij,ej->ei", T6t, fw.mean), 1e-12)
    with pytest.raises(ValueError, match="T_GwX"):
        Forces3D(tab, T, Uv, B, T_GwX=TX[:3])


def test_prepared_forces_equal_forces_3d_and_check_fixed_inputs_once():
    """Forces3D (the time-stepping form) gives forces_3d's numbers bit for bit, call after call, and checks
    its fixed inputs at construction."""
    from skewwind_ros.theory.forces_3d import Forces3D

    tab = random_table(5)
    rng = np.random.default_rng(3)
    T = th.T_LsLw(rng.uniform(-np.pi, np.pi, 6), rng.uniform(-0.3, 0.3, 6))
    Uv = rng.uniform(10, 40, 6)
    f3d = Forces3D(tab, T, Uv, B)
    for _ in range(3):
        a = rng.normal(size=(2, 6, 3)) * 3
        D = rng.normal(size=(2, 6, 6)) * 0.01
        Dd = rng.normal(size=(2, 6, 6)) * 0.5
        ref = th.forces_3d(tab, T, Uv, a, B, Delta_Gw=D, Delta_dot_Gw=Dd)
        assert np.array_equal(f3d(a, D, Dd), ref)
        # the motion as one (..., E, 12) array [Delta, Delta_dot]: the same numbers, a broadcast one too
        assert np.array_equal(f3d(a, motion=np.concatenate([D, Dd], -1)), ref)
        assert np.array_equal(f3d(a, motion=np.concatenate([D[0], Dd[0]], -1)), f3d(a, D[0], Dd[0]))
    with pytest.raises(ValueError, match="not both"):
        f3d(a, D, motion=np.zeros((2, 6, 12)))
    with pytest.raises(ValueError, match="motion"):
        f3d(a, motion=np.zeros((2, 6, 6)))
    assert np.array_equal(f3d.mean, th.mean_forces_3d(tab, T, Uv, B))
    assert np.array_equal(f3d(a, buffeting=False), th.forces_3d(tab, T, Uv, a, B, buffeting=False))
    bad = T.copy()
    bad[0, 0, 0] += 0.1
    with pytest.raises(ValueError, match="T_LsGw"):
        Forces3D(tab, bad, Uv, B)
    with pytest.raises(ValueError, match="U"):
        Forces3D(tab, T, -Uv, B)
    with pytest.raises(ValueError, match="a_Gw"):
        f3d(np.full((6, 3), np.nan))
