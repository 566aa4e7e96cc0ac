"""The measured flutter margin on bags the twin generated (``skewwind bench flutter --measured-twin``).

Issue 15's check, end to end through the project's own pipeline: for each seed and each mean speed the
in-process twin (:class:`skewwind_ros.twin.Twin`: its turbulence, buffeting and self-excited forces) runs in
time domain once, and its measured sensor topics (the sample bag's topics, types and Gaussian sensor noise,
:data:`~skewwind_ros.bag.sample.DEFAULT_NOISE`; decimated) go into an MCAP bag through the project's
:class:`~skewwind_ros.bag.writer.BagWriter`; the bag is read back
(:func:`~skewwind_ros.bag.series.read_series`, the path of ``skewwind oma``) into the modal tracker
(:class:`~skewwind_ros.identification.tracker.ModalTracker`: its windows run ``identify_modes`` with the
jackknife), each window tagged with the
anemometer's mean wind; :func:`~skewwind_ros.flutter.measured.measured_margin` then estimates U_cr from each
seed's windows of all speeds with each regression of :data:`METHODS` (the first, pre-registered in
BENCHMARKS.md, gives the verdict), and its interval is scored against the flutter solver's U_cr of the same
model and direction (a refusal counts as a miss).

The model: the twin cannot run ``config/bridges/section_2dof.yaml`` as it is (no anemometer or response
sensor in it, and its aerodynamic section ``great_belt_east`` has no quasi-steady coefficient table: the
twin's self-excited forces are the quasi-steady skew-wind matrices of the theory core, eqs. 132-135, not the
Theodorsen flutter derivatives of the p-k check, so the p-k U_cr 76.69 m/s is not this model's). The bench
writes a variant into a temporary folder: section_2dof's structure (heave 0.100 Hz, pitch 0.278 Hz, 0.5 %)
with the twin's default section ``bjornafjorden_box`` (config/coefficients) and three sensors (an
anemometer 8 m above the deck, vertical accelerometers at both deck edges, +-15.5 m). Its truth is the
project's flutter solver for the twin's model (:func:`skewwind_ros.twin.flutter_stage.flutter_margin_now`,
3D quasi-steady, the wind's direction), cross-checked against the twin's own integrator: the speed where the
least damped eigenvalue of its modal system ``q'' + (C + C_AE) q' + (K + K_AE) q = 0`` crosses zero.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
import json
import math
import os
from pathlib import Path
import shutil
import tempfile
import time

import numpy as np
from rclpy.serialization import serialize_message
from scipy.optimize import brentq

from skewwind_ros import msgs
from skewwind_ros.bag.sample import DEFAULT_NOISE
from skewwind_ros.bag.series import read_series, to_grid
from skewwind_ros.bag.writer import BagWriter
from skewwind_ros.contract import DESCRIPTION_TOPIC, sensor_topic
from skewwind_ros.flutter.measured import WindowEstimate, measured_margin, zw_margin
from skewwind_ros.flutter.measured_methods import margin_method
from skewwind_ros.identification.tracker import ModalTracker, TrackerConfig
from skewwind_ros.structure.bridge import resolve_bridge_path
from skewwind_ros.twin import Twin, description, load_twin_config
from skewwind_ros.twin.flutter_stage import flutter_margin_now
from skewwind_ros.twin.layout import build_layout
from skewwind_ros.twin.load_stage import element_mean_wind
from skewwind_ros.twin.structure_stage import StructureStage

#: The structure the check is about, and the twin's default aerodynamic section (a coefficient table).
BASE_BRIDGE = "section_2dof"
AERO_SECTION = "bjornafjorden_box"
#: Deck-edge accelerometer offset [m] (B / 2 of section_2dof) and the channels the tracker gets.
EDGE_M = 15.5
CHANNELS = ("AW/z", "AE/z")
#: Twin step rate [Hz] (at 5 Hz the n400 w spectrum leaves > 15 % of its variance above Nyquist: refused),
#: the bag's accelerometer rate [Hz] (Nyquist 0.4 Hz above the 0.278 Hz pitch mode) and anemometer rate [Hz]
#: (only the window's mean wind is needed). Decimated topics: the cost of the check is the rclpy messages.
TWIN_HZ, BAG_HZ, ANEM_HZ = 8.0, 0.8, 0.1
SPINUP_S = 300.0
#: The regressions scored (label, ``measured_margin`` keywords); the first gives the verdict. The first was
#: written down in BENCHMARKS.md (``## flutter``, "pre-registered") before its run on seeds 100-139, chosen on
#: seeds 0-19 and the exact eigenvalues: ZW's margin of this model peaks near 10 % of U_cr and then falls
#: almost linearly (a line in U over the windows above a third of the highest speed), pooled variances (the
#: stated jackknife ones have heavy tails at 8-10 m/s and correlate with the estimate, -0.8 at 5 m/s). The
#: first two are named methods (flutter/measured_methods.py: the twin's default and the library's default
#: for a pair); the third, post hoc, is no method to choose.
METHODS = (
    ("pre-registered: ZW, a line in U above 1/3 of the highest speed, pooled weights",
     {"method": "zw_line_u"}),
    ("library default: ZW quadratic in U, stated weights", {"method": "zw_quadratic"}),
    ("ZW, a line in U over all windows, stated weights (chosen after seeing seeds 0-19)", {"degree": 1}),
)


def write_model(folder: Path, direction_from_deg: float = 270.0) -> tuple[Path, Path]:
    """The bridge variant and a twin config template in ``folder``: (bridge YAML, twin YAML)."""
    src = Path(resolve_bridge_path(BASE_BRIDGE)).read_text()
    if "aero_section: great_belt_east" not in src or "sensors:" in src:
        raise ValueError(f"{BASE_BRIDGE}: the bench expects its aero_section great_belt_east and no sensors")
    src = src.replace("id: section_2dof", "id: section_2dof_twin_bench")
    src = src.replace("aero_section: great_belt_east", f"aero_section: {AERO_SECTION}")
    src += ("sensors:\n"
            "  - {id: W1, kind: anemometer, s_m: 0.5, offset_m: [0.0, 0.0, 8.0]}\n"
            f"  - {{id: AW, kind: accelerometer, s_m: 0.5, offset_m: [0.0, {EDGE_M}, 0.0]}}\n"
            f"  - {{id: AE, kind: accelerometer, s_m: 0.5, offset_m: [0.0, {-EDGE_M}, 0.0]}}\n")
    bridge = folder / "section_2dof_twin_bench.yaml"
    bridge.write_text(src)
    twin = folder / "twin_template.yaml"
    twin.write_text(_twin_yaml(bridge, 20.0, direction_from_deg))
    return bridge, twin


def _twin_yaml(bridge: Path, U: float, direction_from_deg: float) -> str:
    return (f"twin:\n  bridge: {bridge}\n  sample_rate_hz: {TWIN_HZ}\n  duration_s: 600.0\n"
            f"  spinup_s: {SPINUP_S}\n  seed: 1\n  block_size: 1000\n  n_modes: 2\n"
            "  aero: {mode: linear, model: 3d}\n"
            f"wind:\n  U: {U!r}\n  z_ref_m: 14.0\n  profile: uniform\n"
            f"  direction_from_deg: {direction_from_deg!r}\n  inclination_deg: 0.0\n"
            "  I: [0.14, 0.12, 0.08]\n  L_m: [160.0, 40.0, 13.5]\n  spectrum: n400\n")


def solver_u_cr(twin_yaml: Path) -> tuple[float, float]:
    """(U_cr [m/s], f_cr [Hz]) of the project's flutter solver for the twin's model and wind direction."""
    cfg = load_twin_config(twin_yaml)
    L = build_layout(cfg)
    U, bG, tG = element_mean_wind(cfg, L)
    m = flutter_margin_now(cfg, L, U, bG, tG)
    return float(m.U_cr), float(getattr(m, "f_cr", math.nan))


def twin_min_damping(twin_yaml: Path, U: float) -> tuple[float, np.ndarray, np.ndarray]:
    """The twin's own modal system at mean speed U: (least damping ratio, f [Hz], zeta) of its eigenvalues
    (the integrator's matrices, ``q'' + C q' + K q = 0``, mass-normalised modal coordinates)."""
    cfg = load_twin_config(twin_yaml)
    cfg = cfg.replace(wind={**cfg.wind, "U": float(U)})
    st = StructureStage(cfg, build_layout(cfg))
    K, C = np.asarray(st.integ.K), np.asarray(st.integ.C)
    n = K.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    lam = lam[np.argsort(lam.imag)]
    z = -lam.real / np.abs(lam)
    return float(z.min()), np.abs(lam) / (2 * np.pi), z


def twin_u_zero(twin_yaml: Path, U_hi: float) -> float:
    """Speed [m/s] where the twin's least damped mode reaches zero damping (Brent on (1, U_hi))."""
    g = lambda u: twin_min_damping(twin_yaml, u)[0]  # noqa: E731
    if g(U_hi) > 0:
        return math.inf
    return float(brentq(g, 1.0, U_hi, xtol=1e-4))


