"""Structure stage of the twin: modal integration of the element loads, predictions at sensors and nodes.

The modal model comes from ``structure`` (modal reduction and time integration, eqs. 131-135), once per bridge
and shared between processes through the twin's disk cache (:mod:`skewwind_ros.twin.cache`); the aeroelastic
stiffness and damping of the mean wind come from the load stage's element aerodynamics.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import hashlib
from pathlib import Path

import numpy as np

import skewwind_ros.structure as structure_pkg
from skewwind_ros.structure.aeroelastic import load_projection, modal_aero_matrices, modal_forces
from skewwind_ros.structure.bridge import resolve_bridge_path
from skewwind_ros.structure.integrate import ModalIntegrator
from skewwind_ros.structure.modal import modal_model
from skewwind_ros.structure.sensors import SensorSet
from skewwind_ros.twin.cache import cache_dir, hash_sources, shared_pickle
from skewwind_ros.twin.config import TwinConfig
from skewwind_ros.twin.layout import Layout, layout_of
from skewwind_ros.twin.load_stage import element_aero, element_mean_wind

__all__ = ["modal_model_of", "modal_of", "StepOutputs", "StructureStage"]


@lru_cache(maxsize=4)
def modal_model_of(bridge_id: str, n_modes: int):
    """Modal model, computed once per (bridge file, n_modes, structure code) and shared through a disk cache.

    The sparse eigensolver's start vector is random, so near-degenerate mode pairs come out rotated
    differently in every process (frequencies agree to 1e-12, shapes within a pair do not): the node
    processes and an in-process twin would not produce bit-identical outputs. Every process therefore loads
    the same pickled model once it has been computed (:func:`skewwind_ros.twin.cache.shared_pickle`: written
    atomically by whichever process came first).
    """
    h = hashlib.sha256(Path(resolve_bridge_path(bridge_id)).read_bytes())
    hash_sources(h, structure_pkg)
    h.update(f"{n_modes}|modal-v1".encode())
    path = cache_dir() / f"modal-{h.hexdigest()[:20]}.pkl"
    return shared_pickle(path, lambda: modal_model(layout_of(bridge_id).bridge, n_modes))


def modal_of(cfg: TwinConfig):
    """The modal model of the configured bridge with ``cfg.n_modes`` modes (cached)."""
    return modal_model_of(cfg.bridge, cfg.n_modes)


@dataclass(frozen=True)
class _Lazy:
    """Node outputs computed on demand (most blocks never publish them)."""

    phi: np.ndarray
    q: np.ndarray

    def __array__(self, dtype=None, copy=None):
        a = np.einsum("nai,ti->tna", self.phi, self.q)
        return a if dtype is None else a.astype(dtype)


@dataclass(frozen=True)
class StepOutputs:
    """Outputs of a block of n steps.

    nodes : (n, N, 6) dynamic displacement/rotation at the girder nodes in Gs [m, rad] (computed on first
        access: ``q`` (n, nm) times the node mode shapes).
    sensors : (n, S, 6) per response sensor: dynamic acceleration in Gs [m/s^2] (3) and total displacement
        (mean + dynamic) in Gs [m] (3).
    sensor_accel_local : (n, S, 3) dynamic acceleration in each sensor's own axes [m/s^2].
    motion : (E, 12) element-midpoint displacement, rotation, velocity, angular velocity in Gs at the last
        step.
    """

    nodes: np.ndarray
    sensors: np.ndarray
    sensor_accel_local: np.ndarray
    motion: np.ndarray


class StructureStage:
    """Modal integration (structure.ModalIntegrator, exact discretisation, first-order hold).

    Row k of a load block applies at t_k; the state returned for row k is the state at t_k, reached from
    t_(k-1) with the load varying linearly between rows k-1 and k. In linear mode the modal aeroelastic
    stiffness and damping of the configured mean wind are on the left-hand side (eqs. 132-133). The mean
    (static) displacement solves ``(K + K_AE) q_mean = Q_mean`` with the mean load of eq. 39; GNSS outputs are
    mean + dynamic. Wave loads on the pontoons are not modelled.
    """

    def __init__(self, cfg: TwinConfig, layout: Layout):
        self.cfg, self.layout = cfg, layout
        self.modal = modal_of(cfg)
        U, bG, thG = element_mean_wind(cfg, layout)
        self.aero = element_aero(layout, U, bG, thG, model=cfg.aero.model)
        if cfg.aero.mode == "linear":
            self.Kae, self.Cae = modal_aero_matrices(self.modal, self.aero.K_AE, self.aero.C_AE)
        else:
            self.Kae = self.Cae = None
        K = self.modal.K_modal + (0 if self.Kae is None else self.Kae)
        self.q_mean = np.linalg.solve(K, modal_forces(self.modal, self.aero.f_mean))
        self._make = lambda: ModalIntegrator(self.modal, cfg.dt, method="exact", hold="foh",
                                             K_extra=self.Kae, C_extra=self.Cae)
        self.integ = self._make()
        ids = {s.id for s in layout.sensors}
        sens = [s for s in layout.bridge.sensors if s.id in ids]
        self.sset = SensorSet(self.modal, sens)
        # (6E, nm): the motion in one product, with the matrix the integrator projects the loads through
        # (structure.aeroelastic.load_projection: one matrix per step in cache, not two)
        self._phi_mid2 = load_projection(self.modal)[0]
        self.phi_mid = self._phi_mid2.reshape(-1, 6, self.n_modes)  # (E, 6, nm)
        self._qq = np.empty((self.n_modes, 2))                    # [q, q'] of the motion's step
        self.phi_nodes = self.modal.phi                          # (N, 6, nm)
        self.mean_disp = self.sset.response(self.q_mean, frame="Gs")  # (S, 3)
        # the sensors' output matrices in Gs and in their own axes stacked (3S + 3S, nm): every sensor
        # output of a block in one product (SensorSet.response's matrices, rows in its order)
        self._S_all = np.ascontiguousarray(np.concatenate(
            [self.sset.S_Gs.reshape(-1, self.n_modes), self.sset.S.reshape(-1, self.n_modes)]).T)

    @property
    def n_modes(self) -> int:
        return int(self.modal.n_modes)

    def reset(self) -> None:
        """Back to rest (dynamic state zero)."""
        self.integ = self._make()

    def step(self, F: np.ndarray) -> StepOutputs | None:
        """Integrate a block of loads ``F`` (n, E, 6); None if the state became non-finite."""
        st = self.integ.run(F) if F.shape[0] > 1 else self.integ.step(F[0])
        q, qd, qdd = st.q, st.qd, st.qdd
        if q.ndim == 1:
            q, qd, qdd = q[None], qd[None], qdd[None]
        # finite state: one sum first (NaN/inf propagate into it), the exact test only if that is not finite
        if not np.isfinite(q.sum() + qd.sum() + qdd.sum()) and not (
                np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()):
            return None
        nodes = _Lazy(self.phi_nodes, q)
        # [qdd; q] (2n, nm) @ [S_Gs; S]^T: rows :n the accelerations (Gs, sensor axes), n: the displacements
        n, S3 = q.shape[0], self._S_all.shape[1] // 2
        R = np.concatenate([qdd, q]) @ self._S_all
        acc_g = R[:n, :S3].reshape(n, -1, 3)
        acc_l = R[:n, S3:].reshape(n, -1, 3)
        dis = R[n:, :S3].reshape(n, -1, 3) + self.mean_disp
        qq = self._qq
        qq[:, 0] = q[-1]
        qq[:, 1] = qd[-1]
        # element-midpoint displacement and velocity at the last step: (6E, 2) -> (E, [6 disp, 6 vel])
        motion = (self._phi_mid2 @ qq).reshape(-1, 6, 2).transpose(0, 2, 1).reshape(-1, 12)
        return StepOutputs(nodes, np.concatenate([acc_g, dis], -1), acc_l, motion)
