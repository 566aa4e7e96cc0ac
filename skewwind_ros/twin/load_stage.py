"""Load stage of the twin: element loads per unit length in Gs from the element wind table (and the motion).

Nothing here re-derives physics: per-element matrices come from ``theory.element_matrices_3d`` (eqs. 51,
59-64) or ``theory.element_matrices_2d`` (eqs. 100-103, 113-130), non-linear forces from
``theory.forces_3d`` (eqs. 34-39, 52-54). This module only changes frames (Gw <-> Gs, eq. 4 block form) and
wires the pieces together.

Element loads are per unit length in Gs (N/m, N m/m), constant over each element (docs/structure.md,
aeroelastic.py); element motion is taken at element midpoints (linear interpolation of the node values).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from skewwind_ros.theory import aeroelastic_matrices, element_matrices_2d, element_matrices_3d
from skewwind_ros.theory.forces_3d import Forces3D
from skewwind_ros.theory.frames import T_GwGs, block6
from skewwind_ros.theory.sections import load_coefficients, load_normal_coefficients
from skewwind_ros.twin.config import TwinConfig
from skewwind_ros.twin.layout import Layout
from skewwind_ros.twin.wind_stage import storm_of
from skewwind_ros.wind.mean import mean_wind

__all__ = ["coefficients_for", "normal_coefficients_for", "element_mean_wind", "ElementAero", "element_aero",
           "LoadStage"]


@lru_cache(maxsize=16)
def coefficients_for(section_id: str):
    """3D coefficient table of an aerodynamic section id (``theory.sections.load_coefficients``:
    ``config/coefficients/<id>.csv``)."""
    return load_coefficients(section_id)


@lru_cache(maxsize=16)
def normal_coefficients_for(section_id: str):
    """Normal-wind curves of a section (``<id>_normal.csv``) for the 2D approach, or None if not shipped."""
    try:
        return load_normal_coefficients(section_id)
    except ValueError:
        return None


def element_mean_wind(cfg: TwinConfig, layout: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Configured mean wind at the element midpoints: U (E,) [m/s], beta_G, theta_G (E,) [rad]."""
    m = mean_wind(layout.element_mid, storm_of(cfg, layout))
    return m.U, m.beta_G, m.theta_G


@dataclass(frozen=True)
class ElementAero:
    """Per-element aerodynamics at one mean wind, in Gs.

    Attributes
    ----------
    T_GwGs : (E, 3, 3) Gs -> Gw.   T_LsGw : (E, 3, 3).   U, B : (E,).
    P : (E, 6, 3) buffeting matrix in Gs (Gs loads per unit length per Gw turbulence u, v, w).
    K_AE, C_AE : (E, 6, 6) aeroelastic stiffness / damping per unit length in Gs, sign of eqs. 134-135 (added
        to
        the structural matrices): ``-T_GsGw A_Delta T_GwGs``, ``-T_GsGw A_Deltadot T_GwGs``.
    f_mean : (E, 6) mean load per unit length in Gs (eq. 39).
    """

    T_GwGs: np.ndarray
    T_LsGw: np.ndarray
    U: np.ndarray
    B: np.ndarray
    P: np.ndarray
    K_AE: np.ndarray
    C_AE: np.ndarray
    f_mean: np.ndarray
    coeffs: tuple
    groups: tuple


def element_aero(layout: Layout, U: np.ndarray, beta_G: np.ndarray, theta_G: np.ndarray,
                 rho: float = 1.25, model: str = "3d") -> ElementAero:
    """Element aerodynamics at the mean wind (U, beta_G, theta_G) per element: the 3D approach
    (``theory.element_matrices_3d``, eqs. 51, 59-64) or the 2D+1D normal projection
    (``theory.element_matrices_2d``, eqs. 100-103, 113-130; needs the section's normal-wind curves)."""
    br = layout.bridge
    Tg = np.asarray(T_GwGs(beta_G, theta_G), float).reshape(-1, 3, 3)
    T_LsGw = br.T_LsGs @ np.swapaxes(Tg, 1, 2)
    E = br.n_el
    P = np.empty((E, 6, 3))
    KA = np.empty((E, 6, 6))
    CA = np.empty((E, 6, 6))
    fm = np.empty((E, 6))
    T6 = block6(Tg)
    T6t = np.swapaxes(T6, 1, 2)
    coeffs, groups = [], []
    for sec in np.unique(br.aero_section):  # one vectorised call per aerodynamic section
        idx = np.flatnonzero(br.aero_section == sec)
        if model == "2d":
            c = normal_coefficients_for(str(sec))
            if c is None:
                raise ValueError(f"aero model '2d' needs {sec}_normal.csv (normal-wind C_D, C_L, C_M)")
            em = element_matrices_2d(c, T_LsGw[idx], U[idx], br.B[idx], br.H[idx], rho)
        else:
            c = coefficients_for(str(sec))
            em = element_matrices_3d(c, T_LsGw[idx], U[idx], br.B[idx], rho)
        P[idx] = T6t[idx] @ em.A_b
        KA[idx], CA[idx] = aeroelastic_matrices(em.A_Delta, em.A_Deltadot, np.swapaxes(Tg[idx], 1, 2))
        fm[idx] = np.einsum("eij,ej->ei", T6t[idx], em.f_mean)
        coeffs.append(c)
        groups.append(idx)
    return ElementAero(Tg, T_LsGw, np.asarray(U, float), br.B.astype(float), P, KA, CA, fm, tuple(coeffs),
                       tuple(groups))


