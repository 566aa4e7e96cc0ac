"""Scanlan derivatives: flat plate vs Theodorsen forces, conventions, measured tables."""

import numpy as np
import pytest

from skewwind_ros.flutter import (
    critical_speed_section,
    flat_plate_derivatives,
    load_derivative_csv,
    scanlan_to_paper,
    theodorsen,
)
from skewwind_ros.flutter.derivatives import NAMES, PAPER_FLIPPED, TabulatedDerivatives, write_derivative_csv
from skewwind_ros.flutter.flat_plate import theodorsen_complex_matrix

PI = np.pi


@pytest.mark.parametrize("a", [0.0, -0.2, 0.35])
def test_flutter_flat_plate_derivatives_reproduce_theodorsen_forces(a):
    """Scanlan's force expressions with these derivatives = Theodorsen's complex forces (h down, alpha up)."""
    B, rho, U = 2.0, 1.25, 15.0
    for K in np.geomspace(0.05, 20.0, 25):
        w = K * U / B
        d = flat_plate_derivatives(K, a)
        q = 0.5 * rho * U * U
        # L (down) and M (nose up) per unit h0, alpha0 from the module-docstring expressions, x' = i w x
        L = (
            q
            * B
            * np.array(
                [1j * K * w / U * d["H1"] + K**2 * d["H4"] / B, 1j * K * w * B / U * d["H2"] + K**2 * d["H3"]]
            )
        )
        M = (
            q
            * B
            * B
            * np.array(
                [1j * K * w / U * d["A1"] + K**2 * d["A4"] / B, 1j * K * w * B / U * d["A2"] + K**2 * d["A3"]]
            )
        )
        A = theodorsen_complex_matrix(w, U, B / 2, rho, a, 0.0, n_dof=2)
        np.testing.assert_allclose(L, A[0], rtol=1e-11)
        np.testing.assert_allclose(M, A[1], rtol=1e-11)


def test_flutter_flat_plate_derivatives_published_forms():
    """Simiu & Scanlan (1996), with k = b omega / U = K/2 (their flat-plate expressions)."""
    K = np.array([0.1, 0.5, 1.0, 3.0])
    k = K / 2
    C = theodorsen(k)
    F, G = C.real, C.imag
    d = flat_plate_derivatives(K)
    np.testing.assert_allclose(d["H1"], -PI / k * F)
    np.testing.assert_allclose(d["H2"], -PI / (4 * k) * (1 + F + 2 * G / k))
    np.testing.assert_allclose(d["H3"], -PI / (2 * k * k) * (F - k * G / 2))
    np.testing.assert_allclose(d["H4"], PI / 2 * (1 + 2 * G / k))
    np.testing.assert_allclose(d["A1"], PI / (4 * k) * F)
    np.testing.assert_allclose(d["A2"], -PI / (16 * k) * (1 - F - 2 * G / k))
    np.testing.assert_allclose(d["A3"], PI / (8 * k * k) * (k * k / 8 + F - k * G / 2))
    np.testing.assert_allclose(d["A4"], -PI / (4 * k) * G)
    for n in NAMES:
        if n[0] == "P" or n[1] in "56":
            np.testing.assert_array_equal(d[n], 0.0)
    assert set(d) == set(NAMES)


def test_flutter_scanlan_paper_conversion_flips_exactly_the_cross_terms():
    d = {n: np.float64(i + 1) for i, n in enumerate(NAMES)}
    p = scanlan_to_paper(d)
    for n in NAMES:
        assert p[n] == (-d[n] if n in PAPER_FLIPPED else d[n])
    back = scanlan_to_paper(p)
    assert all(back[n] == d[n] for n in NAMES)
    assert PAPER_FLIPPED == {"P2", "P3", "P5", "P6", "H5", "H6", "A5", "A6"}


