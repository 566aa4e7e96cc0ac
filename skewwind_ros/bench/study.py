"""Study engine benchmark: N FD cases of the default bridge serial vs a 2-worker Dask LocalCluster.

Measured in one run (one BLAS thread in every process), against the aims of issue 17:

* LocalCluster(2 workers) start and stop wall time, memory (RSS) per idle worker and after one case;
* per-task scheduling overhead: 400 no-op tasks submitted and gathered, wall time / 400 (and per case at
  the study's batch size);
* the study, **interleaved** serial / cluster / serial / cluster ... (``--repeats`` pairs, fresh stores),
  so both sides see the same load of the shared machine: median wall time of each side (the cluster's
  includes its start and stop and the model build in each worker, as in a real study), the ratio of the
  medians (aim >= 1.6x), the load average before each run; per-case cost serial (median wall / N); the
  per-case overhead of the cluster run ``(workers x (wall - start) - sum of the workers' task times) /
  N_workers`` (worker time not spent computing: scheduling, transfers, idle tail, stop; aim <= 20 ms;
  the cases the client computed while the cluster started are not the workers'); memory per worker at
  the end of the study; bit-identical results; each cluster run starts its own forkserver (its import
  in the timed wall, as in a ``skewwind study run``);
* CPU seconds, which the load of the shared machine changes far less than wall times: the serial run's
  process CPU and its tasks' CPU; the cluster run's CPU in all its processes (client with the scheduler
  and the cases it computed, workers, forkserver) and its tasks' CPU; and the ratio the cluster could
  reach on two otherwise idle cores, serial CPU / (cluster CPU / 2) (an upper bound: it assumes the
  cluster's CPU spreads perfectly over both cores);
* one shard's write-then-rename time and size (a batch of cases, one fsync);
* a projection to 64 cores with the measured per-case cost and the client's serial per-case work
  (scheduling + shard write): ``T = start + max(N c / 64, N (o + w))``.
"""

from __future__ import annotations

import argparse
from multiprocessing import forkserver
import os
from pathlib import Path
import statistics
import tempfile
import time

import dask
from dask.distributed import Client, LocalCluster
import numpy as np

from skewwind_ros.studies import Store, run_study, study_from_mapping
from skewwind_ros.studies.engine import QUIET_DASK, WORKER_ENV, _rss_mib, auto_batch, start_forkserver
from skewwind_ros.studies.model import _modal, clear_caches, run_task

#: the aims of issue 17 (serial / 2-worker cluster wall-time ratio; per-case scheduling overhead [s])
AIM_RATIO = 1.6
AIM_OVERHEAD_S = 0.020


def _noop(i):
    return i


def _met(ok: bool) -> str:
    return "met" if ok else "NOT met"


def _fresh_forkserver() -> float:
    """Stop this process's forkserver (if any; the private ``multiprocessing.forkserver._forkserver._stop``,
    the benchmark only), so the next cluster imports :data:`engine.FORKSERVER_PRELOAD` again as the one
    cluster of a ``skewwind study run`` does: every timed cluster run pays it. Returns the CPU time [s] of
    the stopped server itself (its preload import and forks, not its workers')."""
    fs = forkserver._forkserver
    pid = getattr(fs, "_forkserver_pid", None)
    cpu = _proc_cpu_s(pid) if pid else 0.0
    fs._stop()
    return cpu


