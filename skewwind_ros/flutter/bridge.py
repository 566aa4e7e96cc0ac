"""Multimode bridge flutter from modal data (skew-wind paper eqs. 59-69 and 131-135).

Modal equation of motion with the self-excited forces moved to the left (eqs. 132-133):

    M_q q'' + (C_q + C~_ae(lambda, omega)) q' + (K_q + K~_ae(lambda, omega)) q = 0,
    K~_ae = sum_e int_e Phi_e^T K_AE,e Phi_e ds,    C~_ae alike,

with ``K_AE,e, C_AE,e (n_el, 6, 6)`` per unit length in Gs and the sign of eqs. 134-135
(``K_AE = -T_GsGw A_Delta,Gw T_GwGs``). The wind field is a REFERENCE field (speed ``U_ref`` per element,
directions fixed) scaled by ``lambda``; the solver scans lambda. For a homogeneous field of ``U_ref = 1``
m/s, lambda is the wind speed itself; for the live twin (:mod:`.margin`), ``U_ref`` is the current mean
field and ``lambda_cr`` the flutter margin.

The self-excited models (:class:`QuasiSteadySE`, :func:`quasi_steady_3d`, :func:`quasi_steady_2d`,
:class:`DerivativeSE`; all give ``matrices(lam, omega) -> (K_AE_el, C_AE_el)``) are those of
:mod:`.self_excited`, importable from here.

The p-k solution, mode tracking, divergence detection and results are those of :mod:`.pk`
(:func:`~skewwind_ros.flutter.pk.solve_pk`), applied to the modal coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import weakref

import numpy as np
from scipy import optimize

from skewwind_ros.flutter.derivatives import NAMES, PAPER_FLIPPED, stacked_derivatives
from skewwind_ros.flutter.model import SectionModel
from skewwind_ros.flutter.pk import solve_pk
from skewwind_ros.flutter.result import FlutterResult
from skewwind_ros.flutter.self_excited import DerivativeSE, QuasiSteadySE, quasi_steady_2d, quasi_steady_3d

__all__ = [
    "select_modes",
    "critical_speed_fast",
    "ModalData",
    "QuasiSteadySE",
    "DerivativeSE",
    "ModalAero",
    "quasi_steady_3d",
    "quasi_steady_2d",
    "critical_speed_bridge",
]

_GAUSS = np.array([0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)])


@dataclass(frozen=True)
class ModalData:
    """What the flutter solver needs from a structural model, as plain arrays.

    Attributes
    ----------
    omega : (nm,) circular frequencies [rad/s], > 0.
    zeta : (nm,) structural damping ratios [-].
    modal_mass : (nm,) [kg] (1 for mass-normalised modes).
    phi_q : (n_q, 6, nm) mode shapes at the integration points, Gs components [m/m, rad/m].
    w_q : (n_q,) integration weights [m] (element lengths, or L/2 at two Gauss points).
    el_q : (n_q,) element index of each integration point.
    phi_mid : (n_el, 6, nm) mode shapes at the element midpoints (for outputs).
    kinds : (nm,) 'vertical' | 'torsional' | 'lateral' | 'longitudinal' (for the 1-DOF classification).
    """

    omega: np.ndarray
    zeta: np.ndarray
    modal_mass: np.ndarray
    phi_q: np.ndarray
    w_q: np.ndarray
    el_q: np.ndarray
    phi_mid: np.ndarray
    kinds: tuple[str, ...] = ()

    def __post_init__(self):
        om = np.asarray(self.omega, float)
        nm = om.size
        if om.ndim != 1 or nm == 0 or np.any(~(om > 0)):
            raise ValueError(
                f"ModalData: omega must be a non-empty 1-D array of positive values, got {self.omega}"
            )
        for name, shape in (("zeta", (nm,)), ("modal_mass", (nm,))):
            a = np.asarray(getattr(self, name), float)
            if a.shape != shape or not np.all(np.isfinite(a)):
                raise ValueError(f"ModalData: {name} must be finite with shape {shape}, got {a.shape}")
        if np.any(np.asarray(self.modal_mass) <= 0):
            raise ValueError("ModalData: modal_mass must be > 0")
        pq = np.asarray(self.phi_q, float)
        if pq.ndim != 3 or pq.shape[1:] != (6, nm) or not np.all(np.isfinite(pq)):
            raise ValueError(f"ModalData: phi_q must be finite (n_q, 6, {nm}), got {pq.shape}")
        wq = np.asarray(self.w_q, float)
        if wq.shape != (pq.shape[0],) or np.any(~(wq > 0)):
            raise ValueError(f"ModalData: w_q must be positive with shape ({pq.shape[0]},), got {wq.shape}")
        pm = np.asarray(self.phi_mid, float)
        if pm.ndim != 3 or pm.shape[1:] != (6, nm):
            raise ValueError(f"ModalData: phi_mid must be (n_el, 6, {nm}), got {pm.shape}")
        eq = np.asarray(self.el_q, int)
        if eq.shape != (pq.shape[0],) or eq.min() < 0 or eq.max() >= pm.shape[0]:
            raise ValueError("ModalData: el_q must index the elements of phi_mid")
        kinds = tuple(self.kinds) if len(self.kinds) else ("",) * nm
        if len(kinds) != nm:
            raise ValueError(f"ModalData: kinds has {len(kinds)} entries for {nm} modes")
        for name, val in (("omega", om), ("phi_q", pq), ("w_q", wq), ("phi_mid", pm), ("el_q", eq)):
            object.__setattr__(self, name, val)
        object.__setattr__(self, "zeta", np.asarray(self.zeta, float))
        object.__setattr__(self, "modal_mass", np.asarray(self.modal_mass, float))
        object.__setattr__(self, "kinds", kinds)
        # projection operator: rows (q, i) weighted by sqrt(w)
        sw = np.sqrt(wq)[:, None, None]
        object.__setattr__(self, "_A", (pq * sw).reshape(-1, nm))
        object.__setattr__(self, "_pw", pq * sw)

    @property
    def n_modes(self) -> int:
        return self.omega.size

    @property
    def n_el(self) -> int:
        return self.phi_mid.shape[0]

    @classmethod
    def midpoint(cls, omega, zeta, modal_mass, phi_mid, L, kinds=()) -> ModalData:
        """Midpoint rule: one integration point per element with weight L_e [m]."""
        pm = np.asarray(phi_mid, float)
        n_el = pm.shape[0]
        return cls(omega, zeta, modal_mass, pm, np.asarray(L, float), np.arange(n_el), pm, tuple(kinds))

    @classmethod
    def from_modal_model(cls, mm, modes=None) -> ModalData:
        """From the structure package's ``ModalModel`` (linear interpolation of the nodal mode shapes, exact
        2-point Gauss rule per element: the structure's consistent load rule for K_AE/C_AE).

        ``modes``: None (all), an int (the first n) or an index array (e.g. :func:`select_modes`).
        """
        br = mm.bridge
        if modes is None:
            sel = np.arange(mm.n_modes)
        elif np.isscalar(modes):
            sel = np.arange(int(modes))
        else:
            sel = np.asarray(modes, int)
        nm = sel.size
        a, b = mm.phi[br.conn[:, 0]][:, :, sel], mm.phi[br.conn[:, 1]][:, :, sel]
        pq = a[:, None] + _GAUSS[None, :, None, None] * (b - a)[:, None]  # (n_el, 2, 6, nm)
        n_el = br.n_el
        return cls(
            mm.omega[sel],
            mm.zeta[sel],
            mm.modal_mass[sel],
            pq.reshape(n_el * 2, 6, nm),
            np.repeat(br.L / 2.0, 2),
            np.repeat(np.arange(n_el), 2),
            mm.phi_mid[:, :, sel],
            tuple(str(c) for c in mm.classes[sel]),
        )

    def project(self, k_el: np.ndarray) -> np.ndarray:
        """``sum_q w_q Phi_q^T k_(el_q) Phi_q``: (..., n_el, 6, 6) per unit length -> (..., nm, nm)."""
        k = np.asarray(k_el)[..., self.el_q, :, :]
        kphi = k @ self._pw  # (..., n_q, 6, nm)
        return np.swapaxes(self._A, 0, 1) @ kphi.reshape(*kphi.shape[:-3], -1, self.n_modes)


# --------------------------------------------------------------------------------------------------------
# the modal aeroelastic model and the solver


@dataclass
class ModalAero:
    """Adapter: modal self-excited matrices for :func:`~skewwind_ros.flutter.pk.solve_pk`.

    ``real_matrices(lam, omega) -> (0, -C~_ae, -K~_ae)`` (the p-k form: force = M_a q'' + C_a q' + K_a q).
    """

    modal: ModalData
    se: object
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def frequency_dependent(self) -> bool:
        return bool(getattr(self.se, "frequency_dependent", True))

    def _kind(self):
        """How the modal matrices are made, decided once: ('unit', K1, C1) frequency independent,
        ('basis', r, Kb, Cb, derivatives) one reduced frequency for the girder, or ('project',)."""
        kind = self._cache.get("kind")
        if kind is not None:
            return kind
        if not self.frequency_dependent:
            K1, C1 = self.se.matrices(1.0, 1.0)
            kind = ("unit", self.modal.project(K1), self.modal.project(C1))
        else:
            r = getattr(self.se, "single_K", None)
            if r is not None:
                # one reduced frequency for the whole girder: 18 precomputed modal matrices per derivative
                kind = ("basis", r, *_modal_basis(self.modal, self.se), self.se.derivatives)
            else:
                kind = ("project",)
        self._cache["kind"] = kind
        return kind

    def modal_matrices(self, lam, omega):
        """(K~_ae, C~_ae) (..., nm, nm) at scale lam and frequency omega [rad/s] (scalar or (m,)); ``lam``
        a scalar, or for the frequency-independent and one-reduced-frequency models also an array that
        broadcasts with ``omega`` (one problem per entry)."""
        om = np.asarray(omega, dtype=float)
        kind = self._kind()
        if kind[0] == "unit":
            K1, C1 = kind[1], kind[2]
            la = np.asarray(lam, dtype=float)
            shape = (*np.broadcast_shapes(om.shape, la.shape), *K1.shape)
            la = la[..., None, None]
            return np.broadcast_to(la * la * K1, shape), np.broadcast_to(la * C1, shape)
        if kind[0] == "basis":
            r, Kb, Cb, derivs = kind[1:]  # Kb, Cb (18, nm * nm), paper-convention signs folded in
            dv = stacked_derivatives(derivs, r * om / lam)  # (..., 18), Scanlan's convention
            nm = self.modal.n_modes
            lead = dv.shape[:-1]
            w = om[..., None, None]
            return w * w * (dv @ Kb).reshape(*lead, nm, nm), w * (dv @ Cb).reshape(*lead, nm, nm)
        K, C = self.se.matrices(lam, om)
        return self.modal.project(K), self.modal.project(C)

    def real_matrices(self, lam: float, omega):
        K, C = self.modal_matrices(lam, omega)
        z = self._cache.get("zero")
        if z is None:
            z = self._cache["zero"] = np.zeros(K.shape[-2:])
            z.setflags(write=False)
        return z, -C, -K

    def stiffness_at_speeds(self, lams, omega: float) -> np.ndarray:
        """``K_a = -K~_ae`` (n, nm, nm) at the scales ``lams`` (n,) and one frequency [rad/s] (the static
        divergence scan), one call where the model allows it."""
        lams = np.asarray(lams, dtype=float)
        if self._kind()[0] == "project":
            return np.stack([self.real_matrices(float(la), omega)[2] for la in lams])
        return -self.modal_matrices(lams, np.full(lams.shape, float(omega)))[0]

    def complex_matrix(self, lam: float, omega):
        K, C = self.modal_matrices(lam, omega)
        om = np.asarray(omega, dtype=float)[..., None, None]
        return -(K + 1j * om * C)


#: Modal 18-derivative bases of recent (modal, self-excited model) pairs, keyed by their ids and checked by
#: weak references (a repeated solve of the same bridge and wind field skips the projection).
_BASIS_CACHE: dict = {}
_BASIS_CACHE_SIZE = 16


def _modal_basis(modal: ModalData, se):
    """``(Kb, Cb)`` (18, nm * nm): the modal matrices of each unit derivative at omega = 1 (DerivativeSE
    with one K for the girder), with the Scanlan -> paper sign of each derivative folded in; cached."""
    key = (id(modal), id(se))
    hit = _BASIS_CACHE.get(key)
    if hit is not None and hit[0]() is modal and hit[1]() is se:
        return hit[2]
    Kn, Cn = se.unit_basis_stacked()
    sign = np.array([-1.0 if n in PAPER_FLIPPED else 1.0 for n in NAMES])[:, None]
    nm = modal.n_modes
    basis = (sign * modal.project(Kn).reshape(len(NAMES), nm * nm),
             sign * modal.project(Cn).reshape(len(NAMES), nm * nm))
    if len(_BASIS_CACHE) >= _BASIS_CACHE_SIZE:
        _BASIS_CACHE.pop(next(iter(_BASIS_CACHE)))
    _BASIS_CACHE[key] = (weakref.ref(modal), weakref.ref(se), basis)
    return basis


def bridge_section_model(modal: ModalData, se, B_ref: float | None = None) -> SectionModel:
    """The modal equations as a :class:`~skewwind_ros.flutter.model.SectionModel` (DOFs = modes)."""
    m = modal.modal_mass
    M = np.diag(m)
    K = np.diag(m * modal.omega**2)
    C = np.diag(2.0 * modal.zeta * m * modal.omega)
    B = float(np.mean(getattr(se, "B", 1.0))) if B_ref is None else float(B_ref)
    names = tuple(k or f"mode{i + 1}" for i, k in enumerate(modal.kinds))
    return SectionModel(M, C, K, ModalAero(modal, se), names, B)


def critical_speed_bridge(
    modal: ModalData,
    se,
    U_max: float,
    n_speeds: int = 24,
    tol: float = 1e-8,
    max_iter: int = 60,
    modes: list[int] | None = None,
    beyond: float | None = 0.05,
) -> FlutterResult:
    """Multimode flutter of a bridge (public bridge-level solver of issue 5).

    Parameters
    ----------
    modal : ModalData
        Modal model (:meth:`ModalData.from_modal_model` for the structure package's modes).
    se : QuasiSteadySE or DerivativeSE
        Self-excited forces of the reference wind field (``se.U_ref`` per element).
    U_max : float
        Largest scale lambda searched. With ``U_ref = 1`` m/s everywhere, lambda is the speed [m/s].
    n_speeds, tol, max_iter, modes, beyond :
        See :func:`~skewwind_ros.flutter.pk.solve_pk` (``beyond``: damping curves stop 5 % above the
        first unstable speed by default; None continues to U_max).

    Returns
    -------
    FlutterResult
        ``U_cr`` = lambda_cr * max(U_ref) [m/s] (the largest mean speed along the bridge at flutter),
        ``extra['lambda_cr']``, ``extra['shape']`` the critical mode shape at the element midpoints
        (n_el, 6) complex in Gs, ``extra['participation']`` (nm,) strain-energy shares of the modes in the
        flutter mode; ``kind`` tells coupled / single-mode torsional flutter / single-mode galloping;
        ``U_div`` the static divergence speed; ``U``, ``zeta``, ``freq`` the modal damping curves (U column in
        m/s of the peak speed).
    """
    model = bridge_section_model(modal, se)
    res = solve_pk(
        model, U_max=U_max, n_speeds=n_speeds, tol=tol, max_iter=max_iter, modes=modes, beyond=beyond
    )
    Upk = float(np.max(getattr(se, "U_mean", None) if getattr(se, "U_mean", None) is not None else se.U_ref))
    res.extra["lambda_cr"] = res.U_cr
    res.extra["lambda_div"] = res.U_div
    res.extra["U_ref_max"] = Upk
    res.extra["notes"] = tuple(getattr(se, "notes", ()))
    res.extra["lambda"] = res.U.copy()
    res.U = res.U * Upk
    res.U_max = res.U_max * Upk
    if res.found:
        res.U_cr = res.U_cr * Upk
        res.K_cr = res.K_cr / Upk
        q = res.mode
        e = np.abs(q) ** 2 * modal.modal_mass * modal.omega**2
        res.extra["participation"] = e / e.sum()
        res.extra["shape"] = np.einsum("eim,m->ei", modal.phi_mid, q)
        res.kind = _bridge_kind(res.extra["participation"], modal.kinds)
    if np.isfinite(res.U_div):
        res.U_div = res.U_div * Upk
    return res


def _companion(M, C0, K0, K1, C1, lam):
    """Modal companion matrix at scale lam for frequency-independent forces (K0 + lam^2 K1, C0 + lam C1);
    ``K1, C1`` (nm, nm) or stacked (n, nm, nm) -> (2 nm, 2 nm) or (n, 2 nm, 2 nm)."""
    n = M.shape[0]
    Minv = 1.0 / np.diag(M)
    A = np.zeros((*np.shape(K1)[:-2], 2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :n] = -Minv[:, None] * (K0 + lam * lam * K1)
    A[..., n:, n:] = -Minv[:, None] * (C0 + lam * C1)
    return A


def _divergence_scale(K0: np.ndarray, K1: np.ndarray) -> float:
    """Exact static divergence scale: ``det(K0 + lam^2 K1) = 0`` <=> ``lam^2 = -1/nu`` for the real negative
    eigenvalues nu of ``K0^-1 K1``; the smallest such lam, else nan."""
    nu = np.linalg.eigvals(np.linalg.solve(K0, K1))
    tol = 1e-9 * max(float(np.abs(nu).max()), 1e-300)
    real_neg = nu[(np.abs(nu.imag) < tol) & (nu.real < 0)].real
    return float(np.sqrt(-1.0 / real_neg).min()) if real_neg.size else float("nan")


def critical_speed_fast(
    modal: ModalData, se, U_max: float, n_speeds: int = 16, xtol: float = 1e-6, zeta_flutter: float = 0.0
) -> FlutterResult:
    """Critical scale for FREQUENCY-INDEPENDENT self-excited forces without mode tracking (sweeps, margins).

    ``g(lam) = min over oscillatory eigenvalues of zeta`` is continuous (a minimum of continuous branches),
    so its first sign change on a grid of ``n_speeds`` scales is refined by Brent's method on eigenvalues
    alone; the flutter eigenvector is computed once at the end. Static divergence is exact:
    ``det(K0 + lam^2 K1) = 0`` <=> ``lam^2 = -1/nu`` for the real negative eigenvalues nu of ``K0^-1 K1``.
    Same result fields as :func:`critical_speed_bridge`, except that ``zeta``/``freq`` hold the single
    least-damped curve (no tracking).
    """
    if getattr(se, "frequency_dependent", True):
        raise ValueError(
            "critical_speed_fast needs frequency-independent self-excited forces (QuasiSteadySE)"
        )
    _check_U_max(U_max)
    K1, C1 = ModalAero(modal, se).modal_matrices(1.0, 1.0)
    return fast_from_modal(modal, K1, C1, float(np.max(se.U_ref)), float(np.mean(getattr(se, "B", 1.0))),
                           tuple(getattr(se, "notes", ())), U_max, n_speeds, xtol, zeta_flutter)


def _check_U_max(U_max: float) -> None:
    if not (U_max > 0 and np.isfinite(U_max)):
        raise ValueError(f"critical_speed_fast: U_max must be finite and > 0, got {U_max!r}")


def _still_air(modal: ModalData):
    """(M, K0, C0) diagonal modal matrices of the structure."""
    m = modal.modal_mass
    return np.diag(m), np.diag(m * modal.omega**2), np.diag(2 * modal.zeta * m * modal.omega)


def _zeta_min(s: np.ndarray, w_min: float, zeta_flutter: float) -> tuple[float, float]:
    """(least damping ratio of the oscillatory eigenvalues ``s`` minus ``zeta_flutter``, its omega)."""
    osc = s[s.imag > 1e-3 * w_min]
    z = -osc.real / np.abs(osc)
    i = int(np.argmin(z))
    return float(z[i]) - zeta_flutter, float(osc[i].imag)


def scan_speeds(U_max: float, n_speeds: int) -> np.ndarray:
    """The scales of :func:`critical_speed_fast`'s scan, ``U_max / n ... U_max``."""
    return np.linspace(U_max / n_speeds, U_max, n_speeds)


def scan_many(modal: ModalData, K1s: np.ndarray, C1s: np.ndarray, U_max: float, n_speeds: int,
              zeta_flutter: float = 0.0) -> list[tuple]:
    """:func:`critical_speed_fast`'s scan for several modal self-excited systems ``K1s, C1s (n, nm, nm)`` at
    once: at each scale the systems that have not gone unstable yet get one batched eigenvalue call. Returns
    per system ``(zs, fs, k_hit, s_last)``, exactly what the sequential scan gives."""
    M, K0, C0 = _still_air(modal)
    w_min = float(modal.omega.min())
    lams = scan_speeds(U_max, n_speeds)
    n = K1s.shape[0]
    zs, fs = np.empty((n, n_speeds)), np.empty((n, n_speeds))
    k_hit = [None] * n
    s_last = [None] * n
    active = np.arange(n)
    for k, lam in enumerate(lams):
        if active.size == 0:
            break
        s_all = np.linalg.eigvals(_companion(M, C0, K0, K1s[active], C1s[active], lam))
        still = []
        for i, s in zip(active, s_all):
            zs[i, k], w = _zeta_min(s, w_min, zeta_flutter)
            fs[i, k] = w / (2 * np.pi)
            s_last[i] = s
            if zs[i, k] <= -1e-9:
                k_hit[i] = k
            else:
                still.append(i)
        active = np.array(still, dtype=int)
    return [(zs[i], fs[i], k_hit[i], s_last[i]) for i in range(n)]


def fast_from_modal(modal: ModalData, K1: np.ndarray, C1: np.ndarray, Upk: float, B_mean: float,
                    notes: tuple, U_max: float, n_speeds: int = 16, xtol: float = 1e-6,
                    zeta_flutter: float = 0.0, scan: tuple | None = None) -> FlutterResult:
    """:func:`critical_speed_fast` from the modal self-excited matrices at unit scale ``K1, C1 (nm, nm)``
    (``K~_ae = lam^2 K1``, ``C~_ae = lam C1``); ``Upk`` the largest reference speed [m/s], ``B_mean`` the
    deck width [m] for K_cr; ``scan`` the result of :func:`scan_many` for this system, if already made."""
    M, K0, C0 = _still_air(modal)
    m = modal.modal_mass
    w_min = float(modal.omega.min())
    last = {}

    def zmin(lam):
        s = np.linalg.eigvals(_companion(M, C0, K0, K1, C1, lam))
        last.clear()
        last[lam] = s
        return _zeta_min(s, w_min, zeta_flutter)

    lams = scan_speeds(U_max, n_speeds)
    if scan is None:
        zs, fs = np.empty(n_speeds), np.empty(n_speeds)
        k_hit = None
        for k, lam in enumerate(lams):
            zs[k], w = zmin(lam)
            fs[k] = w / (2 * np.pi)
            if zs[k] <= -1e-9:
                k_hit = k
                break
    else:
        zs, fs, k_hit, s_last = scan
        last[float(lams[n_speeds - 1 if k_hit is None else k_hit])] = s_last
    keep = n_speeds if k_hit is None else k_hit + 1
    res = FlutterResult(
        U_max=float(U_max) * Upk,
        U=lams[:keep] * Upk,
        zeta=(zs[:keep] + zeta_flutter)[:, None],
        freq=fs[:keep, None],
        converged=np.ones((keep, 1), bool),
        method="eigenvalue scan",
    )
    lam_div = _divergence_scale(K0, K1)
    res.U_div = lam_div * Upk if np.isfinite(lam_div) and lam_div <= U_max else float("nan")
    res.extra.update(lambda_div=lam_div, U_ref_max=Upk, notes=notes)
    if k_hit is None:
        res.status = "divergence first" if np.isfinite(res.U_div) else "none below U_max"
        return res
    if k_hit == 0:
        res.status = "unstable at U_min"
        res.diagnostics.append(f"least-damped mode already unstable at lambda={lams[0]:.4g}")
        return res
    # the scan evaluated both ends of the bracket already: Brent gets those values back, not two new
    # eigen-solutions (the same numbers, bit for bit)
    known = {float(lams[k_hit - 1]): zs[k_hit - 1] + 1e-9, float(lams[k_hit]): zs[k_hit] + 1e-9}
    lam_cr = optimize.brentq(
        lambda x: known[x] if x in known else zmin(x)[0] + 1e-9, lams[k_hit - 1], lams[k_hit],
        xtol=xtol * lams[k_hit]
    )
    s, q = _critical_pair(_companion(M, C0, K0, K1, C1, lam_cr), last.get(lam_cr), w_min, modal.n_modes)
    e = np.abs(q) ** 2 * m * modal.omega**2
    res.U_cr, res.f_cr = lam_cr * Upk, float(s.imag / (2 * np.pi))
    res.K_cr = float(B_mean * s.imag / (lam_cr * Upk))
    res.mode, res.found, res.critical_mode = q, True, int(np.argmax(e))
    res.extra.update(
        lambda_cr=lam_cr, participation=e / e.sum(), shape=np.einsum("eim,m->ei", modal.phi_mid, q)
    )
    res.kind = _bridge_kind(e / e.sum(), modal.kinds)
    res.status = "divergence first" if np.isfinite(res.U_div) and res.U_div < res.U_cr else "flutter"
    return res


def _critical_pair(A: np.ndarray, s_all, w_min: float, n: int):
    """The least-damped oscillatory eigenvalue of the companion matrix A and its displacement eigenvector
    (largest component 1). ``s_all``: A's eigenvalues if known (the last root-finding step); the vector
    comes from two steps of inverse iteration at that eigenvalue (one complex LU) instead of a full
    eigen-decomposition with vectors."""
    if s_all is None:
        s_all = np.linalg.eigvals(A)
    osc = np.flatnonzero(s_all.imag > 1e-3 * w_min)
    s = s_all[osc[np.argmin(-s_all[osc].real / np.abs(s_all[osc]))]]
    try:
        v = np.ones(A.shape[0], complex)
        Ash = A - (s * (1 + 1e-12)) * np.eye(A.shape[0])
        for _ in range(2):
            v = np.linalg.solve(Ash, v)
            v = v / np.linalg.norm(v)
        ok = np.linalg.norm(A @ v - s * v) <= 1e-8 * np.linalg.norm(A, 1)
    except np.linalg.LinAlgError:
        ok = False
    if not ok:
        ss, X = np.linalg.eig(A)
        j = int(np.argmin(np.abs(ss - s)))
        s, v = ss[j], X[:, j]
    q = v[:n]
    return s, q / q[np.argmax(np.abs(q))]


def select_modes(
    kinds, freqs_hz, n_per_kind: dict | None = None, f_max_hz: float | None = None
) -> np.ndarray:
    """Indices of the modes kept for flutter: the lowest ``n_per_kind[kind]`` modes of each kind (default
    lateral 6, vertical 10, torsional 8, longitudinal 0) below ``f_max_hz``, sorted by frequency.

    Flutter of long-span decks couples the lowest vertical and torsional modes of similar shape (and, under
    skew wind, lateral ones); keeping them by kind avoids spending the mode budget on clusters such as the
    pontoon-heave modes of a floating bridge.
    """
    if n_per_kind is None:
        n_per_kind = {"lateral": 6, "vertical": 10, "torsional": 8, "longitudinal": 0}
    kinds = np.asarray(kinds)
    f = np.asarray(freqs_hz, float)
    f_lim = np.inf if f_max_hz is None else f_max_hz
    keep: list[int] = []
    for kind, n in n_per_kind.items():
        idx = np.flatnonzero((kinds == kind) & (f <= f_lim))
        keep.extend(idx[np.argsort(f[idx], kind="stable")][:n].tolist())
    if not keep:
        raise ValueError(f"select_modes: no mode of the kinds {sorted(n_per_kind)} below f_max_hz={f_max_hz}")
    return np.array(sorted(keep, key=lambda i: (f[i], i)))


def _bridge_kind(share: np.ndarray, kinds) -> str:
    i = int(np.argmax(share))
    if share[i] < 0.9:
        return "coupled flutter"
    if kinds[i] == "torsional":
        return "single-mode torsional flutter"
    return "single-mode galloping" if kinds[i] in ("vertical", "lateral", "") else f"single-mode ({kinds[i]})"
