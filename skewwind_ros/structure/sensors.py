"""Sensor outputs: accelerometers, GNSS, displacement sensors and anemometers on the girder.

A sensor sits at arc length ``s_m`` with a rigid offset ``offset_m`` from the girder axis in local axes.
Its translation is ``u(s) + theta(s) x r`` (small rotations; u, theta interpolated linearly along the
element, the rule of aeroelastic.py), expressed in the sensor's ``axes``: 'Ls' (local girder axes of its
element), 'Gs', or 'ENU' (east-north-up through the georeference ``gs_azimuth_deg``).
"""

from __future__ import annotations

import numpy as np

from skewwind_ros.structure.bridge import Sensor


class SensorSet:
    """Precomputed modal output matrices of a set of sensors.

    Parameters
    ----------
    modal : ModalModel
    sensors : sequence of Sensor, optional (default: all sensors of the bridge).
    kinds : tuple of str, optional: keep only these kinds.

    Attributes
    ----------
    ids : list of sensor ids; S : (n_s, 3, nm) output matrices (translation per unit q in each sensor's
    axes); S_Gs : (n_s, 3, nm) the same in Gs.
    """

    def __init__(self, modal, sensors=None, kinds: tuple[str, ...] | None = None):
        br = modal.bridge
        sens = list(br.sensors if sensors is None else sensors)
        if kinds is not None:
            sens = [s for s in sens if s.kind in kinds]
        for s in sens:
            if not isinstance(s, Sensor):
                raise ValueError(f"sensors: expected Sensor objects, got {type(s).__name__}")
        self.modal, self.sensors = modal, sens
        self.ids = [s.id for s in sens]
        nm = modal.n_modes
        if not sens:
            self.S_Gs = np.zeros((0, 3, nm))
            self.S = self.S_Gs.copy()
            return
        s_m = np.array([s.s_m for s in sens])
        off = np.array([s.offset_Ls for s in sens])
        phi = modal.at_points(s_m, offset_Ls=off)  # (n_s, 6, nm) Gs
        self.S_Gs = phi[:, :3]
        T_ENU = br.T_ENUGs
        mats = []
        for s in sens:
            if s.axes == "Gs":
                mats.append(np.eye(3))
            elif s.axes == "Ls":
                mats.append(s.T_GsLs.T)
            else:
                mats.append(T_ENU)
        self._T = np.array(mats)  # (n_s, 3, 3) maps Gs -> sensor axes
        self.S = self._T @ self.S_Gs

    def __len__(self) -> int:
        return len(self.sensors)

    def response(self, q: np.ndarray, frame: str = "sensor") -> np.ndarray:
        """Sensor translations for modal ``q (..., nm)`` (displacements, velocities or accelerations,
        whatever q is), shape ``(..., n_s, 3)``; ``frame`` 'sensor' (each sensor's axes) or 'Gs'."""
        S = self.S if frame == "sensor" else self.S_Gs
        if frame not in ("sensor", "Gs"):
            raise ValueError(f"frame must be 'sensor' or 'Gs', got {frame!r}")
        q = np.asarray(q)
        return (q @ S.reshape(-1, S.shape[-1]).T).reshape(q.shape[:-1] + S.shape[:2])  # one GEMM

    def outputs(self, state) -> dict[str, np.ndarray]:
        """Per-sensor outputs of a ModalState: accelerometers -> acceleration, GNSS/displacement ->
        displacement, anemometers -> velocity (of the sensor itself), each ``(..., 3)`` in its axes."""
        acc = self.response(state.qdd)
        dis = self.response(state.q)
        vel = self.response(state.qd)
        out = {}
        for i, s in enumerate(self.sensors):
            src = acc if s.kind == "accelerometer" else vel if s.kind == "anemometer" else dis
            out[s.id] = src[..., i, :]
        return out

    def from_nodal(self, u_nodes: np.ndarray, frame: str = "sensor") -> np.ndarray:
        """Sensor translations from nodal results ``u_nodes (..., n_nodes, 6)`` in Gs (e.g. a static FE
        solution, for comparison with GNSS), shape ``(..., n_s, 3)``; same interpolation and offset rule."""
        br = self.modal.bridge
        u = np.asarray(u_nodes, dtype=float)
        if u.shape[-2:] != (br.n_nodes, 6):
            raise ValueError(f"u_nodes: expected (..., {br.n_nodes}, 6), got {u.shape}")
        if frame not in ("sensor", "Gs"):
            raise ValueError(f"frame must be 'sensor' or 'Gs', got {frame!r}")
        if not self.sensors:
            return np.zeros(u.shape[:-2] + (0, 3))
        e = np.array([s.element for s in self.sensors])
        xi = np.array([s.xi for s in self.sensors])[:, None]
        a, b = u[..., br.conn[e, 0], :], u[..., br.conn[e, 1], :]
        p = a + xi * (b - a)
        r = np.einsum("sij,sj->si", np.array([s.T_GsLs for s in self.sensors]),
                      np.array([s.offset_Ls for s in self.sensors]))
        t = p[..., :3] + np.cross(p[..., 3:], r)
        return t if frame == "Gs" else np.einsum("sij,...sj->...si", self._T, t)
