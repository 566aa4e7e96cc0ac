"""Separation-class spectra (structure/separation.py): eq. 139 summed over classes equals the dense blocks."""

from __future__ import annotations

import numpy as np
import pytest

from skewwind_ros.structure import buffeting_response_fd, modal_model, separation
from skewwind_ros.structure.separation import SeparationSpectra

U = 30.0


def _davenport(br, C=(10.0, 6.5, 3.0)):
    d = np.linalg.norm(br.mid[:, None, :] - br.mid[None, :, :], axis=-1)
    C = np.asarray(C)[None, :, None]

    def values(f, du):
        Sa = 4 * 150.0 / U / (1 + 6 * f * 150.0 / U) ** (5 / 3)
        return Sa[:, None, None] * np.exp(-(C / U) * f[:, None, None] * du[None, None])

    return d, SeparationSpectra.from_separations(d, values)


def test_dense_blocks_equal_the_direct_formula():
    mm = modal_model("hardanger_imported_modes")
    d, S = _davenport(mm.bridge)
    assert S._toeplitz is not None and S.n_classes == mm.bridge.n_el  # a uniformly divided girder
    f = np.array([0.002, 0.1, 0.7])
    got = S(f)
    want = 4 * 150.0 / U / (1 + 6 * f[:, None, None, None] * 150.0 / U) ** (5 / 3) * np.exp(
        -(np.array([10.0, 6.5, 3.0])[None, :, None, None] / U) * f[:, None, None, None] * d[None, None])
    np.testing.assert_allclose(got, want, rtol=1e-8, atol=0)
    object.__setattr__(S, "_toeplitz", None)  # the general gather gives the same blocks
    np.testing.assert_array_equal(S(f), got)


