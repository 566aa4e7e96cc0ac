"""Spreading of per-unit-length element loads and aeroelastic matrices over 12-DOF elements (eqs. 131-135).

Load rule (documented, used everywhere in the structure package)
-----------------------------------------------------------------
* Element loads ``f_el (n_el, 6)`` are **per unit length** in Gs [N/m, N m/m], constant over the element
  (the value at the element midpoint, as the theory evaluates them). The element load is ``F = L f``
  (eq. 34).
* The motion of a point at position ``xi`` in [0, 1] of an element is interpolated **linearly** in all six
  components between the two end nodes: ``Delta(xi) = (1 - xi) Delta_1 + xi Delta_2``.
* Consistent nodal loads of a constant ``f`` for that interpolation are ``L f / 2`` at each end node
  (no end moments): generalised modal force ``Q = sum_e L_e phi_mid,e^T f_e`` with
  ``phi_mid = (phi_1 + phi_2) / 2``.
* Aeroelastic matrices ``K_AE_el, C_AE_el (n_el, 6, 6)`` per unit length in Gs, with the sign of eqs. 132-135
  (they are **added** to K_S and C_S: ``K_AE_el = -T_GsGw A_Delta,Gw T_GwGs``, ``C_AE_el = -T_GsGw
  A_Deltadot,Gw T_GwGs``; eqs. 134-135 without the factor L, which the spreading supplies). The consistent
  12 x 12 element matrix for the linear interpolation is ``L [[k/3, k/6], [k/6, k/3]]``; it is evaluated
  exactly by 2-point Gauss quadrature along the element. ``rule='lumped'`` instead puts ``L k / 2`` at
  each node (quadrature at the nodes), which is what many buffeting codes do. ``rule='midpoint'`` evaluates
  the motion at the element midpoint: ``L phi_mid^T k phi_mid`` (element matrix ``L k / 4`` in all four
  blocks). **The midpoint rule is the default: it is the exact linearisation of non-linear element loads
  computed from the midpoint motion and spread by the load rule above** (what a time-domain twin does with
  eqs. 52-54), so linearised and non-linear runs agree to first order; 'consistent' is the variationally
  consistent choice for the linear interpolation (they differ by O(L^2) terms, ~0.2 % for 25 m elements).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from skewwind_ros import theory as th

_GAUSS = np.array([0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)])


def _quad_points(rule: str) -> np.ndarray:
    if rule == "consistent":
        return _GAUSS
    if rule == "lumped":
        return np.array([0.0, 1.0])
    if rule == "midpoint":
        return np.array([0.5, 0.5])
    raise ValueError(f"rule must be 'consistent', 'lumped' or 'midpoint', got {rule!r}")


def _phi_quad(modal, rule: str) -> np.ndarray:
    """Weighted mode shapes at the 2 quadrature points, ``(n_el, 2, 6, nm)``, times sqrt(L/2)."""
    key = ("phi_quad", rule)
    if key not in modal._cache:
        br = modal.bridge
        a, b = modal.phi[br.conn[:, 0]], modal.phi[br.conn[:, 1]]
        xi = _quad_points(rule)
        pq = a[:, None] + xi[None, :, None, None] * (b - a)[:, None]
        modal._cache[key] = pq * np.sqrt(br.L / 2)[:, None, None, None]
    return modal._cache[key]


def _check_el(name: str, arr, n_el: int, tail: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(arr)
    if a.ndim < 1 + len(tail) or a.shape[-len(tail) - 1:] != (n_el, *tail):
        raise ValueError(f"{name}: expected shape (..., {n_el}, {', '.join(map(str, tail))}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN/inf")
    return a


def modal_aero_matrices(modal, K_AE_el, C_AE_el=None, rule: str = "midpoint"):
    """Modal aeroelastic stiffness and damping from per-element matrices (eqs. 132-135).

    Parameters
    ----------
    modal : ModalModel
    K_AE_el, C_AE_el : array ``(..., n_el, 6, 6)``
        Per-unit-length aerodynamic stiffness [N/m^2, ...] and damping [N s/m^2, ...] in Gs, sign of eqs.
        134-135 (added to the structural matrices). Leading axes (e.g. frequencies) are kept. ``C_AE_el``
        may be None.
    rule : 'consistent' | 'lumped' | 'midpoint'
        See module docstring.

    Returns
    -------
    Kae, Cae : ``(..., nm, nm)`` modal matrices (Cae is None if ``C_AE_el`` is None); complex input gives
        complex output.
    """
    n_el = modal.bridge.n_el
    pq = _phi_quad(modal, rule)
    nm = modal.n_modes
    A = pq.reshape(n_el * 2 * 6, nm)

    def one(k):
        k = _check_el("K_AE_el/C_AE_el", k, n_el, (6, 6))
        kb = k[..., :, None, :, :]  # (..., n_el, 1, 6, 6)
        kphi = kb @ pq  # (..., n_el, 2, 6, nm)
        lead = k.shape[:-3]
        return A.T @ kphi.reshape(*lead, n_el * 12, nm)

    Kae = one(K_AE_el)
    Cae = None if C_AE_el is None else one(C_AE_el)
    return Kae, Cae


def global_aero_matrix(bridge, k_el, rule: str = "midpoint") -> sp.csr_matrix:
    """Global sparse ``(n_dof, n_dof)`` matrix in Gs from per-unit-length ``k_el (n_el, 6, 6)``."""
    k = _check_el("k_el", k_el, bridge.n_el, (6, 6))
    if k.ndim != 3:
        raise ValueError(f"k_el: expected (n_el, 6, 6), got {k.shape}")
    xi = _quad_points(rule)
    w = np.stack([1 - xi, xi], axis=1)  # (2 points, 2 nodes)
    c = (w.T @ w) / 2  # (2, 2): sum_g w_ga w_gb / 2
    blocks = bridge.L[:, None, None, None, None] * c[None, :, :, None, None] * k[:, None, None]
    blocks = blocks.transpose(0, 1, 3, 2, 4).reshape(bridge.n_el, 12, 12)
    dofs = (6 * bridge.conn[:, :, None] + np.arange(6)).reshape(bridge.n_el, 12)
    rows = np.broadcast_to(dofs[:, :, None], blocks.shape).ravel()
    cols = np.broadcast_to(dofs[:, None, :], blocks.shape).ravel()
    n = bridge.n_dof
    return sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def load_projection(modal) -> tuple[np.ndarray, np.ndarray]:
    """The element-load -> modal-force projection as ``(Phi, L)``: ``Q = Phi^T (L f_el).ravel()``.

    ``Phi (n_el * 6, nm)`` the midpoint mode shapes (``phi_mid`` flattened, contiguous), ``L (n_el, 1)``
    the element lengths [m]. The one home of the projection: :func:`modal_forces` and the integrator
    (:class:`~skewwind_ros.structure.integrate.ModalIntegrator`) apply it, and a consumer of the element
    midpoint motion (``Phi q``, e.g. the twin's structure stage) reads the same matrix. Cached on the model.
    """
    key = "load_projection"
    if key not in modal._cache:
        br = modal.bridge
        Phi = np.ascontiguousarray(modal.phi_mid.reshape(br.n_el * 6, modal.n_modes), dtype=float)
        modal._cache[key] = (Phi, np.asarray(br.L, dtype=float).reshape(-1, 1))
    return modal._cache[key]


def modal_load_matrix(modal) -> np.ndarray:
    """``G (n_el * 6, nm) = L phi_mid`` with ``Q = G^T f_el.ravel()`` (the matrix of :func:`modal_forces`,
    equal to its projection to round-off: for consumers that need the explicit matrix)."""
    key = "G_load"
    if key not in modal._cache:
        br = modal.bridge
        G = br.L[:, None, None] * modal.phi_mid  # (n_el, 6, nm)
        modal._cache[key] = np.ascontiguousarray(G.reshape(br.n_el * 6, modal.n_modes))
    return modal._cache[key]


def project_loads(Phi: np.ndarray, L: np.ndarray, f: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``Q (..., nm) = Phi^T (L f).ravel()`` for checked element loads ``f (..., n_el, 6)`` and ``(Phi, L)``
    of :func:`load_projection` (no input checks: for inner loops). ``out`` (..., n_el, 6), optional work
    array for ``L f`` (no allocation per call)."""
    Lf = np.multiply(f, L, out=out)
    return Lf.reshape(*Lf.shape[:-2], -1) @ Phi


def modal_forces(modal, f_el) -> np.ndarray:
    """Generalised (modal) forces from element loads per unit length.

    Parameters
    ----------
    f_el : array ``(..., n_el, 6)`` in Gs [N/m, N m/m], e.g. ``(n_el, 6)`` or ``(n_t, n_el, 6)``.

    Returns
    -------
    Q : ``(..., nm)`` [N m per unit q], ``Q = sum_e L_e phi_mid,e^T f_e`` (:func:`project_loads`).
    """
    f = _check_el("f_el", f_el, modal.bridge.n_el, (6,))
    return project_loads(*load_projection(modal), f)


def nodal_loads(bridge, f_el) -> np.ndarray:
    """Consistent nodal loads ``(..., n_nodes, 6)`` [N, N m] from per-unit-length ``f_el (..., n_el, 6)``."""
    f = _check_el("f_el", f_el, bridge.n_el, (6,))
    half = 0.5 * bridge.L[:, None] * f
    out = np.zeros(f.shape[:-2] + (bridge.n_nodes, 6), dtype=f.dtype)
    out[..., :-1, :] += half
    out[..., 1:, :] += half
    if not np.array_equal(bridge.conn[:, 0], np.arange(bridge.n_el)):
        raise ValueError("nodal_loads assumes a chain girder")
    return out


def modal_buffeting_matrix(modal, P_el) -> np.ndarray:
    """Modal turbulence-to-force matrix ``W (..., nm, n_el, 3)`` from ``P_el (..., n_el, 6, 3)``.

    ``P_el`` maps the turbulence ``a = (u, v, w)`` at each element to Gs forces per unit length
    (``T_GsGw A_b,Gw``, eq. 141 without L). Then ``Q = sum_e W[:, e, :] a_e`` (modal forces).
    """
    br = modal.bridge
    P = _check_el("P_el", P_el, br.n_el, (6, 3))
    Gm = br.L[:, None, None] * modal.phi_mid  # (n_el, 6, nm)
    return np.einsum("eai,...eac->...iec", Gm, P, optimize=True)


@dataclass
class WindElementMatrices:
    """Per-element linearised wind matrices of the theory core, rotated to Gs (per unit length).

    Attributes
    ----------
    T_GsGw : (n_el, 3, 3) mean-wind frame of each element (inhomogeneous wind allowed).
    A_b : (n_el, 6, 3) buffeting matrix in Gs: ``T_GsGw A_b,Gw`` (eq. 141 without L), input (u, v, w) in Gw.
    f_mean : (n_el, 6) mean wind load per unit length in Gs (eq. 39) [N/m, N m/m].
    K_AE, C_AE : (n_el, 6, 6) aeroelastic stiffness and damping per unit length in Gs (eqs. 134-135).
    beta, theta : (n_el,) local mean yaw and inclination [rad].
    """

    T_GsGw: np.ndarray
    A_b: np.ndarray
    f_mean: np.ndarray
    K_AE: np.ndarray
    C_AE: np.ndarray
    beta: np.ndarray
    theta: np.ndarray


def wind_element_matrices(bridge, U, beta_G, theta_G=0.0, coeffs=None, rho: float = 1.25,
                          approach: str = "3d") -> WindElementMatrices:
    """Linearised wind matrices of every element from the theory core, as functions of the mean wind.

    Parameters
    ----------
    bridge : Bridge
    U : float or (n_el,) mean wind speed at each element [m/s] (inhomogeneous wind: per element).
    beta_G, theta_G : float or (n_el,) global yaw and inclination of the mean wind [rad] (eq. 10).
    coeffs : coefficient model (3D: ``CoefficientTable``; 2D: ``NormalCoefficients``); default: the
        bridge's aerodynamic section loaded with ``theory.load_coefficients`` (one section id for all).
    approach : '3d' (eqs. 51, 59-64) or '2d' (eqs. 101, 113-117).
    """
    n = bridge.n_el
    bG = np.broadcast_to(np.asarray(beta_G, dtype=float), (n,))
    tG = np.broadcast_to(np.asarray(theta_G, dtype=float), (n,))
    T_GwGs = th.T_GwGs(bG, tG)
    T_LsGw = th.T_LsGw(bridge.T_LsGs, T_GwGs)
    ids = np.unique(bridge.aero_section)
    if coeffs is None:
        if ids.size != 1:
            raise ValueError(f"bridge {bridge.id!r} has several aerodynamic sections {ids.tolist()}: "
                             "pass coeffs")
        coeffs = th.load_coefficients(str(ids[0])) if approach == "3d" else th.load_normal_coefficients(
            str(ids[0]))
    Uv = np.broadcast_to(np.asarray(U, dtype=float), (n,))
    if approach == "3d":
        em = th.element_matrices_3d(coeffs, T_LsGw, Uv, bridge.B, rho)
    elif approach == "2d":
        em = th.element_matrices_2d(coeffs, T_LsGw, Uv, bridge.B, bridge.H, rho)
    else:
        raise ValueError(f"approach must be '3d' or '2d', got {approach!r}")
    T_GsGw = np.swapaxes(T_GwGs, -1, -2)
    K, C = th.aeroelastic_matrices(em.A_Delta, em.A_Deltadot, T_GsGw)
    T6 = th.block6(T_GsGw)
    beta, theta = th.mean_angles(T_LsGw)
    return WindElementMatrices(T_GsGw=T_GsGw, A_b=T6 @ em.A_b, f_mean=np.einsum("eij,ej->ei", T6, em.f_mean),
                               K_AE=K, C_AE=C, beta=beta, theta=theta)
