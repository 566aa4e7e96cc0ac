"""Plots of ``skewwind run``: the sensors' time series (a readable window beside the whole record's envelope)
and their spectra, with the modal truncation frequency marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skewwind_ros.twin import RunRecord
from skewwind_ros.twin.config import TwinConfig
from skewwind_ros.twin.structure_stage import modal_of

#: The readable window of the time-series plot [s] (the newest part of the record) and the number of time
#: bins of the whole-record envelope beside it.
PLOT_WINDOW_S = 120.0
ENVELOPE_BINS = 600
_STYLES = (("tab:blue", "-"), ("tab:orange", "--"), ("tab:green", "-."), ("tab:red", ":"),
           ("tab:purple", "-"), ("tab:brown", "--"), ("tab:pink", "-."), ("tab:gray", ":"))


def window_and_envelope(t: np.ndarray, x: np.ndarray, window_s: float = PLOT_WINDOW_S,
                        n_bins: int = ENVELOPE_BINS) -> dict[str, np.ndarray]:
    """The newest ``window_s`` of a record and the min / max envelope of all of it.

    Parameters
    ----------
    t : (n,) [s], increasing
    x : (n, k)
        ``k`` channels (NaN rows, never received, are left out).

    Returns
    -------
    dict
        ``t_window`` (m,), ``x_window`` (m, k): the samples with ``t >= t[-1] - window_s``;
        ``t_bins`` (b + 1,) bin edges spanning the record in ``b = min(n_bins, n)`` equal bins,
        ``lo``, ``hi`` (b, k): the smallest and largest sample of each channel in each bin (NaN if none).
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float).reshape(t.size, -1)
    w = t >= t[-1] - window_s
    b = max(1, min(int(n_bins), t.size))
    edges = np.linspace(t[0], t[-1], b + 1)
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, b - 1)
    lo = np.full((b, x.shape[1]), np.inf)
    hi = np.full((b, x.shape[1]), -np.inf)
    ok = ~np.isnan(x)
    for c in range(x.shape[1]):  # a handful of channels; vectorised over samples
        np.minimum.at(lo[:, c], k[ok[:, c]], x[ok[:, c], c])
        np.maximum.at(hi[:, c], k[ok[:, c]], x[ok[:, c], c])
    lo[np.isinf(lo)] = np.nan
    hi[np.isinf(hi)] = np.nan
    return {"t_window": t[w], "x_window": x[w], "t_bins": edges, "lo": lo, "hi": hi}


