"""One case of a study: the FD buffeting response on the converged grid, or the flutter U_cr of a direction.

Shared per process (built once, cached by bridge / approach / direction, never re-sent per task): the modal
model, and per direction and approach the **unit aeroelastic bases** at U = 1 m/s. The quasi-steady
matrices of the theory core scale exactly with the mean speed (checked to 1e-16): ``A_b(U) = U A_b(1)``,
``K_AE(U) = U^2 K_AE(1)``, ``C_AE(U) = U C_AE(1)`` (eqs. 59-64 and 113-117: the loads are
``1/2 rho U^2 B C``, their motion derivatives carry ``U^2`` for displacements and ``U`` for velocities),
so a case only scales three arrays; and the separation path's modal basis ``M`` of eq. 139
(:func:`unit_separation_basis`, ``M(U) = U^2 M(1)``) is built once per direction as well. Turbulence:
Kaimal auto-spectra (wind/spectra.py) with ``sigma = (1, r_v, r_w) I_u U`` and Davenport coherence
``exp(-C_c f d / U)`` over the element separations.

Response quantities per case (the envelope over the girder nodes, Gs components): ``y`` lateral, ``z``
vertical [m], ``rx`` torsion [rad]: the largest std, its estimated relative error (the grid's nested rule),
the zero up-crossing rate at that node, the Davenport peak factor and the expected maximum ``g sigma``; the
largest vertical acceleration std; and the full nodal arrays.

**TD cases** (``grid.domain: [td]``): the same case run in the time domain by the in-process twin
(:class:`skewwind_ros.twin.pipeline.Twin`, the stages the ROS nodes use, no ROS): Kaimal turbulence with the
study's intensities, length scales and Davenport decay (the same coefficient along every separation
component, so the twin's coherence ``exp(-f sqrt(sum (C d_k)^2) / U)`` is the FD model's
``exp(-C f d / U)``), uniform mean wind, seed = the case seed, ``td_sample_rate_hz``, ``td_spinup_s``
discarded, ``td_duration_s`` analysed, the case's ``aero`` (grid axis) or ``td_aero``: linear or
non-linear (the twin's two aero modes, twin/load_stage.py). Stored: the nodal std of the girder
displacement (from the modal coordinates: no (n, N, 6) record is kept), its **statistical** relative error
(:func:`skewwind_ros.structure.uncertainty.std_uncertainty`: a record of finite length), the flag where that
error is only a lower bound, ``std_fixed`` where a node component does not move at all (std exactly 0: the
supports; its relative error is 0/0, the one reason for a NaN in ``std_stat_rel_err``: a NaN anywhere else,
a non-finite record, fails the case), and the same envelope scalars ``sigma_q, err_q, node_q`` (here
``err_q`` is the statistical error, not a grid error).
"""

from __future__ import annotations

from contextlib import nullcontext
from functools import lru_cache
import time
import traceback

import numpy as np

try:
    from threadpoolctl import threadpool_limits
except ImportError:  # optional: then OPENBLAS_NUM_THREADS=1 in the worker environment does it
    threadpool_limits = None

from skewwind_ros import theory
from skewwind_ros.structure import buffeting_response_fd, load_bridge, modal_aero_matrices, modal_model
from skewwind_ros.structure.aeroelastic import wind_element_matrices
from skewwind_ros.structure.frequency import separation_basis
from skewwind_ros.structure.grid import response_grid
from skewwind_ros.structure.separation import ModalBasis, SeparationSpectra, pays
from skewwind_ros.structure.uncertainty import std_uncertainty
from skewwind_ros.studies.store import code_version
from skewwind_ros.wind.directions import meteo_from_beta_G
from skewwind_ros.wind.spectra import auto_spectrum

__all__ = ["QUANTITIES", "compute_case", "compute_td_case", "compute_flutter", "run_task", "run_batch"]

#: response quantity -> Gs DOF column of the nodal arrays
QUANTITIES = {"y": 1, "z": 2, "rx": 3}
#: modes computed for the flutter basis of an FE bridge, then selected by kind (flutter.bridge.select_modes:
#: the lowest lateral, vertical and torsional modes), whatever ``study.n_modes`` is (as twin/flutter_stage.py)
FLUTTER_MIN_MODES = 100


