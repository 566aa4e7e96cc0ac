"""Frequency-domain buffeting response (eqs. 136-141) with modal reduction.

Conventions: single-sided spectra per Hz, ``sigma^2 = int_0^inf S(f) df`` (eq. 136 with f instead of omega;
the trapezoidal rule on the given frequency grid). Cross-spectra ``S_xy = E[X* Y^T]``.

Work per frequency (n_el elements, nm modes), instead of the dense 6N x 6N / 3N x 3N products:

* modal load matrix ``W (nm, n_el, 3) = sum over element DOFs of L_e phi_mid^T P_b`` (eq. 141 folded into
  eq. 139 once, not per frequency unless the admittance makes P_b frequency-dependent);
* ``S_FF = W* S_aa W^T`` (eq. 139), with S_aa given per turbulence component as ``(3, n_el, n_el)`` blocks
  (u, v, w uncorrelated: 3 (nm x n_el x n_el) products) or as a full ``(3 n_el, 3 n_el)`` matrix;
* ``H = [-w^2 M + i w C + K]^-1`` (eq. 140) with the self-excited terms, nm x nm (diagonal fast path when
  nothing couples the modes);
* ``S_qq = H* S_FF H^T`` (eq. 138);
* nodal statistics from the frequency-integrated modal covariances, ``sigma^2 = diag(Phi (int S_qq df)
  Phi^T)`` (eqs. 136-137): Phi does not depend on frequency, so the 6N x 6N matrix is never formed.

Frequencies are processed in chunks, so memory stays bounded for any number of frequencies.

Grids: ``freqs_hz`` is either a plain array (trapezoidal rule, as eq. 136 on that grid) or a
:class:`~skewwind_ros.structure.grid.FrequencyGrid` (default, ``freqs_hz=None``: ``response_grid`` from the
in-wind modes), whose weights resolve every modal peak and whose nested coarser rule gives the error estimate
in ``FDResult.convergence``. A linear grid is far from converged on lightly damped bridges (default bridge,
first mode 0.0103 Hz, zeta ~3 % in wind: sigma_y 0.67 m at 32 linear frequencies, 1.14 m at 128, 1.72 m at
512, converged 1.968 m).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from skewwind_ros.structure import separation
from skewwind_ros.structure.aeroelastic import modal_buffeting_matrix
from skewwind_ros.structure.grid import FrequencyGrid, as_grid, modal_terms_at, response_grid
from skewwind_ros.structure.separation import ModalBasis, SeparationSpectra
from skewwind_ros.theory.frames import block6

EULER_GAMMA = 0.5772156649015329


def trapezoid_weights(f: np.ndarray) -> np.ndarray:
    """Weights w with ``sum w g(f) = trapezoid integral of g`` over the grid ``f`` [Hz]."""
    f = np.asarray(f, dtype=float)
    w = np.zeros_like(f)
    d = np.diff(f)
    w[:-1] += d / 2
    w[1:] += d / 2
    return w


def davenport_peak_factor(nu_hz: np.ndarray, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Davenport (1964) peak factor ``g = sqrt(2 ln(nu T)) + gamma_E / sqrt(2 ln(nu T))``.

    Parameters
    ----------
    nu_hz : mean zero up-crossing rate [Hz] (``sigma_velocity / (2 pi sigma_displacement)``).
    duration_s : T [s].

    Returns
    -------
    g : peak factor; valid : bool mask where ``nu T > e`` (asymptotic formula meaningful). Where not valid
        (including DOFs without response, nu = 0), g is 0: use the std itself, not g, there.
    """
    nu = np.asarray(nu_hz, dtype=float)
    x = nu * duration_s
    valid = x > np.e
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(2 * np.log(np.where(valid, x, np.e)))
        g = np.where(valid, r + EULER_GAMMA / r, 0.0)
    return g, valid