def stack_offsets(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Means (k,) and vertical offsets (k,) that stack ``k`` channels of ``x`` (n, k) without overlap:
    channel ``c`` is drawn as ``x_c - mean_c + offset_c``, ``offset_c = c * 1.1 * max_c(range of x_c -
    mean_c)``, so the traces (and their envelopes) are separate bands, channel 0 at the bottom."""
    x = np.asarray(x, float)
    m = np.nanmean(x, axis=0)
    d = x - m
    span = float(np.nanmax(np.nanmax(d, axis=0) - np.nanmin(d, axis=0))) if x.size else 0.0
    return m, np.arange(x.shape[1]) * 1.1 * (span if span > 0 else 1.0)


def truncation_hz(cfg: TwinConfig) -> float:
    """Highest natural frequency of the twin's modal response basis (``twin.n_modes`` modes) [Hz]: above
    it the predicted spectra fall off because the modes that would respond there are not in the model."""
    return float(np.max(modal_of(cfg).freqs_hz))


def _series_panel(ax_env, ax_win, t: np.ndarray, x: np.ndarray, ids: list[str], unit: str) -> None:
    """One quantity: whole-record envelope (left) and the last window (right), channels stacked."""
    m, off = stack_offsets(x)
    ev = window_and_envelope(t, x)
    mid = 0.5 * (ev["t_bins"][1:] + ev["t_bins"][:-1])
    for c, sid in enumerate(ids):
        col, ls = _STYLES[c % len(_STYLES)]
        label = f"{sid}: mean {m[c]:.3g} {unit}, drawn +{off[c]:.2g}"
        ax_env.fill_between(mid, ev["lo"][:, c] - m[c] + off[c], ev["hi"][:, c] - m[c] + off[c], color=col,
                            alpha=0.45, lw=0, label=label)
        ax_win.plot(ev["t_window"], ev["x_window"][:, c] - m[c] + off[c], color=col, ls=ls, lw=0.8)
    ax_env.legend(fontsize=6, loc="upper left", ncol=2)
    for a in (ax_env, ax_win):
        a.grid(alpha=0.3)


def plots(rec: RunRecord, cfg: TwinConfig, out: Path) -> list[Path]:
    """Time-series and spectra PNGs (matplotlib Agg): ``timeseries.png`` shows, per quantity, the min/max
    envelope of the whole record (left) and its last :data:`PLOT_WINDOW_S` (right), sensors stacked with
    offsets and distinct colours / line styles; ``spectra.png`` marks the modal truncation frequency."""
    import matplotlib  # lazy: measured import cost (0.4 s with pyplot), only plots need it

    matplotlib.use("Agg")
    # lazy: pyplot after matplotlib.use("Agg"); scipy.signal only for these plots
    import matplotlib.pyplot as plt
    from scipy.signal import welch

    k0 = rec.n_spinup
    t = rec.t[k0:]
    s = rec.sensors[k0:]
    acc = [j for j, k in enumerate(rec.sensor_kinds) if k == "accelerometer"][:4]
    gn = [j for j, k in enumerate(rec.sensor_kinds) if k == "gnss"]
    note = "wave loads not modelled"
    rows = [(s[:, acc, 1], [rec.sensor_ids[j] for j in acc], "acc. y (Gs)", "m/s²"),
            (s[:, acc, 2], [rec.sensor_ids[j] for j in acc], "acc. z (Gs)", "m/s²"),
            (s[:, gn, 4], [rec.sensor_ids[j] for j in gn], "GNSS disp. y", "m"),
            (np.linalg.norm(rec.anemometers[k0:, :, :2], axis=2), list(rec.anemometer_ids), "wind speed",
             "m/s")]
    rows = [r for r in rows if r[1]]
    fig, ax = plt.subplots(len(rows), 2, figsize=(14, 2.9 * len(rows)), squeeze=False,
                           gridspec_kw={"width_ratios": [3, 2]})
    for i, (x, ids, what, unit) in enumerate(rows):
        _series_panel(ax[i, 0], ax[i, 1], t, x, ids, unit)
        ax[i, 0].set_ylabel(f"{what} [{unit}]\nabout the mean, stacked", fontsize=8)
    ax[0, 0].set_title(f"whole record ({t[-1] - t[0]:.0f} s): min-max envelope in {ENVELOPE_BINS} time bins",
                       fontsize=9)
    ax[0, 1].set_title(f"last {PLOT_WINDOW_S:.0f} s: every sample", fontsize=9)
    ax[-1, 0].set_xlabel("time [s]")
    ax[-1, 1].set_xlabel("time [s]")
    fig.suptitle(f"skewwind twin: {cfg.bridge}, {cfg.aero.mode} aero, U={cfg.wind.get('U')} m/s ({note})")
    fig.tight_layout()
    files = [out / "timeseries.png"]
    fig.savefig(files[0], dpi=110)
    plt.close(fig)
    fs = 1.0 / cfg.dt
    f_cut = truncation_hz(cfg)
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    acc_all = [j for j, k in enumerate(rec.sensor_kinds) if k == "accelerometer"]
    for n, j in enumerate(acc_all):
        col, ls = _STYLES[n % len(_STYLES)]
        for a, comp in zip(ax, (1, 2)):
            f, P = welch(s[:, j, comp], fs=fs, nperseg=min(4096, s.shape[0]))
            a.loglog(f[1:], P[1:], lw=0.7, color=col, ls=ls, label=rec.sensor_ids[j])
    for a, lab in zip(ax, ("lateral y", "vertical z")):
        a.axvline(f_cut, color="k", lw=1.0, ls="--")
        a.axvspan(f_cut, fs / 2, color="0.85", zorder=0,
                  label=f"above the highest retained mode ({cfg.n_modes} modes): {f_cut:.3f} Hz")
        a.set_xlabel("frequency [Hz]")
        a.set_ylabel(f"PSD acc. {lab} [(m/s²)²/Hz]")
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=6, ncol=2)
    fig.suptitle(f"acceleration spectra (Welch), {cfg.bridge} ({note}); modal truncation at {f_cut:.3f} Hz")
    fig.tight_layout()
    files.append(out / "spectra.png")
    fig.savefig(files[1], dpi=110)
    plt.close(fig)
    return files


# ----------------------------------------------------------------------------------------------- main
