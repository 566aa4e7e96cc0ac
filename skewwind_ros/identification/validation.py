"""Validation of the twin against measurements: predicted against measured response, channel by channel.

ROS-free (numpy, scipy). Inputs are plain arrays on one uniform time grid; a NaN marks a missing sample:
every statistic uses only the samples valid in the series it needs, and spectra average only over gap-free
windows (:func:`~skewwind_ros.identification.fdd.csd_matrix`).

Per channel (sensor id and axis) with a prediction:

* standard deviations of measured and predicted, their ratio ``std_ratio = std_predicted / std_measured``;
* peak values ``max |x - mean|``; Pearson correlation of the two series;
* one-sided PSDs [unit^2/Hz] (Welch, Hann window, 50 % overlap), their peak frequencies, and the
  magnitude-squared coherence ``|G_mp|^2 / (G_mm G_pp)``, also averaged over a frequency band;
* the same standard deviations per mean-wind-speed bin, when the record is long enough for several
  averaging windows (default 600 s).

and the natural frequencies identified from the measured accelerations
(:func:`~skewwind_ros.identification.fdd.identify_frequencies`), matched to the model's.

A bridge model against the modes identified from the recording (:func:`score_model`: ``skewwind validate
--bridge``): every identified mode paired with a model mode as the calibration pairs them
(:func:`~skewwind_ros.identification.calibration.pair_modes`: MAC and frequency distance, Hungarian), its
frequency error and MAC; the RMS frequency error and mean MAC of the pairs. Scoring the model before and
after ``skewwind calibrate`` gives the calibration's before/after on the recording.

Public names: :func:`channel_stats`, :func:`wind_bins`, :func:`validate_arrays`, :func:`score_model`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import math
from typing import Any

import numpy as np

from skewwind_ros.identification.calibration import IdentifiedModes, model_shapes, pair_modes
from skewwind_ros.identification.fdd import csd_matrix, identify_frequencies, match_frequencies
from skewwind_ros.structure.modal import ModalModel

__all__ = ["channel_stats", "wind_bins", "validate_arrays", "score_model"]


def _peak_freq(f: np.ndarray, P: np.ndarray, fmin: float) -> float | None:
    m = f >= fmin
    if not np.any(m) or not np.all(np.isfinite(P[m])):
        return None
    return float(f[m][np.argmax(P[m])])


def channel_stats(measured: np.ndarray, predicted: np.ndarray, fs: float, nperseg: int,
                  band: tuple[float, float] | None = None) -> dict[str, Any]:
    """Statistics of one channel: measured vs predicted (see module docstring).

    Parameters
    ----------
    measured, predicted : ndarray, shape (n,)
        Same grid; NaN = missing.
    fs : float
        Sample rate [Hz].
    nperseg : int
        Welch window [samples].
    band : (f_lo, f_hi), optional
        Band [Hz] of the averaged coherence (default: 1/window .. fs/4).

    Returns
    -------
    dict
        ``n_valid``, ``std_measured``, ``std_predicted``, ``std_ratio``, ``peak_measured``,
        ``peak_predicted``, ``correlation``, ``f_peak_measured``, ``f_peak_predicted``,
        ``coherence_band_mean``, ``n_windows``; and arrays ``f``, ``psd_measured``, ``psd_predicted``,
        ``coherence`` (lists). A statistic that cannot be formed is None with a reason in ``notes``.
    """
    m = np.asarray(measured, float)
    p = np.asarray(predicted, float)
    if m.shape != p.shape or m.ndim != 1:
        raise ValueError(f"measured and predicted must be 1-D of equal length, got {m.shape} and {p.shape}")
    ok = np.isfinite(m) & np.isfinite(p)
    notes: list[str] = []
    out: dict[str, Any] = {"n_valid": int(ok.sum()), "n": int(len(m)), "notes": notes}
    if ok.sum() < 2:
        notes.append("fewer than 2 samples with both measured and predicted values")
        out.update({k: None for k in ("std_measured", "std_predicted", "std_ratio", "peak_measured",
                                      "peak_predicted", "correlation")})
    else:
        mv, pv = m[ok], p[ok]
        sm, sp = float(np.std(mv, ddof=1)), float(np.std(pv, ddof=1))
        out["std_measured"], out["std_predicted"] = sm, sp
        out["std_ratio"] = sp / sm if sm > 0 else None
        if sm == 0:
            notes.append("measured series is constant: no std ratio")
        out["peak_measured"] = float(np.max(np.abs(mv - mv.mean())))
        out["peak_predicted"] = float(np.max(np.abs(pv - pv.mean())))
        out["correlation"] = float(np.corrcoef(mv, pv)[0, 1]) if sm > 0 and sp > 0 else None
    both = np.where(ok[:, None], np.stack([m, p], 1), np.nan)
    f, G, nw = csd_matrix(both, fs, nperseg)
    out["n_windows"] = nw
    if nw == 0:
        notes.append(f"no gap-free stretch of {nperseg} samples: no spectra")
        out.update({"f": [], "psd_measured": [], "psd_predicted": [], "coherence": [],
                    "f_peak_measured": None, "f_peak_predicted": None, "coherence_band_mean": None})
        return out
    Pm, Pp = G[:, 0, 0].real, G[:, 1, 1].real
    with np.errstate(invalid="ignore", divide="ignore"):
        coh = np.abs(G[:, 0, 1]) ** 2 / (Pm * Pp)
    coh = np.where(np.isfinite(coh), coh, 0.0)
    lo, hi = band if band is not None else (fs / nperseg, fs / 4)
    sel = (f >= lo) & (f <= hi)
    out.update({"f": f.tolist(), "psd_measured": Pm.tolist(), "psd_predicted": Pp.tolist(),
                "coherence": coh.tolist(), "f_peak_measured": _peak_freq(f, Pm, fs / nperseg),
                "f_peak_predicted": _peak_freq(f, Pp, fs / nperseg),
                "coherence_band_mean": float(coh[sel].mean()) if sel.any() else None,
                "coherence_band_hz": [float(lo), float(hi)]})
    return out


def wind_bins(speed: np.ndarray, fs: float, window_s: float, edges: Sequence[float]) -> list[dict[str, Any]]:
    """Non-overlapping averaging windows grouped by their mean wind speed.

    Parameters
    ----------
    speed : ndarray, shape (n,)
        Wind speed [m/s] on the grid (NaN = missing).
    fs : float
        Sample rate [Hz].
    window_s : float
        Averaging window [s] (600 s = the 10-min mean).
    edges : sequence of float
        Bin edges [m/s].

    Returns
    -------
    list of dict
        Per non-empty bin: ``lo``, ``hi``, ``windows`` (list of (start, stop) sample slices), ``U_mean``.
    """
    n = len(speed)
    w = int(round(window_s * fs))
    if w <= 0:
        raise ValueError(f"window_s must be positive, got {window_s}")
    bins: dict[int, dict[str, Any]] = {}
    for a in range(0, n - w + 1, w):
        u = speed[a:a + w]
        if np.isfinite(u).mean() < 0.5:
            continue
        um = float(np.nanmean(u))
        k = int(np.searchsorted(edges, um, side="right")) - 1
        if k < 0 or k >= len(edges) - 1:
            continue
        b = bins.setdefault(k, {"lo": float(edges[k]), "hi": float(edges[k + 1]), "windows": [], "U": []})
        b["windows"].append((a, a + w))
        b["U"].append(um)
    out = []
    for k in sorted(bins):
        b = bins[k]
        out.append({"lo": b["lo"], "hi": b["hi"], "windows": b["windows"], "U_mean": float(np.mean(b["U"]))})
    return out


def validate_arrays(t: np.ndarray, measured: Mapping[str, np.ndarray], predicted: Mapping[str, np.ndarray],
                    *, wind_speed: np.ndarray | None = None, model_frequencies: Sequence[float] | None = None,
                    nperseg: int | None = None, window_s: float = 600.0,
                    wind_edges: Sequence[float] = tuple(range(0, 62, 5)), fmax_id: float | None = None,
                    n_id: int = 6, id_method: str = "fdd", id_channels: Sequence[str] | None = None,
                    progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Compare every predicted channel with its measured one; identify frequencies from the measurements.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Uniform time grid [s].
    measured, predicted : mapping of str to ndarray, shape (n,)
        Channel name (e.g. ``"A1W/z"``) -> series; channels present in both are compared.
    wind_speed : ndarray, shape (n,), optional
        Mean-wind speed series [m/s] for the per-bin statistics.
    model_frequencies : sequence of float, optional
        The model's natural frequencies [Hz].
    nperseg : int, optional
        Welch window [samples] (default: the largest power of 2 not above n / 4, at least 64: 7 windows
        at 50 % overlap, resolution ``4 fs / n``; long-period bridges need the resolution).
    window_s : float
        Averaging window of the per-wind-bin statistics [s].
    id_channels : sequence of str, optional
        Measured acceleration channels for the identification (default: every measured channel whose
        name contains ``"/"``).
    progress : callable, optional
        ``progress(text)`` for a progress display.

    Returns
    -------
    dict
        JSON-ready report: ``channels`` (per channel: scalars and spectra), ``summary``, ``identification``,
        ``frequency_match``, ``wind_bins``.
    """
    t = np.asarray(t, float)
    fs = _grid_rate(t, measured, predicted)
    n = len(t)
    if nperseg is None:
        nperseg = int(max(64, 2 ** math.floor(math.log2(max(n / 4, 64)))))
    nperseg = min(nperseg, n)
    common = [c for c in measured if c in predicted]
    rep: dict[str, Any] = {"fs_hz": fs, "n_samples": n, "duration_s": n / fs, "nperseg": nperseg,
                           "channels": {}, "unmatched_measured": sorted(set(measured) - set(predicted)),
                           "unmatched_predicted": sorted(set(predicted) - set(measured))}
    for k, c in enumerate(common):
        if progress is not None:
            progress(f"channel {k + 1}/{len(common)}: {c}")
        rep["channels"][c] = channel_stats(measured[c], predicted[c], fs, nperseg)
    rep["summary"] = _summary(rep["channels"])
    acc_names = list(id_channels) if id_channels is not None else [c for c in measured if "/" in c]
    unknown = [c for c in acc_names if c not in measured]
    if unknown:
        raise ValueError(f"identification channels {unknown} are not measured channels")
    if acc_names:
        if progress is not None:
            progress(f"identification ({id_method}) from {len(acc_names)} channels")
        rep.update(_identification(measured, acc_names, fs, nperseg, n_id, fmax_id, id_method,
                                   model_frequencies))
    if model_frequencies is not None:
        rep["model_frequencies"] = [float(x) for x in model_frequencies]
    rep["wind_bins"] = []
    if wind_speed is not None:
        bins = wind_bins(np.asarray(wind_speed, float), fs, window_s, wind_edges)
        if sum(len(b["windows"]) for b in bins) >= 2:
            rep["wind_bins"] = [_bin_stats(b, common, measured, predicted) for b in bins]
        else:
            rep["wind_bins_note"] = (f"record shorter than two {window_s:g} s windows: no per-wind-bin "
                                     "statistics")
    return rep


