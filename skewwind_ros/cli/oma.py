"""Operational modal analysis (SSI-cov) of a bag or field recording: modes (JSON), stabilisation, shapes."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
from typing import Any

import numpy as np

from skewwind_ros.bag.import_field import UNITS, load_sidecar, load_table
from skewwind_ros.bag.series import read_series, to_grid
from skewwind_ros.cli._args import Parser, number, positive_float, positive_int, report
from skewwind_ros.identification.efdd import efdd
from skewwind_ros.identification.fdd import identify_frequencies
from skewwind_ros.identification.oma import identify_modes

AXES = "xyz"


def _from_bag(path: Path, axes: str) -> tuple[np.ndarray, float, list[str], dict[str, Any]]:
    """Accelerometer channels of a bag on one grid: (y (n, c) [m/s^2], fs [Hz], names, sensor info)."""
    bs = read_series(path)
    if bs.report is not None and bs.report.recovered == 0:
        raise ValueError(f"nothing could be read from {path}")
    acc = {sid: s for (k, sid), s in sorted(bs.measured.items()) if k == "accelerometer"}
    if not acc:
        raise ValueError(f"{path}: no measured accelerometer topic: nothing to identify")
    best = max(acc.values(), key=lambda s: len(s.t_ns))
    if len(best.t_ns) < 16:
        raise ValueError(f"{best.topic}: only {len(best.t_ns)} samples")
    dt = int(np.median(np.diff(best.t_ns)))
    if dt <= 0:
        raise ValueError(f"{best.topic}: non-increasing stamps")
    t0 = min(int(s.t_ns[0]) for s in acc.values())
    n = (max(int(s.t_ns[-1]) for s in acc.values()) - t0) // dt + 1
    desc = {s.get("id"): s for s in (bs.description or {}).get("sensors", []) if isinstance(s, dict)}
    cols, names, info = [], [], {}
    for sid, s in acc.items():
        g = to_grid(s, t0, dt, n)
        d = desc.get(sid, {})
        label = str(d.get("source_name") or sid)
        info[label] = {"topic": s.topic, "position_m": d.get("position_m")}
        for a in axes:
            cols.append(g[:, AXES.index(a)])
            names.append(f"{label}/{a}")
    for sid, d in desc.items():  # a sensor the import described but could not publish (all NaN)
        if d.get("kind") == "accelerometer" and sid not in acc:
            label = str(d.get("source_name") or sid)
            info[label] = {"topic": d.get("topic"), "position_m": d.get("position_m"),
                           "note": "no samples in the bag (dead channel)"}
            names += [f"{label}/{a}" for a in axes]
            cols += [np.full(n, np.nan) for _a in axes]
    return np.column_stack(cols), 1e9 / dt, names, info


def _from_file(path: Path, sidecar: Path, axes: str) -> tuple[np.ndarray, float, list[str], dict[str, Any]]:
    """Acceleration channels of a field recording (the import's sidecar format), in SI."""
    sc = load_sidecar(sidecar)
    chans = [c for c in sc["channels"] if c["quantity"] == "acceleration"
             and str(c.get("component", "")).lower() in axes]
    if not chans:
        raise ValueError(f"sidecar {sidecar}: no acceleration channel with a component in {axes!r}")
    tk = sc.get("time_key", "t")
    cols = load_table(path, [tk] + [c["key"] for c in chans])
    missing = [c["key"] for c in chans if c["key"] not in cols]
    if missing:
        raise ValueError(f"{path}: channels {missing} of the sidecar are not in the data file")
    if tk in cols and len(cols[tk]) > 1:
        fs = 1.0 / float(np.median(np.diff(cols[tk])))
    elif sc.get("samplerate_Hz"):
        fs = float(sc["samplerate_Hz"])
    else:
        raise ValueError(f"{path}: no time column {tk!r} and no samplerate_Hz in the sidecar")
    y = np.column_stack([cols[c["key"]] * UNITS["acceleration"][c["unit"]] for c in chans])
    names = [f"{c['sensor']}/{str(c['component']).lower()}" for c in chans]
    info = {str(c["sensor"]): {"position_m": c.get("position_m")} for c in chans}
    return y, fs, names, info


def plot_stabilisation(res: Any, path: Path, fdd: tuple[np.ndarray, np.ndarray] | None, title: str) -> Path:
    """Stabilisation diagram (poles by order over frequency; stable ones, and the modes' clusters in
    colour), with the first singular value of the CSD matrix (FDD) behind it, as PNG."""
    import matplotlib  # lazy: measured import cost (0.4 s with pyplot), only plots need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after matplotlib.use("Agg")

    p = res.poles
    fig, ax = plt.subplots(figsize=(11, 6), layout="constrained")
    ax.plot(p.f_hz[~p.stable], p.order[~p.stable], ".", ms=2, color="0.75", label="pole")
    ax.plot(p.f_hz[p.stable], p.order[p.stable], "x", ms=3, color="0.35", label="stable pole")
    cmap = plt.get_cmap("tab10")
    for k, m in enumerate(res.modes):
        sel = res.cluster_of == k
        ax.plot(p.f_hz[sel], p.order[sel], "o", ms=4, mfc="none", color=cmap(k % 10))
        ax.axvline(m.f_hz, color=cmap(k % 10), lw=0.8)
        if math.isfinite(m.f_std_hz):
            ax.axvspan(m.f_hz - 2 * m.f_std_hz, m.f_hz + 2 * m.f_std_hz, color=cmap(k % 10), alpha=0.15)
        ax.text(m.f_hz, p.orders[-1] * 1.02, f"{m.f_hz:.3f}", rotation=90, fontsize=7, ha="center",
                va="bottom", color=cmap(k % 10))
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("model order")
    ax.set_ylim(0, p.orders[-1] * 1.12)
    if fdd is not None:
        f, s1 = fdd
        ax2 = ax.twinx()
        ax2.semilogy(f, s1, color="tab:blue", lw=0.8, alpha=0.6)
        ax2.set_ylabel("FDD: first singular value of the normalised CSD [1/Hz]", color="tab:blue")
    ax.set_xlim(res.f_range if res.f_range is not None else (0, res.fs / 2))
    ax.set_title(title + "  (shaded: f +- 2 standard uncertainties, jackknife)", fontsize=9)
    ax.legend(loc="lower right", fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_shapes(out: dict[str, Any], path: Path, n_plot: int = 12) -> Path:
    """The identified mode shapes at the sensors (real part, rotated to the largest component; one line per
    axis over the sensors' X position [m], or their order when no position is known), as PNG."""
    import matplotlib  # lazy: measured import cost (0.4 s with pyplot), only plots need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after matplotlib.use("Agg")

    modes = out["modes"][:n_plot]
    ncol = 3
    nrow = max(1, (len(modes) + ncol - 1) // ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(12, 2.6 * nrow), layout="constrained", squeeze=False)
    sensors = list(dict.fromkeys(c.split("/")[0] for c in out["channels"]))
    pos = [(out["sensors"].get(s) or {}).get("position_m") for s in sensors]
    xs = [p[0] for p in pos] if all(p is not None for p in pos) else list(range(len(sensors)))
    order = np.argsort(xs)
    for ax, (k, m) in zip(axs.flat, enumerate(modes)):
        for a in sorted({c.split("/")[1] for c in out["channels"] if "/" in c}):
            v = [m["shape"].get(f"{s}/{a}", [np.nan, np.nan])[0] for s in sensors]
            ax.plot(np.asarray(xs)[order], np.asarray(v)[order], "o-", ms=3, lw=1, label=a)
        ax.axhline(0, color="k", lw=0.5)
        u = "" if m["f_std_hz"] is None else f" +- {m['f_std_hz']:.4f}"
        ax.set_title(f"mode {k + 1}: {m['f_hz']:.4f}{u} Hz, zeta {100 * m['zeta']:.2f} %, MPC {m['mpc']:.2f}",
                     fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6)
    for ax in list(axs.flat)[len(modes):]:
        ax.axis("off")
    fig.supxlabel("sensor X position [m]" if xs != list(range(len(sensors))) else "sensor", fontsize=8)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _parser() -> Parser:
    ap = Parser(prog="skewwind oma", description=__doc__)
    ap.add_argument("source", help="bag folder / .mcap, or a field recording (.npz, .csv, .mat) + sidecar")
    ap.add_argument("--sidecar", help="sidecar JSON of a field recording (default: the file with .json)")
    ap.add_argument("-o", "--output", help="output folder (default: <source>_oma)")
    ap.add_argument("--axes", default="yz", help="sensor axes to use, any of x, y, z (default yz)")
    ap.add_argument("--fmin", type=number(float, ge=0, unit="Hz"), default=0.0, help="band low end [Hz]")
    ap.add_argument("--fmax", type=positive_float, default=None,
                    help="band high end [Hz] (default 0.99 fs/2)")
    ap.add_argument("--max-order", type=number(int, ge=2), default=60,
                    help="largest model order (default 60)")
    ap.add_argument("--block-rows", type=number(int, ge=2), default=None,
                    help="SSI block rows i (correlation lags up to 2i-1; default from max order and fmin)")
    ap.add_argument("--segments", type=number(int, ge=0), default=5,
                    help="contiguous blocks for the jackknife uncertainty (default 5; 0: none)")
    ap.add_argument("--zeta-max", type=number(float, gt=0, lt=1), default=0.1,
                    help="largest damping ratio kept (default 0.1; bridge modes have a few %%)")
    ap.add_argument("--min-fraction", type=number(float, gt=0, le=1), default=0.3,
                    help="a mode's poles must come from this fraction of the orders (default 0.3)")
    ap.add_argument("--nperseg", type=number(int, ge=8), default=1024, help="FDD cross-check window")
    ap.add_argument("--n-fdd", type=positive_int, default=12, help="FDD peaks (default 12)")
    ap.add_argument("--json", action="store_true", help="print the result JSON on stdout")
    return ap


def _analyse(args: argparse.Namespace) -> tuple[dict[str, Any], Any, Path, tuple | None]:
    src = Path(args.source)
    if not src.exists():
        raise FileNotFoundError(2, "No such file or directory", str(src))
    if not args.axes or set(args.axes) - set(AXES):
        raise ValueError(f"--axes {args.axes!r}: use one or more of the letters x, y, z")
    is_file = src.is_file() and src.suffix.lower() in (".npz", ".csv", ".txt", ".mat")
    if is_file:
        sidecar = Path(args.sidecar) if args.sidecar else src.with_suffix(".json")
        y, fs, names, info = _from_file(src, sidecar, args.axes)
    else:
        y, fs, names, info = _from_bag(src, args.axes)
    fmax = args.fmax if args.fmax is not None else 0.99 * fs / 2
    if fmax <= args.fmin or fmax > fs / 2:
        raise ValueError(f"band {args.fmin:g} .. {fmax:g} Hz: needs fmin < fmax <= fs/2 = {fs / 2:g} Hz")
    res = identify_modes(y, fs, names=names, block_rows=args.block_rows, max_order=args.max_order,
                         f_range=(args.fmin, fmax), zeta_max=args.zeta_max, min_fraction=args.min_fraction,
                         segments=args.segments)
    out = res.to_dict()
    out["source"] = str(src)
    out["sensors"] = info
    out["units"] = {"f_hz": "Hz", "zeta": "-", "shape": "[re, im], largest component 1",
                    "f_std_hz": "Hz, standard uncertainty", "zeta_std": "-, standard uncertainty"}
    fdd = None
    keep = [names.index(c) for c in res.channels]
    try:
        fr = identify_frequencies(y[:, keep], fs, nperseg=min(args.nperseg, len(y) // 4), n_peaks=args.n_fdd,
                                  fmin=args.fmin, fmax=fmax)
        fdd = (np.asarray(fr["f"]), np.asarray(fr["s1"]))
        out["fdd_hz"] = fr["frequencies"]
        for m in out["modes"]:
            near = min(fr["frequencies"], key=lambda f: abs(f - m["f_hz"]), default=None)
            m["fdd_nearest_hz"] = near
    except ValueError as exc:
        out["diagnostics"].append(f"FDD cross-check not possible: {exc}")
    if out["modes"]:
        _efdd_cross_check(out, y[:, keep], fs, min(args.nperseg, len(y) // 4))
    outdir = Path(args.output) if args.output else Path(str(src.resolve()) + "_oma")
    return out, res, outdir, fdd


# EFDD agrees with SSI when: frequency within 1 %, damping within a factor 1.5, shapes MAC >= 0.9
AGREE_DF, AGREE_ZETA_FACTOR, AGREE_MAC = 0.01, 1.5, 0.9


def _efdd_cross_check(out: dict[str, Any], y: np.ndarray, fs: float, nperseg: int) -> None:
    """EFDD (:mod:`~skewwind_ros.identification.efdd`) at each SSI mode: ``mode["efdd"]`` with its f, zeta,
    the differences to SSI, the MAC of the shapes and ``agrees``; a summary in ``out["efdd"]``."""
    try:
        em = efdd(y, fs, [m["f_hz"] for m in out["modes"]], nperseg=nperseg)
    except ValueError as exc:
        out["diagnostics"].append(f"EFDD cross-check not possible: {exc}")
        return
    n_ok = 0
    for m, e in zip(out["modes"], em):
        phi = np.array([complex(*m["shape"][c]) for c in out["channels"]])
        mac = float(abs(np.vdot(phi, e.phi)) ** 2 / (np.vdot(phi, phi).real * np.vdot(e.phi, e.phi).real))
        d: dict[str, Any] = {"f_hz": None, "zeta": None, "f_peak_hz": e.f_peak_hz, "mac_ssi": mac,
                             "n_bins": e.n_bins, "n_extrema": e.n_extrema}
        if math.isfinite(e.f_hz) and math.isfinite(e.zeta):
            df = (e.f_hz - m["f_hz"]) / m["f_hz"]
            ratio = e.zeta / m["zeta"]
            ok = (abs(df) <= AGREE_DF and 1 / AGREE_ZETA_FACTOR <= ratio <= AGREE_ZETA_FACTOR
                  and mac >= AGREE_MAC)
            d.update(f_hz=e.f_hz, zeta=e.zeta, df_rel=df, zeta_ratio=ratio, agrees=bool(ok))
            n_ok += ok
        else:
            d.update(agrees=False, note=e.note)
        m["efdd"] = d
    out["efdd"] = {"method": "EFDD (Brincker, Ventura and Andersen 2001), Hann-window bias divided out",
                   "nperseg": nperseg, "mac_min": 0.85,
                   "agreement_rule": f"|df| <= {AGREE_DF:.0%}, zeta ratio within 1/{AGREE_ZETA_FACTOR:g} .. "
                                     f"{AGREE_ZETA_FACTOR:g}, MAC >= {AGREE_MAC:g}",
                   "agreeing": int(n_ok), "modes": len(em)}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    prog = "skewwind oma"
    try:
        out, res, outdir, fdd = _analyse(args)
    except (ValueError, FileNotFoundError, NotADirectoryError) as exc:
        return report(prog, exc)
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / "modes.json").write_text(json.dumps(out, indent=1))
    png = plot_stabilisation(res, outdir / "stabilisation.png", fdd,
                             f"SSI-cov of {Path(args.source).name}: {len(res.channels)} channels, "
                             f"i = {res.block_rows}, orders 2..{args.max_order}")
    shapes = plot_shapes(out, outdir / "mode_shapes.png") if out["modes"] else None
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        print(f"{len(out['modes'])} modes from {len(res.channels)} channels at {res.fs:g} Hz "
              f"(uncertainty: jackknife over {res.segments} blocks):")
        for m in out["modes"]:
            fs_ = "" if m["f_std_hz"] is None else f" +- {m['f_std_hz']:.4f}"
            zs_ = "" if m["zeta_std"] is None else f" +- {m['zeta_std']:.4f}"
            e = m.get("efdd") or {}
            ef = (f"  EFDD {e['f_hz']:.4f} Hz, {e['zeta']:.4f}" + ("" if e["agrees"] else " (disagrees)")
                  if e.get("f_hz") is not None else "")
            print(f"  f = {m['f_hz']:.4f}{fs_} Hz  zeta = {m['zeta']:.4f}{zs_}  MPC {m['mpc']:.2f}  "
                  f"({m['n_poles']} orders, {m['n_segments']} blocks){ef}")
        for d in out["diagnostics"]:
            print(f"  note: {d}")
        print(f"wrote {outdir / 'modes.json'}, {png}" + (f" and {shapes}" if shapes else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
