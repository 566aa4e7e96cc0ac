"""Coefficient models: interpolation, periodicity, analytic partials, symmetry rules, CSV, cosine rule."""

from __future__ import annotations

from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from theory_helpers import BETA_GRID, THETA_GRID, random_normal, random_table

from skewwind_ros import theory as th

ROOT = Path(__file__).resolve().parents[2]
SET = settings(max_examples=25, deadline=None)


def test_table_reproduces_nodes_and_is_periodic():
    tab = random_table(3)
    B, T = np.meshgrid(BETA_GRID, THETA_GRID, indexing="ij")
    assert np.allclose(tab(B, T), tab.values, atol=1e-12)
    t = np.linspace(THETA_GRID[0], THETA_GRID[-1], 7)
    for k in range(3):  # value, d/dbeta, d/dtheta continuous across -pi/pi
        assert np.allclose(tab.partials(np.pi - 1e-9, t)[k], tab.partials(-np.pi + 1e-9, t)[k], atol=1e-6)
    assert np.allclose(tab(0.3 + 2 * np.pi, t), tab(0.3, t))


@SET
@given(st.integers(0, 10_000), st.floats(-np.pi, np.pi), st.floats(-0.7, 0.7))
def test_table_partials_are_the_derivatives_of_the_interpolant(seed, b, t):
    tab = random_table(seed)
    C, Cb, Ct = tab.partials(b, t)
    h = 1e-6
    assert np.allclose(Cb, (tab(b + h, t) - tab(b - h, t)) / (2 * h), atol=1e-6 * (1 + np.abs(Cb).max()))
    assert np.allclose(Ct, (tab(b, t + h) - tab(b, t - h)) / (2 * h), atol=1e-6 * (1 + np.abs(Ct).max()))


def test_table_exact_for_smooth_function_on_fine_grid():
    b = np.deg2rad(np.arange(-175, 181, 5.0))
    t = np.deg2rad(np.arange(-30, 31, 2.0))
    Bm, Tm = np.meshgrid(b, t, indexing="ij")
    f = np.cos(Bm)[..., None] * np.sin(Tm + 0.2)[..., None] * np.arange(1, 7)
    tab = th.CoefficientTable(b, t, f)
    bq, tq = 0.123, 0.234
    C, Cb, Ct = tab.partials(bq, tq)
    k = np.arange(1, 7)
    assert np.allclose(C, np.cos(bq) * np.sin(tq + 0.2) * k, atol=1e-5)
    assert np.allclose(Cb, -np.sin(bq) * np.sin(tq + 0.2) * k, atol=1e-4)
    assert np.allclose(Ct, np.cos(bq) * np.cos(tq + 0.2) * k, atol=1e-4)


def test_symmetry_rules_expand_tables():
    full = th.CosineRuleCoefficients(random_normal(1), 20.0, 3.0)
    b_half = np.deg2rad(np.arange(0, 181, 10.0))
    t = np.deg2rad(np.arange(-20, 21, 5.0))
    Bm, Tm = np.meshgrid(b_half, t, indexing="ij")
    vals = full(Bm, Tm)
    tab_x = th.CoefficientTable(b_half, t, vals, symmetry="x")
    assert tab_x.beta[0] < 0 and np.isclose(tab_x.beta[-1], np.pi)
    bq = np.deg2rad(-37.0)
    assert np.allclose(tab_x(bq, 0.1), th.MIRROR_X * tab_x(-bq, 0.1))
    b_q = np.deg2rad(np.arange(0, 91, 10.0))
    Bq, Tq = np.meshgrid(b_q, t, indexing="ij")
    tab_xy = th.CoefficientTable(b_q, t, full(Bq, Tq), symmetry="xy")
    assert np.allclose(tab_xy(2.5, 0.05), th.MIRROR_Y * tab_xy(np.pi - 2.5, 0.05))
    assert np.allclose(tab_xy.values, tab_x.values, atol=1e-12)
    # symmetric section: C'beta of the even components and the odd components vanish at beta = 0
    C, Cb, Ct = tab_x.partials(0.0, 0.05)
    assert np.allclose(Cb[[1, 2, 3]], 0.0, atol=1e-12) and np.allclose(C[[0, 4, 5]], 0.0, atol=1e-12)


def test_symmetry_rule_rejects_inconsistent_mirror_line():
    b = np.deg2rad(np.arange(0, 181, 30.0))
    t = np.deg2rad([-10.0, 0.0, 10.0])
    v = np.ones((b.size, t.size, 6))
    with pytest.raises(ValueError, match="C_x must vanish at beta = 0"):
        th.CoefficientTable(b, t, v, symmetry="x")
    with pytest.raises(ValueError, match="symmetry"):
        th.CoefficientTable(b, t, v, symmetry="z")


def test_csv_roundtrip(tmp_path):
    tab = random_table(5)
    p = tmp_path / "t.csv"
    tab.to_csv(p, header_comment="source: random test table")
    back = th.CoefficientTable.from_csv(p)
    assert np.allclose(back.values, tab.values) and np.allclose(back.beta, tab.beta)
    assert back.source == "random test table"