@dataclass
class FDResult:
    """Frequency-domain response.

    Attributes
    ----------
    freqs_hz : (n_f,)
    cov_q, cov_qd, cov_qdd : (nm, nm) modal covariances of displacement, velocity, acceleration.
    std_nodes, std_nodes_vel, std_nodes_acc : (n_nodes, 6) standard deviations in Gs [m, rad, /s, /s^2].
    nu_nodes : (n_nodes, 6) zero up-crossing rates [Hz]; peak_factor, peak_valid : (n_nodes, 6).
    extreme_nodes : (n_nodes, 6) expected extremes ``|mean| + g sigma`` (mean from ``mean_nodes`` or 0).
    S_qq : (n_f, nm, nm) complex modal response cross-spectra, or None (``keep_spectra=False``).
    std_nodes_Ls, std_nodes_acc_Ls : (n_nodes, 6) displacement and acceleration std in the nodes' local
        girder axes (the Ls conversion at the end of sec. 5.2).
    sensor_ids, std_sensors, std_sensors_acc (n_s, 3), S_sensors (n_f, n_s, 3): displacement and
        acceleration std and displacement auto-spectra at sensors in their axes (None without sensors).
    node_spectra : (n_f, n_nodes, 6) if requested.
    duration_s : float (for the peak factors).
    weights : (n_f,) quadrature weights used [Hz].
    convergence : Convergence or None (a FrequencyGrid was used: error estimate of every std).
    """

    freqs_hz: np.ndarray
    cov_q: np.ndarray
    cov_qd: np.ndarray
    cov_qdd: np.ndarray
    std_nodes: np.ndarray
    std_nodes_vel: np.ndarray
    std_nodes_acc: np.ndarray
    nu_nodes: np.ndarray
    peak_factor: np.ndarray
    peak_valid: np.ndarray
    extreme_nodes: np.ndarray
    duration_s: float
    std_nodes_Ls: np.ndarray | None = None
    std_nodes_acc_Ls: np.ndarray | None = None
    S_qq: np.ndarray | None = None
    sensor_ids: list | None = None
    std_sensors: np.ndarray | None = None
    std_sensors_acc: np.ndarray | None = None
    S_sensors: np.ndarray | None = None
    node_spectra: np.ndarray | None = None
    weights: np.ndarray | None = None
    convergence: Convergence | None = None


@dataclass
class Convergence:
    """Error estimate of the frequency integral, from the grid's nested coarser rule (structure/grid.py).

    Attributes
    ----------
    grid : the FrequencyGrid.
    std_rel_err, acc_rel_err : (n_nodes, 6) estimated relative error of the displacement and acceleration std
        at every nodal DOF (Gs), ``|var - var_check| / (8 * 2 var)``; 0 where the std is 0.
    sensor_rel_err, sensor_acc_rel_err : (n_s, 3) the same at the sensors (None without sensors).
    significant : (n_nodes, 6) bool: DOFs whose std is at least 1e-3 of the largest of its kind
        (translations, rotations); the maxima below are over these.
    """

    grid: FrequencyGrid
    std_rel_err: np.ndarray
    acc_rel_err: np.ndarray
    significant: np.ndarray
    sensor_rel_err: np.ndarray | None = None
    sensor_acc_rel_err: np.ndarray | None = None

    def max_err(self, what: str = "displacement", component: int | None = None) -> float:
        """Largest estimated relative error of the std over the significant DOFs (of one component 0-5)."""
        e = self.std_rel_err if what == "displacement" else self.acc_rel_err
        m = self.significant.copy()
        if component is not None:
            m[:, [c for c in range(6) if c != component]] = False
        return float(e[m].max()) if m.any() else 0.0

    def report(self) -> str:
        """Text: the grid and the estimated error of the std per component (displacement, acceleration)."""
        comp = ("x", "y", "z", "rx", "ry", "rz")
        lines = [f"FD grid: {self.grid.describe()}",
                 "  estimated relative error of the std (nested rule on every third point, Richardson h^2), "
                 "max over the nodes:"]
        for what in ("displacement", "acceleration"):
            parts = [f"{comp[c]} {100 * self.max_err(what, c):.2g} %" for c in range(6)
                     if self.significant[:, c].any()]
            lines.append(f"    {what:<12}: max {100 * self.max_err(what):.2g} % ({', '.join(parts)})")
        return "\n".join(lines)


