"""Structure benchmarks: modal time stepping and frequency-domain buffeting, each against a baseline.

TD: 100 modes of the default 5 km bridge driven by loads on its 200 elements, ``ModalIntegrator.step``
(exact, FOH, with full aeroelastic coupling matrices) against (a) a dense full-order Newmark in physical
DOFs and (b) the same modal step with the element-load projection done by a Python loop over elements.

FD: the default bridge, 100 modes, 3D buffeting (theory ``element_matrices_3d`` with the shipped
``bjornafjorden_box`` coefficients, U = 30 m/s, wind normal to the chord) plus self-excited K_AE, C_AE
(eqs. 134-135) with modal coupling, 128 and 1000 frequencies, against a naive dense implementation of eqs.
136-141 (P_b^G 6N x 3N, S_aa 3N x 3N, S_DeltaDelta 6N x 6N per frequency) in the same run. S_aa: Kaimal-type
spectra with Davenport coherence generated here (real, u, v, w uncorrelated; a SeparationSpectra: the fast
FD takes eq. 139 over the girder's distinct separations, the naive baseline its dense blocks), identical for
both.

The linear grids here compare speed at identical work; they are not converged (sigma_y 1.14 m at 128 linear
frequencies against the converged 1.968 m): ``skewwind bench fd`` measures the converged grid
(structure/grid.py) against them.

Timings on a shared 2-core machine are noisy: medians of repeats are printed, and the ratios are the claim.
"""

from __future__ import annotations

import argparse
import gc
import os
import resource
import time
import tracemalloc

import numpy as np

from skewwind_ros.structure import (
    ModalIntegrator,
    buffeting_response_fd,
    global_aero_matrix,
    load_bridge,
    modal_aero_matrices,
    modal_model,
    nodal_loads,
)
from skewwind_ros.structure.aeroelastic import modal_load_matrix, wind_element_matrices
from skewwind_ros.structure.separation import SeparationSpectra

U_MEAN = 30.0  # m/s
BETA_G = 0.0  # rad: global mean-wind yaw (eq. 10): the wind blows along +Y_Gs


CPU = {}


def aim_verdict(value: float, aim: float, unit: str = "s CPU", scale: float = 1.0) -> str:
    """``'aim <= 1 s CPU: met'`` or ``'... NOT met'`` for a measured ``value`` against its ``aim`` (both in
    the unit before ``scale``; ``scale`` converts both for the text, e.g. 1e3 for ms)."""
    return f"aim <= {aim * scale:g} {unit}: {'met' if value <= aim else 'NOT met'}"


def _median_time(fn, repeat: int) -> float:
    """Median wall time [s] of ``repeat`` calls; the median process CPU time goes to ``CPU['last']``."""
    ts, cs = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)
    CPU["last"] = float(np.median(cs))
    return float(np.median(ts))


def _wind_matrices(modal):
    """Per-element A_b (Gs), K_AE, C_AE (Gs) from the theory core for a uniform wind normal to the chord."""
    # beta_G = 0: X_u = (0, 1, 0) by eq. 10, the mean wind blows along +Y_Gs, normal to the chord
    wm = wind_element_matrices(modal.bridge, U_MEAN, BETA_G, 0.0)
    return wm.A_b, None, wm.K_AE, wm.C_AE


def _saa_factory(br, sigma=(3.0, 2.4, 1.5), Lx=(150.0, 50.0, 15.0), C=(10.0, 6.5, 3.0)):
    """S_aa(f) of the girder's elements: Kaimal-type auto-spectra, Davenport coherence exp(-C f d / U).

    A :class:`~skewwind_ros.structure.separation.SeparationSpectra` on the ~n_el distinct separations of the
    uniformly divided girder (rounded to 1 um: the coherence changes by < 1e-9); called, it gives the dense
    blocks (n_f, 3, n_el, n_el).
    """
    d = np.linalg.norm(br.mid[:, None, :] - br.mid[None, :, :], axis=-1)
    sig2, Lx, C = np.asarray(sigma, float)[:, None] ** 2, np.asarray(Lx, float)[:, None], np.asarray(C, float)

    def values(f, du):
        Sa = sig2 * 4 * Lx / U_MEAN / (1 + 6 * f[None] * Lx / U_MEAN) ** (5 / 3)  # (3, n_f)
        coh = np.exp(-(C[:, None, None] / U_MEAN) * f[None, :, None] * du[None, None])  # (3, n_f, n_d)
        return np.moveaxis(coh * Sa[..., None], 0, 1)  # (n_f, 3, n_d)

    return SeparationSpectra.from_separations(d, values)


