"""Run a study: serially, on an embedded Dask LocalCluster, or on a remote Dask scheduler.

* ``scheduler=None, serial=True``: every task in this process (one BLAS thread by threadpoolctl).
* ``scheduler=None``: an in-process-started ``distributed.LocalCluster`` with ``n_workers`` separate worker
  processes, one thread each, ``OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=MKL_NUM_THREADS=1`` in their
  environment (threads sharing a multi-threaded OpenBLAS ran 40x slower here), no dashboard, bound to
  127.0.0.1; stopped at
  the end.
* ``scheduler="tcp://host:8786"``: a running scheduler (connect timeout ``connect_timeout_s``; an
  unreachable one is a user error).

The study payload (settings and turbulence, a few hundred bytes) is scattered once to every worker; each
worker builds the modal model and the unit aeroelastic bases once (studies/model.py caches) and returns
results; **only this process writes the store** (studies/store.py), as results arrive, so a worker killed
mid-study loses nothing (Dask reruns its tasks on another worker) and no case is written twice or half.
Cases already in the store are skipped, so a rerun resumes. Task keys are the case keys (deterministic);
the result of a case depends only on its parameters and seed, so serial and distributed runs are
bit-identical.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import os
import sys
import time

from skewwind_ros.studies.model import run_task
from skewwind_ros.studies.store import Store

__all__ = ["RunSummary", "run_study", "Progress", "WORKER_ENV", "SchedulerUnreachableError"]


class SchedulerUnreachableError(ValueError):
    """The remote Dask scheduler did not answer within the connect timeout (a user error: exit 2)."""

WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclass
class RunSummary:
    """What a run did: tasks total, skipped (already stored), done now, failed now, wall time [s]."""

    total: int
    skipped: int
    done: int
    failed: int
    seconds: float
    engine: str


class Progress:
    """A progress line (cases done / total, rate, ETA) to a stream, at most every ``every_s`` seconds."""

    def __init__(self, total: int, stream=None, every_s: float = 1.0):
        self.total, self.stream, self.every_s = total, stream, every_s
        self.t0 = time.perf_counter()
        self.last = -1e9

    def __call__(self, done: int, failed: int) -> None:
        now = time.perf_counter()
        if now - self.last < self.every_s and done + failed < self.total:
            return
        self.last = now
        el = now - self.t0
        rate = (done + failed) / el if el > 0 else 0.0
        eta = (self.total - done - failed) / rate if rate > 0 else float("inf")
        eta_s = f"{eta:.0f} s" if eta != float("inf") else "?"
        print(f"  {done + failed}/{self.total} tasks ({failed} failed), {rate:.2f}/s, ETA {eta_s}",
              file=self.stream or sys.stderr, flush=True)  # (sys.stderr now: it may have been redirected)


def _tasks(spec, store: Store):
    done = store.done_keys()
    todo = [t for t in (*spec.flutter, *spec.cases) if t.key not in done]
    return todo, len(spec.cases) + len(spec.flutter) - len(todo)


def _record(store: Store, task, out: dict) -> bool:
    if out["ok"]:
        store.write(task, out["result"], out["seconds"], getattr(task, "seed", None))
        return True
    store.write_failure(task, out["error"], out.get("traceback", ""))
    return False


def run_study(spec, store: Store, *, serial: bool = False, scheduler: str | None = None, n_workers: int = 2,
              connect_timeout_s: float = 10.0, progress: Callable[[int, int], None] | None = None,
              on_client: Callable | None = None) -> RunSummary:
    """Compute every task of ``spec`` not yet in ``store`` (module docstring); returns a RunSummary.

    ``on_client(client)`` is called once the Dask client is up (tests use it to kill a worker).
    """
    t0 = time.perf_counter()
    todo, skipped = _tasks(spec, store)
    payload = spec.payload()
    done = failed = 0
    if serial or not todo:
        for t in todo:
            ok = _record(store, t, run_task(payload, t))
            done, failed = done + ok, failed + (not ok)
            if progress:
                progress(done, failed)
        store.consolidate()
        return RunSummary(len(todo) + skipped, skipped, done, failed, time.perf_counter() - t0, "serial")

    from dask.distributed import Client, LocalCluster, as_completed  # lazy: 0.5 s import, only for a cluster

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, host="127.0.0.1", env=dict(WORKER_ENV),
                               silence_logs=40)
        engine = f"LocalCluster({n_workers} workers)"
        client = Client(cluster)
    else:
        engine = f"scheduler {scheduler}"
        try:
            client = Client(scheduler, timeout=f"{connect_timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachableError(f"cannot reach the Dask scheduler {scheduler} within "
                                         f"{connect_timeout_s:g} s ({type(exc).__name__})") from None
    try:
        if on_client is not None:
            on_client(client)
        [pl] = client.scatter([payload], broadcast=True)  # one future (a bare dict would scatter per key)
        by_key = {t.key: t for t in todo}
        futs = [client.submit(run_task, pl, t, key=t.key, pure=False, retries=2) for t in todo]
        for fut in as_completed(futs):
            t = by_key[fut.key]
            try:
                out = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after repeated deaths: recorded
                out = {"ok": False, "error": f"{type(exc).__name__}: {exc}", "seconds": 0.0}
            ok = _record(store, t, out)
            done, failed = done + ok, failed + (not ok)
            if progress:
                progress(done, failed)
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    store.consolidate()
    return RunSummary(len(todo) + skipped, skipped, done, failed, time.perf_counter() - t0, engine)


def default_workers() -> int:
    """Worker processes of the embedded cluster: the cores this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)
