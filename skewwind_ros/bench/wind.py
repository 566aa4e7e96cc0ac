"""Wind benchmark: fast field simulation vs a per-frequency full-Cholesky baseline, and streaming speed.

Case (issue 4): 200 points x 3 components x 1 h at 10 Hz on a curved 4 km girder. The fast path
(:class:`skewwind_ros.wind.simulate.FieldSimulator`) and the baseline (a full 3n x 3n S_aa and its Cholesky
factor at every FFT frequency, :func:`skewwind_ros.wind.simulate.baseline_coefficients`) run in the same
process. The baseline is too slow to run at all 18,000 frequencies here, so it runs on an evenly spread
subset and its time is scaled by the frequency count (stated in the output). Spectra are compared three
ways: the cross-spectral matrix implied by each factorisation vs the target at the subset frequencies, and
Welch spectra/co-coherence of the fast 1-h record vs the target. Streaming: real-time factor of
``WindStream.next_block`` at 20 Hz for 200 points in 1-s blocks, and of ``ConditionalStream.push`` (3 sensors
-> 200 points).
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import tracemalloc

import numpy as np

from skewwind_ros.bench._process import whole_process
from skewwind_ros.wind.analysis import coherence_estimate, welch_spectra
from skewwind_ros.wind.coherence import cross_spectral_matrix
from skewwind_ros.wind.conditional import ConditionalStream
from skewwind_ros.wind.config import Storm
from skewwind_ros.wind.simulate import (
    FieldSimulator,
    _apply_interpolated,
    baseline_coefficients,
    fft_frequencies,
)
from skewwind_ros.wind.streaming import WindStream


def girder(n: int, length: float = 4000.0, radius: float = 5000.0, z: float = 50.0) -> np.ndarray:
    """n points (n, 3) [m] along a horizontally curved girder of the given arc length and radius."""
    a = np.linspace(-0.5, 0.5, n) * length / radius
    return np.stack([radius * np.sin(a), radius * (1 - np.cos(a)), z + 0.0 * a], axis=1)


_CPU: dict[str, float] = {}


def _timed(fn, label: str = ""):
    """(result, wall seconds); the process CPU seconds go to _CPU[label] (less sensitive to other jobs)."""
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    _CPU[label] = time.process_time() - c0
    return out, dt


def _peak_mib(fn) -> float:
    """Peak traced (numpy + Python) memory of fn() [MiB], in a separate, untimed run."""
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def _storm(dur: float, fs: float) -> Storm:
    return Storm(U=30.0, direction_from=np.radians(250.0), I=(0.14, 0.12, 0.08), L=(160.0, 40.0, 13.5),
                 spectrum="n400", sample_rate=fs, duration=dur, seed=1)


def process_run(n_p: int, n_t: int) -> int:
    """What the whole-process row measures: one simulation of the case, float32 output."""
    res = FieldSimulator(girder(n_p), _storm(n_t / 10.0, 10.0)).simulate(n_t, rng=1, dtype=np.float32)
    print(f"std u v w {res.uvw[:, :, 0].std():.3f} {res.uvw[:, :, 1].std():.3f} {res.uvw[:, :, 2].std():.3f}")
    return 0


def _whole_process(n_p: int, n_t: int) -> tuple[float, float, float] | None:
    """(wall [s], CPU user+sys [s], peak RSS [MiB]) of ``process_run`` in a fresh interpreter, or None."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    return whole_process(["skewwind_ros.bench.wind", "--process", str(n_p), str(n_t)], env)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench wind", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="50 points, 10 min (smoke run)")
    ap.add_argument("--baseline-freqs", type=int, default=60, help="baseline frequencies actually run")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="BLAS threads for the whole run (fast, baseline, stream alike; needs threadpoolctl; "
                         "0 = leave the library default). 1 is fastest on this oversubscribed 2-core machine")
    ap.add_argument("--process", nargs=2, type=int, metavar=("N_P", "N_T"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.process:
        return process_run(*args.process)
    if args.blas_threads > 0:
        try:
            # lazy: optional dependency (ImportError below)
            from threadpoolctl import threadpool_limits
        except ImportError:
            print("note: threadpoolctl not installed: BLAS threads left at the library default")
        else:
            with threadpool_limits(limits=args.blas_threads, user_api="blas"):
                print(f"BLAS threads limited to {args.blas_threads} (threadpoolctl) for every measurement")
                return _run(args)
    return _run(args)


def _bench_simulation(args: argparse.Namespace, pts: np.ndarray, storm: Storm, n_t: int):
    """The fast simulation against the full-Cholesky baseline (on a subset of frequencies, scaled): times,
    CPU and memory; returns (simulator, its record, the FFT frequencies [Hz], the subset's indices)."""
    n_p, fs = pts.shape[0], storm.sample_rate
    FieldSimulator(pts[:3], storm).simulate(64, rng=0)  # warm-up: module imports are not timed
    sim, t_setup = _timed(lambda: FieldSimulator(pts, storm), "setup")
    res, t_sim = _timed(lambda: sim.simulate(n_t, rng=1, dtype=np.float32), "sim")
    m_fast = _peak_mib(lambda: FieldSimulator(pts, storm).simulate(n_t, rng=1, dtype=np.float32))
    print(f"fast: setup {t_setup:.2f} s (mean wind, coherence model), simulate {t_sim:.2f} s wall, "
          f"{_CPU['sim']:.2f} s CPU ({res.info['n_coarse']} coarse factorisation frequencies per component, "
          f"float32 output), peak traced memory {m_fast:.0f} MiB (output alone {res.uvw.nbytes / 2**20:.0f} "
          "MiB)")
    t_fast = t_setup + t_sim

    f = fft_frequencies(n_t, fs)
    k_sub = np.unique(np.linspace(0, f.size - 1, min(args.baseline_freqs, f.size)).astype(int))
    rng = np.random.default_rng(0)
    Z = np.exp(2j * np.pi * rng.random((k_sub.size, 3 * n_p)))
    _, t_base_sub = _timed(lambda: baseline_coefficients(sim, f[k_sub], Z), "base")
    m_base = _peak_mib(lambda: baseline_coefficients(sim, f[k_sub[:3]], Z[:3]))
    t_base = t_base_sub * f.size / k_sub.size
    print(f"baseline: full {3 * n_p}x{3 * n_p} S_aa + Cholesky per frequency: {t_base_sub:.2f} s for "
          f"{k_sub.size} frequencies -> scaled to all {f.size}: {t_base:.0f} s (run on a subset and scaled: "
          f"too slow to run in full here); peak traced memory {m_base:.0f} MiB per frequency batch "
          f"(+ the same output arrays as the fast path)")
    cpu_fast = _CPU["setup"] + _CPU["sim"]
    cpu_base = _CPU["base"] * f.size / k_sub.size
    print(f"speed-up fast vs baseline (setup + simulate vs scaled baseline): wall {t_base / t_fast:.0f}x, "
          f"CPU {cpu_base / cpu_fast:.0f}x; fast total wall {t_fast:.2f} s, CPU {cpu_fast:.2f} s "
          f"(target <= 2.5 s, issue 16)")
    wp = _whole_process(n_p, n_t)
    if wp is None:
        print("fast, whole process: /usr/bin/time not available")
    else:
        print(f"fast, whole process (fresh interpreter: imports, set-up, simulate, float32 output; "
              f"/usr/bin/time -v): wall {wp[0]:.2f} s, CPU {wp[1]:.2f} s, peak RSS {wp[2]:.0f} MiB "
              "(target <= 0.6 GB)")
    return sim, res, f, k_sub


def _compare_spectra(sim: FieldSimulator, res, f: np.ndarray, k_sub: np.ndarray, pts: np.ndarray,
                     storm: Storm) -> None:
    """The spectra three ways: both factorisations vs the target at the subset frequencies, Welch
    spectra and neighbour co-coherence of the fast record vs the target."""
    n_p, fs = pts.shape[0], storm.sample_rate
    # spectra compared 1: factor products vs target S_aa at the subset frequencies
    fg, Lg, _ = sim.coarse_factors(f[0], f[-1])
    err_fast, err_base = 0.0, 0.0
    for c in range(3):
        cols = []
        for j in range(n_p):  # interpolated factor, column by column, at the subset frequencies
            E = np.zeros((2, k_sub.size, n_p))
            E[0, :, j] = 1.0
            cols.append(_apply_interpolated(fg, Lg[c], f[k_sub], E)[0])
        Lint = np.stack(cols, axis=-1)
        coh = sim.model.coherence(f[k_sub], c)[:, sim.perm][:, :, sim.perm]  # factorisation order
        err_fast = max(err_fast, float(np.abs(Lint @ np.swapaxes(Lint, 1, 2) - coh).max()))
    for k in k_sub[:5]:  # baseline factor: H H^H vs S (round-off)
        S = cross_spectral_matrix(f[k:k + 1], pts, storm)[0]
        H = np.linalg.cholesky(np.conj(S))
        err_base = max(err_base, float(np.abs(H @ H.conj().T - np.conj(S)).max() / np.abs(S).max()))
    print(f"spectra 1 (factorisations vs target at the subset frequencies): fast max |coh_fast - coh| = "
          f"{err_fast:.1e} (auto-spectra exact by construction); baseline max rel. error {err_base:.1e}")

    # spectra compared 2: Welch of the fast record vs target, band-averaged, 5 points
    fw, Sw = welch_spectra(res.uvw[:, ::max(1, n_p // 5)], fs, 1024)
    tgt = sim.target_spectra(fw)[:, ::max(1, n_p // 5)]
    rows = []
    for lo, hi in [(0.01, 0.05), (0.05, 0.2), (0.2, 1.0), (1.0, 4.0)]:
        sel = (fw >= lo) & (fw < hi)
        ratio = (Sw[sel].mean(0) / tgt[sel].mean(0)).mean(0)
        rows.append(f"[{lo}-{hi} Hz] " + " ".join(f"{x:.3f}" for x in ratio))
    print("spectra 2 (Welch / target, band- and 5-point-averaged, u v w): " + "; ".join(rows))
    std_ratio = res.uvw.std(axis=0) / res.info["target_std_discrete"]
    print(f"std / band-limited target over all points: mean {std_ratio.mean(0).round(4).tolist()}, "
          f"min {std_ratio.min(0).round(4).tolist()}, max {std_ratio.max(0).round(4).tolist()} (u, v, w)")
    fc, co, _ = coherence_estimate(res.uvw[:, 0], res.uvw[:, 1], fs, 1024)
    tc = np.exp(-fc[:, None] * sim.model.decay[:, 0, 1][None])
    sel = (fc > 0.01) & (fc < 0.5)
    d01 = np.linalg.norm(pts[1] - pts[0])
    print(f"spectra 3 (co-coherence of neighbours {d01:.1f} m apart, 0.01-0.5 Hz): "
          f"mean |estimate - target| = {np.abs(co[sel] - tc[sel]).mean(0).round(3).tolist()} (u, v, w)")


def _bench_streams(pts: np.ndarray, storm: Storm, quick: bool) -> None:
    """Real-time factors of ``WindStream`` (all points) and ``ConditionalStream`` (3 sonic positions
    5 m above the deck -> all points) at 20 Hz in 1-s blocks."""
    n_p = pts.shape[0]
    # streaming at 20 Hz
    fs_s = 20.0
    st20 = storm.replace(sample_rate=fs_s)
    stream, t_ss = _timed(lambda: WindStream(pts, st20))
    n_blocks = 600 if quick else 1800
    c0, t0 = time.process_time(), time.perf_counter()
    for _ in range(n_blocks):
        stream.next_block(int(fs_s))
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    print(f"streaming: {n_p} points at {fs_s} Hz, {n_blocks} blocks of 1 s: {dt:.2f} s for {n_blocks} s "
          f"of wind -> real-time factor {n_blocks / dt:.0f}x wall, {n_blocks / dc:.0f}x per CPU second "
          f"(target >= 100x); "
          f"construction {t_ss:.2f} s")

    # live conditioning on 3 sonic positions (5 m above the deck), 20 Hz, 1-s pushes
    sens = pts[[n_p // 20, n_p // 2, n_p - 1 - n_p // 20]] + np.array([0.0, 0.0, 5.0])
    meas = WindStream(sens, st20, rng=3).next_block(int(fs_s) * n_blocks)
    cstream, t_cs = _timed(lambda: ConditionalStream(sens, pts, st20))
    c0, t0 = time.process_time(), time.perf_counter()
    n_out = sum(cstream.push(meas[k:k + int(fs_s)]).shape[0] for k in range(0, meas.shape[0], int(fs_s)))
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    print(f"conditional stream: 3 sensors -> {n_p} points at {fs_s} Hz, {n_blocks} pushes of 1 s: {dt:.2f} s "
          f"-> real-time factor {n_blocks / dt:.0f}x wall, {n_blocks / dc:.0f}x per CPU second; latency "
          f"{cstream.latency_s:.0f} s ({n_out} samples out); construction {t_cs:.2f} s")


def _run(args: argparse.Namespace) -> int:
    n_p, dur, fs = (50, 600.0, 10.0) if args.quick else (200, 3600.0, 10.0)
    storm = _storm(dur, fs)
    pts = girder(n_p)
    n_t = int(dur * fs)
    print(f"case: {n_p} points x 3 components x {dur:.0f} s at {fs} Hz = {n_t} samples "
          f"({n_t // 2 - 1} FFT frequencies), N400 spectra, Davenport coherence, curved 4 km girder")
    print("machine: 2 cores shared with other engineers' jobs -> absolute times are noisy; ratios matter; "
          f"load average at start {os.getloadavg()[0]:.1f}")

    sim, res, f, k_sub = _bench_simulation(args, pts, storm, n_t)
    _compare_spectra(sim, res, f, k_sub, pts, storm)
    _bench_streams(pts, storm, args.quick)
    print(f"process max RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
