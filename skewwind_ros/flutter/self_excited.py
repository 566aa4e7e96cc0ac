"""Self-excited forces along a bridge girder for multimode flutter (skew-wind paper eqs. 59-69, 134-135).

All models give ``matrices(lam, omega) -> (K_AE_el, C_AE_el)``, (..., n_el, 6, 6) per unit length in Gs with
the sign of eqs. 134-135 (``K_AE = -T_GsGw A_Delta,Gw T_GwGs``), for a REFERENCE wind field (speed ``U_ref``
per element, directions fixed) scaled by ``lambda``:

* :class:`QuasiSteadySE` -- frequency independent, ``K_AE = lambda^2 K1``, ``C_AE = lambda C1``; built by
  :func:`quasi_steady_3d` (the 3D skew-wind approach, eqs. 59-64 through :mod:`skewwind_ros.theory`) or
  :func:`quasi_steady_2d` (the 2D(+1D) normal-projection approach, sec. 4).
* :class:`DerivativeSE` -- Scanlan derivatives (flat plate, tables ...) at each element's reduced frequency
  ``K_e = B_e omega / (lambda U_ref,e)`` (eqs. 65-69), iterated with omega by the p-k method.

The solver that uses them is :mod:`.bridge`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skewwind_ros import theory
from skewwind_ros.flutter.derivatives import scanlan_to_paper

__all__ = ["QuasiSteadySE", "DerivativeSE", "quasi_steady_3d", "quasi_steady_2d"]


@dataclass(frozen=True)
class QuasiSteadySE:
    """Frequency-independent self-excited forces ``K_AE = lam^2 K1``, ``C_AE = lam C1`` (eqs. 59-64, 134-135).

    K1, C1 : (n_el, 6, 6) per unit length in Gs for the reference wind field (lambda = 1).
    U_ref : (n_el,) reference speeds [m/s]; B: deck width(s) [m] (for reduced frequencies in reports); name:
    for reports; notes: modelling notes (e.g. elements where the 2D approach is undefined).
    """

    K1: np.ndarray
    C1: np.ndarray
    U_ref: np.ndarray
    B: np.ndarray | float = 1.0
    name: str = "quasi-steady"
    notes: tuple[str, ...] = ()
    frequency_dependent: bool = False

    def matrices(self, lam: float, omega: float):
        return lam * lam * self.K1, lam * self.C1


def _wind_frames(T_LsGs, U, beta_G, theta_G):
    T_LsGs = np.asarray(T_LsGs, float)
    n_el = T_LsGs.shape[0]
    U = np.broadcast_to(np.asarray(U, float), (n_el,)).copy()
    if np.any(~(U > 0)):
        raise ValueError(f"wind field: mean speeds U must be > 0 on every element, got min {np.min(U)!r}")
    bG = np.broadcast_to(np.asarray(beta_G, float), (n_el,))
    tG = np.broadcast_to(np.asarray(theta_G, float), (n_el,))
    if not (np.all(np.isfinite(bG)) and np.all(np.isfinite(tG))):
        raise ValueError("wind field: beta_G / theta_G contain NaN")
    T_GwGs = theory.T_GwGs(bG, tG)
    return T_LsGs, U, T_GwGs, theory.T_LsGw(T_LsGs, T_GwGs)


def quasi_steady_3d(T_LsGs, coeffs, U, beta_G, theta_G, B, rho: float = 1.25) -> QuasiSteadySE:
    """3D quasi-steady skew-wind self-excited forces (eqs. 59-64 -> 134-135) for a reference wind field.

    Parameters
    ----------
    T_LsGs : (n_el, 3, 3) element frames.
    coeffs : coefficient model with ``partials(beta, theta)`` (:mod:`skewwind_ros.theory`).
    U : float or (n_el,) reference mean speeds [m/s] (inhomogeneous allowed).
    beta_G, theta_G : float or (n_el,) global mean wind direction and inclination [rad] (eq. 10).
    B : float or (n_el,) deck width [m].
    rho : air density [kg/m^3].
    """
    T_LsGs, U, T_GwGs, T_LsGw = _wind_frames(T_LsGs, U, beta_G, theta_G)
    em = theory.element_matrices_3d(coeffs, T_LsGw, U, B, rho)
    K, C = theory.aeroelastic_matrices(em.A_Delta, em.A_Deltadot, np.swapaxes(T_GwGs, -1, -2))
    # per unit speed scale: A_Delta ~ U^2, A_Deltadot ~ U
    return QuasiSteadySE(
        K1=K,
        C1=C,
        U_ref=U,
        B=np.broadcast_to(np.asarray(B, float), U.shape).copy(),
        name="3D quasi-steady (skew wind, eqs. 59-64)",
    )


def axial_elements(T_LsGw: np.ndarray) -> np.ndarray:
    """(n_el,) bool: elements within the theory's margin of beta = +-90 deg (wind along the deck), where the
    2D linearisation is undefined."""
    beta, _ = theory.mean_angles(T_LsGw)
    return np.abs(np.abs(np.mod(beta + np.pi, 2 * np.pi) - np.pi) - np.pi / 2) < 1.001 * theory.BETA_MARGIN_2D


def axial_note(count: int) -> str:
    """The 2D approach's note for ``count`` elements left without self-excited forces."""
    return (f"2D approach undefined within {np.rad2deg(theory.BETA_MARGIN_2D):.3g} deg of axial wind: "
            f"{count} element(s) without self-excited forces")


