"""The measured flutter margin (flutter/measured.py) against the flutter solver's U_cr.

Truth: the section_2dof deck (config/bridges/section_2dof.yaml: Great Belt East orders of magnitude) with
Theodorsen flat-plate aerodynamics, whose p-k U_cr is 76.69 m/s (test_flutter_cli.py checks that the file
through the bridge route equals the section solver). At each mean speed the in-wind system is the linear
state-space whose poles and eigenvectors are the p-k roots at that speed (continuation in U from the still-air
modes); its response to white buffeting at two deck-edge channels is simulated exactly (each complex mode a
first-order recursion with pole exp(s dt), scipy's lfilter: vectorised in time), with 5 % measurement noise,
and identified with the project's SSI (identification.oma.identify_modes). Data only up to 60 % of U_cr.
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import lfilter

from skewwind_ros.flutter.measured import (
    MarginHistory,
    ModeEstimate,
    WindowEstimate,
    extrapolate,
    indicator_series,
    measured_margin,
    zw_margin,
)
from skewwind_ros.flutter.section import (
    SectionModel,
    TheodorsenAero,
    critical_speed_section,
    typical_section_matrices,
)
import skewwind_ros.identification.oma as oma_mod
from skewwind_ros.identification.oma import identify_modes
import skewwind_ros.identification.ssi as ssi_mod
from skewwind_ros.structure import load_bridge
from skewwind_ros.twin.cache import cache_dir, shared_pickle

#: the deck of config/bridges/section_2dof.yaml
BR = load_bridge("section_2dof")
SEC = dict(m=22740.0, I=2.47e6, f_h=0.100, f_alpha=0.278, B=31.0, rho=1.25, zeta=0.005)
SPEEDS = np.linspace(10.0, 46.0, 8)   # 13 % .. 60 % of U_cr
REPEATS = 3                            # two-hour windows per speed
FS, T_WIN = 0.8, 7200.0                # sample rate [Hz] and window [s]
SEEDS = range(20)
F_REF = (SEC["f_h"], SEC["f_alpha"])   # still-air frequencies: the pair, matched within 15 %


def _model() -> SectionModel:
    M, C, K = typical_section_matrices(SEC["m"], SEC["I"], SEC["f_h"], SEC["f_alpha"], SEC["B"], SEC["zeta"])
    aero = TheodorsenAero(b=SEC["B"] / 2, rho=SEC["rho"], a=0.0, n_dof=2)
    return SectionModel(M, C, K, aero, ("h", "alpha"), SEC["B"])


def u_cr_truth() -> float:
    return critical_speed_section(SEC["m"], SEC["I"], SEC["f_h"], SEC["f_alpha"], SEC["B"], SEC["rho"],
                                  zeta=SEC["zeta"]).U_cr


def pk_poles(speeds) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """p-k roots s (2,) and displacement eigenvectors (2, 2) of both modes at each speed (continuation in U
    by 0.5 m/s from the still-air modes, each mode iterated to omega = Im s)."""
    model = _model()
    w0, V0 = model.structural_modes()
    s_prev = w0 * (-SEC["zeta"] + 1j * math.sqrt(1 - SEC["zeta"] ** 2))
    x_prev = V0.astype(complex)
    want = np.asarray(speeds, float)
    out = {}
    for U in np.unique(np.concatenate([np.arange(0.5, want.max(), 0.5), want])):
        s_new, x_new = [], []
        for j in range(2):  # a loop over the two modes, each a fixed-point iteration
            s = s_prev[j]
            for _ in range(60):
                ss, X = model.eig(U, abs(s.imag))
                k = int(np.argmin(np.abs(ss - s)))
                done = abs(ss[k] - s) <= 1e-12 * abs(s)
                s = ss[k]
                if done:
                    break
            s_new.append(s)
            x_new.append(X[:, k])
        s_prev, x_prev = np.array(s_new), np.array(x_new).T
        if np.isclose(want, U).any():
            out[float(U)] = (s_prev.copy(), x_prev.copy())
    return out


def simulate(s: np.ndarray, X: np.ndarray, fs: float, T: float, rng) -> np.ndarray:
    """(n, 2) response at the deck edges (z = h +- b alpha) of the state-space with poles s and eigenvectors
    X, each mode driven by white noise scaled to unit response variance, plus 5 % measurement noise."""
    n = int(round(T * fs))
    b = SEC["B"] / 2
    Cout = np.array([[1.0, b], [1.0, -b]])
    lam = np.exp(s / fs)
    y = np.zeros((n, 2))
    for j in range(2):  # a loop over the two complex modes, each one lfilter over time
        e = rng.standard_normal(n + 3000) + 1j * rng.standard_normal(n + 3000)
        q = lfilter([math.sqrt(1 - abs(lam[j]) ** 2)], [1.0, -lam[j]], e)[3000:]
        y += 2 * np.real(np.outer(q, Cout @ X[:, j]))
    return y + 0.05 * y.std(axis=0) * rng.standard_normal(y.shape)


def _windows(seed: int, poles) -> list[dict]:
    """One seed's OMA windows as the modal tracker's documents (WindowResult.to_dict's keys)."""
    rng = np.random.default_rng(seed)
    docs = []
    for k, U in enumerate(np.repeat(SPEEDS, REPEATS)):
        s, X = poles[float(U)]
        r = identify_modes(simulate(s, X, FS, T_WIN, rng), FS, names=["E/z", "W/z"], max_order=12,
                           f_range=(0.04, 0.36), zeta_max=0.4, segments=5)
        docs.append({"window": k, "t_start_s": k * T_WIN, "t_end_s": (k + 1) * T_WIN,
                     "wind": {"U_mps": float(U), "direction_from_deg": 270.0, "samples": 100},
                     "modes": [m.to_dict(r.channels) for m in r.modes]})
    return docs


def _one_blas_thread():
    try:
        from threadpoolctl import threadpool_limits  # lazy: optional dependency
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(1)


def oma_windows() -> list[list[dict]]:
    """Every seed's windows, cached on disk (keyed by the generator's code and settings and the identification
    code)."""
    h = hashlib.sha256("".join(inspect.getsource(f) for f in (_model, pk_poles, simulate, _windows)).encode())
    for mod in (oma_mod, ssi_mod):
        h.update(Path(mod.__file__).read_bytes())
    h.update(f"{SEC}|{list(SPEEDS)}|{REPEATS}|{FS}|{T_WIN}|{list(SEEDS)}".encode())

    def compute():
        poles = pk_poles(SPEEDS)
        with _one_blas_thread():  # many tiny BLAS calls: threads only contend on a loaded machine
            return [_windows(seed, poles) for seed in SEEDS]

    return shared_pickle(cache_dir() / f"measured-margin-{h.hexdigest()[:20]}.pkl", compute)


@pytest.fixture(scope="module")
def seeds_windows():
    return [[WindowEstimate.from_dict(d) for d in docs] for docs in oma_windows()]


@pytest.mark.timeout(600)
def test_measured_margin_against_the_solver_u_cr(seeds_windows):
    """The issue's criterion: >= 20 seeds, data only up to 60 % of U_cr, the 95 % interval holds U_cr in
    >= 90 % of them (a refusal counts as a miss) with a median half-width <= 20 % of U_cr. MEASURED
    (docs/flutter.md "Measured margin"): coverage 0.95 (all 19 estimates hold U_cr; 1 seed refused: unbounded
    above, "only known to exceed 76.4 m/s", true), median half-width 14.1 %, median estimate 76.1 m/s
    (-0.8 %), median 23 windows of the 24 (a window whose heave mode the OMA misses is left out)."""
    U_cr = u_cr_truth()
    assert SPEEDS.max() <= 0.6 * U_cr + 1e-9 and len(seeds_windows) >= 20
    res = [measured_margin(ws, f_hz=F_REF) for ws in seeds_windows]
    assert all(r.indicator == "zw" and r.degree == 2 and r.variable == "U" for r in res)
    usable = [r for r in res if r.usable]
    cover = np.mean([r.usable and r.U_lo <= U_cr <= r.U_hi for r in res])
    hw = np.median([r.half_width if r.usable else np.inf for r in res]) / U_cr
    print(f"\nmeasured margin: U_cr {U_cr:.2f} m/s, {len(usable)}/{len(res)} usable, coverage {cover:.2f}, "
          f"median half-width {100 * hw:.1f} %, median estimate "
          f"{np.median([r.U_cr for r in usable]):.1f} m/s, median windows "
          f"{np.median([r.n_windows for r in res]):.0f}")
    assert cover >= 0.9
    assert hw <= 0.2
    # every estimate is an extrapolation from the data, never inside them
    assert all(r.U_lo >= r.U_data_max - 1e-9 and r.U_lo < r.U_cr < r.U_hi for r in usable)


def test_damping_of_the_critical_mode_refuses_for_hard_flutter(seeds_windows):
    """The torsional mode's damping rises up to 60 % of U_cr (hard, coupled flutter): damping extrapolation
    says so instead of inventing a U_cr."""
    r = measured_margin(seeds_windows[0], f_hz=(SEC["f_alpha"],))
    assert r.indicator == "damping" and not r.usable
    assert "does not fall with the speed" in r.reason and "ZW margin" in r.reason
    assert math.isnan(r.U_cr)


def test_zw_margin_falls_with_the_pk_roots_and_is_zero_at_neutral_stability():
    """F > 0 and falling for the stable p-k roots up to 80 % of U_cr; F = 0 exactly when one mode of the
    pair is neutrally stable (the flutter point, whatever the other mode's damping); F equals the Routh
    discriminant of the pair's quartic over a3^2."""
    P = pk_poles([20.0, 46.0, 61.0])
    F = []
    for _U, (s, _X) in sorted(P.items()):
        f, z = np.abs(s) / (2 * np.pi), -s.real / np.abs(s)
        F.append(float(zw_margin(f[0], z[0], f[1], z[1])))
    assert F[0] > F[1] > F[2] > 0
    assert zw_margin(0.1, 0.3, 0.2, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert zw_margin(0.1, 0.3, 0.2, -0.01) < 0 < zw_margin(0.1, 0.3, 0.2, 0.01)
    p = np.poly(np.array([-0.1 + 1j, -0.1 - 1j, -0.2 + 2j, -0.2 - 2j])).real
    a3, a2, a1, a0 = p[1:]
    wz = lambda r: (abs(r) / (2 * np.pi), -r.real / abs(r))  # noqa: E731
    (f1, z1), (f2, z2) = wz(-0.1 + 1j), wz(-0.2 + 2j)
    assert zw_margin(f1, z1, f2, z2) == pytest.approx(a2 * a1 / a3 - (a1 / a3) ** 2 - a0, rel=1e-12)


def test_linear_damping_extrapolation_has_its_nominal_coverage():
    """Independent truth for the interval: damping exactly linear in U (zero at 80 m/s) with Gaussian noise
    of the stated standard deviation: the Fieller interval covers 80 m/s in ~95 % of 400 draws."""
    rng = np.random.default_rng(3)
    U = np.repeat(np.linspace(15.0, 45.0, 7), 2)
    s = 0.0005 + 0.00002 * U
    hits, widths = 0, []
    for _ in range(400):  # a loop over draws, each a few small solves
        y = 0.02 * (1 - U / 80.0) + s * rng.standard_normal(len(U))
        r = extrapolate(U, y, s, degree=1, max_ratio=3.0)
        hits += r.usable and r.U_lo <= 80.0 <= r.U_hi
        widths.append(r.half_width if r.usable else np.inf)
    assert 0.92 <= hits / 400 <= 0.985
    assert np.median(widths) < 25.0



def test_quadratic_extrapolation_has_its_nominal_coverage():
    """Independent truth for the degree-2 interval: an indicator exactly quadratic in U (zero at 80 m/s, data
    20-60 m/s) with Gaussian noise of the stated standard deviation: Fieller's set covers 80 m/s in ~95 % of
    400 draws (MEASURED 0.9525; an unbounded set counts as a miss). Where the quadratic is the true trend its
    interval is calibrated; its failure on the twin's bags (BENCHMARKS.md) is the extrapolant's."""
    rng = np.random.default_rng(11)
    U = np.repeat(np.linspace(20.0, 60.0, 7), 3)
    y0, s = (80.0 - U) * (U + 40.0) / 3200.0, np.full(len(U), 0.01)
    hits = 0
    for _ in range(400):  # a loop over draws, each a few small solves
        r = extrapolate(U, y0 + s * rng.standard_normal(len(U)), s, indicator="zw", degree=2)
        hits += r.usable and r.U_lo <= 80.0 <= r.U_hi
    assert 0.92 <= hits / 400 <= 0.985


def test_pooled_weights_undo_the_bias_of_uncertainties_that_follow_the_estimate():
    """A jackknife uncertainty of a damping grows with the damping found (the twin's windows: correlation of
    the ZW margin with its stated uncertainty -0.8 at 5 m/s). Truth: linear, zero at 80 m/s, each window's
    stated sd proportional to its own noisy value (20 %): weighting by it favours the low values and biases
    the crossing low (coverage below nominal); pooling the variances of the windows at one speed (``pooled``)
    restores the nominal coverage."""
    rng = np.random.default_rng(12)
    U = np.repeat(np.linspace(15.0, 45.0, 7), 4)
    y0 = 0.02 * (1 - U / 80.0)
    hits = {"stated": 0, "pooled": 0}
    for _ in range(300):  # a loop over draws, each a few small solves
        y = y0 * (1 + 0.2 * rng.standard_normal(len(U)))
        for wt in hits:
            r = extrapolate(U, y, 0.2 * np.abs(y), degree=1, max_ratio=3.0, weights=wt)
            hits[wt] += r.usable and r.U_lo <= 80.0 <= r.U_hi
    # MEASURED: pooled 0.963 (the true sd: 0.963), stated 0.837
    assert 0.92 <= hits["pooled"] / 300 <= 0.985
    assert hits["stated"] / 300 < 0.88


def test_u_min_rel_fits_the_trend_above_a_fraction_of_the_highest_speed():
    """An indicator that rises at low speed (another effect) and then falls linearly to zero at 60 m/s: over
    all windows a line misses; above a third of the highest speed (``U_min_rel``) it hits, and the note says
    how many windows were left out."""
    U = np.linspace(3.0, 36.0, 12)
    zeta = np.where(U < 10.0, 0.008 + 0.0004 * U, 0.02 * (1 - U / 60.0))
    ws = [_win(u, z, std=0.0002) for u, z in zip(U, zeta)]
    full = measured_margin(ws, model_modes=(3,))
    cut = measured_margin(ws, model_modes=(3,), U_min_rel=1 / 3)
    assert cut.usable and cut.U_cr == pytest.approx(60.0, rel=1e-6) and cut.n_windows == 9
    assert "3 window(s) below 0.333 x the highest speed: left out" in cut.notes
    assert not full.usable or abs(full.U_cr - 60.0) > 3.0
    for bad in (-0.1, 1.0, math.nan):
        with pytest.raises(ValueError, match="U_min_rel must be in"):
            measured_margin(ws, model_modes=(3,), U_min_rel=bad)


def _win(U, zeta, std=0.001, t=0.0, d=270.0, mode=3):
    return WindowEstimate(t, U, math.radians(d), (ModeEstimate(0.5, zeta, 0.001, std, mode),))


def test_refusals_name_their_reason():
    U = np.linspace(15, 45, 10)
    ws = [_win(u, 0.02 * (1 - u / 80)) for u in U]
    ok = measured_margin(ws, model_modes=(3,))
    assert ok.usable and ok.U_cr == pytest.approx(80.0, rel=1e-6)
    few = measured_margin(ws[:3], model_modes=(3,))
    assert not few.usable and "3 usable window(s), at least 5 needed" in few.reason
    narrow = measured_margin([_win(40 + 0.1 * k, 0.01) for k in range(10)], model_modes=(3,))
    assert not narrow.usable and "span only" in narrow.reason
    rising = measured_margin([_win(u, 0.01 + 0.0002 * u) for u in U], model_modes=(3,))
    assert not rising.usable and "does not fall" in rising.reason
    noisy = measured_margin([_win(u, 0.02 * (1 - u / 400) + 0.004 * (-1) ** k, std=0.004)
                             for k, u in enumerate(U)], model_modes=(3,))
    assert not noisy.usable and ("unbounded above" in noisy.reason or "does not reach zero" in noisy.reason
                                 or "does not fall" in noisy.reason)
    far = measured_margin([_win(u, 0.02 * (1 - u / 120)) for u in U], model_modes=(3,), max_ratio=2.0)
    assert not far.usable and "does not reach zero below 90.0 m/s" in far.reason
    other = measured_margin(ws, model_modes=(7,))
    assert not other.usable and "10 window(s) without the critical mode(s)" in " ".join(other.notes)
    nostd = measured_margin([_win(u, 0.01, std=math.nan) for u in U], model_modes=(3,))
    assert not nostd.usable and "without a damping uncertainty" in " ".join(nostd.notes)
    for r in (few, narrow, rising, noisy, far, other, nostd):
        assert math.isnan(r.U_cr) and math.isnan(r.U_hi)
    with pytest.raises(ValueError, match="needs 2 mode"):
        indicator_series(ws, "zw", model_modes=(3,))
    with pytest.raises(ValueError, match="degree must be 1 or 2"):
        extrapolate(U, U, U, degree=3)


def test_direction_sector_and_the_windows_documents():
    U = np.linspace(15, 45, 10)
    west = [_win(u, 0.02 * (1 - u / 80), d=270.0) for u in U]
    north = [_win(u, 0.02 * (1 - u / 50), d=5.0) for u in U]
    r = measured_margin(west + north, model_modes=(3,), sector=(math.radians(270.0), math.radians(30.0)))
    assert r.usable and r.U_cr == pytest.approx(80.0, rel=1e-6) and r.n_windows == 10
    r = measured_margin(west + north, model_modes=(3,), sector=(math.radians(355.0), math.radians(20.0)))
    assert r.usable and r.U_cr == pytest.approx(50.0, rel=1e-6)
    doc = {"window": 4, "t_start_s": 0.0, "t_end_s": 600.0,
           "wind": {"U_mps": 30.0, "direction_from_deg": 90.0, "samples": 10},
           "modes": [{"f_hz": 0.3, "zeta": 0.01, "f_std_hz": 0.001, "zeta_std": None,
                      "model": {"mode": 2}}, {"f_hz": 0.5, "zeta": 0.02, "model": None}]}
    w = WindowEstimate.from_dict(doc)
    assert w.t_s == 300.0 and w.direction_from == pytest.approx(math.pi / 2)
    assert w.modes[0].model_mode == 2 and math.isnan(w.modes[0].zeta_std) and w.modes[1].model_mode is None
    for bad, text in ((dict(doc, wind=None), "no wind tag"),
                      (dict(doc, wind={"U_mps": float("nan")}), "not a plausible speed"),
                      (dict(doc, wind={"U_mps": 1e9}), "not a plausible speed"),
                      (dict(doc, modes=[{"f_hz": -1, "zeta": 0.01}]), "out of range"),
                      ([1, 2], "JSON object")):
        with pytest.raises(ValueError, match=text):
            WindowEstimate.from_dict(bad)


def test_history_slides():
    h = MarginHistory(max_windows=12, max_age_s=1000.0)
    for k, u in enumerate(np.linspace(15, 45, 10)):
        h.add(_win(u, 0.02 * (1 - u / 50), t=10.0 * k))
    assert h.estimate(model_modes=(3,)).U_cr == pytest.approx(50.0, rel=1e-6)
    for k, u in enumerate(np.linspace(15, 45, 10)):  # a later period: the old windows leave
        h.add(_win(u, 0.02 * (1 - u / 80), t=5000.0 + 10.0 * k))
    assert len(h) == 10 and h.estimate(model_modes=(3,)).U_cr == pytest.approx(80.0, rel=1e-6)


def test_plot(tmp_path, seeds_windows):
    r = measured_margin(seeds_windows[0], f_hz=F_REF)
    png = tmp_path / "m.png"
    r.plot(str(png), U_cr_predicted=u_cr_truth())
    assert png.read_bytes()[:4] == b"\x89PNG"
    d = r.to_dict()
    assert d["windows"] == r.n_windows and (d["U_cr_mps"] is None) == (not r.usable)


def test_cli_measured(tmp_path, capsys):
    """`skewwind flutter measured`: the tracker's documents (JSON Lines) in, estimate and plot out."""
    import json

    from skewwind_ros.cli.flutter import main

    src = tmp_path / "modes.jsonl"
    src.write_text("\n".join(json.dumps(d) for d in oma_windows()[2]) + "\n" + json.dumps({"window": 99}))
    png = tmp_path / "m.png"
    rc = main(["measured", str(src), "--f-hz", "0.1,0.278", "--U-pred", "76.7", "--png", str(png)])
    out = capsys.readouterr().out
    assert rc == 0 and "U_cr = " in out and "95 % interval" in out and "inside the measured interval" in out
    assert "1 window document(s) skipped: document 24: window 99: no wind tag" in out
    assert png.read_bytes()[:4] == b"\x89PNG"
    rc = main(["measured", str(src), "--f-hz", "0.278", "--png", ""])  # the rising torsional damping
    assert rc == 1 and "does not fall with the speed" in capsys.readouterr().out


def test_measured_stage_compares_with_the_polar():
    """twin.MeasuredStage: the polar's U_cr in the window's direction (linear between directions, inf where
    the solver found none), agree / disagree / not compared, and a bad document raises with its reason."""
    from types import SimpleNamespace

    from skewwind_ros.twin.flutter_stage import MEASURED_FIELDS, MeasuredStage

    beta = np.radians(np.arange(0.0, 360.0, 90.0))  # beta_G 0, 90, 180, 270 deg; wind from the west at az 0
    polar = SimpleNamespace(beta_G=beta, U_cr_3d=np.array([80.0, np.inf, 80.0, 60.0]),
                            layout=SimpleNamespace(bridge=SimpleNamespace(gs_azimuth_deg=0.0)))
    ms = MeasuredStage(polar, [MODE_IN_DOCS], max_windows=10, method="damping_line_u")
    # wind from d is beta_G = 90 deg - d at azimuth 0 (wind.directions.beta_G_from_meteo)
    preds = {d: ms.predicted(math.radians(d)) for d in (0.0, 45.0, 90.0, 135.0, 180.0, 270.0)}
    assert preds[90.0] == pytest.approx(80.0) and preds[180.0] == pytest.approx(60.0)
    assert preds[135.0] == pytest.approx(70.0) and preds[270.0] == pytest.approx(80.0)
    assert math.isinf(preds[0.0]) and math.isinf(preds[45.0])  # next to "none below U_max": none
    d_from = 90.0
    rep = None
    for k, U in enumerate(np.linspace(15.0, 40.0, 8)):
        rep = ms.add(_doc(k, U, 0.02 * (1 - U / 80.0), d_from))
    assert rep["usable"] and rep["level"] == "OK" and rep["agree"] == 1.0 and "they agree" in rep["message"]
    assert rep["U_cr_mps"] == pytest.approx(80.0, rel=1e-6) and set(MEASURED_FIELDS) <= set(rep)
    for k, U in enumerate(np.linspace(15.0, 40.0, 10)):  # the bridge says 50 m/s: disagree
        rep = ms.add(_doc(10 + k, U, 0.02 * (1 - U / 50.0), d_from))
    assert rep["level"] == "WARN" and rep["agree"] == 0.0
    assert "disagree beyond their uncertainty" in rep["message"]
    assert ms.values()["measured_U_cr_mps"] == pytest.approx(50.0, rel=1e-6)
    ms2 = MeasuredStage(polar, [MODE_IN_DOCS], method="damping_line_u")
    for k, U in enumerate(np.linspace(15.0, 40.0, 8)):
        doc = _doc(k, U, 0.02 * (1 - U / 50.0), d_from)
        del doc["wind"]["direction_from_deg"]
        rep = ms2.add(doc)
    assert rep["level"] == "OK" and rep["agree"] == -1.0 and "not compared" in rep["message"]
    assert ms2.values()["measured_U_cr_mps"] == pytest.approx(50.0, rel=1e-6)
    with pytest.raises(ValueError, match="no wind tag"):
        ms2.add({"window": 1, "modes": []})
    assert MeasuredStage(polar, [MODE_IN_DOCS], method="damping_line_u").values() == {
        "measured_U_cr_mps": -1.0, "measured_U_lo_mps": -1.0, "measured_U_hi_mps": -1.0,
        "measured_windows": 0, "measured_method": "damping_line_u"}


MODE_IN_DOCS = 3


def _doc(k: int, U: float, zeta: float, d_from: float) -> dict:
    """A window document as the modal tracker publishes it (one paired mode, one unpaired)."""
    return {"window": k, "t_start_s": 600.0 * k, "t_end_s": 600.0 * (k + 1),
            "wind": {"U_mps": float(U), "direction_from_deg": d_from, "samples": 100},
            "modes": [{"f_hz": 0.4, "f_std_hz": 0.001, "zeta": zeta, "zeta_std": 0.0005,
                       "model": {"mode": MODE_IN_DOCS}},
                      {"f_hz": 0.9, "f_std_hz": 0.001, "zeta": 0.01, "zeta_std": 0.001, "model": None}]}


def test_the_modal_trackers_windows_feed_the_measured_margin():
    """The real chain, ROS-free: a stream of the section's response at 8 mean speeds (2 h each) and its wind
    into identification.tracker.ModalTracker (paired with the still-air modes at the two channels), its window
    documents (WindowResult.to_dict, what /skewwind/modal/modes carries) into the measured margin: every
    window tagged with its speed and direction, the pair found by the tracker's pairing, the same estimate as
    by frequency."""
    from skewwind_ros.identification.tracker import ModalTracker, ReferenceModes, TrackerConfig

    b = SEC["B"] / 2
    ref = ReferenceModes(np.array(F_REF), np.array([[1.0, b], [1.0, -b]]), ["E/z", "W/z"])
    cfg = TrackerConfig(window_s=T_WIN, hop_s=T_WIN, late_s=0.0, f_min_hz=0.04, f_max_hz=0.36, max_order=12,
                        zeta_max=0.4, segments=5)
    tr = ModalTracker(["E/z", "W/z"], FS, cfg, ref)
    poles = pk_poles(SPEEDS)
    rng = np.random.default_rng(7)
    docs = []
    with _one_blas_thread():
        for k, U in enumerate(SPEEDS):  # a loop over the speeds, each one 2-hour record
            y = simulate(*poles[float(U)], FS, T_WIN, rng)
            t = k * T_WIN + np.arange(len(y)) / FS
            tw = t[::8]
            tr.push_wind(tw, np.tile([U, 0.0, 0.0], (len(tw), 1)))  # air moving east: wind from the west
            docs += [r.to_dict() for r in tr.process(t, y)]
        tw = np.array([len(SPEEDS) * T_WIN])
        tr.push_wind(tw, np.array([[1.0, 0.0, 0.0]]))
        docs += [r.to_dict() for r in tr.process(tw + 0.5 / FS, np.zeros((1, 2)))]  # closes the last window
    ws = [WindowEstimate.from_dict(d) for d in docs]
    assert [round(w.U_mps, 6) for w in ws] == [round(float(u), 6) for u in SPEEDS]
    assert all(w.direction_from == pytest.approx(1.5 * math.pi) for w in ws)
    paired = measured_margin(ws, model_modes=(0, 1))
    by_f = measured_margin(ws, f_hz=F_REF)
    assert paired.n_windows >= 6 and paired.n_windows == by_f.n_windows
    assert paired.U_cr == by_f.U_cr or (math.isnan(paired.U_cr) and math.isnan(by_f.U_cr))
    assert paired.reason == by_f.reason