def write_bag(out: Path, twin_yaml: Path, seed: int, duration_s: float) -> int:
    """Run the twin (spin-up + ``duration_s``) and write its measured sensor topics to an MCAP bag at
    :data:`BAG_HZ` and :data:`ANEM_HZ` (every k-th twin sample, as the sample bag: accelerometers and the
    anemometer plus the
    Gaussian noise of :data:`~skewwind_ros.bag.sample.DEFAULT_NOISE`); returns the messages written.

    The sample bag's writer (:func:`~skewwind_ros.bag.sample.generate_sample_bag`) also writes the
    noise-free predicted topics and compresses at zstd level 19: 60 CPU s for 6 h at 2 Hz, which this
    check cannot afford 160 times; the topics, message types and noise model here are the same.
    """
    cfg = load_twin_config(twin_yaml).replace(seed=int(seed), duration=float(duration_s))
    dec, dec_a = int(round(TWIN_HZ / BAG_HZ)), int(round(TWIN_HZ / ANEM_HZ))
    twin = Twin(cfg, with_flutter=False)
    L = twin.layout
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7]))
    w = BagWriter(out, overwrite=True, chunk_size=4 << 20, chunk_interval_s=None, zstd_level=1)
    w.add_topic(DESCRIPTION_TOPIC, "std_msgs/msg/String",
                qos=[{"durability": "transient_local", "depth": 1}])
    w.write(DESCRIPTION_TOPIC, msgs.json_string(description(cfg, L)), 0)
    ch_a = [w.add_topic(sensor_topic("anemometer", a.id), "geometry_msgs/msg/Vector3Stamped")
            for a in L.anemometers]
    acc = [(j, s) for j, s in enumerate(L.sensors) if s.kind == "accelerometer"]
    ch_s = [w.add_topic(sensor_topic("accelerometer", s.id), "sensor_msgs/msg/Imu") for _j, s in acc]
    na, ns = DEFAULT_NOISE["anemometer"], DEFAULT_NOISE["accelerometer"]
    k, n_spin, n_total, dt_ns = 0, cfg.n_spinup, cfg.n_steps, cfg.dt_ns
    while k < n_total:
        n = min(twin.block, n_total - k)
        anem, _W, outp, _f = twin.advance(n)
        steps = k + np.arange(n)
        for i in np.flatnonzero((steps >= n_spin) & ((steps - n_spin) % dec == 0)):
            t = int((steps[i] - n_spin) * dt_ns)
            for c, j in zip(ch_a, range(len(L.anemometers)) if (steps[i] - n_spin) % dec_a == 0 else ()):
                v = anem[i, j] + rng.normal(0.0, na, 3)
                w.write(c, serialize_message(msgs.vector3_stamped(v, t, "enu")), t)
            for c, (j, s) in zip(ch_s, acc):
                a = outp.sensor_accel_local[i, j] + rng.normal(0.0, ns, 3)
                w.write(c, serialize_message(msgs.imu_from_accel(a, t, s.id)), t)
        k += n
    w.close()
    return int(w.message_count)