@lru_cache(maxsize=6)
def _modal(bridge: str, n_modes: int):
    br = load_bridge(bridge)
    return modal_model(br, n_modes if br.kind == "fe" else None)


@lru_cache(maxsize=4)
def _separations(bridge: str, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """Distinct element-midpoint separations [m] and the gather index (n_el * n_el,)."""
    br = _modal(bridge, n_modes).bridge
    d = np.linalg.norm(br.mid[:, None, :] - br.mid[None, :, :], axis=-1)
    du, inv = np.unique(np.round(d, 6), return_inverse=True)
    return du, inv.reshape(-1)


@lru_cache(maxsize=8)
def _coefficients(section: str, approach: str):
    """The section's coefficient model (3d: the 3D table; 2d: the normal-wind curves), read once per process
    (reading the CSV was 20 of the 24 CPU ms of a direction's unit bases)."""
    return theory.load_coefficients(section) if approach == "3d" else theory.load_normal_coefficients(section)


@lru_cache(maxsize=256)
def unit_bases(bridge: str, n_modes: int, approach: str, direction_deg: float):
    """(A_b(1) (n_el, 6, 3), K_ae(1), C_ae(1) (nm, nm)) at U = 1 m/s for a direction [deg] (cached)."""
    mm = _modal(bridge, n_modes)
    ids = np.unique(mm.bridge.aero_section)  # (several sections: wind_element_matrices says so)
    co = _coefficients(str(ids[0]), approach) if ids.size == 1 and approach in ("3d", "2d") else None
    wm = wind_element_matrices(mm.bridge, 1.0, np.deg2rad(direction_deg), 0.0, coeffs=co, approach=approach)
    K, C = modal_aero_matrices(mm, wm.K_AE, wm.C_AE)
    return wm.A_b, K, C


#: unit separation bases kept per process (about 1 MiB each for the default bridge with 20 modes; the
#: engine batches a direction's cases together, so a few suffice)
N_UNIT_SEPARATION_BASES = 16


@lru_cache(maxsize=N_UNIT_SEPARATION_BASES)
def unit_separation_basis(bridge: str, n_modes: int, approach: str,
                          direction_deg: float) -> ModalBasis | None:
    """The separation path's modal basis (structure/separation.py ``ModalBasis``) of ``A_b(1)`` at U = 1 m/s
    for a direction [deg] (cached), or None when the girder has no class table. A case at U uses
    ``.scaled(U)``: ``A_b(U) = U A_b(1)`` (eq. 51; eq. 101 for 2D+1D), so ``M(U) = U^2 M(1)`` (eq. 139), the
    basis ``buffeting_response_fd`` otherwise rebuilds for every case (4.3 ms of ~12 ms per 20-mode case)."""
    classes = _classes(bridge, n_modes)
    if classes is None:
        return None
    n_classes = int(_separations(bridge, n_modes)[0].size)
    S = SeparationSpectra(classes, lambda f: np.zeros((np.size(f), 3, n_classes)), n_classes)
    A1 = unit_bases(bridge, n_modes, approach, direction_deg)[0]
    return separation_basis(_modal(bridge, n_modes), A1, S)


@lru_cache(maxsize=4)
def _classes(bridge: str, n_modes: int) -> np.ndarray | None:
    """The separation class of each element pair (n_el, n_el), or None when the girder's pairs do not form
    a valid :class:`SeparationSpectra` class table (then the dense path)."""
    du, inv = _separations(bridge, n_modes)
    n = _modal(bridge, n_modes).bridge.n_el
    classes = inv.reshape(n, n)
    try:
        SeparationSpectra(classes, lambda f: np.zeros((np.size(f), 3, du.size)), int(du.size))
    except ValueError:
        return None
    return classes


def _spectra(bridge: str, n_modes: int, U: float, I_u: float, turb: dict, n_f: int | None = None):
    """S_aa (module docstring) [(m/s)^2/Hz]: a :class:`SeparationSpectra` on the girder's distinct separations
    when the girder qualifies and that path pays for ``n_f`` frequencies (``structure.separation.pays``; then
    buffeting_response_fd takes eq. 139 as an exact sum over the classes), else the dense callable (n_f, 3,
    n_el, n_el). Both give the same class values, element by element."""
    br = _modal(bridge, n_modes).bridge
    du, inv = _separations(bridge, n_modes)
    r_v, r_w = turb["ratio_vw"]
    sig = I_u * U * np.array([[1.0, r_v, r_w]])
    L = np.asarray(turb["length_scale_m"], dtype=float)
    C = np.asarray(turb["coherence_decay"], dtype=float)

    def values(f):  # (n_f, 3, n_classes): the spectrum of each separation class
        Sa = auto_spectrum(f, np.array([U]), sig, L, "kaimal")[:, 0, :]  # (n_f, 3): uniform wind
        return np.exp(-(C[None, :, None] / U) * f[:, None, None] * du[None, None]) * Sa[:, :, None]

    classes = None if n_f is None else _classes(bridge, n_modes)
    if classes is not None:
        sep = SeparationSpectra(classes, values, int(du.size))
        if pays(sep, int(_modal(bridge, n_modes).n_modes), 3, n_f):
            return sep

    def S(f):  # the dense blocks: the class values gathered to every element pair
        v = values(f)
        out = np.empty((f.size, 3, br.n_el, br.n_el))
        for c in range(3):
            np.take(v[:, c], inv, axis=1, out=out[:, c].reshape(f.size, -1))
        return out

    return S


def compute_case(payload: dict, case) -> dict:
    """The FD response of one case: a dict of scalars and arrays (module docstring)."""
    st, turb = payload["settings"], payload["turbulence"]
    nm = int(st["n_modes"])
    mm = _modal(case.bridge, nm)
    A1, K1, C1 = unit_bases(case.bridge, nm, case.approach, float(case.direction_deg))
    U = float(case.U_mps)
    Kae, Cae = U * U * K1, U * C1
    grid = response_grid(mm, Kae, Cae, points_per_peak=float(st["points_per_peak"]))
    S_aa = _spectra(case.bridge, nm, U, float(case.I_u), turb, n_f=len(grid))
    basis = None
    if isinstance(S_aa, SeparationSpectra):  # (where it pays: the same decision as without a basis)
        unit = unit_separation_basis(case.bridge, nm, case.approach, float(case.direction_deg))
        basis = None if unit is None else unit.scaled(U)
    res = buffeting_response_fd(mm, U * A1, S_aa, grid, K_ae=Kae, C_ae=Cae,
                                duration_s=float(st["duration_s"]), keep_spectra=False, basis=basis)
    out = {"n_freqs": np.int64(len(grid)), "std_nodes": res.std_nodes, "std_nodes_acc": res.std_nodes_acc,
           "nu_nodes": res.nu_nodes, "peak_factor": res.peak_factor, "extreme_nodes": res.extreme_nodes,
           "std_rel_err": res.convergence.std_rel_err, "acc_rel_err": res.convergence.acc_rel_err}
    for q, c in QUANTITIES.items():
        i = int(np.argmax(res.std_nodes[:, c]))
        out[f"sigma_{q}"] = np.float64(res.std_nodes[i, c])
        out[f"err_{q}"] = np.float64(res.convergence.std_rel_err[i, c])
        out[f"nu_{q}"] = np.float64(res.nu_nodes[i, c])
        out[f"g_{q}"] = np.float64(res.peak_factor[i, c])
        out[f"max_{q}"] = np.float64(res.extreme_nodes[:, c].max())
        out[f"node_{q}"] = np.int64(i)
    out["sigma_acc_z"] = np.float64(res.std_nodes_acc[:, 2].max())
    if not np.isfinite(out["sigma_y"]):
        raise FloatingPointError("non-finite response (beyond flutter?)")
    return out


def compute_flutter(payload: dict, task) -> dict:
    """U_cr = min(flutter, divergence) [m/s] of one bridge, approach and direction (NaN: none below U_max)."""
    # lazy: flutter tasks only (scipy.optimize; a study worker imports what its tasks need)
    from skewwind_ros.flutter.bridge import (
        critical_speed_fast,
        quasi_steady_2d,
        quasi_steady_3d,
        select_modes,
    )

    st = payload["settings"]
    nm = int(st["n_modes"])
    mm = _modal(task.bridge, nm)
    if mm.bridge.kind == "fe" and nm < FLUTTER_MIN_MODES:  # the flutter basis is chosen by kind (as the twin)
        nm = FLUTTER_MIN_MODES
        mm = _modal(task.bridge, nm)
    br = mm.bridge
    sel = select_modes(mm.classes, mm.freqs_hz) if br.kind == "fe" else None
    md = _modal_data(task.bridge, nm, None if sel is None else tuple(int(i) for i in sel))
    sec = str(br.aero_section[0])
    b = np.deg2rad(float(task.direction_deg))
    if task.approach == "3d":
        se = quasi_steady_3d(br.T_LsGs, _coefficients(sec, "3d"), 1.0, b, 0.0, br.B)
    else:
        se = quasi_steady_2d(br.T_LsGs, _coefficients(sec, "2d"), 1.0, b, 0.0, br.B, br.H)
    r = critical_speed_fast(md, se, U_max=float(st["flutter_U_max_mps"]))
    u_f = float(r.U_cr) if r.found else float("nan")
    return {"U_flutter": np.float64(u_f), "U_div": np.float64(r.U_div),
            "U_cr": np.float64(np.fmin(u_f, float(r.U_div))),
            "f_cr": np.float64(r.f_cr if r.found else float("nan"))}


@lru_cache(maxsize=4)
def _modal_data(bridge: str, n_modes: int, sel):
    # lazy: flutter tasks only (scipy.optimize; a study worker imports what its tasks need)
    from skewwind_ros.flutter.bridge import ModalData

    return ModalData.from_modal_model(_modal(bridge, n_modes), None if sel is None else np.asarray(sel))


def compute_td_case(payload: dict, case) -> dict:
    """The TD response of one case by the in-process twin (module docstring): a dict of scalars and arrays."""
    # lazy: TD cases only (the twin: 0.5 CPU s more for every worker of an FD study)
    from skewwind_ros.twin.config import twin_config_from_dict
    from skewwind_ros.twin.pipeline import Twin

    st, turb = payload["settings"], payload["turbulence"]
    br = _modal(case.bridge, int(st["n_modes"])).bridge
    r_v, r_w = turb["ratio_vw"]
    az = np.deg2rad(float(br.gs_azimuth_deg))
    d_from = float(np.rad2deg(meteo_from_beta_G(np.deg2rad(float(case.direction_deg)), az)))
    C = [float(c) for c in turb["coherence_decay"]]
    raw = {"twin": {"bridge": case.bridge, "sample_rate_hz": float(st["td_sample_rate_hz"]),
                    "duration_s": float(st["td_duration_s"]), "spinup_s": float(st["td_spinup_s"]),
                    "seed": int(case.seed), "n_modes": int(st["n_modes"]),
                    "aero": {"mode": str(case.aero or st["td_aero"]), "model": case.approach}},
           "wind": {"U": float(case.U_mps), "profile": "uniform", "direction_from_deg": d_from,
                    "inclination_deg": 0.0, "I": [float(case.I_u), r_v * case.I_u, r_w * case.I_u],
                    "L_m": [float(x) for x in turb["length_scale_m"]], "spectrum": "kaimal",
                    "coherence_C": [[c, c, c] for c in C], "quad_spectra": False}}
    cfg = twin_config_from_dict(raw, f"study case {case.key}")
    tw = Twin(cfg, with_flutter=False)
    n_total, n0 = cfg.n_steps, cfg.n_spinup
    phi = tw.structure.phi_nodes[:, 1:4, :]  # (N, 3, nm): y, z, rx of the girder nodes
    linear = cfg.aero.mode == "linear"
    q = np.empty((n_total, tw.structure.n_modes)) if linear else None
    xs = None if linear else np.empty((n_total - n0, phi.shape[0], 3))
    k = 0
    while k < n_total:
        n = min(tw.block, n_total - k)
        nodes = tw.advance(n)[2].nodes
        if linear:
            q[k:k + n] = np.atleast_2d(nodes.q)
        elif k + n > n0:  # non-linear blocks: the twin gives the (n, N, 6) node array itself, no ``q``
            a = np.asarray(nodes)[:, :, 1:4]
            xs[max(k, n0) - n0:k + n - n0] = a[max(0, n0 - k):]
        k += n
    # (n, N, 3) dynamic response after the spin-up
    x = np.einsum("nci,ti->tnc", phi, q[n0:]) if linear else xs
    std = x.std(axis=0)
    err, lower = std_uncertainty(x, axis=0)
    fixed = std == 0.0  # a component that does not move (a support): no relative error (module docstring)
    if np.isnan(err[~fixed]).any():
        raise FloatingPointError("non-finite TD response")
    out = {"std_nodes_yzrx": std, "std_stat_rel_err": err, "std_err_lower_bound": lower, "std_fixed": fixed,
           "n_steps": np.int64(n_total - n0)}
    for j, qn in enumerate(QUANTITIES):
        i = int(np.argmax(std[:, j]))
        out[f"sigma_{qn}"] = np.float64(std[i, j])
        out[f"err_{qn}"] = np.float64(err[i, j])
        out[f"node_{qn}"] = np.int64(i)
    if not np.isfinite(out["sigma_y"]):
        raise FloatingPointError("non-finite TD response")
    return out


def _one(payload: dict, task) -> dict:
    t0, c0 = time.perf_counter(), time.thread_time()
    try:
        if task.key.startswith("flutter-"):
            res = compute_flutter(payload, task)
        elif getattr(task, "domain", "fd") == "td":
            res = compute_td_case(payload, task)
        else:
            res = compute_case(payload, task)
        return {"key": task.key, "ok": True, "result": res, "seconds": time.perf_counter() - t0,
                "cpu_s": time.thread_time() - c0}
    except Exception as exc:  # noqa: BLE001 - a failing case is recorded with its error, the study goes on
        return {"key": task.key, "ok": False, "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                "traceback": traceback.format_exc(limit=6), "seconds": time.perf_counter() - t0}


def blas_one_thread():
    """A context limiting BLAS to one thread (threadpoolctl; a no-op without it: then
    ``OPENBLAS_NUM_THREADS=1`` in the environment does it). Entering it costs about 1 CPU ms (it scans the
    loaded libraries): once per batch or run, not per case."""
    return nullcontext() if threadpool_limits is None else threadpool_limits(1)


def run_batch(payload: dict, tasks, *, limit_blas: bool = True) -> list[dict]:
    """:func:`run_task` for a batch of tasks (one engine task; one BLAS-limit context for all, none with
    ``limit_blas=False``: the caller holds one); never raises.

    A worker whose code version differs from the client's (``payload["code_version"]``, a remote cluster
    with another install) computes nothing: every task is returned as failed with that reason, since its
    numbers would not be those of the client's code.
    """
    want = payload.get("code_version")
    if want is not None and want != code_version():
        err = (f"ValueError: worker code version {code_version()} differs from the client's {want} (another "
               "install on the cluster): not computed")
        return [{"key": t.key, "ok": False, "error": err, "seconds": 0.0} for t in tasks]
    with blas_one_thread() if limit_blas else nullcontext():
        return [_one(payload, t) for t in tasks]


def run_task(payload: dict, task) -> dict:
    """Compute a case or a flutter task with one BLAS thread; never raises (an error is returned).

    Returns ``{"key", "ok", "result" (dict of arrays) or "error" (one line), "traceback", "seconds" (wall),
    "cpu_s" (CPU of the task's thread; results only)}``.
    """
    return run_batch(payload, [task])[0]


def clear_caches() -> None:
    """Forget every per-process cache of this module (modal models, unit bases, separation tables and
    bases, coefficient models): the next case builds them again, as a fresh worker does (benchmarks)."""
    for f in (_modal, _separations, _coefficients, unit_bases, unit_separation_basis, _classes, _modal_data):
        f.cache_clear()
