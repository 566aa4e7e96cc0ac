"""Per-case cost of a serial study's FD cases: dense n_el x n_el blocks, the separation path with its basis
rebuilt by every case, and the separation path with the worker's cached unit basis.

The same study (the default bridge, ``--n-modes`` modes, 3D, converged grid, 12 directions x 4 speeds) run
serially by :func:`~skewwind_ros.studies.run_study` into fresh stores, store writes included, three ways,
**interleaved** in one process, one BLAS thread, medians of ``--repeats`` rounds:

* ``dense``: the co-spectra as dense blocks (``studies.model._spectra``'s fallback, what every case used
  before the separation path);
* ``separation``: a :class:`~skewwind_ros.structure.separation.SeparationSpectra` (eq. 139 as a sum over
  the girder's distinct separations), the modal basis ``M`` rebuilt by every ``buffeting_response_fd`` call
  (what every case did before the cached basis);
* ``cached``: the same with ``studies.model.unit_separation_basis``: ``M`` built once per direction at
  U = 1 m/s and scaled by U^2 (eqs. 51, 139); the cache is cleared before each run, so its 12 builds (one
  per 4 cases here, one per 14 in the 1008-case bench) are in the time.

Then the largest relative difference of every stored array: separation vs dense, cached vs separation.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import shutil
import sys
import tempfile
import time

import numpy as np

from skewwind_ros.studies import Store, model, run_study, study_from_mapping

MODES = ("dense", "separation", "cached")


def _run(spec, root: Path, mode: str) -> tuple[Store, float, float]:
    """(store, wall [s], CPU [s]) per case of one serial run in one of :data:`MODES`."""
    real_classes, real_basis = model._classes, model.unit_separation_basis
    if mode == "dense":
        model._classes = lambda *a: None  # the girder "does not qualify": the dense blocks
    elif mode == "separation":
        model.unit_separation_basis = lambda *a: None  # no cached basis: every call builds its own
    else:
        model.unit_separation_basis.cache_clear()  # the builds of this run in its time
    try:
        st = Store.open(root, spec)
        t0, c0 = time.perf_counter(), time.process_time()
        s = run_study(spec, st, serial=True)
        w, c = time.perf_counter() - t0, time.process_time() - c0
    finally:
        model._classes, model.unit_separation_basis = real_classes, real_basis
    if s.done != len(spec.cases) or s.failed:
        raise RuntimeError(f"study run: {s.done} done, {s.failed} failed of {len(spec.cases)}")
    return st, w / len(spec.cases), c / len(spec.cases)


def _max_rel(a: Store, b: Store) -> dict[str, tuple[float, float]]:
    """The largest (relative, absolute) difference of every stored array over the cases (relative over the
    nonzero entries of ``a``)."""
    out: dict[str, tuple[float, float]] = {}
    for key in sorted(a.done_keys()):
        xa, xb = a.read(key)[1], b.read(key)[1]
        for name, x in xa.items():
            x, y = np.asarray(x, float), np.asarray(xb[name], float)
            nz = np.abs(x) > 0
            r = float((np.abs(y - x)[nz] / np.abs(x[nz])).max()) if nz.any() else 0.0
            d = float(np.abs(y - x).max())
            r0, d0 = out.get(name, (0.0, 0.0))
            out[name] = (max(r0, r), max(d0, d))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skewwind_ros.bench.study_spectra",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--n-modes", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5, help="rounds of the three modes, interleaved")
    a = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    spec = study_from_mapping({"study": {"name": "bench", "seed": 1, "n_modes": a.n_modes, "flutter": False},
                               "grid": {"U_mps": [20.0, 26.7, 33.3, 40.0],
                                        "direction_deg": [30.0 * i for i in range(12)], "approach": ["3d"]}})
    root = Path(tempfile.mkdtemp(prefix="bench-study-spectra-"))
    for m in MODES:  # modal model, unit bases and the separation tables cached, imports done
        _run(spec, root / f"warm-{m}", m)
    print(f"serial study: {len(spec.cases)} FD cases, default bridge {a.n_modes} modes, 3D, converged grid; "
          f"cores {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} (other jobs share the machine)")
    t: dict[str, list[tuple[float, float]]] = {m: [] for m in MODES}
    stores = {}
    for r in range(a.repeats):
        for m in MODES:
            stores[m], w, c = _run(spec, root / f"{m}{r}", m)
            t[m].append((w, c))
        print(f"  round {r + 1}: " + ", ".join(f"{m} {1e3 * t[m][-1][0]:.1f} ms/case wall "
                                                f"({1e3 * t[m][-1][1]:.1f} CPU)" for m in MODES)
              + f", load {os.getloadavg()[0]:.1f}", flush=True)
    med = {m: np.median(np.asarray(v), axis=0) for m, v in t.items()}
    for m, (w, c) in med.items():
        print(f"  median {m}: wall {1e3 * w:.1f} ms/case, CPU {1e3 * c:.1f} ms/case")
    for x, y in (("dense", "separation"), ("separation", "cached")):
        print(f"  {x} / {y}: wall {med[x][0] / med[y][0]:.2f}x, CPU {med[x][1] / med[y][1]:.2f}x")
    for x, y in (("dense", "separation"), ("separation", "cached")):
        rel = _max_rel(stores[x], stores[y])
        same = sum(v == (0.0, 0.0) for v in rel.values())
        print(f"  max relative difference, {y} vs {x}, per stored array ({same} of {len(rel)} bit for bit; "
              "the grid's error estimates, a difference of near-equal integrals, absolute): "
              + ", ".join(f"{k} {v[1] if 'err' in k else v[0]:.1e}" for k, v in sorted(rel.items())))
    shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
