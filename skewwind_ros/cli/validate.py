"""Validate the twin against a bag: predicted vs measured at every sensor, identified vs model frequencies;
with --bridge, bridge models (e.g. an approximate one and its calibrated file) against the modes identified
from the recording (--modes, the modes.json of skewwind oma): frequency errors and MACs, model by model.

Wiring only: the bag is read by ``bag/series.py``, the twin's hindcast is ``twin/hindcast.py``, the analysis
and the report are the ``identification`` capability; the bag's loss report (``bag/loss.py``) goes into the
report."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time
from typing import Any

import numpy as np

from skewwind_ros.bag.series import read_series, to_grid
from skewwind_ros.cli._args import (
    Parser,
    exit_code,
    nonneg_float,
    nonneg_int,
    number,
    positive_float,
    positive_int,
    report,
)
from skewwind_ros.identification import validate_arrays, write_report
from skewwind_ros.identification.calibration import load_identified
from skewwind_ros.identification.validation import score_model
from skewwind_ros.structure.modal import modal_model
from skewwind_ros.twin import load_twin_config
from skewwind_ros.twin.config import default_config_path
from skewwind_ros.twin.hindcast import predict_with_twin
from skewwind_ros.twin.structure_stage import modal_of

AXES = "xyz"


class _Progress:
    def __init__(self) -> None:
        self.t0 = time.monotonic()
        self.last_t = 0.0

    def stage(self, text: str, force: bool = True) -> None:
        now = time.monotonic()
        if not force and now - self.last_t < 0.25:
            return
        self.last_t = now
        end = "" if sys.stderr.isatty() else "\n"
        print(f"\r\033[K[validate {now - self.t0:6.1f} s] {text}" if end == "" else
              f"[validate {now - self.t0:6.1f} s] {text}", end=end, file=sys.stderr, flush=True)

    def frac(self, what: str) -> Any:
        def cb(k: int, n: int) -> None:
            self.stage(f"{what} {k}/{n} ({100 * k / max(n, 1):.0f} %)", force=k >= n)

        return cb

    def tenths(self, what: str) -> Any:
        """``cb(k, n)``: a "<what> k/n" line each time k/n passes another 10 % (and at the last)."""
        shown = [-1]

        def cb(k: int, n: int) -> None:
            step = 10 * k // max(n, 1)
            if step > shown[0] or k >= n:
                shown[0] = step
                self.stage(f"{what} {k}/{n}")

        return cb

    def done(self) -> None:
        print(file=sys.stderr)


def _name(kind: str, sid: str, axis: int) -> str:
    """Channel name: ``<id>/x`` (acceleration, sensor axes) or ``<id>/dx`` (GNSS displacement, Gs)."""
    return f"{sid}/{AXES[axis]}" if kind == "accelerometer" else f"{sid}/d{AXES[axis]}"


def _grid(bs: Any) -> tuple[int, int, int]:
    """(t0_ns, dt_ns, n) of the measured response sensors (median step of the densest series)."""
    resp = [s for (k, _i), s in bs.measured.items() if k in ("accelerometer", "gnss")]
    if not resp:
        raise ValueError("the bag has no measured accelerometer or gnss topic: nothing to validate")
    best = max(resp, key=lambda s: len(s.t_ns))
    if len(best.t_ns) < 16:
        raise ValueError(f"{best.topic}: only {len(best.t_ns)} samples")
    dt = int(np.median(np.diff(best.t_ns)))
    if dt <= 0:
        raise ValueError(f"{best.topic}: non-increasing stamps")
    t0 = min(int(s.t_ns[0]) for s in resp)
    t1 = max(int(s.t_ns[-1]) for s in resp)
    return t0, dt, (t1 - t0) // dt + 1


def _parser() -> Parser:
    ap = Parser(prog="skewwind validate", description=__doc__)
    ap.add_argument("bag", help="bag folder or .mcap file (measured topics; predicted ones optional)")
    ap.add_argument("-o", "--output", help="report folder (default <bag>_validation)")
    ap.add_argument("--predictions", choices=["auto", "recorded", "twin", "none"], default="auto",
                    help="recorded: the bag's /skewwind/predicted/* topics; twin: run the in-process twin on "
                         "the bag's anemometer data; none: only identify natural frequencies from the "
                         "measured accelerations; auto: recorded if present, else twin if the bag has "
                         "anemometers, else none")
    ap.add_argument("--config", help="twin config YAML (default config/twin.yaml)")
    ap.add_argument("--spinup-s", type=nonneg_float, help="discard this much at the start of a twin run [s] "
                    "(default: the config's spin-up, at most a quarter of the record)")
    ap.add_argument("--duration-s", type=positive_float, help="analyse only this much of the bag [s]")
    ap.add_argument("--nperseg", type=number(int, ge=8), help="Welch window [samples]")
    ap.add_argument("--id-method", choices=["fdd", "peak"], default="fdd")
    ap.add_argument("--n-id", type=positive_int, default=6, help="natural frequencies to identify")
    ap.add_argument("--fmax-id", type=positive_float, help="highest frequency searched [Hz]")
    ap.add_argument("--window-s", type=positive_float, default=600.0,
                    help="averaging window of wind bins [s]")
    ap.add_argument("--max-plots", type=nonneg_int, default=60, help="PSD plots to draw at most")
    ap.add_argument("--bridge", action="append", default=[],
                    help="bridge model to score against --modes: a built-in name or a bridge file (an fe "
                         "file, or the calibrated file of skewwind calibrate); repeat it (e.g. the "
                         "approximate model, then its calibrated file) for a before/after; the last one's "
                         "paired modes are the model lines of the identification plot")
    ap.add_argument("--modes", help="modes.json of skewwind oma on this recording (the modes --bridge is "
                    "scored against)")
    ap.add_argument("-n", "--n-modes", type=positive_int, default=30,
                    help="model modes of each --bridge to pair (default 30, as skewwind calibrate)")
    ap.add_argument("--json", action="store_true", help="print the summary as JSON")
    return ap


def _recorded(bs: Any, t0: int, dt: int, n: int) -> tuple[dict[str, np.ndarray], list[float] | None]:
    """Predicted channels from the bag's /skewwind/predicted/* topics, and the model frequencies its
    provenance names (sample bags)."""
    if not bs.predicted:
        raise ValueError("--predictions recorded: the bag has no /skewwind/predicted/* topic")
    predicted = {}
    for (kind, sid), s in sorted(bs.predicted.items()):
        g = to_grid(s, t0, dt, n)
        for a in range(3):
            predicted[_name(kind, sid, a)] = g[:, a]
    try:
        model_f = json.loads(bs.provenance.get("sample_parameters", "{}")).get("model_frequencies_hz")
    except (ValueError, AttributeError):
        model_f = None
    return predicted, model_f


def _hindcast(args: argparse.Namespace, bs: Any, t0: int, dt: int, n: int, pr: _Progress, info: dict
              ) -> tuple[dict[str, np.ndarray], list[float], int]:
    """Predicted channels of the in-process twin run on the bag's anemometers; model frequencies; samples
    of spin-up to discard."""
    cfg = load_twin_config(Path(args.config) if args.config else default_config_path())
    anem = {sid: (s.t_ns, s.values) for (k, sid), s in bs.measured.items() if k == "anemometer"}
    if not anem:
        raise ValueError("--predictions twin: the bag has no /skewwind/anemometer/* topic to drive the twin")
    pr.stage("building the twin")
    n_twin = int((n - 1) * dt // cfg.dt_ns) + 1
    res = predict_with_twin(cfg, anem, t0, n_twin, progress=pr.frac("twin step"))
    info.update({"twin_config": cfg.source, "twin_faults": res["faults"],
                 "missing_anemometers": res["missing_anemometers"]})
    tg = t0 + np.arange(n, dtype=np.int64) * dt
    predicted = {}
    for kind, series in (("accelerometer", res["accel_local"]), ("gnss", res["gnss"])):
        for sid, a in series.items():
            for ax in range(3):
                predicted[_name(kind, sid, ax)] = np.interp(tg, res["t_ns"], a[:, ax])
    spin = args.spinup_s if args.spinup_s is not None else min(cfg.spinup, 0.25 * n * dt / 1e9)
    skip = int(round(spin * 1e9 / dt))
    info["spinup_discarded_s"] = skip * dt / 1e9
    return predicted, res["model_frequencies_hz"], skip


def _model_frequencies(config: str | None) -> list[float] | None:
    """The twin config's modal frequencies [Hz] (None without a config)."""
    if not config:
        return None

    return [float(f) for f in modal_of(load_twin_config(Path(config))).freqs_hz]


