"""Run a study: serially, on an embedded Dask LocalCluster, or on a remote Dask scheduler.

* ``scheduler=None, serial=True``: every task in this process (one BLAS thread by threadpoolctl).
* ``scheduler=None``: an in-process-started ``distributed.LocalCluster`` with ``n_workers`` separate worker
  processes, one thread each, ``OPENBLAS_NUM_THREADS=OMP_NUM_THREADS=MKL_NUM_THREADS=1`` in their
  environment (threads sharing a multi-threaded OpenBLAS ran 40x slower here), no dashboard, bound to
  127.0.0.1; stopped at the end. The workers are forked from a forkserver that imported Dask, numpy and
  the studies once (:func:`start_forkserver`: 0.05 instead of 1.5 CPU s per worker), and while the cluster
  starts (in a thread) this process computes the first batches itself (``compute_while_starting``).
* ``scheduler="tcp://host:8786"``: a running scheduler (connect timeout ``connect_timeout_s``; an
  unreachable one is a user error).

**Batches.** The tasks to do are cut into batches of ``batch_size`` cases in a fixed order (the flutter
tasks, then the cases by bridge, approach, direction and speed, so a batch reuses its worker's cached unit
bases; the order changes no result, each case depends only on its parameters and seed) (default
:func:`auto_batch`: about four batches per worker, at most 16 cases each); one Dask task computes one batch
(:func:`~skewwind_ros.studies.model.run_batch`) and the client writes its results as **one shard**
(studies/store.py: one fsync per batch). At most ``2 x workers`` batches are in flight (``as_completed``
with a bounded window: a worker always has the next batch queued, the scheduler never holds thousands of
tasks, a result is written as soon as it arrives), so the per-task scheduling cost (2.6-3.9 ms measured)
is paid once per batch. Serially the cases are written in the same batches.

**Shared inputs, sent once.** The study payload (settings, turbulence, the client's code version) is
scattered once to every worker (``broadcast=True``: one future, passed by reference to every task). The
modal model and the unit aeroelastic bases are built by each worker once and cached in the worker process
(studies/model.py, keyed by bridge, modes, approach, direction; the payload's code version guarantees a
remote worker runs the same code): nothing of them travels per task.

**Faults.** Only this process writes the store, as batches arrive, so a worker killed mid-study loses
nothing (Dask reruns its batch on another worker) and no case is written twice or half (a shard is atomic;
the store drops a key already stored). Ctrl-C writes the cases computed so far (serial) and stops; cases
already in the store are skipped, so a rerun resumes. A failing case is recorded with its error and the
study goes on. Task keys derive from the case keys (deterministic); the result of a case depends only on
its parameters and seed, so serial and distributed runs are bit-identical. A lost worker of the embedded
cluster is told once, in one line on stderr, with the reason (:class:`_WorkerWatch`); its close prints
nothing (each worker's heartbeat drained first, :func:`_stop_heartbeat`; Ctrl-C reaches the client only,
:func:`start_forkserver`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import hashlib
import logging
import multiprocessing
from multiprocessing import forkserver
import os
import sys
import threading
import time

from skewwind_ros.studies.model import blas_one_thread, run_batch
from skewwind_ros.studies.store import Store, code_version

__all__ = ["RunSummary", "run_study", "Progress", "WORKER_ENV", "SchedulerUnreachableError", "auto_batch",
           "QUIET_DASK", "FORKSERVER_PRELOAD", "start_forkserver"]


class SchedulerUnreachableError(ValueError):
    """The remote Dask scheduler did not answer within the connect timeout (a user error: exit 2)."""

WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: Dask settings of the embedded cluster (its scheduler in this process, its workers inherit them): no
#: statistical profiler (it samples the task's thread every 10 ms, taking the GIL: 15-25 ms of other-thread
#: CPU per 20-mode case measured in a worker, and on an oversubscribed machine every GIL hand-over waits for
#: the OS to schedule the sampler), event-loop health tick 1 s instead of 20 ms, memory and system monitors
#: every 1-2 s instead of 0.1-0.5 s
#: every 1-2 s instead of 0.1-0.5 s; and **no** ``MALLOC_TRIM_THRESHOLD_=65536`` in the workers' environment
#: (Dask's default: glibc then returns freed memory to the OS at once and fixes its mmap threshold, so the
#: 30 MB temporaries of every FD chunk are faulted in afresh: 8,400-9,500 page faults and 31-43 ms of system
#: CPU per 20-mode case in a worker against 3,000 and 10 ms without it, measured per thread with getrusage)
#: ; and workers forked from a **forkserver** instead of spawned (below, :func:`start_forkserver`)
QUIET_DASK = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
              "distributed.worker.memory.monitor-interval": "1s",
              "distributed.admin.system-monitor.interval": "2s",
              "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
              "distributed.worker.multiprocessing-method": "forkserver"}
#: modules the forkserver imports once, before it forks the workers: a spawned worker imported Python, Dask,
#: numpy, scipy and the studies itself, 1.5-1.65 CPU s per worker measured here (all of it in the timed wall
#: of a study, on the cores the cases need); forked from the preloaded server a worker starts in 0.05 CPU s
#: and the import is paid once per client process (about 1.5 CPU s, not once per worker and per cluster)
FORKSERVER_PRELOAD = ("skewwind_ros._ignore_sigint", "distributed", "numpy", "skewwind_ros.studies.model")
#: the value Dask's nanny leaves in this process's environment after spawning a worker (it updates
#: ``os.environ`` with its pre-spawn variables), which later workers would inherit
_DASK_TRIM = ("MALLOC_TRIM_THRESHOLD_", "65536")


@dataclass
class RunSummary:
    """What a run did: tasks total, skipped (already stored), done now, failed now, wall time [s], engine;
    ``task_seconds``: the compute time summed over the tasks done now (as measured inside the workers) [s];
    ``batch_size``; ``worker_rss_mib``: resident memory of each worker at the end [MiB] (cluster runs);
    ``start_s``: cluster start (or connect) time [s]; ``task_cpu_s``: the CPU time of the tasks' threads
    summed over the tasks done now [s] (what the load of a shared machine does not change, unlike
    ``task_seconds``); ``worker_cpu_s``: CPU time of each worker process at the end [s] (cluster runs:
    its tasks, its Dask threads, its start after the fork); ``client_done``, ``client_task_s``: the tasks
    this process computed while the embedded cluster started, and their compute time [s] (in
    ``task_seconds`` too)."""

    total: int
    skipped: int
    done: int
    failed: int
    seconds: float
    engine: str
    task_seconds: float = 0.0
    batch_size: int = 1
    worker_rss_mib: dict = field(default_factory=dict)
    start_s: float = 0.0
    task_cpu_s: float = 0.0
    worker_cpu_s: dict = field(default_factory=dict)
    client_done: int = 0
    client_task_s: float = 0.0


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


def _locality(case) -> tuple:
    """Order of the cases to do: a direction's cases (of one bridge, approach, domain) together, so a batch
    reuses the worker's cached unit bases (studies/model.py) instead of building one per case."""
    return (case.domain, case.bridge, case.approach, case.direction_deg, case.U_mps, case.I_u, case.key)


