"""The measured flutter margin on data the twin generated (bench/_flutter_twin.py, reduced to one seed).

The full check (``skewwind bench flutter --measured-twin``: 20 seeds, BENCHMARKS.md ``## flutter``) runs
the in-process twin at 8 mean speeds, writes MCAP bags, reads them back into the modal tracker and scores
``measured_margin`` against the solver's U_cr. Here: the truth itself (the flutter solver's U_cr of the
twin's model equals the speed where the twin's own integrator loses its damping: two codes, one model),
and one seed of the pipeline, whose windows must carry the mean speed they were generated at and the
torsional damping of the twin's eigenvalues at that speed.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from skewwind_ros.bench import _flutter_twin as ft
from skewwind_ros.flutter.measured import WindowEstimate, measured_margin
from skewwind_ros.flutter.measured_methods import margin_method


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> tuple[Path, Path]:
    return ft.write_model(tmp_path_factory.mktemp("margin_twin"))


def test_the_solver_u_cr_is_where_the_twin_loses_its_damping(model):
    """flutter_margin_now (flutter package, 3D quasi-steady) and the eigenvalues of the twin's integrator
    matrices (structure stage: K + K_AE, C + C_AE) give one flutter speed: MEASURED 39.275 m/s both,
    f 0.260 Hz. The torsional damping falls from 0.50 % (still air), the heave damping rises (quasi-steady
    lift)."""
    _bridge, tmpl = model
    U_cr, f_cr = ft.solver_u_cr(tmpl)
    U_zero = ft.twin_u_zero(tmpl, 2 * U_cr)
    assert U_cr == pytest.approx(39.275, abs=0.05)
    assert U_zero == pytest.approx(U_cr, rel=1e-3)
    zeta_min, f, z = ft.twin_min_damping(tmpl, U_cr)
    assert abs(zeta_min) < 1e-4 and f[1] == pytest.approx(f_cr, rel=2e-3)
    z_lo = ft.twin_min_damping(tmpl, 0.13 * U_cr)[2]
    z_hi = ft.twin_min_damping(tmpl, 0.60 * U_cr)[2]
    assert z_hi[1] < z_lo[1] < 0.0051 and z_hi[0] > z_lo[0] > 0.005


def test_one_seed_through_twin_bag_and_tracker(model):
    """Seed 0 at 4 of the bench's speeds (13 .. 60 % of U_cr), three 2-hour windows each: every window is
    tagged with its generated mean speed (within 3 %, turbulence I_u 14 %) and direction, the tracker finds
    both modes, and the identified torsional frequency and damping follow the twin's own eigenvalues (the
    damping within 3 of its jackknife standard uncertainties in >= 80 % of the windows)."""
    bridge, tmpl = model
    U_cr, _f = ft.solver_u_cr(tmpl)
    speeds = np.array([0.13, 0.29, 0.44, 0.60]) * U_cr
    ws, hits, n = [], 0, 0
    for U in speeds:
        task = (str(bridge.parent), str(bridge), 0, float(U), 270.0, 3, 7200.0, False)
        docs, _cpu = ft.record_windows(task)
        assert len(docs) == 3
        _zm, f_t, z_t = ft.twin_min_damping(tmpl, U)
        for d in docs:
            w = WindowEstimate.from_dict(d)
            ws.append(w)
            assert w.U_mps == pytest.approx(U, rel=0.03)
            assert math.degrees(w.direction_from) == pytest.approx(270.0, abs=3.0)
            tors = min(w.modes, key=lambda m: abs(m.f_hz - f_t[1]))
            assert tors.f_hz == pytest.approx(f_t[1], rel=0.01)
            n += 1
            hits += abs(tors.zeta - z_t[1]) <= 3 * tors.zeta_std
    assert hits >= 0.8 * n
    r = measured_margin(ws, f_hz=(0.1, 0.278))
    assert r.indicator == "zw" and r.n_windows >= 10
    assert not r.usable or r.U_lo >= r.U_data_max


def test_the_pre_registered_trend_through_the_exact_eigenvalues(model):
    """The extrapolant's own bias, without identification scatter: through the ZW margin of the twin's exact
    eigenvalues at the bench's 8 speeds (13-60 % of U_cr) a quadratic in U reaches zero at 37.85 m/s (-3.6 %),
    a line at 40.49 m/s (+3.1 %), the pre-registered line above a third of the highest speed at 39.84 m/s
    (+1.4 %; MEASURED). The verdict's regression is that one, as BENCHMARKS.md ``## flutter`` registers it."""
    _bridge, tmpl = model
    U_cr, _f = ft.solver_u_cr(tmpl)
    speeds = np.linspace(0.13, 0.60, 8) * U_cr
    assert ft.exact_zw_zero(tmpl, speeds, 2) == pytest.approx(37.85, abs=0.02)
    assert ft.exact_zw_zero(tmpl, speeds, 1) == pytest.approx(40.49, abs=0.02)
    assert ft.exact_zw_zero(tmpl, speeds, 1, 1 / 3) == pytest.approx(39.84, abs=0.02)
    label, kw = ft.METHODS[0]
    assert label.startswith("pre-registered") and kw == {"method": "zw_line_u"}
    assert margin_method("zw_line_u").keywords() == {"indicator": "zw", "degree": 1, "variable": "U",
                                                     "weights": "pooled", "U_min_rel": 1 / 3}


def test_the_bench_prints_its_verdict(model, capsys):
    """The scoring prints seeds, usable seeds, coverage, median half-width and met / NOT met. Windows built
    from the twin's exact eigenvalues (three per speed, the identification's typical uncertainties, no
    scatter): the pre-registered line holds U_cr; with fewer than 20 seeds the verdict is NOT met."""
    _bridge, tmpl = model
    U_cr, _f = ft.solver_u_cr(tmpl)
    docs = []
    for U in np.repeat(np.linspace(0.13, 0.60, 8) * U_cr, 3):
        _zm, f, z = ft.twin_min_damping(tmpl, U)
        docs.append({"window": len(docs), "t_end_s": 7200.0 * (len(docs) + 1),
                     "wind": {"U_mps": float(U), "direction_from_deg": 270.0},
                     "modes": [{"f_hz": float(f[j]), "zeta": float(z[j]), "f_std_hz": 3e-4,
                                "zeta_std": (0.004, 0.0007)[j]} for j in range(2)]})
    label, kw = ft.METHODS[0]
    out = ft.score({s: docs for s in range(20)}, U_cr, U_cr, (0.1, 0.278), 24, progress=False, **kw)
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert out["met"] and out["coverage"] == 1.0 and out["usable"] == 20
    assert "20 seeds, 20 usable" in line and "coverage of the solver's U_cr" in line
    assert "median half-width" in line and ": met (>= 20 seeds, coverage >= 0.90" in line
    few = ft.score({s: docs for s in range(3)}, U_cr, U_cr, (0.1, 0.278), 24, progress=False, **kw)
    assert not few["met"] and "NOT met" in capsys.readouterr().out
