"""Leave-one-sensor-out validation of the state estimator on a bag: NRMSE, correlation, +-2 sigma coverage.

``skewwind estimate BAG --hold-out SENSOR`` (or ``--hold-out all``: every sensor in turn) runs the Kalman
filter and RTS smoother of :mod:`skewwind_ros.estimation` on the bag's measured accelerometer and GNSS
topics without that sensor and scores its estimate of the sensor's measurement (and of the noise-free
prediction, where the bag has one: the twin's own bags). Writes ``estimate.json`` and per held-out sensor
``timeseries_<id>.png`` and ``psd_<id>.png`` (docs/estimation.md).

The model: the twin config that made the bag (its ``sample_parameters``), ``--config``, or ``--bridge``
without wind (then the flat load model with its level fitted to the data). Both the accelerations and the
GNSS displacements enter with their record mean removed (the estimator's states are the dynamic response).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
import sys
from typing import Any

import numpy as np

from skewwind_ros.bag.series import read_series, to_grid
from skewwind_ros.cli._args import Parser, number, positive_int, report
from skewwind_ros.configkit import share_path
from skewwind_ros.estimation import SteadyStateFilter, score_channels, steady_state_gain
from skewwind_ros.estimation.build import VARIANTS, base_load_model, fitted_scale, model_factory
from skewwind_ros.estimation.kalman import NIS_TOLERANCE, START_UP_S
from skewwind_ros.estimation.model import twin_parts
from skewwind_ros.structure.bridge import load_bridge
from skewwind_ros.twin import load_twin_config
from skewwind_ros.twin.layout import build_layout
from skewwind_ros.twin.structure_stage import StructureStage, modal_model_of
from skewwind_ros.twin.wind_stage import storm_of

KINDS = ("accelerometer", "gnss")
#: A held-out channel whose estimate from the other sensors correlates below this with its measurement is
#: named as a likely wrong sign or axis (a right one correlates positively even where the model is poor:
#: >= 0.03 at the Bergsoysund recording's vertical channels, >= 0.56 on the twin's data).
ANTI_CORRELATED = -0.3
#: ... and one with less of its samples within the estimate's +-2 sigma than this as a disagreement of the
#: sensor and the model (0.78-1.00 on the Bergsoysund recording with the approximate model, 0.90-0.98 on
#: the twin's data).
LOW_COVERAGE = 0.5
#: Noise std per kind when the bag does not state it (the sample bag's defaults): [m/s^2], [m].
NOISE = {"accelerometer": 0.002, "gnss": 0.01, "displacement": 0.01}


def _parser() -> Parser:
    p = Parser(prog="skewwind estimate", description=__doc__.splitlines()[0])
    p.add_argument("bag", help="bag folder or .mcap file with measured accelerometer/gnss topics")
    p.add_argument("--hold-out", default="all", help="sensor id to leave out and score, or 'all' (default)")
    p.add_argument("--config", help="twin config YAML of the model (default: the one that made the bag)")
    p.add_argument("--bridge", help="bridge id or file, without wind (when the bag has no twin config)")
    p.add_argument("--n-modes", type=positive_int, help="modes of the model (default: the config's, or 100)")
    p.add_argument("--variant", choices=VARIANTS, default="buffeting",
                   help="buffeting load model (default) or the augmented unknown-input filter")
    p.add_argument("--tau-s", type=number(float, gt=0, unit="s"), default=math.inf,
                   help="unknown-input variant: random-walk time constant [s] (default inf: a pure "
                        "random walk)")
    p.add_argument("--noise-acc", type=number(float, gt=0), help="accelerometer noise std [m/s^2]")
    p.add_argument("--noise-gnss", type=number(float, gt=0), help="GNSS noise std [m]")
    p.add_argument("--filter-only", action="store_true", help="score the filtered (causal) estimate")
    p.add_argument("--skip-start-s", type=number(float, ge=0, unit="s"),
                   help=f"leave the filter's start-up out of the scores [s] (default {START_UP_S:g}, "
                        "measured, at most a tenth of the record; the filter starts warm, from the "
                        "stationary prior updated with the first sample)")
    p.add_argument("-o", "--out", default="skewwind_estimate", help="output folder")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    return p


def _grid(bs) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, str], float, int]:
    """Measured (and predicted) sensors on one grid: values by id (n, 3), kinds, frames, dt [s], t0 [ns]."""
    meas = {sid: s for (k, sid), s in bs.measured.items() if k in KINDS}
    if not meas:
        raise ValueError("the bag has no measured accelerometer or gnss topic")
    best = max(meas.values(), key=lambda s: len(s.t_ns))
    if len(best.t_ns) < 32:
        raise ValueError(f"{best.topic}: only {len(best.t_ns)} samples")
    dt = int(np.median(np.diff(best.t_ns)))
    if dt <= 0:
        raise ValueError(f"{best.topic}: non-increasing stamps")
    t0 = min(int(s.t_ns[0]) for s in meas.values())
    n = (max(int(s.t_ns[-1]) for s in meas.values()) - t0) // dt + 1
    vals = {sid: to_grid(s, t0, dt, n) for sid, s in sorted(meas.items())}
    pred = {sid: to_grid(s, t0, dt, n) for (k, sid), s in bs.predicted.items() if k in KINDS and sid in vals}
    kinds = {sid: s.kind for sid, s in meas.items()}
    frames = {sid: s.frame for sid, s in meas.items()}
    return {**{f"m/{k}": v for k, v in vals.items()}, **{f"p/{k}": v for k, v in pred.items()}}, kinds, \
        frames, dt * 1e-9, t0


def _bag_config(label: str, sha256: str | None, notes: list[str]) -> str | None:
    """The bag's twin config by its provenance label (relative to the package's share folder, e.g.
    ``config/twin.yaml``, whatever the working directory; else relative to it); a note when it is missing
    or its content is not the one that made the bag (SHA-256)."""
    try:
        path = share_path(label)
    except FileNotFoundError:
        path = Path(label)
    if not path.is_file():
        notes.append(f"the bag's twin config {label!r} is not found (share folders, working directory): "
                     "the model is its bridge without wind (give --config)")
        return None
    if sha256 and hashlib.sha256(path.read_bytes()).hexdigest() != sha256:
        notes.append(f"{path}: not the content that made the bag (SHA-256 differs); used as the model")
    return str(path)


def _model_parts(args, bs, notes: list[str]) -> tuple[dict, Any, str]:
    """(parts, storm or None, what) of the model: twin config (with its mean wind) or a bridge alone."""
    params = {}
    if "sample_parameters" in bs.provenance:
        try:
            params = json.loads(bs.provenance["sample_parameters"])
        except ValueError:
            params = {}
    cfg_path = args.config or (params.get("twin_config") if not args.bridge else None)
    if cfg_path and not args.config:
        cfg_path = _bag_config(str(cfg_path), bs.provenance.get("config_sha256"), notes)
    if cfg_path and Path(cfg_path).exists():
        cfg = load_twin_config(cfg_path)
        if params and not args.config:
            cfg = cfg.replace(seed=int(params.get("seed", cfg.seed)))
        if args.n_modes:
            cfg = cfg.replace(n_modes=int(args.n_modes))
        L = build_layout(cfg)
        st = StructureStage(cfg, L)
        return twin_parts(st), storm_of(cfg, L), f"twin config {cfg_path} (bridge {cfg.bridge}, U = " \
            f"{cfg.wind.get('U')} m/s)"
    bridge = args.bridge or (bs.description or {}).get("bridge_id")
    if not bridge:
        raise ValueError("no model: the bag names no twin config or bridge; give --config or --bridge")
    modal = modal_model_of(str(bridge), int(args.n_modes or 100))
    return {"modal": modal}, None, f"bridge {bridge} without wind (flat load model, level fitted)"


def _sensors(bridge, kinds: dict[str, str], data: dict[str, np.ndarray]) -> tuple[list, list[str]]:
    """Bridge sensors measured in the bag (live ones), and notes on the rest."""
    by_id = {s.id: s for s in bridge.sensors}
    out, notes = [], []
    for sid, kind in sorted(kinds.items()):
        v = data[f"m/{sid}"]
        if sid not in by_id:
            notes.append(f"{sid}: not a sensor of bridge {bridge.id}, left out")
        elif by_id[sid].kind != kind:
            notes.append(f"{sid}: a {by_id[sid].kind} in the bridge file but a {kind} topic, left out")
        elif not np.isfinite(v).any() or np.nanstd(v, axis=0).max() == 0:
            notes.append(f"{sid}: dead channel (no finite, varying sample), left out")
        else:
            out.append(by_id[sid])
    return out, notes


def _measurements(model, data: dict[str, np.ndarray]) -> np.ndarray:
    """(n, m) channels of the model: record means removed, axes the bag has not (all NaN) stay NaN."""
    y = np.column_stack([data[f"m/{c.sensor}"][:, c.axis] for c in model.channels])
    with np.errstate(invalid="ignore"):
        return y - np.nanmean(y, axis=0)


def _skip(args, n_t: int, dt: float) -> int:
    """Samples left out of the scores at the start: ``--skip-start-s``, or the measured start-up
    :data:`~skewwind_ros.estimation.kalman.START_UP_S` but at most a tenth of the record."""
    if args.skip_start_s is not None:
        return int(round(args.skip_start_s / dt))
    return min(n_t // 10, int(round(START_UP_S / dt)))


def _hold_out(args, model, y, data, sid) -> dict[str, Any]:
    """Run ``model`` without sensor ``sid`` and score its channels (measured; predicted if the bag has it)."""
    chans = model.channels
    mine = np.array([c.sensor == sid for c in chans])
    live = np.isfinite(y).any(axis=0)
    keep = np.flatnonzero(~mine & live)
    kf = SteadyStateFilter(model, keep)
    res = kf.filter(y[:, keep]) if args.filter_only else kf.smooth(y[:, keep])
    rows = model.H[mine]
    est = res.x @ rows.T
    sd = kf.std(rows, smoothed=not args.filter_only)
    sd_meas = np.sqrt(sd**2 + model.R[mine])
    n_skip = _skip(args, y.shape[0], model.dt)
    truth = y[:, mine]
    sc = score_channels(est[n_skip:], truth[n_skip:], sd_meas)
    nis_dof = float(np.sum(res.nis[n_skip:]) / max(1, int(np.sum(res.m_k[n_skip:]))))
    out = {"sensor": sid, "kind": chans[int(np.flatnonzero(mine)[0])].kind, "channels": [
        {"channel": c.name, "nrmse": _f(sc["nrmse"][j]), "corr": _f(sc["corr"][j]),
         "coverage_2sigma": _f(sc["coverage"][j]), "std_measured": _f(sc["rms_truth"][j]),
         "sigma_estimate": _f(sd[j])} for j, c in enumerate(c for c in chans if c.sensor == sid)],
        "warnings": list(kf.warnings) + _diagnose(sc, [c.name for c in chans if c.sensor == sid], nis_dof),
        "skipped_start_s": n_skip * model.dt, "nis_per_dof": _f(nis_dof)}
    if f"p/{sid}" in data:
        p = data[f"p/{sid}"][:, [c.axis for c in chans if c.sensor == sid]]
        with np.errstate(invalid="ignore"):
            p = p - np.nanmean(p, axis=0)
        sp = score_channels(est[n_skip:], p[n_skip:], sd)
        for j, ch in enumerate(out["channels"]):
            ch.update({"nrmse_vs_predicted": _f(sp["nrmse"][j]),
                       "coverage_vs_predicted": _f(sp["coverage"][j])})
    out["_series"] = (est, sd_meas, truth, model.dt)
    return out


def _diagnose(sc: dict, names: list[str], nis_dof: float) -> list[str]:
    """The problems a leave-one-out run names: a held-out channel anti-correlated with its estimate from
    the others (a wrong sign or axis), one mostly outside its +-2 sigma band, and innovations of the other
    channels far from what the model states (NIS per degree of freedom beyond the tolerated model error)."""
    out = []
    for j, name in enumerate(names):
        corr, cov = sc["corr"][j], sc["coverage"][j]
        if np.isfinite(corr) and corr < ANTI_CORRELATED:
            out.append(f"{name}: anti-correlated with its estimate from the other sensors (corr {corr:.2f}): "
                       "a wrong sign or axis?")
        elif np.isfinite(cov) and cov < LOW_COVERAGE:
            out.append(f"{name}: only {cov:.0%} of its samples within the estimate's +-2 sigma: the sensor "
                       "and the model disagree there")
    tol = 1.0 + NIS_TOLERANCE
    if np.isfinite(nis_dof) and not 1.0 / tol <= nis_dof <= tol:
        out.append(f"innovations of the other channels {nis_dof:.2f} x the model's variance (tolerated "
                   f"[{1 / tol:.2f}, {tol:.2f}]): the model and the data disagree (a sensor with a wrong "
                   "sign or axis, or a model far from the data)")
    return out


def _f(x) -> float | None:
    x = float(x)
    return round(x, 4) if math.isfinite(x) else None


def _plots(out: Path, r: dict[str, Any]) -> None:
    import matplotlib  # lazy: only plots need it (0.4 s)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after matplotlib.use("Agg")
    from scipy.signal import welch  # lazy: only the PSD plot needs it

    est, sd, truth, dt = r["_series"]
    t = np.arange(est.shape[0]) * dt
    names = [c["channel"] for c in r["channels"]]
    fig, axs = plt.subplots(len(names), 1, figsize=(11, 2.2 * len(names)), sharex=True, layout="constrained")
    for ax, j in zip(np.atleast_1d(axs), range(len(names))):
        ax.fill_between(t, est[:, j] - 2 * sd[j], est[:, j] + 2 * sd[j], color="tab:orange", alpha=0.25,
                        label="estimate +- 2 sigma")
        ax.plot(t, truth[:, j], color="k", lw=0.6, label="measured (held out)")
        ax.plot(t, est[:, j], color="tab:orange", lw=0.6, label="estimate")
        ax.set_ylabel(names[j] + (" [m/s^2]" if r["kind"] == "accelerometer" else " [m]"))
    np.atleast_1d(axs)[0].legend(loc="upper right", fontsize=7)
    np.atleast_1d(axs)[-1].set_xlabel("time [s]")
    fig.savefig(out / f"timeseries_{r['sensor']}.png", dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 5), layout="constrained")
    nper = min(1024, est.shape[0])
    for j, name in enumerate(names):
        ok = np.isfinite(truth[:, j])
        if ok.sum() < nper:
            continue
        f, pm = welch(truth[ok, j], fs=1 / dt, nperseg=nper)
        _, pe = welch(est[ok, j], fs=1 / dt, nperseg=nper)
        line, = ax.loglog(f[1:], pm[1:], lw=0.8, label=f"{name} measured")
        ax.loglog(f[1:], pe[1:], lw=0.8, ls="--", color=line.get_color(), label=f"{name} estimate")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD [unit^2/Hz]")
    ax.legend(fontsize=7)
    fig.savefig(out / f"psd_{r['sensor']}.png", dpi=100)
    plt.close(fig)


def run(args) -> dict[str, Any]:
    """The whole job (module docstring); returns the summary written to estimate.json."""
    bs = read_series(args.bag)
    if bs.report is not None and bs.report.recovered == 0:
        raise ValueError(f"nothing could be read from {args.bag}")
    data, kinds, frames, dt, _t0 = _grid(bs)
    notes: list[str] = []
    parts, storm, what = _model_parts(args, bs, notes)
    modal = parts["modal"]
    sensors, sensor_notes = _sensors(modal.bridge, kinds, data)
    notes += sensor_notes
    for d in (bs.description or {}).get("sensors", []):  # described by an import, never published
        if isinstance(d, dict) and d.get("kind") in KINDS and d.get("id") not in kinds:
            notes.append(f"{d.get('id')}: no samples in the bag (dead channel), left out")
    if len(sensors) < 2:
        raise ValueError(f"{len(sensors)} usable sensor(s) in the bag: leave-one-out needs at least 2 "
                         f"({notes})")
    synth = ((bs.description or {}).get("synthetic") or {}).get("noise_std") or {}
    noise = {**NOISE, **{k: float(v) for k, v in synth.items() if k in NOISE}}
    noise.update({k: v for k, v in (("accelerometer", args.noise_acc), ("gnss", args.noise_gnss)) if v})
    gframes = {frames[s.id] for s in sensors if s.kind == "gnss"}
    disp_frame = "Gs" if gframes <= {"bridge", ""} else "sensor"
    load = base_load_model(parts, storm)
    make = model_factory(parts, load, sensors, dt, noise, args.variant, args.tau_s, disp_frame)
    model = make(1.0)
    y = _measurements(model, data)
    if args.skip_start_s is not None and _skip(args, y.shape[0], dt) > y.shape[0] - 32:
        raise ValueError(f"--skip-start-s {args.skip_start_s:g}: the record is {y.shape[0] * dt:.1f} s long")
    live = np.flatnonzero(np.isfinite(y).any(axis=0))
    if args.variant == "unknown-input":  # its limit first, named (DetectabilityError), before any fit
        steady_state_gain(model, live)
    scale = 1.0 if storm is not None else fitted_scale(make, y[:, live], live)
    if scale != 1.0:
        model = make(scale)  # one model (discretisation, stationary covariance) for every hold-out
    targets = [s.id for s in sensors] if args.hold_out == "all" else [args.hold_out]
    unknown = [t for t in targets if t not in {s.id for s in sensors}]
    if unknown:
        raise ValueError(f"--hold-out {unknown[0]}: not a live measured sensor of the bag "
                         f"({', '.join(s.id for s in sensors)})")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for sid in targets:
        r = _hold_out(args, model, y, data, sid)
        if not args.no_plots:
            _plots(out, r)
        r.pop("_series")
        results.append(r)
    summary = {"bag": str(args.bag), "model": what, "variant": args.variant, "tau_s": _f(args.tau_s)
               if math.isfinite(args.tau_s) else "inf", "n_modes": int(modal.n_modes), "dt_s": dt,
               "load_rule": load.rule, "load_scale": scale, "noise_std": noise,
               "estimate": "filtered" if args.filter_only else "smoothed", "notes": notes,
               "hold_out": results}
    (out / "estimate.json").write_text(json.dumps(summary, indent=1))
    return summary


def _print(summary: dict[str, Any]) -> None:
    print(f"model: {summary['model']}; variant {summary['variant']}, load scale {summary['load_scale']:.3g}")
    for n in summary["notes"]:
        print(f"  note: {n}")
    print(f"{'channel':<12} {'NRMSE':>7} {'corr':>6} {'cov2s':>6}")
    for r in summary["hold_out"]:
        for c in r["channels"]:
            cells = [c["nrmse"], c["corr"], c["coverage_2sigma"]]
            print(f"{c['channel']:<12} " + " ".join(f"{v:>6.3f}" if v is not None else f"{'-':>6}"
                                                    for v in cells))
        for w in r["warnings"]:
            print(f"  warning ({r['sensor']}): {w}")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.bridge:
        load_bridge(args.bridge)  # a bad bridge is a one-line user error before the bag is read
    try:
        summary = run(args)
    except (ValueError, FileNotFoundError, NotADirectoryError) as exc:
        return report("skewwind estimate", exc)
    if args.json:
        json.dump(summary, sys.stdout, indent=1)
        print()
    else:
        _print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