def _score_bridges(args: argparse.Namespace, pr: _Progress) -> list[dict[str, Any]]:
    """Every --bridge against the --modes (the pairing of skewwind calibrate)."""
    if not args.bridge:
        return []
    ident = load_identified(args.modes)
    scores = []
    for k, b in enumerate(args.bridge):
        pr.stage(f"bridge {k + 1}/{len(args.bridge)} {b}: modal analysis ({args.n_modes} modes) and pairing "
                 f"with {len(ident)} identified modes")
        scores.append(score_model(modal_model(b, args.n_modes), ident, label=str(b)))
    return scores


def _analyse(args: argparse.Namespace, pr: _Progress) -> tuple[dict[str, Any], dict[str, Path], str, int]:
    """Read the bag, form the predictions, compare, write the report: (report, paths, mode, id channels)."""

    scores = _score_bridges(args, pr)  # first: a bad bridge or modes file fails before the bag is read
    bs = read_series(args.bag, progress=pr.frac("decoding"))
    if bs.report is not None and bs.report.recovered == 0:
        raise ValueError(f"nothing could be read from {args.bag}")
    t0, dt, n = _grid(bs)
    if args.duration_s:
        n = min(n, int(args.duration_s * 1e9 / dt))
    mode = args.predictions
    if mode == "auto":
        has_wind = any(k == "anemometer" for k, _i in bs.measured)
        mode = "recorded" if bs.predicted else ("twin" if has_wind else "none")
    measured: dict[str, np.ndarray] = {}
    for (kind, sid), s in sorted(bs.measured.items()):
        if kind in ("accelerometer", "gnss"):
            g = to_grid(s, t0, dt, n)
            for a in range(3):
                if np.isfinite(g[:, a]).any():
                    measured[_name(kind, sid, a)] = g[:, a]
    wind = [to_grid(s, t0, dt, n) for (k, _i), s in sorted(bs.measured.items()) if k == "anemometer"]
    speed = np.nanmean(np.stack([np.linalg.norm(w, axis=1) for w in wind]), axis=0) if wind else None
    info: dict[str, Any] = {"bag": str(args.bag), "predictions": mode, "grid_dt_s": dt / 1e9}
    predicted: dict[str, np.ndarray] = {}
    skip = 0
    if mode == "recorded":
        predicted, model_f = _recorded(bs, t0, dt, n)
    elif mode == "none":
        model_f = _model_frequencies(args.config)
    else:
        predicted, model_f, skip = _hindcast(args, bs, t0, dt, n, pr, info)
    if scores:  # the plot's model lines: the last model's paired modes in the band
        f_top = args.fmax_id or 0.5e9 / dt
        model_f = [f for f in scores[-1]["paired_model_hz"] if f <= f_top]
    t = (np.arange(n - skip) * dt) / 1e9
    acc_only = [k for k in measured if "/d" not in k]
    rep = validate_arrays(t, {k: v[skip:] for k, v in measured.items()},
                          {k: v[skip:] for k, v in predicted.items()},
                          wind_speed=None if speed is None else speed[skip:], model_frequencies=model_f,
                          nperseg=args.nperseg, window_s=args.window_s, n_id=args.n_id, fmax_id=args.fmax_id,
                          id_method=args.id_method, progress=lambda x: pr.stage(x, force=False),
                          id_channels=acc_only)
    rep["info"] = info
    if scores:  # the models are scored on the modes; the FDD peaks are the cross-check, not matched again
        rep["model_scores"] = scores
        rep.pop("frequency_match", None)
    elif rep.get("frequency_match"):  # the plot shows the model modes the identified ones matched, not all
        rep["model_frequencies_all"] = rep.get("model_frequencies")
        rep["model_frequencies"] = sorted({m["f_model"] for m in rep["frequency_match"]})
    if bs.report is not None:
        rep["bag_loss"] = bs.report.loss.to_dict()
        if not bs.report.intact:
            rep["bag_damage"] = bs.report.text()
    out = Path(args.output) if args.output else Path(str(Path(args.bag).resolve()) + "_validation")
    n_psd = min(args.max_plots, sum(1 for ch in rep["channels"].values() if ch.get("f")))
    ident = rep.get("identification", {})
    pr.stage(f"writing {out}: report.json, index.html, {n_psd} PSD plot(s) of {len(rep['channels'])} "
             f"compared channels (--max-plots {args.max_plots})"
             + (", the identification plot" if "frequencies" in ident else "")
             + (" (the PSD plots are the slow part; --max-plots 0 leaves them out)" if n_psd >= 10 else ""))
    units = {k: ("m" if "/d" in k else "m/s²") for k in rep["channels"]}
    title = f"skewwind validation of {Path(args.bag).name} ({mode} predictions)"
    paths = write_report(rep, out, units=units, max_plots=args.max_plots, title=title,
                         progress=pr.tenths("PSD plot"))
    return rep, paths, mode, len(acc_only)