def windows_from_bag(bag: Path, window_s: float) -> list[dict]:
    """Read a bag back (the path of ``skewwind oma``) into the modal tracker: its window documents
    (``/skewwind/modal/modes`` JSON, each tagged with the anemometer's mean wind)."""
    bs = read_series(bag)
    acc = {sid: s for (k, sid), s in bs.measured.items() if k == "accelerometer"}
    anem = next(s for (k, _sid), s in bs.measured.items() if k == "anemometer")
    t0 = min(int(s.t_ns[0]) for s in acc.values())
    dt = int(round(1e9 / BAG_HZ))
    n = int((max(int(s.t_ns[-1]) for s in acc.values()) - t0) // dt + 1)
    y = np.column_stack([to_grid(acc[c.split("/")[0]], t0, dt, n)[:, "xyz".index(c[-1])] for c in CHANNELS])
    tr = ModalTracker(list(CHANNELS), BAG_HZ, TrackerConfig(
        window_s=window_s, hop_s=window_s, late_s=0.0, f_min_hz=0.05, f_max_hz=0.38, segments=5))
    tr.push_wind((anem.t_ns - t0) * 1e-9, anem.values)
    docs = [tr.analyse(w).to_dict() for w in tr.push(np.arange(n) / BAG_HZ, y)]
    # the last window closes once both streams have passed its end
    tail = tr.push_wind(np.array([n / BAG_HZ + 1.0]), np.zeros((1, 3)))
    tail += tr.push(np.array([n / BAG_HZ + 1.0]), np.full((1, len(CHANNELS)), np.nan))
    return docs + [tr.analyse(w).to_dict() for w in tail]


def exact_zw_zero(twin_yaml: Path, speeds: np.ndarray, degree: int, U_min_rel: float = 0.0) -> float:
    """Where a polynomial of ``degree`` in U through the ZW margin of the twin's exact eigenvalues at
    ``speeds`` (those at or above ``U_min_rel`` x the highest) reaches zero above them [m/s] (the
    extrapolant's own bias, without identification scatter; unweighted)."""
    speeds = np.asarray(speeds, float)
    speeds = speeds[speeds >= U_min_rel * speeds.max()]
    F = [zw_margin(f[0], z[0], f[1], z[1]) for f, z in (twin_min_damping(twin_yaml, u)[1:] for u in speeds)]
    r = np.roots(np.polyfit(speeds, F, degree))
    r = r[(np.abs(r.imag) < 1e-9) & (r.real > speeds.max())].real
    return float(r.min()) if r.size else math.inf


def record_windows(args: tuple) -> tuple[list[dict], dict]:
    """One seed at one speed: twin -> bag -> read back -> tracker windows (JSON documents) and CPU times.

    ``args`` = (folder, bridge YAML, seed, U [m/s], direction [deg], windows, window_s [s], keep_bag).
    """
    folder, bridge, seed, U, direction, n_win, window_s, keep = args
    tag = f"s{seed:03d}_U{U:05.2f}"
    cfg_path = Path(folder) / f"twin_{tag}.yaml"
    cfg_path.write_text(_twin_yaml(Path(bridge), float(U), float(direction)))
    bag = Path(folder) / f"bag_{tag}"
    c0 = time.process_time()
    write_bag(bag, cfg_path, int(seed) * 1000 + int(round(100 * U)), n_win * window_s)
    c1 = time.process_time()
    docs = windows_from_bag(bag, window_s)
    c2 = time.process_time()
    if not keep:
        shutil.rmtree(bag, ignore_errors=True)
        cfg_path.unlink(missing_ok=True)
    return docs, {"twin_bag_cpu_s": c1 - c0, "read_oma_cpu_s": c2 - c1, "seed": seed, "U": U}


def _generate(tasks: list, jobs: int, n_speeds: int, docs_out: str | None, progress: bool
              ) -> tuple[dict[int, list[dict]], dict]:
    """Run :func:`record_windows` on every task (a process pool when ``jobs`` > 1): seed -> documents."""
    per_seed: dict[int, list[dict]] = {}
    cpu = {"twin_bag_cpu_s": 0.0, "read_oma_cpu_s": 0.0}
    w0 = time.perf_counter()
    pool = ProcessPoolExecutor(jobs) if jobs > 1 else None
    try:
        results = pool.map(record_windows, tasks) if pool else map(record_windows, tasks)
        for done, (docs, tm) in enumerate(results, 1):
            per_seed.setdefault(tm["seed"], []).extend(docs)
            if docs_out:
                with open(docs_out, "a") as fh:
                    fh.write(json.dumps({"seed": tm["seed"], "U": tm["U"], "windows": docs}) + "\n")
            cpu["twin_bag_cpu_s"] += tm["twin_bag_cpu_s"]
            cpu["read_oma_cpu_s"] += tm["read_oma_cpu_s"]
            if progress and (done % n_speeds == 0 or done == 1):
                print(f"  {done}/{len(tasks)} records, {time.perf_counter() - w0:.0f} s wall, CPU "
                      f"twin+bag {cpu['twin_bag_cpu_s']:.0f} s, read+OMA {cpu['read_oma_cpu_s']:.0f} s, "
                      f"load {os.getloadavg()[0]:.1f}", flush=True)
    finally:
        if pool:
            pool.shutdown()
    cpu["wall_s"] = time.perf_counter() - w0
    return per_seed, cpu


def run(seeds: int = 20, speeds: np.ndarray | None = None, windows: int = 3, window_s: float = 7200.0,
        direction_from_deg: float = 270.0, jobs: int = 1, first_seed: int = 0, keep: str | None = None,
        progress: bool = True, docs_out: str | None = None, docs_in: str | None = None) -> dict:
    """The whole check; returns the numbers of the first of :data:`METHODS` (``met`` is the verdict) with the
    others' under ``"others"``. ``speeds`` default: 8 from 13 to 60 % of the solver's U_cr;
    ``docs_in``: score the window documents a previous run wrote (``docs_out``) instead of generating."""
    folder = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="skewwind-margin-"))
    folder.mkdir(parents=True, exist_ok=True)
    try:
        bridge, tmpl = write_model(folder, direction_from_deg)
        U_cr, f_cr = solver_u_cr(tmpl)
        U_zero = twin_u_zero(tmpl, 2.0 * U_cr if math.isfinite(U_cr) else 200.0)
        _z, f0, _zs = twin_min_damping(tmpl, 1e-3)
        speeds = np.linspace(0.13, 0.60, 8) * U_cr if speeds is None else np.asarray(speeds, float)
        print(f"model: {BASE_BRIDGE} structure + {AERO_SECTION} quasi-steady coefficients; wind from "
              f"{direction_from_deg:g} deg; solver U_cr {U_cr:.2f} m/s (f {f_cr:.3f} Hz); twin's own zero "
              f"damping at {U_zero:.2f} m/s; still-air f {np.round(f0, 4).tolist()} Hz", flush=True)
        if docs_in:
            per_seed, cpu = load_docs(docs_in), {}
            print(f"window documents of {len(per_seed)} seed(s) from {docs_in}", flush=True)
        else:
            print(f"speeds {np.round(speeds, 2).tolist()} m/s ({100 * speeds.min() / U_cr:.0f}-"
                  f"{100 * speeds.max() / U_cr:.0f} % of U_cr); {windows} x {window_s / 3600:g} h windows "
                  f"each; twin {TWIN_HZ:g} Hz, bag {BAG_HZ:g} Hz; {seeds} seeds; {jobs} process(es)",
                  flush=True)
            tasks = [(str(folder), str(bridge), s, float(u), direction_from_deg, windows, window_s,
                      bool(keep)) for s in range(first_seed, first_seed + seeds) for u in speeds]
            per_seed, cpu = _generate(tasks, jobs, len(speeds), docs_out, progress)
        q2, q1 = exact_zw_zero(tmpl, speeds, 2), exact_zw_zero(tmpl, speeds, 1)
        q1t = exact_zw_zero(tmpl, speeds, 1, margin_method(METHODS[0][1]["method"]).U_min_rel)
        print(f"the ZW margin of the twin's exact eigenvalues at these speeds reaches zero at {q2:.2f} m/s "
              f"(quadratic in U) / {q1:.2f} m/s (a line in U) / {q1t:.2f} m/s (a line in U above 1/3 of the "
              "highest speed)", flush=True)
        rows = []
        for k, (label, kw) in enumerate(METHODS):
            print(f"[{k + 1}] {label}:", flush=True)
            rows.append(score(per_seed, U_cr, U_zero, tuple(f0), windows * len(speeds),
                              progress=progress and k == 0, **kw))
            rows[-1]["label"] = label
        out = dict(rows[0], others=rows[1:], speeds=speeds.tolist(), cpu=cpu)
        seeds_run = f"{min(per_seed)}-{max(per_seed)}" if per_seed else "none"
        print(f"verdict ([1], seeds {seeds_run}): " + ("met" if out["met"] else "NOT met"), flush=True)
        return out
    finally:
        if not keep:
            shutil.rmtree(folder, ignore_errors=True)