def quasi_steady_2d(T_LsGs, normal, U, beta_G, theta_G, B, H, rho: float = 1.25, C_x=None) -> QuasiSteadySE:
    """2D(+1D) normal-projection self-excited forces (sec. 4, eqs. 79-130 -> 134-135).

    ``normal`` is a normal-wind coefficient model (``partials(theta_yz)``), ``H`` the deck depth [m] (drag
    reference), ``C_x`` an optional axial coefficient (+1D). Elements within the theory's margin of
    beta = +-90 deg (wind along the deck), where the 2D linearisation is undefined, get zero matrices; they
    are listed in ``notes`` (their normal wind component is ~0 there, and so are their 2D forces).
    """
    T_LsGs, U, T_GwGs, T_LsGw = _wind_frames(T_LsGs, U, beta_G, theta_G)
    n_el = U.size
    near = axial_elements(T_LsGw)
    ok = ~near
    K = np.zeros((n_el, 6, 6))
    C = np.zeros((n_el, 6, 6))
    notes = [axial_note(int(near.sum()))] if np.any(near) else []
    if np.any(ok):
        Bv = np.broadcast_to(np.asarray(B, float), (n_el,))[ok]
        Hv = np.broadcast_to(np.asarray(H, float), (n_el,))[ok]
        Cx = None if C_x is None else np.broadcast_to(np.asarray(C_x, float), (n_el,))[ok]
        em = theory.element_matrices_2d(normal, T_LsGw[ok], U[ok], Bv, Hv, rho, C_x=Cx)
        K[ok], C[ok] = theory.aeroelastic_matrices(em.A_Delta, em.A_Deltadot, np.swapaxes(T_GwGs[ok], -1, -2))
    return QuasiSteadySE(
        K1=K,
        C1=C,
        U_ref=U,
        B=np.broadcast_to(np.asarray(B, float), U.shape).copy(),
        name="2D normal projection (sec. 4)",
        notes=tuple(notes),
    )


