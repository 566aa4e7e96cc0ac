"""Records the twin's own physics makes, with their in-wind (aeroelastic) truth: the truths of
``test_oma_truth.py``.

A rigid section model (``config/bridges/section_3dof.yaml``: sway 0.052, heave 0.100, pitch 0.278 Hz dry,
0.5 % structural damping, the Great Belt box's mass and inertia; the box girder coefficients of
``config/coefficients/bjornafjorden_box.csv``, since the file's own ``great_belt_east`` table is not
shipped) in a skew mean wind. Response: the structure package's exact modal integrator
(:class:`ModalIntegrator`, first-order hold) with the linearised self-excited forces K_AE, C_AE (eqs.
132-135) on its left-hand side, driven by the linear buffeting loads ``A_b a(t)`` (eq. 49) of turbulence
``a = (u, v, w)`` simulated by the wind package (:class:`FieldSimulator`, n400 spectra) at the section.
Outputs: sway and heave acceleration at the two deck edges (y, z at -B/2 and +B/2: three independent
channels) plus white sensor noise.

Truth: the eigenvalues of the in-wind system ``q'' + (C_s + C_ae) q' + (K_s + K_ae) q = 0`` from the flutter
package (``ModalData``, ``quasi_steady_3d``, ``ModalAero``, ``quadratic_eig``), i.e. the same machinery the
flutter margin uses, at the record's mean wind. The exact discretisation keeps those poles exactly
(``exp(s dt)``), so the truth is not a discretisation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from skewwind_ros import theory as th
from skewwind_ros.flutter.bridge import ModalAero, ModalData, quasi_steady_3d
from skewwind_ros.flutter.model import quadratic_eig
from skewwind_ros.structure import ModalIntegrator, load_bridge, modal_aero_matrices, modal_model
from skewwind_ros.structure.aeroelastic import wind_element_matrices
from skewwind_ros.wind.config import Storm
from skewwind_ros.wind.simulate import FieldSimulator

BRIDGE = "section_3dof"
COEFFS = "bjornafjorden_box"
U_MPS = 20.0                   # mean wind speed [m/s]
DIRECTION_FROM_DEG = 120.0     # meteorological, with the deck axis (Gs X) to the north: 30 deg yaw
FS_HZ = 1.0                    # sample rate [Hz] (the pitch mode at 0.275 Hz is below the 0.5 Hz Nyquist)
T_S = 36000.0                  # record length [s]: 10 h (zeta w T = 112, 890, 297 for sway, heave, pitch)
PERIODS = 4                    # the turbulence is simulated over 4 record lengths (see record())
NOISE = 0.05                   # sensor noise std, relative to each channel's std


@dataclass(frozen=True)
class Truth:
    """In-wind modes: f [Hz], zeta [-] (ascending f), the dry ones, and the mean wind."""

    f_hz: np.ndarray
    zeta: np.ndarray
    f_dry_hz: np.ndarray
    zeta_dry: np.ndarray
    U: float
    beta_G: float


@lru_cache(maxsize=4)
def _setup(bridge: str = BRIDGE, U_mps: float = U_MPS, fs: float = FS_HZ):
    br = load_bridge(bridge)
    mm = modal_model(br)
    coeffs = th.load_coefficients(COEFFS)
    mid = br.mid.reshape(-1, 3)
    storm = Storm(U=U_mps, direction_from=np.radians(DIRECTION_FROM_DEG), z_ref=float(mid[0, 2]) or 10.0,
                  sample_rate=fs, duration=T_S, max_unresolved_variance=0.5)
    # (the turbulence variance above the Nyquist frequency is left out: it lies far above the modes)
    sim = FieldSimulator(mid, storm, sample_rate=fs)
    U, bG, tG = float(sim.mean.U[0]), float(sim.mean.beta_G[0]), float(sim.mean.theta_G[0])
    wm = wind_element_matrices(br, U, bG, tG, coeffs=coeffs)
    Kae, Cae = modal_aero_matrices(mm, wm.K_AE, wm.C_AE)
    integ = ModalIntegrator(mm, dt=1.0 / fs, K_extra=Kae, C_extra=Cae)
    # the truth: the flutter package's in-wind eigenvalues at this mean wind
    md = ModalData.from_modal_model(mm)
    se = quasi_steady_3d(br.T_LsGs, coeffs, np.full(br.n_el, U), bG, tG, br.B)
    K1, C1 = ModalAero(md, se).modal_matrices(1.0, 1.0)
    s, _X = quadratic_eig(np.eye(mm.n_modes), mm.C_modal + C1, mm.K_modal + K1)
    s = s[s.imag > 0]
    s = s[np.argsort(np.abs(s))]
    truth = Truth(np.abs(s) / (2 * np.pi), -s.real / np.abs(s), mm.freqs_hz.copy(), mm.zeta.copy(), U, bG)
    # the outputs: y and z at the deck edges, from the modal shapes at the element midpoint (Ls = Gs here)
    b = float(br.B[0]) / 2
    phi = mm.phi_mid[0]  # (6, nm)
    out = np.stack([phi[1], phi[2] - b * phi[3], phi[2] + b * phi[3]])  # (3, nm): y, z left, z right
    if not np.any(phi[1]):  # no sway DOF: the z channels only
        out = out[1:]
    return mm, wm, integ, sim, out, truth


def truth(bridge: str = BRIDGE, U_mps: float = U_MPS, fs: float = FS_HZ) -> Truth:
    """The in-wind modes of the record's mean wind (see the module docstring)."""
    return _setup(bridge, U_mps, fs)[-1]


@lru_cache(maxsize=64)
def record(seed: int, T: float = T_S, bridge: str = BRIDGE, U_mps: float = U_MPS, fs: float = FS_HZ
           ) -> np.ndarray:
    """Accelerations (n, 3) [m/s^2] at (y, z left edge, z right edge) of one seed (cached in-process)."""
    mm, wm, integ, sim, out, _t = _setup(bridge, U_mps, fs)
    rng = np.random.default_rng(seed)
    n = int(round(T * fs))
    warm = int(round(600 * fs))  # 10 min of spin-up dropped (the initial state is at rest)
    # The spectral representation draws random phases with exact amplitudes: over its whole period the
    # periodogram of the turbulence IS the target spectrum, so records of one full period scatter far less
    # between seeds than measured ones (measured here: SSI's frequency and damping errors 2-5 times below
    # what the uncertainty of the data segments says). One quarter of a 4 x longer field is Gaussian noise
    # with the usual scatter.
    a = sim.simulate(PERIODS * (n + warm), rng).uvw[:n + warm, 0, :]  # (n, 3) u, v, w in Gw [m/s]
    f_el = a @ wm.A_b[0].T  # (n, 6) buffeting loads per unit length in Gs [N/m, N m/m] (eq. 49)
    integ.reset()
    st = integ.run(f_el[:, None, :])
    y = (st.qdd @ out.T)[warm:]
    return y + NOISE * y.std(axis=0) * rng.standard_normal(y.shape)