def _print_summary(rep: dict[str, Any], mode: str, n_acc: int, html_path: Path) -> None:
    s = rep["summary"]
    if s["channels_compared"]:
        print(f"validation ({mode} predictions): {s['channels_compared']} channels; std ratio "
              f"predicted/measured median {s['std_ratio_median']:.3f} (min {s['std_ratio_min']:.3f}, "
              f"max {s['std_ratio_max']:.3f}); correlation median {s['correlation_median']:.3f}")
    else:
        print(f"no predictions ({mode}): identification only, from {n_acc} measured channels")
    ident = rep.get("identification", {})
    if "frequencies" in ident and not rep.get("frequency_match"):
        found = ", ".join(f"{f:.4f}" for f in ident["frequencies"]) or "no clear peak"
        print(f"  identified [Hz]: {found} (resolution {ident['resolution_hz']:.4f} Hz)")
    elif "error" in ident:
        print(f"  identification: {ident['error']}")
    for m in rep.get("frequency_match") or []:
        print(f"  identified {m['f_identified']:.4f} Hz ~ model mode {m['mode']} {m['f_model']:.4f} Hz "
              f"({100 * m['rel_error']:+.1f} %)")
    if "bag_damage" in rep:
        print(f"  bag: {rep['bag_loss']['text']}")
    scores = rep.get("model_scores") or []
    if scores:
        _print_scores(scores)
    print(f"report: {html_path}")


