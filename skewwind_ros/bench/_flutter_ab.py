"""Interleaved A/B of the p-k flutter solve: an exported older tree (A) against this one (B), one process.

Both copies of the package are imported side by side (the older one under its own module objects), each
builds its own cases, and the calls alternate A, B, A, B ... so that a drift of the shared machine's speed
hits both alike. CPU time per call (``time.process_time``, one BLAS thread), medians and quartiles, the load
average before and after, and the relative differences of U_cr and f_cr between A and B. Cases: the IABSE
TG3.1 step-2a suspension bridge (12 modes, BB3 table; ``../shared/data/iabse-2a``, left out without it) and
the 12-mode suspension bridge of ``bench flutter`` row [1] (Theodorsen derivatives).

Usage (issue 16's before/after of the p-k solve)::

    git -C /work/main archive d3e6c2e skewwind_ros | tar -x -C /tmp/old
    .venv/bin/python -m skewwind_ros.bench._flutter_ab /tmp/old 30
"""

from __future__ import annotations

import os
from pathlib import Path
import sys
import time

import numpy as np
from threadpoolctl import threadpool_limits


def _load(root: Path) -> dict:
    """The cases' solve calls of the package found under ``root`` (its own module objects)."""
    for k in [k for k in sys.modules if k == "skewwind_ros" or k.startswith("skewwind_ros.")]:
        del sys.modules[k]
    sys.path.insert(0, str(root))
    try:
        import skewwind_ros  # lazy: each tree's own copy, imported after sys.path points at it
        from skewwind_ros.bench import iabse  # lazy: as above
        from skewwind_ros.bench.flutter import suspension_bridge_12  # lazy: as above
        from skewwind_ros.flutter import FlatPlateDerivatives  # lazy: as above
        from skewwind_ros.flutter.bridge import DerivativeSE, critical_speed_bridge  # lazy: as above
    finally:
        sys.path.remove(str(root))
    if not Path(skewwind_ros.__file__).resolve().is_relative_to(root.resolve()):
        raise RuntimeError(f"{root}: imported skewwind_ros from {skewwind_ros.__file__} instead")
    calls = {}
    if CASE.is_file():
        c = iabse.build(CASE)
        md, se = c.modal_data(), c.self_excited()
        calls["IABSE 2a"] = lambda: critical_speed_bridge(md, se, U_max=150.0)
    md12, B, T, _ = suspension_bridge_12()
    se12 = DerivativeSE(FlatPlateDerivatives(), B, np.ones(B.size), T, 1.25)
    calls["12-mode bridge [1]"] = lambda: critical_speed_bridge(md12, se12, U_max=150.0)
    for f in calls.values():
        f()  # the 18-derivative modal basis, once (cached afterwards)
    return calls


CASE = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "iabse-2a" / "case.json"


def main(argv: list[str] | None = None) -> int:
    """``python -m skewwind_ros.bench._flutter_ab OLD_TREE [N]``: N (default 30) alternated calls per case."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print(__doc__)
        return 2
    old = Path(argv[0])
    n = int(argv[1]) if len(argv) > 1 else 30
    here = Path(__file__).resolve().parents[2]
    sides = {"A (old tree)": _load(old), "B (this tree)": _load(here)}
    with threadpool_limits(1):
        for case in sides["B (this tree)"]:
            ts = {k: [] for k in sides}
            res = {}
            la0 = os.getloadavg()[0]
            for _ in range(n):
                for k, calls in sides.items():
                    t = time.process_time()
                    res[k] = calls[case]()
                    ts[k].append(time.process_time() - t)
            la1 = os.getloadavg()[0]
            print(f"{case}: {n} calls each, alternated, load average {la0:.2f} -> {la1:.2f}")
            for k, v in ts.items():
                v = 1e3 * np.array(v)
                print(f"  {k:14s}: median {np.median(v):6.2f} ms CPU (quartiles {np.percentile(v, 25):.2f}-"
                      f"{np.percentile(v, 75):.2f}); U_cr {res[k].U_cr!r} m/s, f_cr {res[k].f_cr!r} Hz")
            (a, ra), (b, rb) = ((ts[k], res[k]) for k in sides)
            print(f"  ratio A/B {np.median(a) / np.median(b):.2f}; |U_cr A/B - 1| "
                  f"{abs(ra.U_cr / rb.U_cr - 1):.1e}; |f_cr A/B - 1| {abs(ra.f_cr / rb.f_cr - 1):.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