def buffeting_response_fd(modal, A_b_el, S_aa: np.ndarray | Callable, freqs_hz=None, *, T_GsGw=None,
                          K_ae=None, C_ae=None, duration_s: float = 600.0, mean_nodes=None, sensors=None,
                          include_hydro: bool = True, keep_spectra: bool = True, node_spectra: bool = False,
                          chunk: int = 32, S_layout: str = "auto",
                          basis: ModalBasis | None = None) -> FDResult:
    """Buffeting response spectra and statistics (eqs. 136-141).

    Parameters
    ----------
    modal : ModalModel
    A_b_el : ``(n_el, 6, 3)`` or ``(n_f, n_el, 6, 3)``
        Per-unit-length buffeting matrices mapping (u, v, w) [m/s] at each element to forces per unit
        length [N/m, N m/m]. In Gs, or in Gw if ``T_GsGw`` is given (then ``P_b = T_GsGw A_b,Gw``, eq. 141;
        the element length L is applied by the modal spreading). Frequency-dependent with admittance.
    S_aa : array or callable ``S_aa(freqs_hz_chunk) -> array``
        Single-sided turbulence cross-spectra [(m/s)^2/Hz] at the elements, either ``(n_f, 3, n_el, n_el)``
        (u, v, w uncorrelated, one n_el x n_el block per component; ``(3, n_f, n_el, n_el)``, the layout of
        ``skewwind_ros.wind.coherence.cross_spectral_blocks``, is accepted too) or ``(n_f, 3 n_el, 3 n_el)``
        with index ``3 e + c``; ``S_ij = E[conj(X_i) X_j]``. A callable is evaluated chunk by chunk
        (bounded memory). A :class:`~skewwind_ros.structure.separation.SeparationSpectra` (co-spectra that
        depend on the pair through its separation only) takes eq. 139 as an exact sum over the separation
        classes when the buffeting matrices are constant and real and that needs fewer flops.
    freqs_hz : (n_f,) increasing frequencies >= 0 [Hz] (trapezoidal rule), or a
        :class:`~skewwind_ros.structure.grid.FrequencyGrid` (its weights; error estimate in
        ``FDResult.convergence``), or None: :func:`~skewwind_ros.structure.grid.response_grid` of ``modal``
        with ``K_ae``/``C_ae`` (then S_aa must be a callable and A_b_el constant).
    T_GsGw : (3, 3) or (n_el, 3, 3), optional.
    K_ae, C_ae : ``(nm, nm)``, ``(n_f, nm, nm)`` or a callable ``f -> (n_f, nm, nm)``, optional
        Modal aeroelastic stiffness/damping (sign of eqs. 132-133: added), real or complex.
    duration_s : float
        Duration for the Davenport peak factors [s].
    mean_nodes : (n_nodes, 6), optional mean displacements (static.py) for the expected extremes.
    sensors : SensorSet, optional: also give displacement std and spectra at these sensors.
    include_hydro : bool
        Add frequency-dependent pontoon added mass/damping (FE bridges with tables).
    keep_spectra : bool
        Keep ``S_qq`` (n_f x nm x nm complex) in the result.
    node_spectra : bool
        Also return displacement auto-spectra at all nodes ``(n_f, n_nodes, 6)``.
    chunk : int
        Frequencies per chunk.
    S_layout : 'auto' | 'fc' | 'cf'
        Block layout of S_aa, frequency-first or component-first ('auto' decides from the shape).
    basis : :class:`~skewwind_ros.structure.separation.ModalBasis`, optional
        A prebuilt separation basis (:func:`separation_basis`, then ``.scaled(s)`` for buffeting matrices
        ``s`` times the reference ones): S_aa must be the SeparationSpectra of its classes and ``A_b_el``
        constant; it is then always used (no rebuild, no flops test) and checked against this call's modal
        load matrices (ValueError if it is another's). None: built here when it pays, as before.

    Returns
    -------
    FDResult
    """
    br = modal.bridge
    n_el, nm = br.n_el, modal.n_modes
    if freqs_hz is None:
        freqs_hz = response_grid(modal, K_ae, C_ae, include_hydro=include_hydro)
    f_in, w_grid, w_check, grid = as_grid(freqs_hz)
    f, A = _checked_inputs(modal, A_b_el, f_in, T_GsGw, duration_s, S_layout)
    n_f = f.size
    freq_dep_W = A.ndim == 4
    W_const, Wt_const, active = (None, None, None) if freq_dep_W else _load_matrices(modal, A)

    w_int = trapezoid_weights(f) if w_grid is None else w_grid
    cov = np.zeros((3, nm, nm))
    cov_chk = None if w_check is None else np.zeros((3, nm, nm))
    K0, C0 = np.asarray(modal.K_modal), np.asarray(modal.C_modal)
    K_c, C_c, K_ae, C_ae, coupled, hydro = _folded_terms(modal, K0, C0, K_ae, C_ae, include_hydro)
    sep_M, sep_scale = _separation_basis(S_aa, Wt_const, active, basis, n_el, nm, n_f)
    S_keep = np.empty((n_f, nm, nm), dtype=complex) if keep_spectra else None
    sens_S = None
    if sensors is not None and len(sensors):
        Ssens = sensors.S.reshape(-1, nm)  # (n_s*3, nm)
        sens_S = np.empty((n_f, Ssens.shape[0]))
    node_S = np.empty((n_f, br.n_nodes * 6)) if node_spectra else None
    Phi = modal.phi_dof

    for sl in _chunks(n_f, chunk, S_layout):
        fc = f[sl]
        if sep_M is not None:  # eq. 139 as a sum over separation classes (structure/separation.py)
            v = S_aa.class_values(fc)
            SFF = separation.force_spectra(v if len(active) == 3 else v[:, active], sep_M, nm, sep_scale)
        else:
            S, blocks = _chunk_spectra(S_aa, sl, fc, n_el, S_layout)
            W = modal_buffeting_matrix(modal, A[sl]) if freq_dep_W else W_const  # ([nc,] nm, n_el, 3)
            if blocks and active is not None and len(active) < 3:
                S = S[:, active]
            SFF = _force_spectra(W, Wt_const, S, blocks, n_el)
        om = 2 * np.pi * fc
        if coupled:
            Sqq, Re = _coupled_response(modal, K_c, C_c, K_ae, C_ae, hydro, sl, fc, SFF, S_keep is not None)
        else:
            h = 1.0 / (-(om**2)[:, None] + 1j * om[:, None] * np.diag(C0) + np.diag(K0))  # (nc, nm)
            Sqq = np.conj(h)[:, :, None] * SFF * h[:, None, :]
            Re = Sqq.real
        if S_keep is not None:
            S_keep[sl] = Sqq
        wc = w_int[sl]
        cov[0] += np.tensordot(wc, Re, axes=1)
        cov[1] += np.tensordot(wc * om**2, Re, axes=1)
        cov[2] += np.tensordot(wc * om**4, Re, axes=1)
        if cov_chk is not None:
            wk = w_check[sl]
            cov_chk[0] += np.tensordot(wk, Re, axes=1)
            cov_chk[2] += np.tensordot(wk * om**4, Re, axes=1)
        if sens_S is not None:
            sens_S[sl] = np.einsum("ki,fij,kj->fk", Ssens, Re, Ssens, optimize=True)
        if node_S is not None:
            node_S[sl] = np.einsum("ki,fij,kj->fk", Phi, Re, Phi, optimize=True)
    res = _statistics(modal, f, cov, duration_s, mean_nodes, S_keep)
    if sens_S is not None:
        Ssens3 = sensors.S
        var = np.einsum("sai,ij,saj->sa", Ssens3, cov[0], Ssens3)
        var_a = np.einsum("sai,ij,saj->sa", Ssens3, cov[2], Ssens3)
        res.sensor_ids = list(sensors.ids)
        res.std_sensors = _sqrt_var(var, "sensor")
        res.std_sensors_acc = _sqrt_var(var_a, "sensor acceleration")
        res.S_sensors = sens_S.reshape(n_f, len(sensors), 3)
    if node_S is not None:
        res.node_spectra = node_S.reshape(n_f, br.n_nodes, 6)
    res.weights = w_int
    if grid is not None:
        res.convergence = _convergence(modal, grid, cov, cov_chk, sensors if sens_S is not None else None)
    return res


