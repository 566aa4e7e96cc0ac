"""Flutter benchmarks: fast solvers against straightforward implementations, in the same run.

1. 12-mode suspension bridge (analytic sine modes, Hardanger Bridge orders of magnitude: 1310 m, B = 18.3 m,
   m = 12.8 t/m, I = 4.0e5 kg m^2/m, 80 elements), frequency-dependent Theodorsen flat-plate derivatives:
   ``critical_speed_bridge`` (batched p-k, per-derivative modal basis, predictor, mode tracking) against a
   straightforward p-k (0.5 m/s speed grid, per-mode fixed-point iteration, modal aerodynamic matrices
   assembled element by element in Python at every iteration, tracking by the nearest eigenvalue).
2. 100-mode floating bridge (the default ``bjornafjorden_curved_5km``, first 100 modes), 3D quasi-steady
   skew-wind self-excited forces at beta_G = 0: ``critical_speed_fast`` (eigenvalue scan + Brent) and
   ``critical_speed_bridge`` (tracked) against a straightforward scan (1 m/s grid, element-loop projection
   and a full eigen-solution at every speed, linear interpolation of the first damping sign change).
3. 72-direction sweep of the default bridge (24 modes selected by kind), 3D and 2D approaches:
   ``direction_sweep`` against the straightforward scan of (2), timed on a subset of directions.
4. IABSE TG3.1 step 2a (12 modes, BB3 derivative table; ``../shared/data/iabse-2a``, skipped without it):
   ``critical_speed_bridge`` against the same solver with the issue-16 speed-ups off (a full eigen-solution
   at every p-k iteration, the 18-derivative basis rebuilt per call) and against the peer code wawi 0.0.19
   (``itflutter_cont_naive`` on the same modes and derivatives, run in its own interpreter: wawi needs
   numpy < 2.4; ``--wawi-python PY`` uses an interpreter that has it, ``--wawi-venv DIR`` creates one there
   with pip, about 3 min and 1.4 GB once; without either the wawi column is left out and says so).
5. ``--measured-twin`` (only this row): issue 15's measured flutter margin on bags the twin generated, scored
   against the flutter solver's U_cr over ``--seeds`` (20) seeds from ``--first-seed`` (0; the pre-registered
   check of BENCHMARKS.md ran 100-139) (:mod:`skewwind_ros.bench._flutter_twin`).

All runs use one BLAS thread (threadpoolctl) because the machine is shared: timings are noisy, the ratios
and the agreement of the results are the claims. Medians of repeats are printed.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import time

import numpy as np

from skewwind_ros import theory
from skewwind_ros.bench import iabse
from skewwind_ros.bench._process import timed
from skewwind_ros.bench.structure import aim_verdict
from skewwind_ros.flutter import FlatPlateDerivatives
from skewwind_ros.flutter import bridge as bridge_mod
from skewwind_ros.flutter import pk as pk_mod
from skewwind_ros.flutter.bridge import (
    DerivativeSE,
    ModalData,
    critical_speed_bridge,
    critical_speed_fast,
    quasi_steady_2d,
    quasi_steady_3d,
    select_modes,
)
from skewwind_ros.flutter.sweep import direction_sweep
from skewwind_ros.structure import load_bridge, modal_model

CPU: dict = {}
#: issue 16's aim for the 72-direction sweep of the default bridge [s] (CPU time, one BLAS thread)
SWEEP_AIM_S = 1.0


def _median(fn, repeat):
    """Median wall time [s] of ``repeat`` calls (the median CPU time of the process goes to CPU['last'])."""
    out, wall, CPU["last"] = timed(fn, repeat)
    return wall, out


# ---------------------------------------------------------------------------------------------------------
# a 12-mode suspension bridge with analytic modes


def suspension_bridge_12(n_el: int = 80):
    """ModalData and frame data of a 1310 m simply supported girder with 12 sine modes (Hardanger-like)."""
    Lb, m, I = 1310.0, 12800.0, 4.0e5
    x = (np.arange(n_el) + 0.5) / n_el * Lb
    spec = [  # (dof, half-waves, f [Hz], kind)
        (1, 1, 0.050, "lateral"),
        (1, 2, 0.098, "lateral"),
        (1, 3, 0.216, "lateral"),
        (1, 4, 0.350, "lateral"),
        (2, 2, 0.110, "vertical"),
        (2, 1, 0.140, "vertical"),
        (2, 3, 0.203, "vertical"),
        (2, 4, 0.274, "vertical"),
        (3, 1, 0.360, "torsional"),
        (3, 2, 0.462, "torsional"),
        (3, 3, 0.600, "torsional"),
        (3, 4, 0.750, "torsional"),
    ]
    phi = np.zeros((n_el, 6, len(spec)))
    om = np.empty(len(spec))
    kinds = []
    for j, (dof, n, f, kind) in enumerate(spec):
        mass = I if dof == 3 else m
        phi[:, dof, j] = np.sqrt(2 / (mass * Lb)) * np.sin(n * np.pi * x / Lb)
        om[j] = 2 * np.pi * f
        kinds.append(kind)
    md = ModalData.midpoint(
        om, np.full(len(spec), 0.005), np.ones(len(spec)), phi, np.full(n_el, Lb / n_el), kinds
    )
    return md, np.full(n_el, 18.3), np.broadcast_to(np.eye(3), (n_el, 3, 3)).copy(), np.full(n_el, Lb / n_el)


def naive_pk(md, derivs, B, T_GsLs, L, rho, U_max, dU, tol=1e-6, max_iter=50):
    """Straightforward p-k: speed grid, per-mode fixed point, element-loop assembly, tracking by the nearest
    eigenvalue to the mode's previous one, linear interpolation of the first sign change of a mode's damping.
    Returns (U_cr, f_cr)."""
    nm = md.n_modes
    w0 = md.omega.copy()
    Ms = np.eye(nm)
    Ks = np.diag(w0**2)
    Cs = np.diag(2 * md.zeta * w0)
    s_last = -md.zeta * w0 + 1j * w0 * np.sqrt(1 - md.zeta**2)  # previous speed's eigenvalue of each mode
    prev = None
    for U in np.arange(dU, U_max + 1e-9, dU):
        zetas = np.empty(nm)
        fr = np.empty(nm)
        s_new = s_last.copy()
        for j in range(nm):
            w = s_last[j].imag
            target = s_last[j]
            for _ in range(max_iter):
                Kq = np.zeros((nm, nm))
                Cq = np.zeros((nm, nm))
                for e in range(md.n_el):  # element by element
                    K = B[e] * w / U
                    d = derivs(np.array([K]))
                    q = 0.5 * rho * U * U
                    A = np.zeros((6, 6))
                    Ad = np.zeros((6, 6))
                    # Ls rows/cols (y, z, rx) = (p, -h, -alpha) of Scanlan's convention: cross terms flip
                    A[2, 2] = q * K * K * d["H4"][0]
                    A[2, 3] = q * K * K * B[e] * d["H3"][0]
                    A[3, 2] = q * K * K * B[e] * d["A4"][0]
                    A[3, 3] = q * K * K * B[e] ** 2 * d["A3"][0]
                    Ad[2, 2] = 0.5 * rho * U * K * B[e] * d["H1"][0]
                    Ad[2, 3] = 0.5 * rho * U * K * B[e] ** 2 * d["H2"][0]
                    Ad[3, 2] = 0.5 * rho * U * K * B[e] ** 2 * d["A1"][0]
                    Ad[3, 3] = 0.5 * rho * U * K * B[e] ** 3 * d["A2"][0]
                    A[1, 1] = q * K * K * d["P4"][0]
                    Ad[1, 1] = 0.5 * rho * U * K * B[e] * d["P1"][0]
                    T6 = np.zeros((6, 6))
                    T6[:3, :3] = T6[3:, 3:] = T_GsLs[e]
                    ph = md.phi_mid[e]
                    Kq -= L[e] * ph.T @ (T6 @ A @ T6.T) @ ph
                    Cq -= L[e] * ph.T @ (T6 @ Ad @ T6.T) @ ph
                Asys = np.block(
                    [
                        [np.zeros((nm, nm)), np.eye(nm)],
                        [-np.linalg.solve(Ms, Ks + Kq), -np.linalg.solve(Ms, Cs + Cq)],
                    ]
                )
                s = np.linalg.eigvals(Asys)
                s = s[s.imag > 0]
                k = int(np.argmin(np.abs(s - target)))  # nearest to the previous eigenvalue of this mode
                target = s[k]
                w_new = s[k].imag
                done = abs(w_new - w) < tol * w
                w = w_new
                if done:
                    break
            zetas[j] = -s[k].real / abs(s[k])
            fr[j] = w
            s_new[j] = s[k]
        s_last = s_new
        if prev is not None:
            j = np.flatnonzero((prev[1] > 0) & (zetas <= 0))
            if j.size:
                j = int(j[0])
                t = prev[1][j] / (prev[1][j] - zetas[j])
                return prev[0] + t * dU, (prev[2][j] + t * (fr[j] - prev[2][j])) / (2 * np.pi)
        prev = (U, zetas, fr)
    return float("nan"), float("nan")


def naive_quasi_steady(md, K_el, C_el, U_max, dU):
    """Straightforward scan for frequency-independent forces: at every speed, project the element matrices
    element by element, full eigen-solution, first sign change of the least damping, linear interpolation."""
    nm = md.n_modes
    w0 = md.omega
    prev = None
    for U in np.arange(dU, U_max + 1e-9, dU):
        Kq = np.zeros((nm, nm))
        Cq = np.zeros((nm, nm))
        for qp in range(md.phi_q.shape[0]):
            e = md.el_q[qp]
            ph = md.phi_q[qp]
            Kq += md.w_q[qp] * ph.T @ (U * U * K_el[e]) @ ph
            Cq += md.w_q[qp] * ph.T @ (U * C_el[e]) @ ph
        Asys = np.block(
            [[np.zeros((nm, nm)), np.eye(nm)], [-(np.diag(w0**2) + Kq), -(np.diag(2 * md.zeta * w0) + Cq)]]
        )
        s, _ = np.linalg.eig(Asys)
        s = s[s.imag > 1e-3 * w0.min()]
        z = -s.real / np.abs(s)
        k = int(np.argmin(z))
        if prev is not None and prev[1] > 0 >= z[k]:
            t = prev[1] / (prev[1] - z[k])
            return prev[0] + t * dU, (prev[2] + t * (s[k].imag - prev[2])) / (2 * np.pi)
        prev = (U, z[k], s[k].imag)
    return float("nan"), float("nan")


def _case_suspension(rep: int, quick: bool, rho: float) -> None:
    """[1] The 12-mode suspension bridge, Theodorsen derivatives: batched against straightforward p-k."""
    md, B, T, L = suspension_bridge_12()
    se = DerivativeSE(FlatPlateDerivatives(), B, np.ones(B.size), T, rho)
    t_fast, r = _median(lambda: critical_speed_bridge(md, se, U_max=150.0), rep)
    c_fast = CPU["last"]
    dU = 2.0 if quick else 0.5
    t0 = time.perf_counter()
    U_n, f_n = naive_pk(md, FlatPlateDerivatives(), B, T, L, rho, 150.0, dU)
    t_naive = time.perf_counter() - t0
    print(
        "\n[1] 12-mode suspension bridge (Hardanger-like, 80 elements), Theodorsen flat-plate derivatives,"
        " p-k"
    )
    print(
        f"    fast  critical_speed_bridge : U_cr = {r.U_cr:8.3f} m/s  f_cr = {r.f_cr:.4f} Hz  "
        f"median {1e3 * t_fast:8.1f} ms wall, {1e3 * c_fast:.1f} ms CPU  ({r.kind})"
    )
    print(
        f"    naive p-k, {dU:g} m/s grid     : U_cr = {U_n:8.3f} m/s  f_cr = {f_n:.4f} Hz  "
        f"        {1e3 * t_naive:8.1f} ms"
    )
    print(f"    ratio naive / fast = {t_naive / t_fast:6.1f}   ({aim_verdict(c_fast, 0.1, 'ms CPU', 1e3)})")


def _case_floating(rep: int, quick: bool, rho: float):
    """[2] The 100-mode floating bridge, 3D quasi-steady at beta_G = 0: the fast scan and the tracked solver
    against the straightforward scan; returns (bridge, 3D coefficients, normal coefficients) for [3]."""
    br = load_bridge()
    mm = modal_model(br, n_modes=100)
    md100 = ModalData.from_modal_model(mm)
    coeffs = theory.load_coefficients(br.aero_section[0])
    normal = theory.load_normal_coefficients(br.aero_section[0])
    qs = quasi_steady_3d(br.T_LsGs, coeffs, 1.0, 0.0, 0.0, br.B, rho)
    t_f, rf = _median(lambda: critical_speed_fast(md100, qs, U_max=150.0), rep)
    c_f = CPU["last"]
    t_t, rt = _median(lambda: critical_speed_bridge(md100, qs, U_max=150.0), max(1, rep // 2))
    dU2 = 5.0 if quick else 1.0
    t0 = time.perf_counter()
    U_n2, f_n2 = naive_quasi_steady(md100, qs.K1, qs.C1, 150.0, dU2)
    t_n2 = time.perf_counter() - t0
    print(f"\n[2] 100-mode floating bridge ({br.id}, {br.n_el} elements), 3D quasi-steady, beta_G = 0")
    print(
        f"    fast  critical_speed_fast   : U_cr = {rf.U_cr:8.3f} m/s  f_cr = {rf.f_cr:.4f} Hz  "
        f"median {1e3 * t_f:8.1f} ms wall, {1e3 * c_f:.1f} ms CPU  ({rf.kind})"
    )
    print(
        f"    tracked critical_speed_bridge: U_cr = {rt.U_cr:8.3f} m/s  f_cr = {rt.f_cr:.4f} Hz  "
        f"median {1e3 * t_t:8.1f} ms  (damping curves of all 100 modes)"
    )
    print(
        f"    naive scan, {dU2:g} m/s grid     : U_cr = {U_n2:8.3f} m/s  f_cr = {f_n2:.4f} Hz  "
        f"        {1e3 * t_n2:8.1f} ms"
    )
    print(f"    ratio naive / fast = {t_n2 / t_f:6.1f}, naive / tracked = {t_n2 / t_t:6.1f}")
    return br, coeffs, normal


def _case_sweep(br, coeffs, normal, quick: bool, rho: float) -> None:
    """[3] The 72-direction sweep (modes selected by kind), 3D and 2D: ``direction_sweep`` against the
    straightforward scan on a subset of directions."""
    mm150 = modal_model(br, n_modes=100)
    sel = select_modes(mm150.classes, mm150.freqs_hz)
    md24 = ModalData.from_modal_model(mm150, sel)
    t_s, sw = _median(
        lambda: direction_sweep(md24, br.T_LsGs, br.B, br.H, coeffs, normal, U_max=150.0), 1 if quick else 3
    )
    c_s = CPU["last"]
    # every direction solved (what a bridge without mirror symmetry costs), same answers
    t_all, sw_all = _median(
        lambda: direction_sweep(md24, br.T_LsGs, br.B, br.H, coeffs, normal, U_max=150.0, reuse_mirror=False),
        1 if quick else 3,
    )
    c_all = CPU["last"]
    d_all = max(float(np.nanmax(np.abs(sw_all.critical(a) / sw.critical(a) - 1))) for a in ("3D", "2D"))
    sub = np.arange(0.0, 360.0, 90.0 if quick else 30.0)
    t_sub = []
    agree = []
    for bd in sub:
        t0 = time.perf_counter()
        for approach in ("3D", "2D"):
            if approach == "3D":
                s_ = quasi_steady_3d(br.T_LsGs, coeffs, 1.0, np.deg2rad(bd), 0.0, br.B, rho)
            else:
                s_ = quasi_steady_2d(br.T_LsGs, normal, 1.0, np.deg2rad(bd), 0.0, br.B, br.H, rho)
            Un, _ = naive_quasi_steady(md24, s_.K1, s_.C1, 150.0, 2.0 if quick else 1.0)
            i = int(np.flatnonzero(sw.beta_G_deg == bd)[0])
            Uf = sw.U_flutter[approach][i]
            agree.append(0.0 if np.isnan(Un) and np.isnan(Uf) else abs(Un - Uf))
        t_sub.append(time.perf_counter() - t0)
    per_fast = t_s / sw.beta_G_deg.size
    per_naive = float(np.median(t_sub))
    print(f"\n[3] 72-direction sweep, {br.id}, {md24.n_modes} modes selected by kind, 3D and 2D approaches")
    print(
        f"    fast  direction_sweep       : {1e3 * t_s:8.1f} ms for {sw.beta_G_deg.size} directions x 2 "
        "approaches "
        f"({1e3 * per_fast:.1f} ms per direction; {c_s:.2f} s CPU; {aim_verdict(c_s, SWEEP_AIM_S)})"
    )
    print(
        f"      directions solved: {sw.solved['3D']} (3D), {sw.solved['2D']} (2D) of {sw.beta_G_deg.size}, "
        "the others mirror images (same modal system up to mode signs)"
    )
    print(
        f"      every direction solved      : {1e3 * t_all:8.1f} ms ({c_all:.2f} s CPU; "
        f"{aim_verdict(c_all, SWEEP_AIM_S)}); max relative difference of U_cr {d_all:.1e}"
    )
    print(
        f"    naive scan per direction    : median {1e3 * per_naive:8.1f} ms over {sub.size} directions "
        f"(72 directions would take ~{72 * per_naive:.1f} s)"
    )
    print(
        f"    ratio naive / fast per direction = {per_naive / per_fast:6.1f}; "
        f"max |U_cr naive - fast| = {max(agree):.3f} m/s (naive grid interpolation)"
    )
    i0 = int(np.nanargmin(sw.critical("3D")))
    i1 = int(np.nanargmin(sw.critical("2D")))
    print(
        f"    lowest critical speed: 3D {sw.critical('3D')[i0]:.2f} m/s at {sw.beta_G_deg[i0]:g} deg, "
        f"2D {sw.critical('2D')[i1]:.2f} m/s at {sw.beta_G_deg[i1]:g} deg"
    )


#: The peer code's flutter solve of the step-2a case, in wawi's own interpreter: argv = case.json, repeats.
#: Derivatives: the case's table with the file's own flips (wawi's convention), linear in v = U/(omega B),
#: quasi-steady beyond the table (what the wawi tests' pickled functions do inside their range).
_WAWI_SCRIPT = r"""
import json, sys, time
import numpy as np
from wawi.wind import itflutter_cont_naive
d = json.load(open(sys.argv[1]))["step_2a"]
st, ad = d["structure"], d["aerodynamic_derivatives"]
m, k = np.array(st["modal_mass"]), np.array(st["modal_stiffness"])
Ms, Ks, Cs = np.diag(m), np.diag(k), np.diag(2 * st["zeta"] * np.sqrt(k * m))
phi, x = np.array(st["phi_full_426x12"]), np.array(st["node_matrix_[id,x,y,z]"])[:, 1]
v, flip = np.array(ad["v_grid"]), set(ad["sign_flip_applied_in_test"])
def fun(n):
    y = (-1.0 if n in flip else 1.0) * np.array(ad["values_raw"][n])
    p = 1 if n[1] in "125" else 2
    return lambda vv: float(np.interp(vv, v, y)) if vv <= v[-1] else float(y[-1] * (vv / v[-1]) ** p)
