"""The estimator's state-space model: the modal model with the aeroelastic terms of the current mean wind,
load states, and the measurement models of the sensors (accelerometers, GNSS, displacement, strain).

State ``x = [q, q', p]`` (``3 nm``; modal displacement [per unit q], velocity, modal load [N m per unit q];
unit modal masses, eq. 131 projected on the modes, with eqs. 132-133 on the left-hand side)::

    q'' = p - (C_modal + C_ae) q' - (K_modal + K_ae) q
    p'  = -diag(a) p + w,     E[w w^T] = Qw delta      (skewwind_ros.estimation.loads)

Discretisation (``dt`` [s], exact for the white-noise input): ``Phi = expm(A dt)`` and
``Qd = int_0^dt expm(A s) G Qw G^T expm(A s)^T ds`` by Van Loan's (1978) block exponential (one
``scipy.linalg.expm`` of a ``6 nm`` square matrix).

Measurement models (one row of ``H`` per channel ``<sensor>/<axis>``, noise ``R`` diagonal)

* accelerometer: the dynamic acceleration (gravity removed, as the twin's and the import's Imu messages
  carry it) along each of the sensor's axes (``axes`` of the bridge file: local girder axes, Gs or ENU;
  :class:`~skewwind_ros.structure.sensors.SensorSet`, offsets from the girder axis included):
  ``y = S_a (p - C q' - K q)``;
* gnss / displacement: the dynamic displacement ``y = S q`` in the frame of the messages (``Gs``, the
  twin's ``bridge`` frame, or the sensors' own axes); the mean (static) displacement is removed by the
  caller (the model's mean-wind response, or the record's mean). The quasi-static (below the first mode)
  displacement is observable only with these sensors: accelerations of a displacement at frequency f scale
  with f^2;
* strain: axial strain at a fibre of an element (:func:`strain_rows`): the difference of the element's end
  rotations and displacements in its local axes over its length (linear interpolation: constant curvature
  per element).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from skewwind_ros.estimation.loads import LoadModel
from skewwind_ros.structure.aeroelastic import modal_aero_matrices
from skewwind_ros.structure.bridge import Sensor
from skewwind_ros.structure.sensors import SensorSet

__all__ = ["Channel", "EstimatorModel", "check_detectability", "strain_rows", "make_sensor",
           "DetectabilityError"]

AXES = "xyz"
MEASURED_KINDS = ("accelerometer", "gnss", "displacement")


class DetectabilityError(ValueError):
    """The pair (Phi, H) is not detectable: a non-decaying state direction no sensor sees."""


@dataclass(frozen=True)
class Channel:
    """One measured scalar: ``sensor`` id, ``kind``, ``axis`` (0, 1, 2 = x, y, z of its frame)."""

    sensor: str
    kind: str
    axis: int

    @property
    def name(self) -> str:
        return f"{self.sensor}/{AXES[self.axis]}"


def make_sensor(bridge, sid: str, kind: str, s_m: float, offset_m=(0.0, 0.0, 0.0),
                axes: str = "Ls") -> Sensor:
    """A (virtual) sensor on the girder at arc length ``s_m`` [m], offset ``offset_m`` (Ls) [m]."""
    if axes not in ("Ls", "Gs", "ENU"):
        raise ValueError(f"sensor {sid!r}: axes must be Ls, Gs or ENU, got {axes!r}")
    e, xi = bridge.locate(float(s_m))
    e, xi = int(e[0]), float(xi[0])
    off = np.asarray(offset_m, float).reshape(3)
    a, b = bridge.xyz[bridge.conn[e, 0]], bridge.xyz[bridge.conn[e, 1]]
    T = np.asarray(bridge.T_GsLs[e], float)
    return Sensor(id=sid, kind=kind, axes=axes, s_m=float(s_m), element=e, xi=xi,
                  xyz=a + xi * (b - a) + T @ off, offset_Ls=off, T_GsLs=T)


def strain_rows(modal, element: int, fibre_yz_m, xi: float = 0.5) -> np.ndarray:
    """Axial strain per unit q at a fibre ``(y, z)`` [m] of ``element`` (local axes), ``(nm,)`` [-].

    ``eps = du_x/dx - y d(theta_z)/dx + z d(theta_y)/dx`` (Euler-Bernoulli, local axes), with the element's
    end displacements and rotations interpolated linearly (constant along the element, ``xi`` unused but
    kept for the signature of a higher-order rule).
    """
    br = modal.bridge
    if not 0 <= int(element) < br.n_el:
        raise ValueError(f"element {element} outside 0 .. {br.n_el - 1}")
    y, z = (float(v) for v in np.asarray(fibre_yz_m, float).reshape(2))
    n0, n1 = br.conn[int(element)]
    T = np.asarray(br.T_GsLs[int(element)], float).T  # Gs -> Ls
    d = (modal.phi[n1] - modal.phi[n0]) / br.L[int(element)]  # (6, nm) Gs
    du, dth = T @ d[:3], T @ d[3:]
    return du[0] - y * dth[2] + z * dth[1]


@dataclass
class EstimatorModel:
    """The estimator's discrete model at one mean wind (module docstring).

    Parameters
    ----------
    modal : ModalModel
    dt : float
        Sample interval [s], > 0.
    load : LoadModel
    sensors : sequence of Sensor
        Measured sensors (kinds accelerometer, gnss, displacement), in the order of the channels.
    noise_std : mapping kind -> float
        Measurement noise standard deviation per kind [m/s^2 for accelerometers, m for displacements].
    K_ae, C_ae : (nm, nm), optional
        Modal aeroelastic stiffness [1/s^2] and damping [1/s] of the mean wind (sign of eqs. 132-133).
    displacement_frame : str
        Frame of gnss/displacement values: ``Gs`` (the twin's ``bridge`` frame) or ``sensor`` (own axes).
    """

    modal: object
    dt: float
    load: LoadModel
    sensors: list
    noise_std: dict
    K_ae: np.ndarray | None = None
    C_ae: np.ndarray | None = None
    displacement_frame: str = "Gs"
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be finite and > 0, got {self.dt!r}")
        nm = self.modal.n_modes
        self.K = np.array(self.modal.K_modal, float)
        self.C = np.array(self.modal.C_modal, float)
        for name, X, tgt in (("K_ae", self.K_ae, self.K), ("C_ae", self.C_ae, self.C)):
            if X is not None:
                X = np.asarray(X)
                if X.shape != (nm, nm) or not np.all(np.isfinite(X)) or np.iscomplexobj(X):
                    raise ValueError(f"{name}: expected a finite real ({nm}, {nm}) matrix, got {X.shape}")
                tgt += X
        if self.load.a.shape != (nm,) or self.load.Qw.shape != (nm, nm):
            raise ValueError(f"load model: expected a ({nm},) and Qw ({nm}, {nm})")
        if self.displacement_frame not in ("Gs", "sensor"):
            raise ValueError(f"displacement_frame must be 'Gs' or 'sensor', got {self.displacement_frame!r}")
        bad = [s.id for s in self.sensors if s.kind not in MEASURED_KINDS]
        if bad:
            raise ValueError(f"sensors {bad}: only {MEASURED_KINDS} are measured by the estimator")
        for s in self.sensors:
            if s.kind not in self.noise_std or not (np.isfinite(self.noise_std[s.kind])
                                                    and self.noise_std[s.kind] > 0):
                raise ValueError(f"noise_std[{s.kind!r}] must be a finite std > 0 (sensor {s.id})")
        self.channels = [Channel(s.id, s.kind, k) for s in self.sensors for k in range(3)]
        self.H = self.rows(self.sensors, "measured")
        self.R = np.array([self.noise_std[c.kind] ** 2 for c in self.channels])

    @property
    def nm(self) -> int:
        return int(self.modal.n_modes)

    @property
    def n(self) -> int:
        """State dimension ``3 nm``."""
        return 3 * self.nm

    @property
    def acc_map(self) -> np.ndarray:
        """``(nm, 3 nm)``: modal acceleration ``q'' = [-K, -C, I] x``."""
        nm = self.nm
        return np.hstack([-self.K, -self.C, np.eye(nm)])

    def selector(self, quantity: str) -> np.ndarray:
        """``(nm, 3 nm)`` map of the state to modal displacement, velocity, acceleration or load."""
        nm = self.nm
        Z, Id = np.zeros((nm, nm)), np.eye(nm)
        maps = {"displacement": np.hstack([Id, Z, Z]), "velocity": np.hstack([Z, Id, Z]),
                "load": np.hstack([Z, Z, Id])}
        if quantity == "acceleration":
            return self.acc_map
        if quantity not in maps:
            raise ValueError(f"quantity must be displacement/velocity/acceleration/load, got {quantity!r}")
        return maps[quantity]

    def rows(self, sensors, quantity: str = "measured", frame: str | None = None) -> np.ndarray:
        """Output rows ``(3 n_s, 3 nm)`` of sensors (x, y, z per sensor): their measured quantity
        (``measured``: acceleration of accelerometers, displacement of the others) or ``displacement``,
        ``velocity``, ``acceleration``; in the sensors' axes, or ``frame='Gs'``."""
        sens = list(sensors)
        if not sens:
            return np.zeros((0, self.n))
        ss = SensorSet(self.modal, sens)
        out = []
        for i, s in enumerate(sens):
            q = quantity
            if quantity == "measured":
                q = "acceleration" if s.kind == "accelerometer" else "displacement"
            f = frame or ("Gs" if q == "displacement" and quantity == "measured" and
                          self.displacement_frame == "Gs" else "sensor")
            S = ss.S_Gs[i] if f == "Gs" else ss.S[i]  # (3, nm)
            out.append(S @ self.selector(q))
        return np.vstack(out)

    def node_rows(self, quantity: str = "displacement", frame: str = "Gs") -> np.ndarray:
        """Output rows ``(6 n_nodes, 3 nm)`` at every girder node (x, y, z, rx, ry, rz per node) in Gs or in
        the nodes' local girder axes (``frame='Ls'``: x along, y lateral, z vertical)."""
        if frame not in ("Gs", "Ls"):
            raise ValueError(f"frame must be 'Gs' or 'Ls', got {frame!r}")
        phi = self.modal.phi_dof if frame == "Gs" else self.modal.phi_local().reshape(-1, self.nm)
        return phi @ self.selector(quantity)

    # ------------------------------------------------------------------- continuous and discrete
    def continuous(self) -> tuple[np.ndarray, np.ndarray]:
        """``A (3nm, 3nm)`` and ``G Qw G^T (3nm, 3nm)`` of ``x' = A x + G w``."""
        nm = self.nm
        A = np.zeros((3 * nm, 3 * nm))
        A[:nm, nm:2 * nm] = np.eye(nm)
        A[nm:2 * nm] = self.acc_map
        A[2 * nm:, 2 * nm:] = -np.diag(self.load.a)
        GQG = np.zeros_like(A)
        GQG[2 * nm:, 2 * nm:] = self.load.Qw
        return A, GQG

    @property
    def discrete(self) -> tuple[np.ndarray, np.ndarray]:
        """``Phi, Qd`` (Van Loan 1978; cached)."""
        if "disc" not in self._cache:
            A, GQG = self.continuous()
            n = A.shape[0]
            M = np.zeros((2 * n, 2 * n))
            M[:n, :n] = -A * self.dt
            M[:n, n:] = GQG * self.dt
            M[n:, n:] = A.T * self.dt
            E = sla.expm(M)
            Phi = E[n:, n:].T
            Qd = Phi @ E[:n, n:]
            self._cache["disc"] = (np.ascontiguousarray(Phi), 0.5 * (Qd + Qd.T))
        return self._cache["disc"]

    def prior_covariance(self) -> np.ndarray:
        """Stationary state covariance without measurements, ``P = Phi P Phi^T + Qd`` (needs a stable
        model: positive total damping and ``a > 0``); ValueError otherwise."""
        if "prior" not in self._cache:
            Phi, Qd = self.discrete
            rho = float(np.abs(np.linalg.eigvals(Phi)).max())
            if rho >= 1.0:
                raise ValueError(f"the model has no stationary covariance: spectral radius {rho:.6f} >= 1 "
                                 "(beyond flutter, or random-walk loads)")
            self._cache["prior"] = sla.solve_discrete_lyapunov(Phi, Qd)
        return self._cache["prior"]


def check_detectability(Phi: np.ndarray, H: np.ndarray, warn_rate: float = 1e-4,
                        rel_tol: float = 1e-7) -> list[str]:
    """Popov-Belevitch-Hautus test of the pair ``(Phi, H)``; raise or return warnings.

    For every eigenvalue ``lam`` of Phi with ``|lam| >= 1`` (not decaying), ``[lam I - Phi; H]`` must have
    full column rank (smallest singular value, columns scaled to unit norm, above ``rel_tol``): otherwise a
    non-decaying state direction is seen by no sensor and :class:`DetectabilityError` is raised (no
    steady-state Kalman filter exists: the error in that direction never decays). A repeated eigenvalue
    is tested as one (its whole eigenspace). This is what happens to the augmented (joint input-state)
    filter with random-walk loads and accelerometers only: the static solution ``K q = p`` gives zero
    acceleration (Lourens et al. 2012; Naets et al. 2015), so only displacement-type sensors (GNSS, strain)
    can see it, and only as many load directions as they have independent channels. Eigenvalues with
    ``1 - warn_rate < |lam| < 1`` failing the same test are returned as warnings: stable, but their
    estimate reverts to the prior over about ``dt / (1 - |lam|)``.
    """
    lam, V = np.linalg.eig(Phi)
    n = Phi.shape[0]
    Hn = H / max(float(np.linalg.norm(H, 2)), np.finfo(float).tiny)
    near = np.abs(lam) > 1.0 - warn_rate
    # cheap first: an eigenvector the sensors see, of an eigenvalue that is not repeated, passes
    hv = np.linalg.norm(Hn @ V, axis=0) / np.maximum(np.linalg.norm(V, axis=0), np.finfo(float).tiny)
    gap = np.abs(lam[:, None] - lam[None, :]) + np.eye(n)
    repeated = (gap < 1e-6).any(axis=1)
    cand = lam[near & ((hv <= 1e3 * rel_tol) | repeated)]
    centres: list[complex] = []
    for c in cand[np.argsort(-np.abs(cand))]:
        if not any(abs(c - d) < 1e-6 for d in centres):
            centres.append(c)
    bad, weak = [], []
    for c in centres:
        M = np.vstack([c * np.eye(n) - Phi, Hn.astype(complex)])
        M = M / np.maximum(np.linalg.norm(M, axis=0), np.finfo(float).tiny)
        if np.linalg.svd(M, compute_uv=False)[-1] <= rel_tol:
            (bad if abs(c) >= 1.0 - 1e-12 else weak).append(c)
    if bad:
        raise DetectabilityError(f"non-decaying state direction(s) at eigenvalue(s) "
                                 f"{[complex(round(b.real, 9), round(b.imag, 9)) for b in bad][:3]} that no "
                                 "sensor sees: not detectable. Random-walk loads need displacement-type "
                                 "sensors (GNSS, strain), one independent channel per load direction; with "
                                 "accelerometers only use a finite tau")
    if weak:
        return [f"{len(weak)} slowly decaying state direction(s) no sensor sees (|eigenvalue| up to "
                f"{max(abs(w) for w in weak):.8f}): their estimate reverts to the prior (e.g. the "
                "quasi-static "
                "load with accelerometers only)"]
    return []

def twin_parts(stage) -> dict:
    """The pieces of a twin structure stage the estimator needs, without importing the twin.

    ``stage`` is a :class:`skewwind_ros.twin.structure_stage.StructureStage` (or anything with ``modal``,
    ``aero`` (``P``, ``K_AE``, ``C_AE``, ``U``), ``q_mean`` and ``layout``): returns ``modal``, ``K_ae``,
    ``C_ae`` (modal aeroelastic matrices of its mean wind, the midpoint rule of the structure package),
    ``P_el`` (buffeting matrices in Gs), ``points`` (element midpoints), ``q_mean`` (mean modal displacement).
    """

    K_ae, C_ae = modal_aero_matrices(stage.modal, stage.aero.K_AE, stage.aero.C_AE)
    return {"modal": stage.modal, "K_ae": K_ae, "C_ae": C_ae, "P_el": stage.aero.P,
            "points": stage.layout.element_mid, "q_mean": stage.q_mean}