def _convergence(modal, grid: FrequencyGrid, cov: np.ndarray, cov_chk: np.ndarray, sensors) -> Convergence:
    """Estimated relative error of every std from the nested rule ((I - I_check) / 8, structure/grid.py)."""
    Phi = modal.phi_dof

    def rel(P, C, Cc):
        v = np.einsum("ki,ij,kj->k", P, C, P, optimize=True)
        vc = np.einsum("ki,ij,kj->k", P, Cc, P, optimize=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(v > 0, np.abs(v - vc) / 16.0 / v, 0.0)

    n = modal.bridge.n_nodes
    e_d = rel(Phi, cov[0], cov_chk[0]).reshape(n, 6)
    e_a = rel(Phi, cov[2], cov_chk[2]).reshape(n, 6)
    sd = np.sqrt(np.maximum(np.einsum("ki,ij,kj->k", Phi, cov[0], Phi, optimize=True), 0.0)).reshape(n, 6)
    sig = np.zeros_like(sd, dtype=bool)
    for cols in ((0, 1, 2), (3, 4, 5)):
        top = sd[:, cols].max()
        sig[:, cols] = (sd[:, cols] >= 1e-3 * top) & (top > 0)
    out = Convergence(grid=grid, std_rel_err=e_d, acc_rel_err=e_a, significant=sig)
    if sensors is not None:
        Ss = sensors.S.reshape(-1, modal.n_modes)
        out.sensor_rel_err = rel(Ss, cov[0], cov_chk[0]).reshape(len(sensors), 3)
        out.sensor_acc_rel_err = rel(Ss, cov[2], cov_chk[2]).reshape(len(sensors), 3)
    return out


def _chunks(n_f: int, chunk: int, S_layout: str) -> list[slice]:
    """Slices of at most ``chunk`` frequencies; with ``S_layout='auto'`` no chunk of exactly 3 frequencies
    (ambiguous between the block layouts) unless the whole grid has 3."""
    chunk = max(1, int(chunk))
    edges = list(range(0, n_f, chunk)) + [n_f]
    if S_layout == "auto" and len(edges) > 2 and edges[-1] - edges[-2] == 3:
        edges[-2] -= 1 if edges[-2] - edges[-3] > 4 else -1
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def _folded_terms(modal, K0: np.ndarray, C0: np.ndarray, K_ae, C_ae, include_hydro: bool):
    """Constant self-excited terms folded into the modal stiffness/damping once (not per chunk).

    Returns ``(K_c, C_c, K_ae, C_ae, coupled, hydro)``: the folded matrices, what stays frequency-dependent
    (None when folded), whether the modes couple (off-diagonal terms, self-excited or pontoon tables) and
    whether the pontoon's frequency-dependent added mass/damping applies.
    """
    nm = K0.shape[0]
    off_diag = np.count_nonzero(C0 - np.diag(np.diag(C0))) + np.count_nonzero(K0 - np.diag(np.diag(K0)))
    hydro = include_hydro and modal.assembled is not None and bool(modal.assembled.freq_items)
    coupled = K_ae is not None or C_ae is not None or off_diag > 0 or hydro
    K_c, C_c = K0, C0
    if K_ae is not None and not callable(K_ae) and np.shape(K_ae) == (nm, nm):
        K_c, K_ae = K0 + np.asarray(K_ae), None
    if C_ae is not None and not callable(C_ae) and np.shape(C_ae) == (nm, nm):
        C_c, C_ae = C0 + np.asarray(C_ae), None
    return K_c, C_c, K_ae, C_ae, coupled, hydro


def _checked_inputs(modal, A_b_el, freqs_hz, T_GsGw, duration_s, S_layout) -> tuple[np.ndarray, np.ndarray]:
    """The frequencies (n_f,) [Hz] and the buffeting matrices in Gs (eq. 141), checked."""
    n_el = modal.bridge.n_el
    f = np.asarray(freqs_hz, dtype=float)
    if f.ndim != 1 or f.size < 2 or not np.all(np.isfinite(f)) or np.any(f < 0) or np.any(np.diff(f) <= 0):
        raise ValueError("freqs_hz: expected >= 2 finite, non-negative, strictly increasing frequencies")
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be > 0, got {duration_s!r}")
    if S_layout not in ("auto", "fc", "cf"):
        raise ValueError(f"S_layout must be 'auto', 'fc' or 'cf', got {S_layout!r}")
    n_f = f.size
    A = np.asarray(A_b_el)
    if A.shape not in ((n_el, 6, 3), (n_f, n_el, 6, 3)):
        raise ValueError(f"A_b_el: expected ({n_el}, 6, 3) or ({n_f}, {n_el}, 6, 3), got {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("A_b_el: contains NaN/inf")
    if T_GsGw is not None:
        T = np.asarray(T_GsGw, dtype=float)
        if T.shape not in ((3, 3), (n_el, 3, 3)):
            raise ValueError(f"T_GsGw: expected (3, 3) or ({n_el}, 3, 3), got {T.shape}")
        A = block6(T) @ A
    return f, A


def _load_matrices(modal, A: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Constant buffeting matrices ``A`` (n_el, 6, 3) in Gs -> the modal load matrices ``W`` (nm, n_el, 3)
    (eq. 141 folded into eq. 139), ``Wt`` (n_active, nm, n_el) of the turbulence components that carry load
    (a component without load gets no product) and those components."""
    W = modal_buffeting_matrix(modal, A)  # (nm, n_el, 3)
    Wt = np.ascontiguousarray(np.moveaxis(W, -1, 0))  # (3, nm, n_el)
    active = [c for c in range(3) if np.any(Wt[c])]
    if len(active) < 3:
        Wt = Wt[active]
    return W, Wt, active


def separation_basis(modal, A_b_el, S_aa: SeparationSpectra, *, T_GsGw=None) -> ModalBasis:
    """The separation path's modal basis (structure/separation.py) of constant real buffeting matrices
    ``A_b_el`` (n_el, 6, 3) (in Gs, or in Gw with ``T_GsGw``, as :func:`buffeting_response_fd`) and the class
    table of ``S_aa``, to pass as ``buffeting_response_fd(..., basis=...)`` to every call with the same
    classes and buffeting matrices ``s A_b_el`` (``.scaled(s)``: ``M(s A_b) = s^2 M(A_b)``, eqs. 139, 141).
    Its values are those :func:`buffeting_response_fd` builds itself; only ``S_aa``'s classes are used."""
    if not isinstance(S_aa, SeparationSpectra):
        raise ValueError(f"separation_basis: S_aa must be a SeparationSpectra, got {type(S_aa).__name__}")
    n_el = modal.bridge.n_el
    if S_aa.n_el != n_el:
        raise ValueError(f"separation_basis: S_aa has {S_aa.n_el} elements, the bridge {n_el}")
    _, A = _checked_inputs(modal, A_b_el, np.array([0.0, 1.0]), T_GsGw, 1.0, "auto")
    if A.ndim != 3 or np.iscomplexobj(A):
        raise ValueError(f"separation_basis: A_b_el must be constant and real (n_el, 6, 3), got {A.shape} "
                         f"{A.dtype}")
    _, Wt, active = _load_matrices(modal, A)
    M = separation.modal_basis(S_aa, Wt)
    return ModalBasis(M, Wt, tuple(active), S_aa.classes, S_aa.n_classes)


def _separation_basis(S_aa, Wt_const, active, basis, n_el: int, nm: int, n_f: int):
    """``(M, s^2)``: the separation path's modal basis (structure/separation.py) and the factor of its
    ``S_FF``, or ``(None, 1)`` (dense blocks). Without a prebuilt ``basis``: built here when S_aa is a
    SeparationSpectra of the girder, the buffeting matrices are constant and real, and it needs fewer flops
    than the dense blocks. A prebuilt one (``ModalBasis``: ``S_FF = s^2 (v @ M_ref)``, eq. 139) is checked
    against this call's modal load matrices ``Wt_const`` (None: frequency-dependent)."""
    if basis is not None:
        why = "the buffeting matrices are frequency-dependent" if Wt_const is None else basis.fits(
            S_aa, Wt_const, active)
        if why is not None:
            raise ValueError(f"basis: not the separation basis of this call ({why})")
        return basis.M, basis.scale * basis.scale
    if not isinstance(S_aa, SeparationSpectra) or Wt_const is None or np.iscomplexobj(Wt_const):
        return None, 1.0
    if S_aa.n_el != n_el or not separation.pays(S_aa, nm, Wt_const.shape[0], n_f):
        return None, 1.0
    return separation.modal_basis(S_aa, Wt_const), 1.0


def _chunk_spectra(S_aa, sl: slice, fc: np.ndarray, n_el: int, S_layout: str) -> tuple[np.ndarray, bool]:
    """S_aa at the chunk ``fc``: ``(nc, 3, n_el, n_el)`` blocks (True) or ``(nc, 3 n_el, 3 n_el)`` (False)."""
    nc = fc.size
    S = S_aa(fc) if callable(S_aa) else np.asarray(S_aa)[sl]
    S = np.asarray(S)
    blocks = True
    fc_ok, cf_ok = S.shape == (nc, 3, n_el, n_el), S.shape == (3, nc, n_el, n_el)
    if fc_ok and cf_ok and S_layout == "auto":
        raise ValueError("S_aa: a chunk of 3 frequencies is ambiguous between (n_f, 3, n, n) and "
                         "(3, n_f, n, n): pass S_layout='fc' or 'cf'")
    if cf_ok and (S_layout == "cf" or (S_layout == "auto" and not fc_ok)):
        S = np.moveaxis(S, 0, 1)
    elif fc_ok and S_layout in ("auto", "fc"):
        pass
    elif S.shape == (nc, 3 * n_el, 3 * n_el):
        blocks = False
    else:
        raise ValueError(f"S_aa: expected (n_f, 3, {n_el}, {n_el}), (3, n_f, {n_el}, {n_el}) or "
                         f"(n_f, {3 * n_el}, {3 * n_el}) for a chunk of {nc} frequencies, got {S.shape}")
    if not np.isfinite(np.sum(S)) and not np.all(np.isfinite(S)):  # one pass; the exact check only then
        raise ValueError(f"S_aa: NaN/inf at frequencies {fc[~np.isfinite(S).reshape(nc, -1).all(1)][:3]}")
    if np.iscomplexobj(S) and not np.any(S.imag):  # no quad-spectra: real arithmetic (half the flops)
        S = S.real
    return S, blocks


def _force_spectra(W, Wt_const, S, blocks: bool, n_el: int) -> np.ndarray:
    """Modal force cross-spectra ``S_FF = W* S_aa W^T`` (eq. 139), (nc, nm, nm)."""
    if blocks:
        # one batched product over (frequency, component): sum_c W_c* S_c W_c^T
        Wt = Wt_const if Wt_const is not None else np.ascontiguousarray(np.moveaxis(W, -1, -3))
        Wl = np.conj(Wt) if np.iscomplexobj(Wt) else Wt
        return ((Wl @ S) @ np.swapaxes(Wt, -1, -2)).sum(axis=-3)
    Wf = W.reshape(*W.shape[:-2], n_el * 3)
    return (np.conj(Wf) @ S) @ np.swapaxes(Wf, -1, -2)


def _coupled_response(modal, K0, C0, K_ae, C_ae, hydro: bool, sl: slice, fc: np.ndarray, SFF: np.ndarray,
                      keep: bool):
    """``S_qq = H* S_FF H^T`` (eq. 138) with ``H`` of eq. 140 (self-excited and hydrodynamic terms coupling
    the modes); returns (S_qq or None when not ``keep`` and S_FF is real, Re S_qq)."""
    nm = K0.shape[0]
    om = 2 * np.pi * fc
    Z = np.empty((fc.size, nm, nm), dtype=complex)
    Z.real = np.real(K0)
    Z.real[:, np.arange(nm), np.arange(nm)] -= (om**2)[:, None]
    Z.imag = om[:, None, None] * np.real(C0)
    if np.iscomplexobj(K0) or np.iscomplexobj(C0):  # complex constant self-excited terms
        Z += 1j * np.imag(K0) - om[:, None, None] * np.imag(C0)
    if hydro:
        dM, dC = modal.hydro(fc)
        Z += -(om**2)[:, None, None] * dM + 1j * om[:, None, None] * dC
    Kc = modal_terms_at(K_ae, fc, nm, "K_ae", sl)
    Cc = modal_terms_at(C_ae, fc, nm, "C_ae", sl)
    if Kc is not None:
        Z = Z + Kc
    if Cc is not None:
        Z = Z + 1j * om[:, None, None] * Cc
    H = np.linalg.inv(Z)
    if np.iscomplexobj(SFF):
        Sqq = np.conj(H) @ SFF @ np.swapaxes(H, -1, -2)  # eq. 138
        return Sqq, Sqq.real
    # real S_FF: Re(H* S H^T) = Hr S Hr^T + Hi S Hi^T, Im = Hr S Hi^T - Hi S Hr^T (half the flops of complex
    # products); Hb = [Hr, Hi] stacked (nc, nm, 2, nm): Y = (Hb S) (nc, nm, 2, nm), Re = [Y1, Y2] [Hr, Hi]^T
    # in two real products of twice the size instead of four
    nc = fc.size
    Hb = np.ascontiguousarray(H.view(float).reshape(nc, nm, nm, 2).transpose(0, 1, 3, 2))
    Y = (Hb.reshape(nc, 2 * nm, nm) @ SFF).reshape(nc, nm, 2, nm)
    Re = Y.reshape(nc, nm, 2 * nm) @ np.swapaxes(Hb.reshape(nc, nm, 2 * nm), -1, -2)
    if not keep:
        return None, Re
    Hr, Hi = Hb[:, :, 0], Hb[:, :, 1]
    return Re + 1j * (Y[:, :, 0] @ np.swapaxes(Hi, -1, -2) - Y[:, :, 1] @ np.swapaxes(Hr, -1, -2)), Re


def _sqrt_var(v: np.ndarray, what: str) -> np.ndarray:
    """Standard deviation from variances; a negative variance beyond round-off raises."""
    tol = 1e-9 * max(float(np.abs(v).max()), np.finfo(float).tiny)
    if np.any(v < -tol):
        raise ValueError(f"negative {what} variance {v.min():.3e}: S_aa is not positive semidefinite or "
                         "the system is unstable (check K_ae/C_ae)")
    return np.sqrt(np.maximum(v, 0.0))  # only round-off below zero remains


def _statistics(modal, f: np.ndarray, cov: np.ndarray, duration_s: float, mean_nodes, S_keep) -> FDResult:
    """Nodal standard deviations (Gs and local axes), crossing rates and expected extremes (eqs. 136-137)."""
    br, nm = modal.bridge, modal.n_modes
    Phi = modal.phi_dof

    def nodal_var(Cq, P=Phi):
        v = np.einsum("ki,ij,kj->k", P, Cq, P, optimize=True)
        return _sqrt_var(v, "nodal").reshape(br.n_nodes, 6)

    sd, sv, sa = (nodal_var(c) for c in cov)
    Phi_L = modal.phi_local().reshape(-1, nm)
    sd_L, sa_L = nodal_var(cov[0], Phi_L), nodal_var(cov[2], Phi_L)
    with np.errstate(divide="ignore", invalid="ignore"):
        nu = np.where(sd > 0, sv / (2 * np.pi * sd), 0.0)
    g, valid = davenport_peak_factor(nu, duration_s)
    mean = np.zeros_like(sd) if mean_nodes is None else np.abs(np.asarray(mean_nodes, dtype=float))
    if mean.shape != sd.shape:
        raise ValueError(f"mean_nodes: expected {sd.shape}, got {mean.shape}")
    return FDResult(freqs_hz=f, cov_q=cov[0], cov_qd=cov[1], cov_qdd=cov[2], std_nodes=sd, std_nodes_vel=sv,
                    std_nodes_acc=sa, nu_nodes=nu, peak_factor=g, peak_valid=valid,
                    extreme_nodes=mean + g * sd, duration_s=float(duration_s),
                    std_nodes_Ls=sd_L, std_nodes_acc_Ls=sa_L, S_qq=S_keep)
