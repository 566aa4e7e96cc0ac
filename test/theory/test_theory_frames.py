"""Frames: orthonormality, chaining (eqs. 5-6), eq. 10, element frames, mean angles in geometric cases."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from skewwind_ros import theory as th
from skewwind_ros.theory.frames import wind_angles_xyz

ang = st.floats(-np.pi, np.pi, allow_nan=False)
incl = st.floats(-1.3, 1.3, allow_nan=False)
SET = settings(max_examples=60, deadline=None)


def _assert_rotation(T):
    I = np.einsum("...ki,...kj->...ij", T, T)
    assert np.allclose(I, np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(T), 1.0, atol=1e-12)


@SET
@given(ang, incl, ang)
def test_elemental_and_wind_frames_are_proper_rotations(g, t, b):
    for R in (th.R_X(g), th.R_Y(g), th.R_Z(g), th.T_GwGs(b, t), th.T_LsLw(b, t), th.T_LsdLs([g, t, b])):
        _assert_rotation(R)


def test_elemental_rotations_follow_right_hand_rule():
    q = np.pi / 2
    assert np.allclose(th.R_X(q) @ [0, 1, 0], [0, 0, 1])
    assert np.allclose(th.R_Y(q) @ [0, 0, 1], [1, 0, 0])
    assert np.allclose(th.R_Z(q) @ [1, 0, 0], [0, 1, 0])


@SET
@given(ang, incl)
def test_T_GwGs_matches_eq10_closed_form(b, t):
    cb, sb, ct, s_t = np.cos(b), np.sin(b), np.cos(t), np.sin(t)
    eq10 = np.array([[-ct * sb, ct * cb, s_t], [-cb, -sb, 0.0], [s_t * sb, -s_t * cb, ct]])
    assert np.allclose(th.T_GwGs(b, t), eq10, atol=1e-14)


@SET
@given(st.lists(st.floats(-100, 100, allow_nan=False), min_size=6, max_size=6), ang, incl)
def test_element_frames_and_chaining(p, bG, tG):
    start, end = np.array(p[:3]), np.array(p[3:])
    d = end - start
    if np.linalg.norm(d) < 1e-3 or np.linalg.norm(np.cross([0, 0, 1], d)) < 1e-3 * np.linalg.norm(d):
        return
    T_LsGs = th.element_frames(start, end)
    _assert_rotation(T_LsGs)
    assert np.allclose(T_LsGs[0], d / np.linalg.norm(d))  # x along start -> end
    assert abs(T_LsGs[1, 2]) < 1e-12  # y horizontal
    assert T_LsGs[2, 2] > 0  # z up-ish
    T_GwGs = th.T_GwGs(bG, tG)
    T_LsGw = th.T_LsGw(T_LsGs, T_GwGs)
    _assert_rotation(T_LsGw)
    # eq. 6 chaining both ways and eq. 5 inverse = transpose
    v_Gw = np.array([1.3, -0.4, 2.2])
    assert np.allclose(T_LsGw @ v_Gw, T_LsGs @ (T_GwGs.T @ v_Gw))
    assert np.allclose(np.linalg.inv(T_LsGw), T_LsGw.T)
    # 6x6 block form (eq. 4) chains the same way
    assert np.allclose(th.block6(T_LsGw), th.block6(T_LsGs) @ th.block6(T_GwGs.T))


def test_element_frames_rule_vertical_member_needs_up():
    with pytest.raises(ValueError, match="up"):
        th.element_frames([0, 0, 0], [0, 0, 10])
    T = th.element_frames([0, 0, 0], [0, 0, 10], up=[1, 0, 0])
    _assert_rotation(T)
    with pytest.raises(ValueError, match="zero-length"):
        th.element_frames([1, 2, 3], [1, 2, 3])


def _angles_deg(T_LsGs, bG_deg, tG_deg=0.0):
    T = th.T_LsGw(T_LsGs, th.T_GwGs(np.deg2rad(bG_deg), np.deg2rad(tG_deg)))
    b, t = th.mean_angles(T)
    return np.rad2deg(b), np.rad2deg(t)


def test_mean_angles_geometric_cases_straight_girder():
    T = th.element_frames([0, 0, 0], [100, 0, 0])  # girder along X
    assert np.allclose(_angles_deg(T, 0.0), (0.0, 0.0), atol=1e-12)  # wind along +Y: normal
    # wind along +x (beta_G = -90 deg turns X_u to +X): projection along x -> beta = -90
    assert np.allclose(_angles_deg(T, -90.0), (-90.0, 0.0), atol=1e-12)
    # wind along -x: beta = +90 (x-projection against x)
    assert np.allclose(_angles_deg(T, 90.0), (90.0, 0.0), atol=1e-12)
    # wind from the other side (along -Y): beta = 180 (in ]-180, 180])
    b, t = _angles_deg(T, 180.0)
    assert np.isclose(b, 180.0) and np.isclose(t, 0.0)
    b, t = _angles_deg(T, -180.0)
    assert np.isclose(b, 180.0)
    # inclined wind: theta = theta_G on a horizontal girder, yaw unchanged
    assert np.allclose(_angles_deg(T, 30.0, 7.0), (30.0, 7.0), atol=1e-12)


def test_mean_angles_sloped_girder():
    a = np.deg2rad(5.0)
    T = th.element_frames([0, 0, 0], [np.cos(a), 0, np.sin(a)])  # rising along X by 5 deg
    # horizontal wind normal to the girder: still beta = 0, theta = 0
    assert np.allclose(_angles_deg(T, 0.0), (0.0, 0.0), atol=1e-12)
    # horizontal wind along -X (beta_G = 90): seen from the sloped axis it comes from above the xy-plane
    b, t = _angles_deg(T, 90.0)
    assert np.isclose(b, 90.0) and np.isclose(t, 5.0)


def test_mean_angles_curved_girder_vary_along_arc():
    R = 1000.0
    phi = np.linspace(-0.4, 0.4, 41)
    nodes = np.stack([R * np.sin(phi), R * (1 - np.cos(phi)), np.zeros_like(phi)], axis=-1)
    T_LsGs = th.girder_frames(nodes)
    b, t = th.mean_angles(th.T_LsGw(T_LsGs, th.T_GwGs(0.0, 0.0)))
    phi_mid = 0.5 * (phi[:-1] + phi[1:])  # chord direction of each element
    assert np.allclose(b, -phi_mid, atol=1e-12)  # tangent turned by phi -> beta = -phi
    assert np.allclose(t, 0.0, atol=1e-12)
    assert np.all(np.diff(b) < 0)


@SET
@given(ang, st.floats(-1.5, 1.5, allow_nan=False))
def test_mean_angles_invert_T_LsLw(b, t):
    bb, tt = th.mean_angles(th.T_LsLw(b, t))
    assert np.isclose(np.cos(bb - b), 1.0) and np.isclose(tt, t)
    assert -np.pi < bb <= np.pi


def test_T_LwGw_identity_for_horizontal_elements_and_a_roll_otherwise():
    T_h = th.girder_frames(np.array([[0, 0, 0], [10, 3, 0], [20, 2, 0.0]]))
    T_g = th.T_GwGs(0.3, 0.1)
    assert np.allclose(th.T_LwGw(th.T_LsGw(T_h, T_g)), np.eye(3), atol=1e-12)
    T_s = th.element_frames([0, 0, 0], [10, 0, 2.0])
    R = th.T_LwGw(th.T_LsGw(T_s, th.T_GwGs(0.0, 0.0)))
    _assert_rotation(R)
    assert np.allclose(R[:, 0], [1, 0, 0]) and not np.allclose(R, np.eye(3))


def test_T_LsLw_partials_match_finite_differences():
    b, t, h = 0.7, -0.3, 1e-6
    T, Tb, Tt = th.T_LsLw_partials(b, t)
    assert np.allclose(Tb, (th.T_LsLw(b + h, t) - th.T_LsLw(b - h, t)) / (2 * h), atol=1e-9)
    assert np.allclose(Tt, (th.T_LsLw(b, t + h) - th.T_LsLw(b, t - h)) / (2 * h), atol=1e-9)


def test_moving_frame_linearisation_eq29_is_first_order_of_eq28():
    r = np.array([1e-4, -2e-4, 3e-4])
    assert np.allclose(th.T_LsdLs(r), th.T_LsdLs(r, linearised=True), atol=1e-7)
    lin = th.T_LsdLs(r, linearised=True)
    assert np.allclose(lin, np.array([[1, r[2], -r[1]], [-r[2], 1, r[0]], [r[1], -r[0], 1]]))


@SET
@given(st.floats(-1.55, 1.55), st.floats(-0.5, 0.5))
def test_lnw_frame_axes(b, t):
    if abs(abs(b) - np.pi / 2) < 0.02:
        return
    uyz, th_yz, S, T = th.lnw_frame(b, t)
    _assert_rotation(T)
    V = th.wind_vector_Ls(b, t, 1.0)
    D = np.array([0, V[1], V[2]]) / np.hypot(V[1], V[2])
    assert np.allclose(T[:, 0], D)  # eq. 85
    assert np.allclose(T[:, 1], [-S, 0, 0])
    assert np.allclose(T[:, 2], np.cross(T[:, 0], T[:, 1]))
    assert np.isclose(uyz, np.hypot(V[1], V[2])) and np.isclose(np.sin(th_yz), V[2] / uyz)  # eqs. 79-80


def test_lnw_frame_reduces_to_Gw_at_normal_wind():
    uyz, th_yz, S, T = th.lnw_frame(0.0, 0.0)
    assert np.allclose(T.T @ th.T_LsLw(0.0, 0.0), np.eye(3))


def test_T_LsdLs_closed_form_equals_the_product_of_eqs_7_to_9():
    """T_LsdLs's closed form (T_LsdLs_entries) is (R_X R_Y R_Z)^T of the elemental rotations (eq. 28), for
    small and large angles; the linearised entries are I - [r]x (eq. 29); wind_angles_xyz = wind_angles."""
    rng = np.random.default_rng(7)
    r = np.concatenate([rng.normal(size=(50, 3)) * 0.01, rng.uniform(-np.pi, np.pi, (50, 3))])
    ref = np.swapaxes(th.R_X(r[:, 0]) @ th.R_Y(r[:, 1]) @ th.R_Z(r[:, 2]), -1, -2)
    assert np.abs(th.T_LsdLs(r) - ref).max() < 1e-15 * 8
    skew = np.zeros((r.shape[0], 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -r[:, 2], r[:, 1], -r[:, 0]
    skew -= np.swapaxes(skew, 1, 2)
    assert np.array_equal(th.T_LsdLs(r, linearised=True), np.eye(3) - skew)
    V = rng.normal(size=(40, 3))
    b, t = th.wind_angles(V)
    b2, t2 = wind_angles_xyz(V[:, 0], V[:, 1], V[:, 2])
    assert np.array_equal(b, b2) and np.array_equal(t, t2)
    assert th.wind_angles([1.0, -1.0, 0.0])[0] == pytest.approx(-3 * np.pi / 4)
    with pytest.raises(ValueError, match="yaw undefined"):
        wind_angles_xyz(np.zeros(2), np.zeros(2), np.ones(2))