ads = {n: fun(n) for n in ad["values_raw"]}
ts = []
for _ in range(int(sys.argv[2])):
    c0, t0 = time.process_time(), time.perf_counter()
    res = itflutter_cont_naive(Ms, Cs, Ks, phi, x, ads, float(d["section"]["B"]), V=0.1,
                               rho=float(d["wind"]["rho_kg_m3"]), dV=5, overshoot_factor=0.5, itmax={},
                               tol={}, print_progress=False)
    ts.append((time.perf_counter() - t0, time.process_time() - c0))
print(json.dumps({"U_cr": float(res["V"][-1]), "wall": [t[0] for t in ts], "cpu": [t[1] for t in ts]}))
"""


def _wawi_python(a) -> tuple[str | None, str]:
    """The interpreter with wawi, and a note: ``--wawi-python``, ``--wawi-venv`` (created if missing) or
    ``SKEWWIND_WAWI_PYTHON``; None when none is given."""
    if a.wawi_python:
        return a.wawi_python, "given"
    if a.wawi_venv:
        py = Path(a.wawi_venv) / "bin" / "python"
        if not py.exists():
            print(f"    creating the wawi venv in {a.wawi_venv} (pip install wawi==0.0.19 'numpy<2.4' dill)",
                  flush=True)
            subprocess.run([sys.executable, "-m", "venv", a.wawi_venv], check=True)
            subprocess.run([str(py), "-m", "pip", "install", "-q", "wawi==0.0.19", "numpy<2.4", "dill"],
                           check=True)
        return str(py), "venv"
    env = os.environ.get("SKEWWIND_WAWI_PYTHON")
    return (env, "SKEWWIND_WAWI_PYTHON") if env else (None, "not requested")


def _run_wawi(py: str, rep: int) -> dict | None:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    try:
        out = subprocess.run([py, "-c", _WAWI_SCRIPT, str(iabse.CASE_FILE), str(rep)], capture_output=True,
                             text=True, timeout=600, env=env, check=True)
        return json.loads(out.stdout.strip().splitlines()[-1])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError) as exc:
        print(f"    wawi run failed: {exc}")
        return None


def _case_iabse(rep: int, a) -> None:
    """[4] IABSE step 2a: the solver now, with the issue-16 speed-ups off, and wawi."""
    print("\n[4] IABSE TG3.1 step 2a (12 modes, BB3 table), multimode flutter, p-k")
    if not iabse.case_available():
        print(f"    skipped: {iabse.CASE_FILE} not found")
        return
    c = iabse.build()
    md, se = c.modal_data(), c.self_excited()
    critical_speed_bridge(md, se, U_max=150.0)  # the 18-derivative basis, once (cached afterwards)
    t_now, r = _median(lambda: critical_speed_bridge(md, se, U_max=150.0), rep)
    c_now = CPU["last"]

    def previous():
        bridge_mod._BASIS_CACHE.clear()
        return critical_speed_bridge(md, se, U_max=150.0)

    flags = ("_NEWTON", "_SLOPE", "_WARM", "_EXTRAPOLATE", "_RATE")  # every p-k shortcut of issue 16
    for f in flags:
        setattr(pk_mod, f, False)
    try:
        t_old, r_old = _median(previous, rep)
    finally:
        for f in flags:
            setattr(pk_mod, f, True)
    c_old = CPU["last"]
    print(f"    now   critical_speed_bridge : U_cr = {r.U_cr:8.3f} m/s  f_cr = {r.f_cr:.4f} Hz  median "
          f"{1e3 * t_now:7.1f} ms wall, {1e3 * c_now:6.1f} ms CPU   (benchmark U_cr 69.8 m/s; "
          f"{aim_verdict(c_now, iabse.FLUTTER_AIM_S, 'ms CPU', 1e3)})")
    print(f"    speed-ups off (full eig)    : U_cr = {r_old.U_cr:8.3f} m/s  f_cr = {r_old.f_cr:.4f} Hz  "
          f"median {1e3 * t_old:7.1f} ms wall, {1e3 * c_old:6.1f} ms CPU   ratio {c_old / c_now:5.1f} (CPU)")
    py, how = _wawi_python(a)
    if py is None:
        print("    wawi 0.0.19: not run (pass --wawi-python PY or --wawi-venv DIR; needs numpy < 2.4)")
        return
    w = _run_wawi(py, max(1, rep // 2))
    if w is None:
        return
    wc, ww = float(np.median(w["cpu"])), float(np.median(w["wall"]))
    print(f"    wawi itflutter_cont_naive   : U_cr = {w['U_cr']:8.3f} m/s                  median "
          f"{1e3 * ww:7.1f} ms wall, {1e3 * wc:6.1f} ms CPU   ratio wawi / now {wc / c_now:5.1f} (CPU), "
          f"{ww / t_now:5.1f} (wall)  [{how}]")
    print("    (wawi: linear table interpolation, dV = 5 m/s steps with overshoot halving, tol 1e-3 m/s; "
          "now: PCHIP of K X1 / K^2 X3, U_cr to 1e-8)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench flutter", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="coarser baselines and fewer repeats")
    ap.add_argument("--wawi-python", help="a Python interpreter with wawi 0.0.19 (numpy < 2.4) for row [4]")
    ap.add_argument("--wawi-venv", help="a directory for a wawi venv (created with pip if missing)")
    ap.add_argument("--only-iabse", action="store_true", help="run only row [4]")
    ap.add_argument("--measured-twin", action="store_true",
                    help="only the measured flutter margin on twin-generated bags (issue 15; "
                         "skewwind_ros/bench/_flutter_twin.py): seeds, coverage, median half-width, met")
    ap.add_argument("--seeds", type=int, default=20, help="--measured-twin: seeds (default 20; --quick 2)")
    ap.add_argument("--jobs", type=int, default=1, help="--measured-twin: worker processes (default 1)")
    ap.add_argument("--first-seed", type=int, default=0, help="--measured-twin: first seed (default 0)")
    ap.add_argument("--docs-out", help="--measured-twin: append every record's tracker windows (JSON lines)")
    ap.add_argument("--docs-in", help="--measured-twin: score the windows a --docs-out run wrote (no twin)")
    a = ap.parse_args(argv)
    if a.measured_twin:
        from skewwind_ros.bench import _flutter_twin  # lazy: rclpy (the bag writer) only for this row

        _flutter_twin.run(seeds=2 if a.quick else a.seeds, jobs=a.jobs, docs_out=a.docs_out,
                           docs_in=a.docs_in, first_seed=a.first_seed)
        return 0
    try:
        # lazy: optional dependency (ImportError below)
        from threadpoolctl import threadpool_limits

        limiter = threadpool_limits(1)
        print("BLAS threads: 1 (threadpoolctl)")
    except ImportError:
        limiter = None
        print("BLAS threads: library default (threadpoolctl not installed)")
    rep = 3 if a.quick else 7
    rho = 1.25
    if not a.only_iabse:
        _case_suspension(rep, a.quick, rho)
        br, coeffs, normal = _case_floating(rep, a.quick, rho)
        _case_sweep(br, coeffs, normal, a.quick, rho)
    _case_iabse(rep, a)
    del limiter
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