def test_flutter_paper_convention_same_forces():
    """Forces in Ls (z up, rx = -alpha, y = p) from the paper's eqs. 68-69 with converted derivatives equal
    Scanlan's forces transformed to Ls, for arbitrary derivative values."""
    rng = np.random.default_rng(3)
    d = {n: rng.normal() for n in NAMES}
    p = scanlan_to_paper(d)
    B, rho, U, K = 3.0, 1.2, 20.0, 0.7
    q = 0.5 * rho * U * U
    # Scanlan in (p, h, alpha): rows D, L, M
    S_k = (
        q
        * K
        * K
        * np.array(
            [
                [d["P4"], d["P6"], B * d["P3"]],
                [d["H6"], d["H4"], B * d["H3"]],
                [B * d["A6"], B * d["A4"], B * B * d["A3"]],
            ]
        )
    )
    S_c = (
        0.5
        * rho
        * U
        * K
        * np.array(
            [
                [B * d["P1"], B * d["P5"], B * B * d["P2"]],
                [B * d["H5"], B * d["H1"], B * B * d["H2"]],
                [B * B * d["A5"], B * B * d["A1"], B**3 * d["A2"]],
            ]
        )
    )
    # paper eqs. 68-69 rows/cols (y, z, rx)
    P_k = (
        q
        * K
        * K
        * np.array(
            [
                [p["P4"], p["P6"], B * p["P3"]],
                [p["H6"], p["H4"], B * p["H3"]],
                [B * p["A6"], B * p["A4"], B * B * p["A3"]],
            ]
        )
    )
    P_c = (
        0.5
        * rho
        * U
        * K
        * np.array(
            [
                [B * p["P1"], B * p["P5"], B * B * p["P2"]],
                [B * p["H5"], B * p["H1"], B * B * p["H2"]],
                [B * B * p["A5"], B * B * p["A1"], B**3 * p["A2"]],
            ]
        )
    )
    # (y, z, rx) = S (p, h, alpha) with S = diag(1, -1, -1); forces transform the same way
    S = np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(S @ S_k @ S, P_k, atol=1e-12)
    np.testing.assert_allclose(S @ S_c @ S, P_c, atol=1e-12)


def _csv(tmp_path, body, name="t.csv"):
    p = tmp_path / name
    p.write_text(body)
    return p


def test_flutter_table_roundtrip_and_interpolation(tmp_path):
    Vr = np.linspace(1.0, 16.0, 16)
    path = write_derivative_csv(tmp_path / "fp.csv", Vr, flat_plate_derivatives, source="test")
    tab = load_derivative_csv(path)
    assert tab.source == "test"
    exact = flat_plate_derivatives(2 * PI / Vr)
    got = tab(2 * PI / Vr)
    for n in ("H1", "H2", "H3", "H4", "A1", "A2", "A3", "A4"):
        np.testing.assert_allclose(got[n], exact[n], atol=1e-6)
    assert np.all(got["P1"] == 0)
    # interpolation='linear' (the behaviour before issue 16): X linear in V_r between points
    lin = load_derivative_csv(path, interpolation="linear")
    mid = lin(2 * PI / 2.5)
    assert mid["H1"] == pytest.approx(0.5 * (got["H1"][1] + got["H1"][2]), rel=1e-12)
    # default: K X1 / K^2 X3 by PCHIP in V_r; closer to the analytic value between the points
    ex = flat_plate_derivatives(2 * PI / 2.5)
    new = tab(2 * PI / 2.5)
    for n in ("H1", "H2", "H3", "H4", "A1", "A2", "A3", "A4"):
        assert abs(new[n] - ex[n]) <= abs(mid[n] - ex[n]) + 1e-12, n
    with pytest.raises(ValueError, match="interpolation must be one of"):
        TabulatedDerivatives(V_r=tab.V_r, values=tab.values, interpolation="cubic")


def test_flutter_coarse_table_u_cr_error_before_and_after():
    """Issue 16: a coarse flat-plate table (V_r = 1, 2, 4, 6, 8, 10, 14, 20) against the analytic Theodorsen
    derivatives: linear interpolation of X under-predicts the section U_cr by about 1 %; PCHIP of K X1 and
    K^2 X3 is within 0.02 %. Also shape preservation: K H1 between two points stays between their values."""
    base = dict(m=15000.0, I=1.2e6, f_h=0.15, f_alpha=0.45, B=25.0, rho=1.25, U_max=130.0, n_speeds=40)
    exact = critical_speed_section(**base).U_cr
    Vr = np.array([1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 14.0, 20.0])
    fp = flat_plate_derivatives(2 * PI / Vr)
    vals = {n: fp[n] for n in ("H1", "H2", "H3", "H4", "A1", "A2", "A3", "A4")}
    err = {}
    for how in ("linear", "pchip"):
        tab = TabulatedDerivatives(V_r=Vr, values=vals, outside="hold", interpolation=how)
        err[how] = critical_speed_section(**base, derivatives=tab).U_cr / exact - 1.0
    assert -0.015 < err["linear"] < -0.007
    assert abs(err["pchip"]) < 2e-4
    tab = TabulatedDerivatives(V_r=Vr, values=vals, outside="hold")
    Vq = np.linspace(10.0, 14.0, 41)
    KH1 = 2 * PI / Vq * tab(2 * PI / Vq)["H1"]
    lo, hi = sorted((2 * PI / 10.0 * fp["H1"][5], 2 * PI / 14.0 * fp["H1"][6]))
    assert np.all((KH1 >= lo - 1e-12) & (KH1 <= hi + 1e-12))