def test_modal_basis_is_the_sum_over_each_class_for_any_classes():
    rng = np.random.default_rng(1)
    n, nm, K = 12, 5, 7
    c = rng.integers(0, K, size=(n, n))
    c = np.triu(c) + np.triu(c, 1).T  # symmetric, not Toeplitz
    S = SeparationSpectra(c, lambda f: np.ones((f.size, 3, K)), K)
    assert S._toeplitz is None
    Wt = rng.normal(size=(2, nm, n))
    M = separation.modal_basis(S, Wt).reshape(2, K, -1)
    tu = np.triu_indices(nm)
    for comp in range(2):
        for k in range(K):
            want = Wt[comp] @ (c == k).astype(float) @ Wt[comp].T
            np.testing.assert_allclose(M[comp, k], want[tu], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("toeplitz", [True, False])
def test_fd_through_the_classes_equals_the_dense_blocks(toeplitz, monkeypatch):
    mm = modal_model("hardanger_imported_modes")
    rng = np.random.default_rng(3)
    A = rng.normal(size=(mm.bridge.n_el, 6, 3)) * 100
    nm = mm.n_modes
    Kae, Cae = rng.normal(size=(nm, nm)) * 1e-3, rng.normal(size=(nm, nm)) * 1e-3
    _, S = _davenport(mm.bridge)
    if not toeplitz:
        object.__setattr__(S, "_toeplitz", None)
    f = np.linspace(0.005, 0.6, 300)
    assert separation.pays(S, nm, 3, f.size)
    calls = []
    basis = separation.modal_basis
    monkeypatch.setattr(separation, "modal_basis", lambda *a: calls.append(1) or basis(*a))
    r_sep = buffeting_response_fd(mm, A, S, f, K_ae=Kae, C_ae=Cae)
    assert calls == [1]  # the class path was taken
    r_dense = buffeting_response_fd(mm, A, lambda fc: S(fc), f, K_ae=Kae, C_ae=Cae)
    assert calls == [1]
    np.testing.assert_allclose(r_sep.std_nodes, r_dense.std_nodes, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(r_sep.std_nodes_acc, r_dense.std_nodes_acc, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(r_sep.S_qq, r_dense.S_qq, rtol=1e-9, atol=1e-12 * np.abs(r_dense.S_qq).max())
    # uncoupled modes (no self-excited terms: the diagonal path), same answer
    u_sep = buffeting_response_fd(mm, A, S, f).std_nodes
    u_dense = buffeting_response_fd(mm, A, lambda fc: S(fc), f).std_nodes
    np.testing.assert_allclose(u_sep, u_dense, rtol=1e-10, atol=1e-14)
    assert calls == [1, 1]
    # a component that carries no load gets no product, same answer
    A0 = A.copy()
    A0[..., 1] = 0.0
    r0s = buffeting_response_fd(mm, A0, S, f, K_ae=Kae, C_ae=Cae)
    r0d = buffeting_response_fd(mm, A0, lambda fc: S(fc), f, K_ae=Kae, C_ae=Cae)
    np.testing.assert_allclose(r0s.std_nodes, r0d.std_nodes, rtol=1e-10, atol=1e-14)


def test_few_frequencies_or_frequency_dependent_loads_use_the_dense_blocks(monkeypatch):
    mm = modal_model("hardanger_imported_modes")
    A = np.random.default_rng(2).normal(size=(mm.bridge.n_el, 6, 3))
    _, S = _davenport(mm.bridge)
    monkeypatch.setattr(separation, "modal_basis", lambda *a: pytest.fail("class path taken"))
    f = np.array([0.05, 0.1])
    assert not separation.pays(S, mm.n_modes, 3, f.size)
    r = buffeting_response_fd(mm, A, S, f)
    assert np.all(np.isfinite(r.std_nodes))
    buffeting_response_fd(mm, np.broadcast_to(A, (f.size, *A.shape)), S, f)  # admittance-like (n_f, ...)


def test_subnormal_values_are_flushed_to_zero():
    S = SeparationSpectra(np.zeros((2, 2), int), lambda f: np.full((f.size, 3, 1), 1e-310), 1)
    assert np.all(S.class_values(np.array([0.1])) == 0.0)


def test_bad_input():
    with pytest.raises(ValueError, match="symmetric"):
        SeparationSpectra(np.array([[0, 1], [0, 0]]), lambda f: None, 2)
    with pytest.raises(ValueError, match="square"):
        SeparationSpectra(np.zeros((2, 3), int), lambda f: None, 1)
    with pytest.raises(ValueError, match="integer"):
        SeparationSpectra(np.zeros((2, 2)), lambda f: None, 1)
    with pytest.raises(ValueError, match="finite"):
        SeparationSpectra.from_separations(np.array([[0.0, np.nan], [np.nan, 0.0]]), lambda f, d: None)
    f = np.array([0.1, 0.2])
    S = SeparationSpectra(np.zeros((2, 2), int), lambda f: np.ones((f.size, 3, 2)), 1)
    with pytest.raises(ValueError, match=r"expected \(2, 3, 1\)"):
        S(f)
    S = SeparationSpectra(np.zeros((2, 2), int), lambda f: np.full((f.size, 3, 1), 1 + 1j), 1)
    with pytest.raises(ValueError, match="quad-spectra"):
        S(f)
    S = SeparationSpectra(np.zeros((2, 2), int), lambda f: np.where(f[:, None, None] > 0.15, np.nan, 1.0)
                          * np.ones((1, 3, 1)), 1)
    with pytest.raises(ValueError, match=r"NaN/inf at frequencies \[0.2\]"):
        S(f)



def test_prebuilt_basis_scaled_by_s_squared_and_refused_for_other_loads():
    """``separation_basis`` once, then ``basis.scaled(s)`` for buffeting matrices ``s A``: W is linear in A
    (eq. 141), M quadratic (eq. 139). Scale 1 is the call's own basis bit for bit; another scale equals the
    rebuilt basis to round-off; a basis of other loads or classes is refused."""
    from skewwind_ros.structure.frequency import separation_basis

    mm = modal_model("hardanger_imported_modes")
    rng = np.random.default_rng(4)
    A = rng.normal(size=(mm.bridge.n_el, 6, 3)) * 100
    A[..., 1] = 0.0  # a component without load (no product for it, also in the basis)
    nm = mm.n_modes
    Kae, Cae = rng.normal(size=(nm, nm)) * 1e-3, rng.normal(size=(nm, nm)) * 1e-3
    _, S = _davenport(mm.bridge)
    f = np.linspace(0.005, 0.6, 300)
    b = separation_basis(mm, A, S)
    assert b.active == (0, 2) and b.scale == 1.0
    own = buffeting_response_fd(mm, A, S, f, K_ae=Kae, C_ae=Cae)
    got = buffeting_response_fd(mm, A, S, f, K_ae=Kae, C_ae=Cae, basis=b)
    for name in ("std_nodes", "std_nodes_acc", "S_qq"):
        np.testing.assert_array_equal(getattr(got, name), getattr(own, name))
    s = 1.7
    ref = buffeting_response_fd(mm, s * A, S, f, K_ae=Kae, C_ae=Cae)
    sc = buffeting_response_fd(mm, s * A, S, f, K_ae=Kae, C_ae=Cae, basis=b.scaled(s))
    np.testing.assert_allclose(sc.std_nodes, ref.std_nodes, rtol=1e-13, atol=1e-14 * ref.std_nodes.max())
    np.testing.assert_allclose(sc.S_qq, ref.S_qq, rtol=1e-12, atol=1e-13 * np.abs(ref.S_qq).max())
    with pytest.raises(ValueError, match="not scale x those the basis was built for"):
        buffeting_response_fd(mm, 2 * A, S, f, basis=b)  # the scale forgotten
    A2 = A.copy()
    A2[:, :, 0] *= 1.01
    with pytest.raises(ValueError, match="not scale x those"):
        buffeting_response_fd(mm, A2, S, f, basis=b)  # another direction's loads
    with pytest.raises(ValueError, match="other loaded components"):
        buffeting_response_fd(mm, rng.normal(size=A.shape), S, f, basis=b)
    with pytest.raises(ValueError, match="another separation class table"):
        buffeting_response_fd(mm, A, SeparationSpectra(np.zeros_like(S.classes), S.values, 1), f, basis=b)
    with pytest.raises(ValueError, match="not a SeparationSpectra"):
        buffeting_response_fd(mm, A, lambda fc: S(fc), f, basis=b)
    with pytest.raises(ValueError, match="frequency-dependent"):
        buffeting_response_fd(mm, np.broadcast_to(A, (f.size, *A.shape)), S, f, basis=b)
    with pytest.raises(ValueError, match="factor > 0"):
        b.scaled(float("nan"))
    with pytest.raises(ValueError, match="must be a SeparationSpectra"):
        separation_basis(mm, A, lambda fc: S(fc))