def _grid_rate(t: np.ndarray, measured: Mapping[str, np.ndarray], predicted: Mapping[str, np.ndarray]
               ) -> float:
    """Sample rate [Hz] of the uniform grid ``t`` [s]; ValueError for a short or uneven grid or a channel of
    another length."""
    n = len(t)
    if n < 16:
        raise ValueError(f"time grid too short: {n} samples")
    dts = np.diff(t)
    dt = float(np.median(dts))
    if dt <= 0 or np.max(np.abs(dts - dt)) > 1e-6 * max(dt, 1e-12) + 1e-9:
        raise ValueError("time grid must be uniform and increasing")
    for name, arr in list(measured.items()) + list(predicted.items()):
        if np.shape(arr) != (n,):
            raise ValueError(f"channel {name!r} has shape {np.shape(arr)}, expected ({n},)")
    return 1.0 / dt


def _summary(channels: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Median / min / max of the std ratios and the median correlation over the compared channels."""
    ratios = [v["std_ratio"] for v in channels.values() if v.get("std_ratio") is not None]
    cors = [v["correlation"] for v in channels.values() if v.get("correlation") is not None]
    return {"channels_compared": len(channels),
            "std_ratio_median": float(np.median(ratios)) if ratios else None,
            "std_ratio_min": float(np.min(ratios)) if ratios else None,
            "std_ratio_max": float(np.max(ratios)) if ratios else None,
            "correlation_median": float(np.median(cors)) if cors else None}


def _identification(measured: Mapping[str, np.ndarray], names: Sequence[str], fs: float, nperseg: int,
                    n_id: int, fmax_id: float | None, method: str,
                    model_frequencies: Sequence[float] | None) -> dict[str, Any]:
    """``identification`` (or its ``error``) and ``frequency_match`` entries of the report."""
    try:
        ident = identify_frequencies(np.stack([measured[c] for c in names], 1), fs, nperseg, n_peaks=n_id,
                                     fmax=fmax_id, method=method)
    except ValueError as exc:
        return {"identification": {"error": str(exc)}}
    ident["channels"] = list(names)
    out: dict[str, Any] = {"identification": ident}
    if model_frequencies is not None:
        out["frequency_match"] = match_frequencies(ident["frequencies"], model_frequencies)
    return out


def _bin_stats(b: Mapping[str, Any], common: Sequence[str], measured: Mapping[str, np.ndarray],
               predicted: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """Mean standard deviations (measured, predicted, ratio) per channel over one wind bin's windows."""
    row = {"lo": b["lo"], "hi": b["hi"], "U_mean": b["U_mean"], "n_windows": len(b["windows"]),
           "channels": {}}
    for c in common:
        sm, sp = [], []
        for a, z in b["windows"]:
            mm, pp = measured[c][a:z], predicted[c][a:z]
            ok = np.isfinite(mm) & np.isfinite(pp)
            if ok.sum() > 1:
                sm.append(np.std(mm[ok], ddof=1))
                sp.append(np.std(pp[ok], ddof=1))
        if sm and np.mean(sm) > 0:
            row["channels"][c] = {"std_measured": float(np.mean(sm)), "std_predicted": float(np.mean(sp)),
                                  "std_ratio": float(np.mean(sp) / np.mean(sm))}
    return row


def score_model(modal: ModalModel, identified: IdentifiedModes, *, label: str | None = None, w_f: float = 1.0,
                mac_min: float = 0.5, df_max: float = 1.0) -> dict[str, Any]:
    """A model's modes against identified ones: the pairing of ``skewwind calibrate``, per identified mode.

    Parameters
    ----------
    modal : ModalModel
        The model (any bridge kind; its shapes are evaluated at the identified channels' sensors).
    identified : IdentifiedModes
        Modes identified from the recording (``modes.json`` of ``skewwind oma``).
    label : str, optional
        Name of the model in the report (default: the bridge id).
    w_f, mac_min, df_max : float
        Pairing cost weight and gates (:func:`~skewwind_ros.identification.calibration.pair_modes`).

    Returns
    -------
    dict
        JSON-ready: ``bridge``, ``n_modes``, ``modes`` (per identified mode: ``f_id_hz``, ``zeta_id``, and
        ``model``: its partner's 1-based ``mode``, ``class``, ``f_model_hz``, ``freq_error`` =
        (f_model - f_id) / f_id, ``mac``, ``zeta_model``; None when unpaired), ``n_pairs``,
        ``rms_freq_error``, ``max_abs_freq_error``, ``mean_mac`` (None without a pair),
        ``paired_model_hz`` (the partners' frequencies, ascending).

    Raises
    ------
    ValueError
        When no identified channel is a sensor of the model's bridge.
    """
    phi = model_shapes(modal, identified.channels)
    if not np.isfinite(phi).all(axis=1).any():
        raise ValueError(f"bridge {modal.bridge.id!r} has none of the identified channels' sensors "
                         f"({sorted({c.split('/')[0] for c in identified.channels})})")
    p = pair_modes(modal.freqs_hz, phi, identified.f_hz, identified.shapes, w_f=w_f, mac_min=mac_min,
                   df_max=df_max)
    modes = []
    for k in range(len(identified)):
        hit = np.flatnonzero(p.ident == k)
        z = identified.zeta[k]
        row: dict[str, Any] = {"f_id_hz": float(identified.f_hz[k]),
                               "zeta_id": float(z) if np.isfinite(z) else None, "model": None}
        if hit.size:
            j, m = int(hit[0]), int(p.model[hit[0]])
            row["model"] = {"mode": m + 1, "class": str(modal.classes[m]),
                            "f_model_hz": float(modal.freqs_hz[m]), "freq_error": float(p.df[j]),
                            "mac": float(p.mac[j]), "zeta_model": float(modal.zeta[m])}
        modes.append(row)
    return {"bridge": label or modal.bridge.id, "n_modes": int(modal.n_modes), "modes": modes,
            "n_pairs": len(p), "rms_freq_error": float(np.sqrt(np.mean(p.df ** 2))) if len(p) else None,
            "max_abs_freq_error": float(np.abs(p.df).max()) if len(p) else None,
            "mean_mac": float(p.mac.mean()) if len(p) else None,
            "paired_model_hz": sorted(float(modal.freqs_hz[m]) for m in p.model)}