@dataclass(frozen=True)
class DerivativeSE:
    """Self-excited forces from Scanlan derivatives along the girder (eqs. 65-69, 134-135).

    Parameters
    ----------
    derivatives : Derivatives or callable K -> mapping (Scanlan convention, :mod:`.derivatives`), evaluated
        with an (n_el,) array of reduced frequencies.
    B : (n_el,) deck width [m].
    U_ref : (n_el,) reference speed normal to the deck [m/s] (the derivative's U).
    U_mean : (n_el,) optional mean speed (for reports; default U_ref).
    T_GsLs : (n_el, 3, 3) element frames with local y pointing DOWNWIND (use :meth:`from_wind`).
    rho : air density [kg/m^3].
    """

    derivatives: object
    B: np.ndarray
    U_ref: np.ndarray
    T_GsLs: np.ndarray
    rho: float = 1.25
    name: str = "Scanlan derivatives"
    notes: tuple[str, ...] = ()
    U_mean: np.ndarray | None = None

    @property
    def frequency_dependent(self) -> bool:
        return bool(getattr(self.derivatives, "frequency_dependent", True))

    @classmethod
    def from_wind(cls, derivatives, T_LsGs, B, U, beta_G, theta_G=0.0, rho: float = 1.25) -> DerivativeSE:
        """Derivatives driven by the mean wind component normal to each element, U_yz (eq. 79).

        Where the wind blows towards -y, the element frame is turned by pi about z so that the derivative
        frame has the wind on its windward (-y) side (a deck symmetric about its centre line is assumed).
        """
        T_LsGs, U, T_GwGs, T_LsGw = _wind_frames(T_LsGs, U, beta_G, theta_G)
        U_Ls = np.einsum("eij,j->ei", T_LsGw, np.array([1.0, 0.0, 0.0])) * U[:, None]
        U_yz = np.hypot(U_Ls[:, 1], U_Ls[:, 2])
        if np.any(U_yz <= 1e-6 * U):
            raise ValueError(
                "DerivativeSE.from_wind: the wind is along the deck axis on some element "
                "(no normal component); derivatives are undefined there"
            )
        flip = np.where(U_Ls[:, 1] < 0, -1.0, 1.0)
        T_GsLs = np.swapaxes(T_LsGs, -1, -2) * np.stack([flip, flip, np.ones_like(flip)], -1)[:, None, :]
        n_el = U.size
        return cls(
            derivatives,
            np.broadcast_to(np.asarray(B, float), (n_el,)).copy(),
            U_yz,
            T_GsLs,
            rho,
            name=getattr(derivatives, "name", "Scanlan derivatives"),
            U_mean=U,
        )

    @property
    def single_K(self) -> float | None:
        """``B_e / U_ref,e`` if it is the same on every element (then all elements share one K), else None."""
        r = self.B / self.U_ref
        return float(r[0]) if np.allclose(r, r[0], rtol=1e-12, atol=0.0) else None

    def unit_basis(self):
        """Per-derivative element matrices at omega = 1: ``K_AE = omega^2 sum_n d_n Kn``,
        ``C_AE = omega sum_n d_n Cn`` (eqs. 68-69: U^2 K^2 = B^2 omega^2 and U K = B omega, so with one K
        for all elements only the 18 derivative values depend on the frequency). All 18 in one vectorised
        pass; returns ``{name: (Kn, Cn)}`` with (n_el, 6, 6) arrays."""
        Kn, Cn = self.unit_basis_stacked()
        return {n: (Kn[i], Cn[i]) for i, n in enumerate(theory.FLUTTER_DERIVATIVE_NAMES)}

    def unit_basis_stacked(self):
        """:meth:`unit_basis` as two (18, n_el, 6, 6) arrays in the order of ``FLUTTER_DERIVATIVE_NAMES``."""
        names = theory.FLUTTER_DERIVATIVE_NAMES
        eye = np.eye(len(names))[:, :, None]  # (18, 18, 1): derivative i = 1 in problem i
        AD, ADd = theory.scanlan_matrices({n: eye[:, j] for j, n in enumerate(names)}, self.U_ref, self.B,
                                          self.B / self.U_ref, self.rho)
        return theory.aeroelastic_matrices(AD, ADd, self.T_GsLs)

    def matrices(self, lam: float, omega):
        """(K_AE, C_AE) (..., n_el, 6, 6) per unit length in Gs; ``omega`` scalar or (m,) [rad/s]."""
        U = lam * self.U_ref
        K = self.B * np.asarray(omega, dtype=float)[..., None] / U
        d = scanlan_to_paper(self.derivatives(K))
        AD, ADd = theory.scanlan_matrices(d, U, self.B, K, self.rho)
        return theory.aeroelastic_matrices(AD, ADd, self.T_GsLs)
