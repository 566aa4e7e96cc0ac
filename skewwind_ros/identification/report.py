"""The validation report on disk: ``report.json``, PNG plots (PSD overlays with coherence, the FDD curve)
and an ``index.html`` that shows them. ROS-free; matplotlib is imported only inside the plotting functions.

Public names: :func:`write_report`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import html
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_report"]


def _f3(v: Any) -> str:
    return "-" if v is None else f"{v:.3f}"


def _plain(x: float, _pos: Any = None) -> str:
    """A tick label as plain text (``0.01``, ``1e-05``): no mathtext to parse and lay out."""
    return f"{x:g}"


class _PsdFigure:
    """One figure for every PSD plot of a report: its lines get each channel's data (``set_data``).

    Cheap on purpose (39 plots of the sample bag took 115 s at load): plain-text tick labels instead of
    matplotlib's mathtext ones on the log axes, fixed margins instead of ``tight_layout``, the Agg canvas
    of a bare :class:`~matplotlib.figure.Figure` (no pyplot state), and its artists (ticks, legend, grid)
    made once.
    """

    DPI = 90

    def __init__(self) -> None:
        # lazy: measured import cost (0.4 s with pyplot), only plots need it; Figure needs no pyplot
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.ticker import FuncFormatter, NullFormatter

        self.fig = Figure(figsize=(7, 6), dpi=self.DPI)
        FigureCanvasAgg(self.fig)
        a1, a2 = self.fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
        self.fig.subplots_adjust(left=0.12, right=0.97, top=0.94, bottom=0.09, hspace=0.08)
        a1.set_xscale("log")
        a1.set_yscale("log")
        a2.set_xscale("log")
        for axis in (a1.xaxis, a1.yaxis, a2.xaxis):
            axis.set_major_formatter(FuncFormatter(_plain))
            axis.set_minor_formatter(NullFormatter())
        (self.meas,) = a1.plot([], [], label="measured", lw=1.2)
        (self.pred,) = a1.plot([], [], label="predicted", lw=1.2)
        (self.coh,) = a2.plot([], [], color="k", lw=1)
        a1.legend(loc="upper right")
        a1.grid(True, which="both", alpha=0.3)
        a2.set_ylim(0, 1.05)
        a2.set_ylabel("coherence [-]")
        a2.set_xlabel("frequency [Hz]")
        a2.grid(True, which="both", alpha=0.3)
        self.a1, self.a2 = a1, a2

    def draw(self, path: Path, name: str, ch: Mapping[str, Any], unit: str) -> None:
        """``path``: measured and predicted PSD [unit^2/Hz] and their coherence against frequency [Hz]."""
        f = np.asarray(ch["f"], dtype=float)[1:]
        pm = np.asarray(ch["psd_measured"], dtype=float)[1:]
        pp = np.asarray(ch["psd_predicted"], dtype=float)[1:]
        self.meas.set_data(f, pm)
        self.pred.set_data(f, pp)
        self.coh.set_data(f, np.asarray(ch["coherence"], dtype=float)[1:])
        ok = (f > 0) & np.isfinite(f)
        if ok.any():
            self.a2.set_xlim(f[ok].min(), f[ok].max())
        pos = np.concatenate([pm[np.isfinite(pm) & (pm > 0)], pp[np.isfinite(pp) & (pp > 0)]])
        if pos.size:  # the limits of this channel, never the previous plot's
            lo, hi = pos.min(), pos.max()
            pad = (hi / lo) ** 0.04 if hi > lo else 10.0
            self.a1.set_ylim(lo / pad, hi * pad)
        else:  # nothing positive to show on a log axis
            self.a1.set_ylim(0.1, 10.0)
        self.a1.set_ylabel(f"PSD [({unit})²/Hz]")
        ratio = ch.get("std_ratio")
        self.a1.set_title(f"{name}: std ratio {ratio:.3f}" if ratio is not None else name)
        self.fig.savefig(path, dpi=self.DPI)


def _plot_fdd(path: Path, ident: Mapping[str, Any], model: Sequence[float] | None) -> None:
    import matplotlib  # lazy: measured import cost (0.4 s with pyplot), only plots need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after matplotlib.use("Agg")
    from matplotlib.ticker import FuncFormatter, NullFormatter  # lazy: with matplotlib, only plots need it

    f, s1 = np.asarray(ident["f"]), np.asarray(ident["s1"])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(f[1:], s1[1:], lw=1, label=f"{ident['method'].upper()} first singular value (measured)")
    ax.yaxis.set_major_formatter(FuncFormatter(_plain))  # plain text: mathtext labels are slow to lay out
    ax.yaxis.set_minor_formatter(NullFormatter())
    for k, fi in enumerate(ident["frequencies"]):
        ax.axvline(fi, color="C1", ls="-", lw=1, label="identified" if k == 0 else None)
    for k, fm in enumerate(model or []):
        if fm <= f[-1]:
            ax.axvline(fm, color="C2", ls="--", lw=1, label="model" if k == 0 else None)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("s1 [-] (channels normalised)")
    ax.set_xlim(0, min(f[-1], 3 * max(ident["frequencies"] or [f[-1] / 3])))
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_report(report: Mapping[str, Any], out_dir: str | os.PathLike[str], *,
                 units: Mapping[str, str] | None = None, title: str = "skewwind validation",
                 max_plots: int = 60, progress: Callable[[int, int], None] | None = None
                 ) -> dict[str, Path]:
    """Write ``report.json``, PNGs and ``index.html`` into ``out_dir``; returns their paths by role.

    Parameters
    ----------
    report : mapping
        The comparison of :func:`~skewwind_ros.identification.validate_arrays`.
    out_dir : path
        Report folder (created).
    units : mapping, optional
        Channel -> unit of its samples (plain text, e.g. ``m/s²``; default ``m/s²``).
    title : str
        Page title.
    max_plots : int
        PSD plots drawn at most (the first channels with a spectrum).
    progress : callable, optional
        ``progress(k, n)`` after the k-th of the n PSD plots (k = 1..n), the slow part of the report.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {"json": out / "report.json"}
    out_json = dict(report)
    (out / "report.json").write_text(json.dumps(out_json, indent=1, allow_nan=False, default=float))
    todo = [(name, ch) for k, (name, ch) in enumerate(report["channels"].items())
            if k < max_plots and ch.get("f")]
    pngs = []
    fig = _PsdFigure() if todo else None
    for k, (name, ch) in enumerate(todo):
        p = out / f"psd_{name.replace('/', '_')}.png"
        fig.draw(p, name, ch, (units or {}).get(name, "m/s²"))
        pngs.append((name, p))
        if progress is not None:
            progress(k + 1, len(todo))
    ident = report.get("identification")
    if ident and "frequencies" in ident:
        _plot_fdd(out / "identification.png", ident, report.get("model_frequencies"))
        paths["identification"] = out / "identification.png"
    rows = []
    for name, ch in report["channels"].items():
        def fmt(v: Any, spec: str = ".4g") -> str:
            return "-" if v is None else format(v, spec)

        cells = [html.escape(name), fmt(ch.get("std_measured")), fmt(ch.get("std_predicted")),
                 f"<b>{fmt(ch.get('std_ratio'), '.3f')}</b>", fmt(ch.get("correlation"), ".3f"),
                 fmt(ch.get("coherence_band_mean"), ".3f"), fmt(ch.get("peak_measured")),
                 fmt(ch.get("peak_predicted")), fmt(ch.get("f_peak_measured"), ".4f"),
                 fmt(ch.get("f_peak_predicted"), ".4f"), str(ch.get("n_valid"))]
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    fm = report.get("frequency_match") or []
    frows = "".join(f"<tr><td>{m['f_identified']:.4f}</td><td>{m['mode']}</td><td>{m['f_model']:.4f}</td>"
                    f"<td>{100 * m['rel_error']:+.1f} %</td></tr>" for m in fm)
    brows = ""
    for b in report.get("wind_bins", []):
        rs = [v["std_ratio"] for v in b["channels"].values()]
        brows += (f"<tr><td>{b['lo']:g}-{b['hi']:g}</td><td>{b['U_mean']:.1f}</td><td>{b['n_windows']}</td>"
                  f"<td>{np.median(rs):.3f}</td></tr>" if rs else "")
    s = report.get("summary", {})
    imgs = "".join(f"<figure><img src='{p.name}' alt='{html.escape(n)}'><figcaption>{html.escape(n)}"
                   f"</figcaption></figure>" for n, p in pngs)
    ident_html = ""
    if "identification" in paths:
        ident_html = (f"<h2>Natural frequencies ({html.escape(ident['method'].upper())}, "
                      f"{ident['n_windows']} windows, resolution {ident['resolution_hz']:.4f} Hz)</h2>"
                      f"<img src='identification.png' alt='identification'>"
                      f"<table><tr><th>identified [Hz]</th><th>model mode</th><th>model [Hz]</th>"
                      f"<th>error</th></tr>{frows}</table>")
    elif ident and "error" in ident:
        ident_html = f"<h2>Natural frequencies</h2><p>{html.escape(ident['error'])}</p>"
    bins_html = (f"<h2>Per mean-wind bin</h2><table><tr><th>U bin [m/s]</th><th>U mean</th><th>windows</th>"
                 f"<th>median std ratio</th></tr>{brows}</table>" if brows else
                 f"<p>{html.escape(report.get('wind_bins_note', ''))}</p>")
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;margin:1.5em;max-width:1400px}}
table{{border-collapse:collapse;margin:1em 0}}
td,th{{border:1px solid #bbb;padding:3px 8px;text-align:right}}th{{background:#eee}}
figure{{display:inline-block;margin:4px}}img{{max-width:640px}}</style></head><body>
<h1>{html.escape(title)}</h1>
<p>{report['n_samples']} samples at {report['fs_hz']:g} Hz ({report['duration_s']:.0f} s); Welch window
{report['nperseg']} samples. Channels compared: {s.get('channels_compared')}; median std ratio
(predicted/measured) <b>{_f3(s.get('std_ratio_median'))}</b>; median correlation
{_f3(s.get('correlation_median'))}.</p>
<table><tr><th>channel</th><th>std meas.</th><th>std pred.</th><th>ratio</th><th>corr.</th>
<th>coh. (band)</th><th>peak meas.</th><th>peak pred.</th><th>f peak meas. [Hz]</th>
<th>f peak pred. [Hz]</th><th>n valid</th></tr>
{''.join(rows)}</table>
{ident_html}
{bins_html}
<h2>Spectra</h2>{imgs}
</body></html>"""
    (out / "index.html").write_text(page)
    paths["html"] = out / "index.html"
    return paths
