"""Design and long-term studies: run (resumable, serial / local Dask / remote), status, report."""

from __future__ import annotations

from pathlib import Path

from skewwind_ros.cli._args import Parser, number, positive_int
from skewwind_ros.studies import Store, load_study, run_study, study_report
from skewwind_ros.studies.engine import Progress
from skewwind_ros.studies.plots import plot_study


def _parser() -> Parser:
    ap = Parser(prog="skewwind study", description=__doc__)
    ap.add_argument("action", choices=("run", "status", "report"))
    ap.add_argument("study", help="study YAML file (config/studies/*.yaml, docs/studies.md)")
    ap.add_argument("--store", help="store directory (default: <study file stem>.store in the current dir)")
    ap.add_argument("--serial", action="store_true", help="run every case in this process (no cluster)")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://host:8786)")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes of the embedded LocalCluster (default 2)")
    ap.add_argument("--batch-size", type=positive_int, default=None,
                    help="cases per engine task and per store shard (default: about four batches per worker, "
                         "at most 16)")
    ap.add_argument("--png", help="report: also write the figures (polar, map, return period) here")
    ap.add_argument("--connect-timeout-s", type=number(float, gt=0, le=600, unit="s"), default=10.0,
                    help="connect timeout for --scheduler [s]")
    return ap


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    spec = load_study(a.study)
    root = Path(a.store) if a.store else Path(Path(a.study).stem + ".store")  # in the current folder
    if a.action == "run":
        if a.serial and a.scheduler:
            raise ValueError("--serial and --scheduler exclude each other")
        store = Store.open(root, spec)
        n = len(spec.cases) + len(spec.flutter)
        print(f"study {spec.settings.name!r}: {len(spec.cases)} cases + {len(spec.flutter)} flutter tasks, "
              f"{len(store.done_keys())} already stored in {root}", flush=True)
        s = run_study(spec, store, serial=a.serial, scheduler=a.scheduler, n_workers=a.workers,
                      connect_timeout_s=a.connect_timeout_s, progress=Progress(n - len(store.done_keys())),
                      batch_size=a.batch_size)
        rss = list(s.worker_rss_mib.values())
        mem = f"; memory per worker {min(rss):.0f}-{max(rss):.0f} MiB" if rss else ""
        if s.client_done:
            mem += f"; {s.client_done} computed here while the cluster started"
        print(f"{s.engine}: {s.done} done, {s.failed} failed, {s.skipped} skipped (already stored) in "
              f"{s.seconds:.1f} s ({s.batch_size} cases per batch{mem})")
        return 0 if s.failed == 0 else 1
    store = Store.open(root, spec, create=False)
    if a.action == "status":
        done, failed = store.done_keys(), store.failed_keys()
        keys = {t.key for t in (*spec.cases, *spec.flutter)}
        print(f"study {spec.settings.name!r} ({spec.config_hash}): {len(done & keys)}/{len(keys)} tasks "
              f"stored, {len(failed - done)} failed, {len(keys - done - failed)} to do; store {root}")
        for f in store.failures()[:10]:
            print(f"  failed {f['key']}: {f['error']}")
        return 0
    print(study_report(spec, store))
    if a.png:
        for p in plot_study(spec, store, a.png):
            print(f"figure: {p}")
    return 0