def _tasks(spec, store: Store):
    done = store.done_keys()
    todo = [t for t in (*spec.flutter, *sorted(spec.cases, key=_locality)) if t.key not in done]
    return todo, len(spec.cases) + len(spec.flutter) - len(todo)


def auto_batch(n_tasks: int, n_workers: int) -> int:
    """Cases per batch: about four batches per worker (load balance, little lost work if a worker dies),
    at most 16 cases (a shard of ~1 MiB for the default bridge) and at least 1."""
    return max(1, min(16, -(-n_tasks // (4 * max(1, n_workers)))))


def _group(task) -> tuple:
    """The unit bases a task needs (bridge, approach, direction, domain); a flutter task is its own."""
    if task.key.startswith("flutter-"):
        return ("flutter", task.key)
    return _locality(task)[:4]


def _batches(todo: list, size: int) -> list[list]:
    """``todo`` (in its order) cut into batches of at most ``size`` tasks that do not split a direction's
    cases (a group, :func:`_group`) where it fits in one batch: a group split between two batches may go to
    two workers, and each builds its unit bases (about 9 CPU ms a direction for the default bridge, 20
    modes). A group larger than ``size`` fills whole batches."""
    out: list[list] = []
    cur: list = []
    i = 0
    while i < len(todo):
        j = i + 1
        while j < len(todo) and _group(todo[j]) == _group(todo[i]):
            j += 1
        grp = todo[i:j]
        if cur and len(cur) + len(grp) > size:
            out.append(cur)
            cur = []
        while len(grp) > size:
            out.append(grp[:size])
            grp = grp[size:]
        cur += grp
        if len(cur) >= size:
            out.append(cur)
            cur = []
        i = j
    if cur:
        out.append(cur)
    return out


class _Writer:
    """Records batch results in the store (one shard per batch, failures one record each) and counts."""

    def __init__(self, store: Store, progress):
        self.store, self.progress = store, progress
        self.done = self.failed = 0
        self.task_seconds = self.task_cpu_s = 0.0

    def __call__(self, tasks: list, outs: list[dict]) -> None:
        good = []
        for t, out in zip(tasks, outs):
            if out["ok"]:
                good.append((t, out["result"], out["seconds"], getattr(t, "seed", None)))
                self.task_seconds += float(out["seconds"])
                self.task_cpu_s += float(out.get("cpu_s", 0.0))
            else:
                self.store.write_failure(t, out["error"], out.get("traceback", ""))
        self.store.write_many(good)
        self.done += len(good)
        self.failed += len(tasks) - len(good)
        if self.progress:
            self.progress(self.done, self.failed)


def _run_serial(payload: dict, todo: list, size: int, write: _Writer) -> None:
    """Batches in this process (one BLAS-limit context for the run); a case's result is passed to
    ``progress`` at once, a batch is written when full, and on Ctrl-C (or any exception) what was computed
    is written before it propagates."""
    with blas_one_thread():
        for batch in _batches(todo, size):
            _serial_batch(payload, batch, write)


def _serial_batch(payload: dict, batch: list, write: _Writer) -> None:
    outs: list[dict] = []
    try:
        for t in batch:
            outs.extend(run_batch(payload, [t], limit_blas=False))
            if write.progress:
                write.progress(write.done + sum(o["ok"] for o in outs),
                               write.failed + sum(not o["ok"] for o in outs))
    finally:
        progress, write.progress = write.progress, None  # (counted above)
        write(batch[:len(outs)], outs)
        write.progress = progress


def _batch_key(batch: list) -> str:
    return "batch-" + hashlib.sha256(" ".join(t.key for t in batch).encode()).hexdigest()[:16]


def _rss_mib() -> float:
    """Resident set size of this process [MiB] (Linux /proc; NaN elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, AttributeError):
        return float("nan")


def _process_stats() -> tuple[float, float]:
    """(RSS [MiB], CPU time [s]) of this process (run in each worker at the end of a study)."""
    return _rss_mib(), time.process_time()


def _own_session() -> int:
    """Run in a worker process: make it a session leader (``os.setsid``), hence its own scheduling group.

    Linux with ``kernel.sched_autogroup_enabled = 1`` (the default of most distributions, and here) shares
    the CPU fairly between *sessions*, not processes: worker processes spawned by the client stay in the
    client's session and, on a machine loaded by other sessions, all of them together get the share of one
    process (measured here at load 13-20: a 2-worker cluster 0.2-0.3x as fast as the serial run, the workers'
    compute 4x slower per case). As session leaders they compete like any other program. Returns the new
    session id (the pid), or 0 where not possible."""
    try:
        os.setsid()
        return os.getsid(0)
    except (OSError, AttributeError):  # already a session/group leader, or not POSIX
        return 0


async def _stop_heartbeat(dask_worker, wait_s: float = 10.0) -> bool:
    """Run in each worker of the embedded cluster before it closes: stop the worker's heartbeat to the
    scheduler and wait (at most ``wait_s`` [s]) until no heartbeat waits for the scheduler's reply; True if
    none does.

    Dask's ``Worker.close`` stops the heartbeat's periodic callback but then closes the worker's connection
    pool under a heartbeat still waiting for its reply (the scheduler runs in the client's process and, on a
    loaded machine, answers late): the worker logged ``ERROR Failed to communicate with scheduler during
    heartbeat`` with a ``CommClosedError: ... Stream is closed`` traceback at a normal end of a study,
    although every case was done (the scheduler itself closes only after the workers, SpecCluster closes
    them first). Stopped and drained here, the worker has nothing in flight when it closes. The heartbeat's
    only business at the end of a study is liveness; a worker that dies now is still removed by its nanny."""
    import asyncio  # lazy: runs in a worker

    pc = dask_worker.periodic_callbacks.get("heartbeat")
    if pc is not None:
        pc.stop()
    addr = dask_worker.scheduler.address
    t_end = time.monotonic() + wait_s
    while dask_worker.rpc.occupied.get(addr) and time.monotonic() < t_end:  # a heartbeat in flight
        await asyncio.sleep(0.01)
    return not dask_worker.rpc.occupied.get(addr)


def _quiet_workers(client, n_workers: int = 0, wait_s: float = 10.0) -> None:
    """:func:`_stop_heartbeat` on every worker of the embedded cluster before it closes, once ``n_workers``
    are up (at most ``wait_s`` [s]: the nanny of a lost worker starts a new one, which joined after the
    drain and still heartbeat at the close; the close waits for a starting worker anyway). Best effort: a
    worker that left, or a scheduler already gone, changes nothing of the close that follows."""
    try:
        if n_workers:
            try:
                client.wait_for_workers(n_workers, timeout=wait_s)
            except TimeoutError:
                pass
        client.run(_stop_heartbeat, on_error="ignore")
    except Exception:  # noqa: BLE001 - the close that follows handles what is left
        pass


def _run_dask(client, payload: dict, batches: list[list], n_workers: int, write: _Writer) -> None:
    """Batches on the cluster, at most ``2 n_workers`` in flight (module docstring)."""
    from dask.distributed import as_completed  # lazy: Dask only on clusters

    [pl] = client.scatter([payload], broadcast=True)  # one future (a bare dict would scatter per key)
    pending = iter(batches)
    by_key: dict[str, list] = {}

    def submit():
        batch = next(pending, None)
        if batch is None:
            return None
        k = _batch_key(batch)
        by_key[k] = batch
        return client.submit(run_batch, pl, batch, key=k, pure=False, retries=2)

    first = [f for f in (submit() for _ in range(2 * n_workers)) if f is not None]
    ac = as_completed(first)
    for fut in ac:
        batch = by_key.pop(fut.key)
        try:
            outs = fut.result()
        except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after repeated deaths: recorded
            outs = [{"ok": False, "error": f"{type(exc).__name__}: {exc}", "seconds": 0.0}] * len(batch)
        fut.release()
        nxt = submit()
        if nxt is not None:
            ac.add(nxt)
        write(batch, outs)


def run_study(spec, store: Store, *, serial: bool = False, scheduler: str | None = None, n_workers: int = 2,
              connect_timeout_s: float = 10.0, progress: Callable[[int, int], None] | None = None,
              on_client: Callable | None = None, batch_size: int | None = None,
              compute_while_starting: bool = True) -> RunSummary:
    """Compute every task of ``spec`` not yet in ``store`` (module docstring); returns a RunSummary.

    ``batch_size``: cases per engine task and per shard (default :func:`auto_batch`). ``on_client(client)``
    is called once the Dask client is up (tests use it to kill a worker). ``compute_while_starting``: this
    process computes cases (in batches of a quarter of ``batch_size``) while the embedded LocalCluster
    starts, instead of waiting idle (module docstring).
    """
    t0 = time.perf_counter()
    todo, skipped = _tasks(spec, store)
    payload = {**spec.payload(), "code_version": code_version()}
    write = _Writer(store, progress)
    if serial or not todo:
        size = batch_size or auto_batch(len(todo), 1)
        _run_serial(payload, todo, size, write)
        store.consolidate()
        return RunSummary(len(todo) + skipped, skipped, write.done, write.failed, time.perf_counter() - t0,
                          "serial", write.task_seconds, size, task_cpu_s=write.task_cpu_s)

    # lazy: 0.5 s import, only for a cluster. distributed before the config.set: its defaults must be in
    # dask's config already, or leaving the set removes the whole "distributed" section it inserted (the
    # next cluster of the process failed with KeyError 'comm')
    import dask  # lazy: see above
    import distributed  # noqa: F401  # lazy: see above

    with dask.config.set(QUIET_DASK):
        return _run_cluster(spec, store, todo, skipped, payload, write, t0, scheduler, n_workers,
                            connect_timeout_s, on_client, batch_size, compute_while_starting)


class _LocalStart(threading.Thread):
    """The embedded LocalCluster and its Client, started in a thread while the client computes cases.

    Its workers: separate processes with one thread, :data:`WORKER_ENV`, bound to 127.0.0.1, each made a
    session leader (:func:`_own_session`)."""

    def __init__(self, n_workers: int):
        super().__init__(name="study-cluster-start", daemon=True)
        self.n_workers = n_workers
        self.cluster = self.client = self.error = None
        self.watch = _WorkerWatch()

    def run(self) -> None:
        try:
            from dask.distributed import Client, LocalCluster  # lazy: Dask only on clusters

            self.cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None, host="127.0.0.1", env=dict(WORKER_ENV),
                                        silence_logs=40)
            self.watch.attach(self.cluster.scheduler)
            self.client = Client(self.cluster)
            self.client.run(_own_session)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the calling thread by result()
            self.error = exc

    def result(self):
        """(cluster, client) once started; the start's exception if it failed (then closed)."""
        self.join()
        if self.error is not None:
            self.close()
            raise self.error
        return self.cluster, self.client

    def close(self) -> None:
        self.join()
        self.watch.closing = True
        self.watch.detach()
        if self.client is not None:
            _quiet_workers(self.client)
        for x in (self.client, self.cluster):
            if x is not None:
                x.close()


#: the scheduler's stimulus of a worker's removal, in words
_LOSS_REASON = {"handle-worker-cleanup": "its connection broke: the process died or the network failed",
                "worker-died": "its process died", "check-worker-ttl": "no heartbeat within the worker TTL"}


class _WorkerWatch(logging.Filter):
    """The embedded cluster's lost workers, reported once each in one line on stderr (the study goes on:
    Dask reruns the worker's batches elsewhere and the nanny starts a new worker).

    :meth:`attach` adds a scheduler plugin (its ``remove_worker`` hook: a worker removed before the study
    closes, ``closing``, was lost: killed, crashed, or its connection broke; the reason from the scheduler's
    stimulus, :data:`_LOSS_REASON`) and filters the scheduler's logger:
    after a loss, its ``ERROR Couldn't gather keys: {...: 'processing'}`` (the client asked for a batch the
    lost worker held; the client reschedules it, and a batch that cannot be computed still reaches the study
    as that batch's error) is the same event told again and dropped. The scheduler can log it before it
    removes the worker (the client's gather meets the broken connection first): such a record is held until
    a loss explains it, and logged at :meth:`detach` if none did (nothing is hidden)."""

    def __init__(self, stream=None):
        super().__init__()
        self.stream, self.closing, self.lost = stream, False, 0
        self._logger = None
        self._held: list[logging.LogRecord] = []  # gather errors no loss has explained yet

    def attach(self, scheduler) -> None:
        from distributed.diagnostics.plugin import SchedulerPlugin  # lazy: Dask only on clusters

        watch = self

        class _Plugin(SchedulerPlugin):
            name = "skewwind-worker-watch"

            def remove_worker(self, scheduler, worker, *, stimulus_id=None, **kwargs):
                watch.removed(worker, stimulus_id)

        scheduler.add_plugin(_Plugin())
        self._logger = logging.getLogger("distributed.scheduler")
        self._logger.addFilter(self)

    def detach(self) -> None:
        if self._logger is not None:
            self._logger.removeFilter(self)
            for rec in self._held:  # not explained by a lost worker: logged as they came
                self._logger.handle(rec)
            self._held.clear()
            self._logger = None

    def removed(self, worker: str, stimulus_id: str | None) -> None:
        if self.closing:
            return
        self.lost += 1
        self._held.clear()  # the gather errors logged before this removal told the same loss
        why = (stimulus_id or "").rstrip("0123456789.-")
        why = _LOSS_REASON.get(why, why or "reason unknown")
        print(f"study: worker {worker} lost ({why}); its batches are computed again on the other workers",
              file=self.stream or sys.stderr, flush=True)

    def filter(self, record: logging.LogRecord) -> bool:
        if not str(record.msg).startswith("Couldn't gather keys"):
            return True
        if not self.lost:
            self._held.append(record)  # perhaps a loss the scheduler has not registered yet
        return False


def _compute_while(alive: Callable[[], bool], payload: dict, todo: list, size: int, write: _Writer) -> int:
    """Batches of ``todo`` in this process while ``alive()``; returns the tasks done (all of the batches
    begun; one BLAS-limit context)."""
    k = 0
    with blas_one_thread():
        while k < len(todo) and alive():
            _serial_batch(payload, todo[k:k + size], write)
            k += size
    return min(k, len(todo))


def start_forkserver() -> None:
    """Start multiprocessing's forkserver (if not yet running in this process) with
    :data:`FORKSERVER_PRELOAD` imported and :data:`WORKER_ENV` (one BLAS thread) in its environment, which
    the workers forked from it inherit (numpy reads it at import). This process's environment is restored.

    The server ignores SIGINT from its first preload module on (``skewwind_ros._ignore_sigint``; ignoring it
    in this process around the start instead lost a Ctrl-C that came meanwhile), and so do the workers forked
    from it: a Ctrl-C at the terminal reaches the
    whole foreground process group, and it killed the server in its 1-2 s preload (the nanny logged
    ``ERROR Failed to start process`` with an ``EOFError`` traceback) or a worker just forked, before it
    leaves the group (:func:`_own_session`; a traceback of its interrupted start). The client alone handles
    Ctrl-C (it writes what is done and closes the cluster); the nannies stop their workers.

    Dask's nanny sets ``pre-spawn-environ`` variables in this process's environment before it starts a
    worker; a forked worker has the forkserver's environment instead, where the engine leaves none of them
    (:data:`QUIET_DASK` drops Dask's ``MALLOC_TRIM_THRESHOLD_``)."""
    if os.environ.get(_DASK_TRIM[0]) == _DASK_TRIM[1]:  # left by an earlier spawning cluster
        del os.environ[_DASK_TRIM[0]]
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(FORKSERVER_PRELOAD))
    saved = {k: os.environ.get(k) for k in WORKER_ENV}
    os.environ.update(WORKER_ENV)
    try:
        forkserver.ensure_running()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _run_cluster(spec, store, todo, skipped, payload, write, t0, scheduler, n_workers, connect_timeout_s,
                 on_client, batch_size, compute_while_starting) -> RunSummary:
    # lazy: Dask only on clusters (0.5 CPU s to import)
    import dask
    from dask.distributed import Client

    cluster = watch = None
    n_local = 0
    local_s = 0.0
    if scheduler is None:
        if os.environ.get(_DASK_TRIM[0]) == _DASK_TRIM[1]:  # left by an earlier cluster of this process
            del os.environ[_DASK_TRIM[0]]
        if dask.config.get("distributed.worker.multiprocessing-method") == "forkserver":
            start_forkserver()
        engine = f"LocalCluster({n_workers} workers)"
        size = batch_size or auto_batch(len(todo), n_workers)
        starting = _LocalStart(n_workers)
        starting.start()
        try:
            if compute_while_starting:
                n_local = _compute_while(starting.is_alive, payload, todo, max(1, size // 4), write)
                local_s = write.task_seconds
            cluster, client = starting.result()
            watch = starting.watch
        except BaseException:
            starting.close()
            raise
    else:
        engine = f"scheduler {scheduler}"
        try:
            client = Client(scheduler, timeout=f"{connect_timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachableError(f"cannot reach the Dask scheduler {scheduler} within "
                                         f"{connect_timeout_s:g} s ({type(exc).__name__})") from None
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        size = batch_size or auto_batch(len(todo), n_workers)
    t_start = time.perf_counter() - t0
    rss: dict = {}
    cpu: dict = {}
    try:
        if on_client is not None:
            on_client(client)
        _run_dask(client, payload, _batches(todo[n_local:], size), n_workers, write)
        try:
            stats = client.run(_process_stats)
            rss, cpu = ({w: v[i] for w, v in stats.items()} for i in (0, 1))
        except Exception:  # noqa: BLE001 - a measurement only; a worker may have left
            rss, cpu = {}, {}
    finally:
        if cluster is not None:
            watch.closing = True
            _quiet_workers(client, n_workers)
        client.close()
        if cluster is not None:
            cluster.close()
            watch.detach()
    store.consolidate()
    return RunSummary(len(todo) + skipped, skipped, write.done, write.failed, time.perf_counter() - t0,
                      engine, write.task_seconds, size, rss, t_start, write.task_cpu_s, cpu, n_local, local_s)


def default_workers() -> int:
    """Worker processes of the embedded cluster: the cores this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)