def _print_scores(scores: list[dict[str, Any]]) -> None:
    """Per identified mode: each bridge's partner (mode, f, error, MAC); per bridge: RMS error, mean MAC."""
    head = f"{'identified f [Hz]':>17} {'zeta':>6}"
    for k, _sc in enumerate(scores):
        head += f" | {'model ' + str(k + 1) + ': mode':>14} {'f [Hz]':>7} {'error':>8} {'MAC':>4}"
    print(head)
    for i, row in enumerate(scores[0]["modes"]):
        z = row["zeta_id"]
        line = f"{row['f_id_hz']:>17.4f} {'-' if z is None else format(z, '.4f'):>6}"
        for sc in scores:
            m = sc["modes"][i]["model"]
            line += (f" | {'unpaired':>14} {'':>7} {'':>8} {'':>4}" if m is None else
                     f" | {str(m['mode']) + ' ' + m['class']:>14} {m['f_model_hz']:>7.4f} "
                     f"{100 * m['freq_error']:>+7.1f}% {m['mac']:>4.2f}")
        print(line)
    for k, sc in enumerate(scores):
        if sc["n_pairs"]:
            print(f"model {k + 1} ({sc['bridge']}): {sc['n_pairs']} of {len(sc['modes'])} identified modes "
                  f"paired, RMS frequency error {100 * sc['rms_freq_error']:.1f} % (largest "
                  f"{100 * sc['max_abs_freq_error']:.1f} %), mean MAC {sc['mean_mac']:.3f}")
        else:
            print(f"model {k + 1} ({sc['bridge']}): no identified mode paired")


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    if args.bridge and not args.modes:
        ap.error("--bridge needs --modes: the modes.json skewwind oma identified from this recording")
    if args.modes and not args.bridge:
        ap.error("--modes needs at least one --bridge to score against them")
    pr = _Progress()
    try:
        pr.stage("reading bag")
        rep, paths, mode, n_acc = _analyse(args, pr)
        pr.done()
    except (ValueError, FileNotFoundError, FloatingPointError) as exc:
        pr.done()
        return report("skewwind validate", exc, exit_code(exc))
    if args.json:
        summary = {"report": str(paths["json"]), "html": str(paths["html"]), "predictions": mode,
                   **rep["summary"], "identified_hz": rep.get("identification", {}).get("frequencies"),
                   "frequency_match": rep.get("frequency_match"), "bag_loss": rep.get("bag_loss"),
                   "model_scores": rep.get("model_scores")}
        print(json.dumps(summary, indent=1))
    else:
        _print_summary(rep, mode, n_acc, paths["html"])
    return 0