def naive_fd(modal, A_b_Gs, T_GsGw, S_fn, freqs, Kae, Cae):
    """Eqs. 136-141 literally with dense global matrices per frequency (the baseline); A_b_Gs already in Gs
    (T_GsGw unused, kept for the signature)."""
    br = modal.bridge
    n, nm = br.n_nodes, modal.n_modes
    T6 = np.eye(6)
    # eq. 141 assembled into P_b^G (6 N_N x 3 N_el) with L/2 to each end node
    P = np.zeros((6 * n, 3 * br.n_el))
    for e in range(br.n_el):
        Pe = br.L[e] * T6 @ A_b_Gs[e]
        for node in br.conn[e]:
            P[6 * node:6 * node + 6, 3 * e:3 * e + 3] += 0.5 * Pe
    Phi = modal.phi_dof
    var = np.zeros(6 * n)
    w = np.zeros_like(freqs)
    d = np.diff(freqs)
    w[:-1] += d / 2
    w[1:] += d / 2
    for k, f in enumerate(freqs):
        Sb = S_fn(np.array([f]))[0]
        Saa = np.zeros((3 * br.n_el, 3 * br.n_el))
        for c in range(3):
            Saa[c::3, c::3] = Sb[c]
        SFF = Phi.T @ P @ Saa @ P.T @ Phi  # eq. 139
        om = 2 * np.pi * f
        H = np.linalg.inv(-om**2 * np.eye(nm) + 1j * om * (modal.C_modal + Cae) + modal.K_modal + Kae)  # 140
        Sqq = np.conj(H) @ SFF @ H.T  # eq. 138
        SDD = Phi @ Sqq @ Phi.T  # eq. 137, 6N x 6N
        var += w[k] * np.real(np.diag(SDD))
    return np.sqrt(var).reshape(n, 6)


