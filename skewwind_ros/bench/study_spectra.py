"""Per-case cost of a serial study's FD cases: dense n_el x n_el spectral blocks against the separation path.

The same study (the default bridge, ``--n-modes`` modes, 3D, converged grid, 12 directions x 4 speeds) run
serially by :func:`~skewwind_ros.studies.run_study` into fresh stores, store writes included, with the
co-spectra as dense blocks (``studies.model._spectra``'s fallback, what every case used before) and as a
:class:`~skewwind_ros.structure.separation.SeparationSpectra` (eq. 139 as a sum over the girder's distinct
separations), **interleaved** dense / separation in one process, one BLAS thread; medians of ``--repeats``
pairs; then the largest relative difference of every stored array between the two.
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


def _run(spec, root: Path, dense: bool) -> tuple[Store, float, float]:
    """(store, wall [s], CPU [s]) per case of one serial run, dense blocks or the separation path."""
    real = model._classes
    if dense:
        model._classes = lambda *a: None  # the girder "does not qualify": the dense blocks
    try:
        st = Store.open(root, spec)
        t0, c0 = time.perf_counter(), time.process_time()
        s = run_study(spec, st, serial=True)
        w, c = time.perf_counter() - t0, time.process_time() - c0
    finally:
        model._classes = real
    if s.done != len(spec.cases) or s.failed:
        raise RuntimeError(f"study run: {s.done} done, {s.failed} failed of {len(spec.cases)}")
    return st, w / len(spec.cases), c / len(spec.cases)


def _max_rel(a: Store, b: Store) -> dict[str, float]:
    """The largest relative difference of every stored array over the cases (nonzero entries of ``a``)."""
    out: dict[str, float] = {}
    for key in sorted(a.done_keys()):
        xa, xb = a.read(key)[1], b.read(key)[1]
        for name, x in xa.items():
            x, y = np.asarray(x, float), np.asarray(xb[name], float)
            nz = np.abs(x) > 0
            r = float((np.abs(y - x)[nz] / np.abs(x[nz])).max()) if nz.any() else 0.0
            out[name] = max(out.get(name, 0.0), r)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skewwind_ros.bench.study_spectra",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--n-modes", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5, help="dense/separation pairs, interleaved")
    a = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    spec = study_from_mapping({"study": {"name": "bench", "seed": 1, "n_modes": a.n_modes, "flutter": False},
                               "grid": {"U_mps": [20.0, 26.7, 33.3, 40.0],
                                        "direction_deg": [30.0 * i for i in range(12)], "approach": ["3d"]}})
    root = Path(tempfile.mkdtemp(prefix="bench-study-spectra-"))
    _run(spec, root / "warm-d", True)  # modal model and unit bases cached, imports done
    _run(spec, root / "warm-s", False)
    print(f"serial study: {len(spec.cases)} FD cases, default bridge {a.n_modes} modes, 3D, converged grid; "
          f"cores {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} (other jobs share the machine)")
    t: dict[str, list[tuple[float, float]]] = {"dense": [], "separation": []}
    stores = {}
    for r in range(a.repeats):
        for m in t:
            stores[m], w, c = _run(spec, root / f"{m}{r}", m == "dense")
            t[m].append((w, c))
        (wd, cd), (ws, cs) = t["dense"][-1], t["separation"][-1]
        print(f"  pair {r + 1}: dense {1e3 * wd:.1f} ms/case wall ({1e3 * cd:.1f} CPU), separation "
              f"{1e3 * ws:.1f} ms/case wall ({1e3 * cs:.1f} CPU), load {os.getloadavg()[0]:.1f}")
    med = {m: np.median(np.asarray(v), axis=0) for m, v in t.items()}
    for m, (w, c) in med.items():
        print(f"  median {m}: wall {1e3 * w:.1f} ms/case, CPU {1e3 * c:.1f} ms/case")
    print(f"  dense / separation: wall {med['dense'][0] / med['separation'][0]:.2f}x, CPU "
          f"{med['dense'][1] / med['separation'][1]:.2f}x")
    rel = _max_rel(stores["dense"], stores["separation"])
    shutil.rmtree(root, ignore_errors=True)
    print("  max relative difference, separation vs dense, per stored array: "
          + ", ".join(f"{k} {v:.1e}" for k, v in sorted(rel.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