def _proc_cpu_s(pid: int) -> float:
    """utime + stime [s] of a process (Linux /proc; 0 elsewhere)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as f:
            x = f.read().rsplit(")", 1)[1].split()
        return (int(x[11]) + int(x[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return 0.0


def _cluster_figures(nm: int) -> dict:
    """Start/stop [s], RSS per idle worker and after one case [MiB], per-task overhead [s] (no-op tasks)."""
    dask.config.set(QUIET_DASK)  # (this benchmark process only: as the engine's cluster)
    os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)  # (as the engine: no trim threshold for the workers)
    _fresh_forkserver()
    t0 = time.perf_counter()
    start_forkserver()  # (as the engine: workers forked from a preloaded server)
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           host="127.0.0.1", env=dict(WORKER_ENV), silence_logs=40)
    client = Client(cluster)
    t_start = time.perf_counter() - t0
    rss = client.run(_rss_mib)
    warm = study_from_mapping({"study": {"n_modes": nm, "flutter": False}, "grid": {"direction_deg": [0.0]}})
    client.gather([client.submit(run_task, warm.payload(), warm.cases[0], pure=False, workers=[w])
                   for w in rss])
    rss_busy = client.run(_rss_mib)
    n_noop = 400
    t0 = time.perf_counter()
    client.gather(client.map(_noop, range(n_noop), pure=False))
    t_over = (time.perf_counter() - t0) / n_noop
    t0 = time.perf_counter()
    client.close()
    cluster.close()
    return {"start": t_start, "stop": time.perf_counter() - t0,
            "rss_idle": float(np.mean(list(rss.values()))),
            "rss_busy": float(np.mean(list(rss_busy.values()))), "per_task": t_over}


def _identical(a: Store, b: Store) -> bool:
    keys = a.done_keys()
    if keys != b.done_keys():
        return False
    for k in keys:
        x, y = a.read(k)[1], b.read(k)[1]
        if x.keys() != y.keys() or not all(np.array_equal(x[n], y[n], equal_nan=True) for n in x):
            return False
    return True


def _shard_write(spec, src: Store, tmp: Path, size: int) -> tuple[float, float]:
    """Write-then-rename of one shard of ``size`` stored cases into fresh stores: (s per shard, KiB)."""
    items = []
    for c in spec.cases[:size]:
        items.append((c, src.read(c.key)[1], 0.0, c.seed))
    ts = []
    for i in range(5):
        st = Store.open(tmp / f"w{i}", spec)
        t0 = time.perf_counter()
        st.write_many(items)
        ts.append(time.perf_counter() - t0)
    kib = sum(p.stat().st_size for p in st.cases_dir.glob("*.npz")) / 1024
    return statistics.median(ts), kib


def main(argv: list[str] | None = None) -> int:  # long: one benchmark report, a section per figure in order
    ap = argparse.ArgumentParser(prog="skewwind bench study", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="16 cases of 10 modes, 1 pair, instead of 48 of 20, 3 pairs")
    ap.add_argument("--cases", type=int, default=None, help="FD cases (the issue's figure: 1000)")
    ap.add_argument("--n-modes", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=None, help="serial/cluster pairs, interleaved (default 3)")
    a = ap.parse_args(argv)
    n_cases = a.cases or (16 if a.quick else 48)
    nm = a.n_modes or (10 if a.quick else 20)
    reps = a.repeats or (1 if a.quick else 3)
    os.environ.update(WORKER_ENV)

    print(f"cores {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} (other jobs share the machine)")
    cf = _cluster_figures(nm)
    print(f"LocalCluster(2 workers, 1 thread, separate processes): start {cf['start']:.2f} s, stop "
          f"{cf['stop']:.2f} s, RSS per idle worker {cf['rss_idle']:.0f} MiB, after one case (modal model, "
          f"bases, FD buffers) {cf['rss_busy']:.0f} MiB")
    b = auto_batch(n_cases, 2)
    print(f"scheduling overhead: {1e3 * cf['per_task']:.2f} ms per task (400 no-op tasks, 2 workers) = "
          f"{1e3 * cf['per_task'] / b:.2f} ms per case at {b} cases per task")

    n_dir = max(1, min(72, n_cases // 4))
    speeds = np.linspace(20.0, 40.0, int(np.ceil(n_cases / n_dir)))
    cfg = {"study": {"name": "bench", "seed": 1, "n_modes": nm, "flutter": False},
           "grid": {"U_mps": [float(u) for u in speeds],
                    "direction_deg": [float(d) for d in np.arange(n_dir) * (360.0 / n_dir)],
                    "approach": ["3d"]}}
    spec = study_from_mapping(cfg)
    N = len(spec.cases)
    t0 = time.perf_counter()
    _modal(spec.cases[0].bridge, nm)
    t_model = time.perf_counter() - t0
    print(f"study: {N} FD cases, default bridge {nm} modes, 3D, converged grid, at most {b} cases per task "
          f"and shard (a direction's cases together); {reps} serial/cluster pairs interleaved (modal model "
          f"in this process: {t_model:.1f} s)")
    ser_w, dist_w, over, rss = [], [], [], []
    cpu: dict[str, list[float]] = {"serial": [], "tasks_s": [], "cluster": [], "tasks_c": []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for r in range(reps):
            st = Store.open(tmp / f"serial{r}", spec)
            clear_caches()  # (both runs build their modal model and unit bases, as a fresh process does)
            load = os.getloadavg()[0]
            c0 = time.process_time()
            s = run_study(spec, st, serial=True)
            c_ser = time.process_time() - c0
            ser_w.append(s.seconds)
            cpu["serial"].append(c_ser)
            cpu["tasks_s"].append(s.task_cpu_s)
            print(f"  A serial  #{r + 1}: {s.seconds:6.1f} s = {1e3 * s.seconds / N:.0f} ms per case "
                  f"({s.done} done, {s.failed} failed), load {load:.1f}; CPU {c_ser:.1f} s (tasks "
                  f"{s.task_cpu_s:.1f} s = {1e3 * s.task_cpu_s / N:.1f} ms per case)", flush=True)
            d = Store.open(tmp / f"dist{r}", spec)
            _fresh_forkserver()  # (each cluster run pays its forkserver's import, as a CLI run does)
            clear_caches()  # (the cases the client computes while the cluster starts: not warmed by A)
            load = os.getloadavg()[0]
            c0 = time.process_time()
            t0 = time.perf_counter()
            x = run_study(spec, d, n_workers=2)
            w = time.perf_counter() - t0
            c_cli = time.process_time() - c0
            c_fs = _fresh_forkserver()
            c_wk = sum(x.worker_cpu_s.values())
            dist_w.append(w)
            n_w = N - x.client_done  # cases of the workers
            o = (2 * (w - x.start_s) - (x.task_seconds - x.client_task_s)) / n_w if n_w else float("nan")
            over.append(o)
            rss.extend(x.worker_rss_mib.values())
            cpu["cluster"].append(c_cli + c_wk + c_fs)
            cpu["tasks_c"].append(x.task_cpu_s)
            print(f"  B cluster #{r + 1}: {w:6.1f} s (start {x.start_s:.1f} s, {x.client_done} cases "
                  f"computed by the client meanwhile; {x.done} done, {x.failed} failed; task time "
                  f"{1e3 * (x.task_seconds - x.client_task_s) / max(1, n_w):.0f} ms per case in the workers, "
                  f"overhead {1e3 * o:.1f} ms per case), load {load:.1f}; serial / cluster "
                  f"{s.seconds / w:.2f}x; CPU {c_cli + c_wk + c_fs:.1f} s (client {c_cli:.1f}, workers "
                  f"{c_wk:.1f}, forkserver {c_fs:.1f}; tasks {x.task_cpu_s:.1f} s = "
                  f"{1e3 * x.task_cpu_s / N:.1f} ms per case)", flush=True)
        same = _identical(st, d)
        t_w, kib = _shard_write(spec, st, tmp, b)
    ms, md = statistics.median(ser_w), statistics.median(dist_w)
    fin = [o for o in over if np.isfinite(o)]  # (NaN: the client computed every case before a worker)
    ratio, o_med = ms / md, statistics.median(fin) if fin else float("nan")
    c = ms / N
    print(f"  median: serial {ms:.1f} s ({1e3 * c:.0f} ms per case), cluster {md:.1f} s; serial / cluster "
          f"{ratio:.2f}x; per-case overhead of the cluster {1e3 * o_med:.1f} ms; memory per worker at the "
          f"end {np.mean(rss):.0f} MiB (max {np.max(rss):.0f}); bit-identical serial vs cluster: {same}")
    mc = {k: statistics.median(v) for k, v in cpu.items()}
    print(f"  CPU (the load does not change it much), medians: serial run {mc['serial']:.1f} s (its tasks "
          f"{mc['tasks_s']:.1f} s), cluster run {mc['cluster']:.1f} s in all processes (its tasks "
          f"{mc['tasks_c']:.1f} s); tasks cluster / serial {mc['tasks_c'] / mc['tasks_s']:.2f}; the "
          f"cluster's CPU spread over 2 otherwise idle cores against the serial CPU: serial / cluster <= "
          f"{mc['serial'] / (mc['cluster'] / 2):.2f}x")
    print(f"  store: one shard of {b} cases, write-then-rename with fsync {1e3 * t_w:.1f} ms = "
          f"{1e3 * t_w / b:.2f} ms per case, {kib:.0f} KiB")
    o_client = cf["per_task"] / b + t_w / b
    for n in (1000, 10000):
        t64 = cf["start"] + max(n * c / 64, n * o_client)
        print(f"  projection, {n} cases on 64 cores at {1e3 * c:.0f} ms/case, client "
              f"{1e3 * o_client:.2f} ms/case (scheduling + shard write): {t64:.0f} s (serial here "
              f"{n * c:.0f} s)")
    print("aims (issue 17):")
    print(f"  serial / 2-worker cluster >= {AIM_RATIO}x: {ratio:.2f}x ({N} cases, median of {reps}): "
          f"{_met(ratio >= AIM_RATIO)}")
    print(f"  per-case scheduling overhead <= {1e3 * AIM_OVERHEAD_S:.0f} ms: {1e3 * o_med:.1f} ms end to "
          f"end, {1e3 * cf['per_task'] / b:.2f} ms no-op per case: "
          + (_met(o_med <= AIM_OVERHEAD_S) if np.isfinite(o_med) else "n/a (the client computed every case "
             "while the cluster started: too few cases)"))
    print(f"  bit-identical serial vs cluster: {_met(same)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