def test_flutter_table_outside_range(tmp_path):
    tab = TabulatedDerivatives(
        V_r=np.array([2.0, 4.0, 8.0]),
        values={"H1": np.array([-1.0, -2.0, -4.0]), "H3": np.array([-0.5, -1.0, -3.0])},
    )
    with pytest.raises(ValueError, match=r"V_r=16 .*outside the table range \[2, 8\]"):
        tab(2 * PI / 16.0)
    with pytest.raises(ValueError, match="outside"):
        tab(2 * PI / 1.0)
    hold = TabulatedDerivatives(V_r=tab.V_r, values=tab.values, outside="hold")
    assert hold(2 * PI / 16.0)["H1"] == -4.0
    assert hold(2 * PI / 1.0)["H1"] == -1.0
    qs = TabulatedDerivatives(V_r=tab.V_r, values=tab.values, outside="quasi-steady")
    # K H1 and K^2 H3 constant beyond the last point
    K_end, K = 2 * PI / 8.0, 2 * PI / 24.0
    assert K * qs(K)["H1"] == pytest.approx(K_end * -4.0)
    assert K * K * qs(K)["H3"] == pytest.approx(K_end**2 * -3.0)
    with pytest.raises(ValueError, match="outside must be"):
        TabulatedDerivatives(V_r=tab.V_r, values=tab.values, outside="clip")


def test_flutter_table_bad_files(tmp_path):
    hdr = "# source: unit test\nV_r,H1,A2\n"
    p = _csv(tmp_path, hdr + "1,-0.5,0.1\n2,,0.2\n3,-1.5,0.3\n")
    with pytest.raises(ValueError, match=r"t.csv: column 'H1' is empty/NaN at line 4 \(V_r=2"):
        load_derivative_csv(p)
    filled = load_derivative_csv(p, on_nan="interpolate")
    assert filled(2 * PI / 2.0)["H1"] == pytest.approx(-1.0)
    p = _csv(tmp_path, hdr + "1,-0.5,0.1\n2,-1,0.2\n3,-1.5,nan\n", "end.csv")
    with pytest.raises(ValueError, match="end.csv: column 'A2' is empty/NaN at line 5.*at an end"):
        load_derivative_csv(p, on_nan="interpolate")
    p = _csv(tmp_path, hdr + "1,-0.5,0.1\n1,-1,0.2\n", "dup.csv")
    with pytest.raises(ValueError, match="duplicate V_r=1 "):
        load_derivative_csv(p)
    p = _csv(tmp_path, "V_r,H9\n1,2\n2,3\n", "unk.csv")
    with pytest.raises(ValueError, match="unknown column 'H9'"):
        load_derivative_csv(p)
    p = _csv(tmp_path, hdr + "1,-0.5,0.1\n2,abc,0.2\n", "txt.csv")
    with pytest.raises(ValueError, match="line 4, column 'H1': 'abc' is not a number"):
        load_derivative_csv(p)
    with pytest.raises(ValueError, match="strictly increasing"):
        TabulatedDerivatives(V_r=np.array([1.0, 1.0]), values={})
    with pytest.raises(ValueError, match="NaN"):
        TabulatedDerivatives(V_r=np.array([1.0, 2.0]), values={"H1": np.array([1.0, np.nan])})
    with pytest.raises(ValueError, match="K = B omega / U must be finite and > 0"):
        flat_plate_derivatives(-1.0)


def test_flutter_example_csv_in_config_loads():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "config" / "derivatives" / "flat_plate_theodorsen.csv"
    tab = load_derivative_csv(path)
    assert "Theodorsen" in tab.source
    Vr = tab.V_r
    exact = flat_plate_derivatives(2 * PI / Vr)
    np.testing.assert_allclose(tab(2 * PI / Vr)["A2"], exact["A2"], atol=2e-6)