def score(per_seed: dict, U_cr: float, U_zero: float, f_ref: tuple, n_expected: int, progress: bool = True,
          **kw) -> dict:
    """Score the measured margin of each seed's windows (``per_seed``: seed -> window documents) against
    the solver's ``U_cr`` (and the twin's own zero-damping speed ``U_zero``); ``kw`` go to
    :func:`~skewwind_ros.flutter.measured.measured_margin` (default: the pair ``f_ref``, ZW quadratic in
    U)."""
    kw.setdefault("f_hz", f_ref)
    res = []
    for s, docs in sorted(per_seed.items()):
        r = measured_margin([WindowEstimate.from_dict(d) for d in docs if d.get("wind")], **kw)
        res.append(r)
        if progress:
            print(f"  seed {s}: {r.summary()}", flush=True)
    cover = float(np.mean([r.usable and r.U_lo <= U_cr <= r.U_hi for r in res]))
    cover0 = float(np.mean([r.usable and r.U_lo <= U_zero <= r.U_hi for r in res]))
    hw = float(np.median([r.half_width if r.usable else np.inf for r in res]) / U_cr)
    usable = [r for r in res if r.usable]
    est = float(np.median([r.U_cr for r in usable])) if usable else math.nan
    met = cover >= 0.9 and hw <= 0.2 and len(res) >= 20
    out = {"U_cr": U_cr, "U_zero_twin": U_zero, "seeds": len(res), "usable": len(usable), "coverage": cover,
           "coverage_twin_zero": cover0, "median_half_width": hw, "median_estimate": est,
           "median_windows": float(np.median([r.n_windows for r in res])), "met": met, "results": res}
    ind = f"{res[0].indicator}, degree {res[0].degree} in {res[0].variable}" if res else "-"
    print(f"measured margin on twin bags ({ind}): {len(res)} seeds, {len(usable)} usable, coverage of the "
          f"solver's U_cr {U_cr:.2f} m/s: {cover:.2f} (of the twin's zero damping {U_zero:.2f} m/s: "
          f"{cover0:.2f}), median half-width {100 * hw:.1f} % of U_cr, median estimate {est:.1f} m/s, median "
          f"windows {out['median_windows']:.0f} of {n_expected}: " + ("met" if met else "NOT met")
          + " (>= 20 seeds, coverage >= 0.90, half-width <= 20 %)", flush=True)
    return out


def load_docs(path: str) -> dict:
    """The ``docs_out`` JSON lines of :func:`run`: seed -> window documents."""
    per_seed: dict[int, list[dict]] = {}
    with open(path) as fh:
        for line in fh:
            d = json.loads(line)
            per_seed.setdefault(int(d["seed"]), []).extend(d["windows"])
    return per_seed
