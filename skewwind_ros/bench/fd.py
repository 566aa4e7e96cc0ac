"""FD buffeting std of the default bridge: the old linear grids against the converged grid, accuracy and time.

Case (the one of ``skewwind bench structure``): the default 5 km bridge, 100 modes, 3D buffeting and
quasi-steady self-excited K_AE/C_AE from the theory core at U = 30 m/s normal to the chord, Kaimal-type
spectra with Davenport coherence on the girder's distinct separations (a
:class:`~skewwind_ros.structure.separation.SeparationSpectra`: eq. 139 as a sum over them). Printed in one
run:

* the converged value: the grid of structure/grid.py at 8x the default density (N ~ 2700);
* linear grids ``linspace(0.001, 0.5, n)`` (what the FD benchmark and the studies used) at several n: sigma_y,
  its error, CPU time;
* the default grid (``buffeting_response_fd(..., freqs_hz=None)``): sigma_y, the actual error of every nodal
  std against the converged value, the grid's own estimate, call time (wall and CPU, medians);
* the whole process (a fresh interpreter: imports, modal analysis, wind matrices, grid, FD, report), wall time
  and peak RSS by ``/usr/bin/time -v``.
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from skewwind_ros.bench._process import timed, whole_process
from skewwind_ros.bench.structure import _saa_factory, _wind_matrices, aim_verdict
from skewwind_ros.structure import buffeting_response_fd, load_bridge, modal_aero_matrices, modal_model
from skewwind_ros.structure.grid import POINTS_PER_PEAK, response_grid

#: issue 16's aims for the converged FD std of the default bridge [s]: the call and the whole process (CPU,
#: one BLAS thread: on the shared machine the wall time measures the queue)
CALL_AIM_S = 1.0
PROCESS_AIM_S = 3.0


def _case():
    modal = modal_model(load_bridge(), 100)
    A_b, _, K_el, C_el = _wind_matrices(modal)
    Kae, Cae = modal_aero_matrices(modal, K_el, C_el)
    return modal, A_b, _saa_factory(modal.bridge), Kae, Cae


def process_run() -> int:
    """What the whole-process row measures: one converged FD std of the default bridge, with its report."""
    modal, A_b, S, Kae, Cae = _case()
    res = buffeting_response_fd(modal, A_b, S, K_ae=Kae, C_ae=Cae, keep_spectra=False)
    print(f"sigma_y max {res.std_nodes[:, 1].max():.4f} m")
    print(res.convergence.report())
    return 0


def _whole_process() -> tuple[float, float, float] | None:
    """(wall [s], CPU user+sys [s], peak RSS [MiB]) of ``process_run`` in a fresh interpreter, or None."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS=os.environ.get("OPENBLAS_NUM_THREADS", "1"))
    return whole_process(["skewwind_ros.bench.fd", "--process"], env)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench fd", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer linear grids, no whole-process run")
    ap.add_argument("--process", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.process:
        return process_run()
    print("BLAS threads: OPENBLAS_NUM_THREADS=" + os.environ.get("OPENBLAS_NUM_THREADS", "<unset>")
          + f", cores {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} (other engineers' jobs)")
    modal, A_b, S, Kae, Cae = _case()
    print(f"FD: bridge {modal.bridge.id}, {modal.n_modes} modes (first {modal.freqs_hz[0]:.4f} Hz, zeta "
          f"{modal.zeta[0]:.3f} structural), 3D buffeting + self-excited K_AE/C_AE at U = 30 m/s")

    def fd(freqs):
        return buffeting_response_fd(modal, A_b, S, freqs, K_ae=Kae, C_ae=Cae, keep_spectra=False)

    g_ref = response_grid(modal, Kae, Cae, points_per_peak=8 * POINTS_PER_PEAK)
    ref, _, c_ref = timed(lambda: fd(g_ref), 1)
    sd_ref, sa_ref = ref.std_nodes, ref.std_nodes_acc
    sig = ref.convergence.significant
    y_ref = sd_ref[:, 1].max()
    print(f"  converged: {len(g_ref)} points (8x the default density): sigma_y max {y_ref:.4f} m, its own "
          f"error estimate {100 * ref.convergence.max_err():.1e} % (CPU {c_ref:.1f} s)")

    def errs(r):
        with np.errstate(divide="ignore", invalid="ignore"):
            ed = np.abs(r.std_nodes / np.where(sig, sd_ref, 1) - 1)[sig].max()
            ea = np.abs(r.std_nodes_acc / np.where(sig, sa_ref, 1) - 1)[sig].max()
        return abs(r.std_nodes[:, 1].max() / y_ref - 1), ed, ea

    g = response_grid(modal, Kae, Cae)
    res, t_def, c_def = timed(lambda: fd(None), 3 if args.quick else 5)
    ey, ed, ea = errs(res)
    cv = res.convergence
    print(f"  default grid ({len(g)} points, {POINTS_PER_PEAK:g} per peak): sigma_y max "
          f"{res.std_nodes[:, 1].max():.4f} m, error {100 * ey:.2f} %; every nodal std: displacement "
          f"{100 * ed:.2f} %, acceleration {100 * ea:.2f} % (estimated by the grid itself: "
          f"{100 * cv.max_err():.2f} %, {100 * cv.max_err('acceleration'):.2f} %)")
    print(f"    call (grid + FD): wall {t_def:.3f} s, CPU {c_def:.3f} s (medians); "
          f"{aim_verdict(c_def, CALL_AIM_S)}")
    print("  linear grids linspace(0.001, 0.5, n), trapezoidal rule (the old FD benchmark and studies):")
    print(f"    {'n':>5} {'sigma_y [m]':>11} {'err sigma_y':>11} {'err all std':>11} {'err all acc':>11} "
          f"{'CPU [s]':>8}  vs default grid: error x, CPU x")
    for n in ((32, 128, 512) if args.quick else (32, 128, 512, 2048)):
        r, _, c = timed(lambda n=n: fd(np.linspace(0.001, 0.5, n)), 1)
        ly, ld, la = errs(r)
        print(f"    {n:5d} {r.std_nodes[:, 1].max():11.4f} {100 * ly:10.2f}% {100 * ld:10.1f}% "
              f"{100 * la:10.1f}% {c:8.3f}  x{ly / max(ey, 1e-12):.0f}, x{c / c_def:.2f}")
    print(cv.report())
    if not args.quick:
        wp = _whole_process()
        if wp is None:
            print("  whole process: /usr/bin/time not available")
        else:
            print("  whole process (fresh interpreter: imports, modal analysis, wind matrices, grid, FD, "
                  f"report): wall {wp[0]:.2f} s, CPU {wp[1]:.2f} s, peak RSS {wp[2]:.0f} MiB "
                  f"(/usr/bin/time -v); {aim_verdict(wp[1], PROCESS_AIM_S)}")
    print("note: shared 2-core machine; wall times depend on the share of a core the process got, CPU times "
          "less so.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