class LoadStage:
    """Element loads per unit length in Gs from the wind table (and the motion, non-linear mode).

    * linear: ``f = P a`` (buffeting only, eq. 51 rotated to Gs). The self-excited part is in K_AE/C_AE of the
      :class:`StructureStage`; this stage never adds it.
    * nonlinear: ``f = T_GsGw f_b,Gw(a, Delta, Delta_dot)`` (eqs. 52-54, buffeting = total - mean), with the
      element motion given (the structure's motion of the previous step); the Gs <-> Gw rotations are
      chained into ``theory.Forces3D`` (its ``T_GwX``).

    The per-element matrices are evaluated at the mean wind carried by the table (columns U, beta, theta)
    and cached until it changes.
    """

    def __init__(self, cfg: TwinConfig, layout: Layout):
        self.cfg, self.layout = cfg, layout
        self.nonlinear = cfg.aero.mode == "nonlinear"
        if cfg.aero.model != "3d" and self.nonlinear:
            raise ValueError(f"{cfg.source}: twin.aero.model = {cfg.aero.model!r} with aero.mode "
                             "'nonlinear': the non-linear time-domain loads are wired for the 3D approach "
                             "only")
        self._key: bytes | None = None
        self.aero: ElementAero | None = None

    def _update(self, mean_cols: np.ndarray) -> ElementAero:
        key = mean_cols.tobytes()
        if key != self._key:
            self.aero = element_aero(self.layout, mean_cols[:, 0], mean_cols[:, 1], mean_cols[:, 2],
                                     model=self.cfg.aero.model)
            self._key = key
        return self.aero

    def forces(self, W: np.ndarray, motion: np.ndarray | None = None) -> np.ndarray:
        """Loads (n, E, 6) [N/m, N m/m] in Gs for a wind table ``W`` (n, E, 6); ``motion`` (E, 12) in Gs."""
        ae = self._update(W[0, :, 3:6])
        a = W[..., :3]
        if not self.nonlinear:
            if getattr(self, "_Pt_key", None) is not self.aero:
                self._Pt, self._Pt_key = np.ascontiguousarray(np.swapaxes(ae.P, 1, 2)), self.aero  # (E, 3, 6)
            # f[t, e] = P[e] a[t, e]: one (n x 3) @ (3 x 6) product per element (batched matmul)
            f = np.empty(a.shape[:-1] + (6,))
            np.matmul(np.swapaxes(a, 0, 1), self._Pt, out=np.swapaxes(f, 0, 1))
            return f
        m = np.zeros((self.layout.n_elements, 12)) if motion is None else motion
        if getattr(self, "_f3d_key", None) is not self.aero:
            # once per mean wind, per section group: the force model with its frames, speeds and widths
            # checked, its mean force (eq. 39) computed, and the motion and the forces in Gs (T_GwX = T_GwGs:
            # the Gs <-> Gw rotation chained into the element frames once)
            self._f3d_key = self.aero
            self._f3d = [(Forces3D(c, ae.T_LsGw[idx], ae.U[idx], ae.B[idx], T_GwX=ae.T_GwGs[idx]),
                          slice(None) if len(idx) == self.layout.n_elements and np.array_equal(
                              idx, np.arange(len(idx))) else idx)
                         for c, idx in zip(ae.coeffs, ae.groups)]
        # the motion with the table's leading axes (a broadcast inside Forces3D costs more than the product)
        if m.ndim == a.ndim:
            mb = m
        elif a.shape[:-2] == (1,) * (a.ndim - 2):  # one step: a view with the leading axes of ones
            mb = m.reshape(a.shape[:-2] + m.shape)
        else:
            mb = np.broadcast_to(m, a.shape[:-2] + m.shape)
        if len(self._f3d) == 1 and isinstance(self._f3d[0][1], slice):  # one section: no gather/scatter
            return self._f3d[0][0](a, motion=mb)
        f = np.empty(a.shape[:-1] + (6,))
        for f3d, idx in self._f3d:
            f[:, idx] = f3d(a[:, idx], motion=mb[:, idx])
        return f
