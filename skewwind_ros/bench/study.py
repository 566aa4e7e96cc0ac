"""Study engine benchmark: N FD cases of the default bridge serial vs a 2-worker Dask LocalCluster.

Measured in one run (one BLAS thread in every process):

* LocalCluster(2 workers) start and stop wall time, memory (RSS) per worker process;
* per-task scheduling overhead: N no-op tasks submitted and gathered, wall time / N;
* the study: N FD cases (default bridge, converged grid, 3D, directions x speeds) serial in this process
  and on the 2-worker cluster (each worker builds the modal model once: included, as in a real study),
  wall times and their ratio; per-case cost (serial, after the model build);
* one shard's write-then-rename time and size (the store);
* a projection to 64 cores with the measured per-case cost and overhead: ``T = N c / 64 + N o``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import tempfile
import time

from dask.distributed import Client, LocalCluster
import numpy as np

from skewwind_ros.studies import Store, run_study, study_from_mapping
from skewwind_ros.studies.engine import WORKER_ENV
from skewwind_ros.studies.model import _modal, run_task


def _rss_mib() -> float:
    """Resident set size of this process [MiB] (Linux /proc; no extra dependency)."""
    with open("/proc/self/statm", encoding="ascii") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def _noop(i):
    return i


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench study", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="8 cases of 10 modes instead of 16 of 20")
    ap.add_argument("--cases", type=int, default=None)
    ap.add_argument("--n-modes", type=int, default=None)
    a = ap.parse_args(argv)
    n_cases = a.cases or (8 if a.quick else 16)
    nm = a.n_modes or (10 if a.quick else 20)
    os.environ.update(WORKER_ENV)

    print(f"cores {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} (other jobs share the machine)")
    t0 = time.perf_counter()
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
    t_stop = time.perf_counter() - t0
    print(f"LocalCluster(2 workers, 1 thread, separate processes): start {t_start:.2f} s, stop "
          f"{t_stop:.2f} s, RSS per idle worker {np.mean(list(rss.values())):.0f} MiB, after one case (modal "
          f"model, bases, FD buffers) {np.mean(list(rss_busy.values())):.0f} MiB")
    print(f"scheduling overhead: {1e3 * t_over:.2f} ms per task ({n_noop} no-op tasks, 2 workers)")

    n_dir = max(1, min(72, n_cases // 4))
    speeds = np.linspace(20.0, 40.0, int(np.ceil(n_cases / n_dir)))
    cfg = {"study": {"name": "bench", "seed": 1, "n_modes": nm, "flutter": False},
           "grid": {"U_mps": [float(u) for u in speeds],
                    "direction_deg": [float(d) for d in np.arange(n_dir) * (360.0 / n_dir)],
                    "approach": ["3d"]}}
    spec = study_from_mapping(cfg)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        _modal(spec.cases[0].bridge, nm)
        t_model = time.perf_counter() - t0
        st = Store.open(Path(tmp) / "serial", spec)
        s = run_study(spec, st, serial=True)
        c = s.seconds / s.done
        d = Store.open(Path(tmp) / "dist", spec)
        t0 = time.perf_counter()
        r = run_study(spec, d, n_workers=2)
        t_dist = time.perf_counter() - t0
        k = sorted(st.done_keys())[0]
        meta, arr = st.read(k)
        case = next(x for x in spec.cases if x.key == k)
        t0 = time.perf_counter()
        for _ in range(20):
            st.write(case, arr, 0.0, case.seed)
        t_w = (time.perf_counter() - t0) / 20
        size = (st.cases_dir / f"{k}.npz").stat().st_size
        same = all(np.array_equal(st.read(x)[1][n], d.read(x)[1][n]) for x in st.done_keys()
                   for n in st.read(x)[1])
    print(f"study: {s.done} FD cases, default bridge {nm} modes, 3D, converged grid (modal model built once "
          f"per process: {t_model:.1f} s here)")
    print(f"  serial (this process, model already built): {s.seconds:.1f} s = {c:.2f} s per case")
    print(f"  LocalCluster(2 workers) incl. start/stop and the model build per worker: {t_dist:.1f} s "
          f"({r.done} done, {r.failed} failed); serial / cluster {s.seconds / t_dist:.2f}x; bit-identical: "
          f"{same}")
    print(f"  store: one shard write-then-rename {1e3 * t_w:.1f} ms, {size / 1024:.0f} KiB")
    for N in (1000, 10000):
        t64 = N * c / 64 + N * t_over
        print(f"  projection, {N} cases on 64 cores at {c:.2f} s/case + {1e3 * t_over:.1f} ms overhead: "
              f"{t64:.0f} s (serial here {N * c:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