def test_shipped_example_table_loads_and_matches_its_derivation():
    tab = th.load_coefficients("bjornafjorden_box")
    assert "synthetic" in tab.source.lower() or "derived" in tab.source.lower()
    ref = th.example_box_girder_model()
    b = np.deg2rad([-150.0, -60.0, 0.0, 33.0, 120.0])
    t = np.deg2rad([-8.0, 3.0, 0.0, 11.0, -2.0])
    assert np.allclose(tab(b, t), ref(b, t), atol=2e-3)
    with pytest.raises(ValueError, match="no_such_section"):
        th.load_coefficients("no_such_section")


def test_cosine_rule_reproduces_normal_data_and_classical_cos2():
    nc = random_normal(2)
    B, H = 20.0, 3.0
    cr = th.CosineRuleCoefficients(nc, B, H)
    # beta = 0, theta = 0: C_y = (H/B) C_D, C_z = C_L, C_rx = -C_M (moment about A = -x)
    C0 = cr(0.0, 0.0)
    Cn = nc(0.0)
    assert np.allclose(C0, [0, H / B * Cn[0], Cn[2], -Cn[4], 0, 0])
    for b in np.deg2rad([10.0, 45.0, 80.0]):
        assert np.allclose(cr(b, 0.1), cr(0.0, 0.1) * np.cos(b) ** 2)
    C, Cb, Ct = cr.partials(0.4, 0.1)
    h = 1e-6
    assert np.allclose(Cb, (cr(0.4 + h, 0.1) - cr(0.4 - h, 0.1)) / (2 * h), atol=1e-7)
    assert np.allclose(Ct, (cr(0.4, 0.1 + h) - cr(0.4, 0.1 - h)) / (2 * h), atol=1e-7)


@SET
@given(st.integers(0, 1000), st.floats(-np.pi, np.pi), st.floats(-0.6, 0.6))
def test_Gw_Ls_conversion_and_its_partials(seed, b, t):
    tab = random_table(seed)
    C_Ls, Cb_Ls, Ct_Ls = tab.partials(b, t)
    C, Cb, Ct = th.coefficients_to_Gw(C_Ls, Cb_Ls, Ct_Ls, b, t)
    back = th.coefficients_to_Ls(C, Cb, Ct, b, t)
    for x, y in zip(back, (C_Ls, Cb_Ls, Ct_Ls)):
        assert np.allclose(x, y, atol=1e-12)
    h = 1e-6

    def cgw(bb, tt):
        return th.coefficients_to_Gw(*tab.partials(bb, tt), bb, tt)[0]

    assert np.allclose(Cb, (cgw(b + h, t) - cgw(b - h, t)) / (2 * h), atol=1e-6 * (1 + np.abs(Cb).max()))
    assert np.allclose(Ct, (cgw(b, t + h) - cgw(b, t - h)) / (2 * h), atol=1e-6 * (1 + np.abs(Ct).max()))


def test_normal_coefficients_derivative():
    nc = random_normal(4)
    C, D = nc.partials(0.2)
    h = 1e-6
    assert np.allclose(D, (nc(0.2 + h) - nc(0.2 - h)) / (2 * h), atol=1e-7)
    assert np.all(C[[1, 3, 5]] == 0)


def test_uniform_grid_fast_location_equals_bisection():
    tab = random_table(12)
    ref = random_table(12)
    ref._ub = ref._ut = False  # force the general (bisection) path
    assert tab._ub and tab._ut
    rng = np.random.default_rng(1)
    b = np.concatenate([rng.uniform(-4, 4, 2000), BETA_GRID, [np.pi, -np.pi]])
    edges = np.resize(THETA_GRID[[0, -1]], b.size - 2000)  # the table's theta limits, alternating
    t = np.concatenate([rng.uniform(THETA_GRID[0], THETA_GRID[-1], 2000), edges])
    for x, y in zip(tab.partials(b, t), ref.partials(b, t)):
        assert np.allclose(x, y, atol=1e-9)


def test_theta_outside_hold_is_explicit_and_warns():
    import warnings

    tab = random_table(3)
    held = th.CoefficientTable(tab.beta, tab.theta, tab.values, theta_outside="hold")
    t_hi = THETA_GRID[-1]
    with pytest.warns(th.SkewWindWarning, match="held"):
        C, Cb, Ct = held.partials([0.3, 0.3], [t_hi + 0.2, t_hi - 0.1])
    assert np.allclose(C[0], tab(0.3, t_hi)) and np.allclose(Cb[0], tab.partials(0.3, t_hi)[1])
    assert np.all(Ct[0] == 0) and np.allclose(Ct[1], tab.partials(0.3, t_hi - 0.1)[2])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        held(0.3, 0.0)  # inside: no warning
    with pytest.raises(ValueError, match="theta_outside"):
        th.CoefficientTable(tab.beta, tab.theta, tab.values, theta_outside="clip")


def test_values_of_is_the_checked_evaluation():
    """values_of (no input conversion, Forces3D's inner loop) gives __call__'s values bit for bit, and the
    same error for an inclination outside the table."""
    tab = random_table(5)
    rng = np.random.default_rng(2)
    b = rng.uniform(-4, 4, 300)
    t = rng.uniform(THETA_GRID[0], THETA_GRID[-1], 300)
    assert np.array_equal(tab.values_of(b, t), tab(b, t))
    assert np.array_equal(tab.values_of(b.reshape(3, 100), t.reshape(3, 100)), tab(b, t).reshape(3, 100, 6))
    with pytest.raises(ValueError, match="outside the coefficient table"):
        tab.values_of(b[:2], np.array([0.0, THETA_GRID[-1] + 0.1]))