def bench_fd(modal, n_freqs: list[int], naive_freqs: int, repeat: int) -> None:
    A_b, T_GsGw, K_el, C_el = _wind_matrices(modal)
    t0 = time.perf_counter()
    Kae, Cae = modal_aero_matrices(modal, K_el, C_el)
    t_ae = time.perf_counter() - t0
    S_fn = _saa_factory(modal.bridge)
    print(f"FD: bridge {modal.bridge.id}, {modal.bridge.n_nodes} nodes, {modal.n_modes} modes, 3D buffeting "
          f"(theory.element_matrices_3d, U = {U_MEAN} m/s) + self-excited K_AE/C_AE, modal coupling")
    print(f"  modal aeroelastic assembly (200 elements -> 100x100): {t_ae * 1e3:.1f} ms")
    results = {}
    for nf in n_freqs:
        f = np.linspace(0.001, 0.5, nf)
        rep = repeat if nf <= 128 else max(1, repeat // 2)
        t_s = _median_time(lambda f=f: S_fn.class_values(f[:32]), repeat) * nf / 32  # what the FD evaluates

        def run(f=f):
            return buffeting_response_fd(modal, A_b, S_fn, f, T_GsGw=T_GsGw, K_ae=Kae, C_ae=Cae,
                                         keep_spectra=False)
        t = _median_time(run, rep)
        gc.collect()
        tracemalloc.start()
        res = run()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        results[nf] = res
        print(f"  fast  n_f = {nf:5d}: wall {t:6.3f} s, CPU {CPU['last']:6.3f} s (medians of {rep}; S_aa "
              f"generation ~{t_s:.3f} s of it); peak traced memory {peak / 2**20:6.1f} MiB")
    nf = naive_freqs
    f = np.linspace(0.001, 0.5, nf)
    gc.collect()
    c0, t0 = time.process_time(), time.perf_counter()
    sd_naive = naive_fd(modal, A_b, T_GsGw, S_fn, f, Kae, Cae)
    t_naive, c_naive = time.perf_counter() - t0, time.process_time() - c0
    tracemalloc.start()
    naive_fd(modal, A_b, T_GsGw, S_fn, f[:2], Kae, Cae)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()

    def fast_run():
        return buffeting_response_fd(modal, A_b, S_fn, f, T_GsGw=T_GsGw, K_ae=Kae, C_ae=Cae,
                                     keep_spectra=False)
    fast = fast_run()
    t_fast = _median_time(fast_run, repeat)
    c_fast = CPU["last"]
    m = sd_naive > 1e-6 * sd_naive.max()
    diff = float(np.max(np.abs(fast.std_nodes[m] / sd_naive[m] - 1)))
    print(f"  naive n_f = {nf:5d}: wall {t_naive:6.3f} s, CPU {c_naive:6.3f} s (one run); peak traced memory "
          f"{peak / 2**20:6.1f} MiB (per-frequency 6N x 6N products, not stored)")
    print(f"  fast vs naive at n_f = {nf}: wall x{t_naive / t_fast:.0f}, CPU x{c_naive / c_fast:.0f}; "
          f"max relative difference of the nodal std {diff:.1e}")
    print("  (linear grids: same work for both, not converged; the converged grid: skewwind bench fd)")


def _step_rate(integ, F: np.ndarray, n_steps: int, repeat: int) -> tuple[float, float]:
    """(steps per wall second, steps per CPU second) of ``integ.step`` over ``n_steps`` element loads cycled
    from ``F`` (64, n_el, 6) [N/m, N m/m], median of ``repeat`` runs."""
    def run():
        for k in range(n_steps):
            integ.step(F[k & 63])
    sps = n_steps / _median_time(run, repeat)
    return sps, n_steps / CPU["last"]


def _loop_projection_rate(modal, integ, F: np.ndarray, dense_steps: int) -> tuple[float, float]:
    """Baseline (b): ``integ``'s modal recursion with the load projection by a Python loop over elements;
    (steps per wall second, per CPU second)."""
    br = modal.bridge
    G = modal_load_matrix(modal).reshape(br.n_el, 6, modal.n_modes)
    Ad, Gn, Gp = integ._Ad, integ._Gn, integ._Gp
    x = np.zeros(2 * modal.n_modes)
    fprev = np.zeros(modal.n_modes)

    def loop_proj():
        nonlocal x, fprev
        for k in range(dense_steps):
            fe = F[k & 63]
            q = np.zeros(modal.n_modes)
            for e in range(br.n_el):
                q += fe[e] @ G[e]
            x = Ad @ x + Gn @ q + Gp @ fprev
            fprev = q
    sps_l = dense_steps / _median_time(loop_proj, 1)
    return sps_l, dense_steps / CPU["last"]


def _dense_newmark_rate(modal, K_el, C_el, F: np.ndarray, dt: float,
                        dense_steps: int) -> tuple[float, float, int]:
    """Baseline (a): dense full-order Newmark in the physical (free) DOFs of the FE model, with the same
    aeroelastic terms (global sparse matrices, eqs. 132-133); (steps per wall second, per CPU second,
    DOFs)."""
    br = modal.bridge
    asm = modal.assembled
    K, M, C = (X.toarray() for X in asm.reduced())
    fr = asm.free_idx
    nd = K.shape[0]
    K = K + global_aero_matrix(br, K_el).toarray()[np.ix_(fr, fr)]
    C = C + global_aero_matrix(br, C_el).toarray()[np.ix_(fr, fr)]
    beta, gamma = 0.25, 0.5
    Keff_inv = np.linalg.inv(K + gamma / (beta * dt) * C + M / (beta * dt**2))
    Fn = nodal_loads(br, F).reshape(64, -1)[:, fr]
    u = np.zeros(nd)
    v = np.zeros(nd)
    a = np.zeros(nd)

    def dense():
        nonlocal u, v, a
        for k in range(dense_steps):
            rhs = (Fn[k & 63] + M @ (u / (beta * dt**2) + v / (beta * dt) + (0.5 / beta - 1) * a)
                   + C @ (gamma / (beta * dt) * u + (gamma / beta - 1) * v
                          + dt * (gamma / (2 * beta) - 1) * a))
            un = Keff_inv @ rhs
            an = (un - u) / (beta * dt**2) - v / (beta * dt) - (0.5 / beta - 1) * a
            v = v + dt * ((1 - gamma) * a + gamma * an)
            u, a = un, an
    sps_d = dense_steps / _median_time(dense, 1)
    return sps_d, dense_steps / CPU["last"], nd


def bench_td(modal, n_steps: int, repeat: int, dense_steps: int) -> None:
    br = modal.bridge
    _, _, K_el, C_el = _wind_matrices(modal)
    Kae, Cae = modal_aero_matrices(modal, K_el, C_el)
    dt = 0.05
    rng = np.random.default_rng(0)
    F = rng.normal(size=(64, br.n_el, 6)) * 1e3
    integ = ModalIntegrator(modal, dt, method="exact", hold="foh", K_extra=Kae, C_extra=Cae)
    sps, cps = _step_rate(integ, F, n_steps, repeat)
    print(f"TD: {modal.n_modes} modes, loads on {br.n_el} elements (n_el x 6 per step), dt = {dt} s, "
          "exact FOH with full 100x100 K_AE/C_AE coupling")
    print(f"  fast ModalIntegrator.step:           {sps:9.0f} steps/s wall, {cps:9.0f} per CPU-s "
          f"({1e6 / sps:6.1f} us/step, median of {repeat} x {n_steps})")
    integ32 = ModalIntegrator(modal, dt, K_extra=Kae, C_extra=Cae, projection_dtype=np.float32)
    sps32, c32 = _step_rate(integ32, F, n_steps, repeat)
    print(f"  fast, float32 load projection:       {sps32:9.0f} steps/s wall, {c32:9.0f} per CPU-s"
          f"  ({1e6 / sps32:6.1f} us/step)")
    integ_n = ModalIntegrator(modal, dt, method="newmark", K_extra=Kae, C_extra=Cae)
    sps_n, cn = _step_rate(integ_n, F, n_steps, repeat)
    print(f"  fast ModalIntegrator.step (Newmark): {sps_n:9.0f} steps/s wall, {cn:9.0f} per CPU-s"
          f"  ({1e6 / sps_n:6.1f} us/step)")
    sps_l, cps_l = _loop_projection_rate(modal, integ, F, dense_steps)
    sps_d, cps_d, nd = _dense_newmark_rate(modal, K_el, C_el, F, dt, dense_steps)
    print(f"  baseline: modal, Python loop over elements for the loads: {sps_l:8.0f} steps/s wall "
          f"-> fast x{sps / sps_l:.0f} (CPU x{cps / cps_l:.0f})")
    print(f"  baseline: dense full-order Newmark ({nd} DOFs, dense M, C, K): {sps_d:8.0f} steps/s wall "
          f"-> fast x{sps / sps_d:.0f} (CPU x{cps / cps_d:.0f})")
    print(f"  target >= 20,000 steps/s, float64: per CPU-second {'met' if cps >= 20000 else 'NOT met'}, wall "
          f"{'met' if sps >= 20000 else 'NOT met'} (wall depends on the share of a core this process got)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench structure", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes (smoke run)")
    args = ap.parse_args(argv)

    print("BLAS threads: OPENBLAS_NUM_THREADS=" + os.environ.get("OPENBLAS_NUM_THREADS", "<unset>")
          + f", cores {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} (other engineers' jobs)")
    t0 = time.perf_counter()
    modal = modal_model(load_bridge(), 100)
    print(f"modal analysis of the default bridge (sparse eigsh, 100 modes): {time.perf_counter() - t0:.2f} s")
    if args.quick:
        bench_td(modal, n_steps=2000, repeat=3, dense_steps=200)
        bench_fd(modal, [128], naive_freqs=8, repeat=2)
    else:
        bench_td(modal, n_steps=20000, repeat=5, dense_steps=1000)
        bench_fd(modal, [128, 1000], naive_freqs=128, repeat=5)
    ru = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"process peak RSS (everything above, incl. the naive baseline): {ru:.0f} MiB")
    print("note: shared 2-core machine; absolute times are noisy, compare the ratios.")
    return 0
