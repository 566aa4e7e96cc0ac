"""Automated operational modal analysis: SSI-cov, stable poles, clustering into modes, and an uncertainty
of every identified frequency and damping ratio (a jackknife over blocks of the record).

ROS-free (numpy, scipy). Pipeline (:func:`identify_modes`):

1. channels (:func:`~.quality.screen_channels`): a dead, flat, clipped channel, one with unpairable gaps
   or one a factor 9.81 off its axis group (a wrong unit) is dropped and named in ``diagnostics`` (never a
   mode made up from it); NaN gaps inside a channel stay gaps (:func:`~.ssi.output_correlations`); an RMS
   far off its group that no factor 9.81 explains is named as ambiguous and kept;
2. SSI-cov at model orders ``2, 4, ..., max_order`` (:func:`~.ssi.ssi_cov`) and the stabilisation criteria
   between consecutive orders (:func:`~.ssi.stabilisation`);
3. automatic pole selection (a mode whose period the record spans fewer than ``min_cycles`` times is
   dropped and named): agglomerative (average-linkage) clustering of the stable poles with the distance
   ``d_ab = |f_a - f_b| / max(f_a, f_b) + (1 - MAC_ab)`` (the distance of Magalhaes, Cunha and Caetano 2009,
   "Online automatic identification of the modal parameters of a long span arch bridge", Mech. Syst. Signal
   Process. 23(2), 316-329), cut at ``d_max``; a cluster counts as a mode when its poles come from at least
   ``min_fraction`` of the orders. Within a cluster one pole per order is kept (the one nearest the cluster's
   median frequency); the mode's f and zeta are the medians of those, its shape is the medoid's.
   Why not HDBSCAN (what koma uses): with a fixed, physically read threshold (2 % frequency + MAC) the result
   is deterministic and needs no extra dependency (scipy only); on the tests' 3-DOF records both find the
   same modes. HDBSCAN's density threshold adapts to the number of orders, which a simple ``min_fraction``
   does here too;
4. uncertainty: the delete-one-block jackknife (Quenouille 1956, Tukey 1958; blocks for serially correlated
   data, Kuensch 1989): the record is cut into ``K`` contiguous blocks, each replicate is SSI-cov of the
   record without one block (its correlations from the blocks' lagged-product sums,
   :func:`~.ssi.block_lag_products`, so the record is passed over once), identified the same way; each
   replicate's modes are paired with the full record's (frequency within 5 %, MAC >= 0.8), and
   ``u^2 = (K_m - 1) / K_m sum (x_k - mean)^2`` over the ``K_m`` paired replicates is the standard
   uncertainty of f and zeta (a 95 % interval: ``x +- t(0.975, K_m - 1) u``). ``uncertainty="segments"``
   keeps the older standard error ``s / sqrt(K_m)`` of K independent segment estimates, which overstates the
   full record's scatter 2-5 times on the tests' in-wind records (a segment of T/K scatters more than
   ``sqrt(K)`` times the record of T). The spread of a cluster across model orders is *not* an uncertainty
   of the estimate (the orders see the same data) and is reported separately only as ``f_spread_orders``.

Public names: :class:`Mode`, :class:`OMAResult`, :func:`cluster_poles`, :func:`identify_modes`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

from skewwind_ros.identification.quality import screen_channels
from skewwind_ros.identification.ssi import (
    Poles,
    block_lag_products,
    mac,
    mpc,
    mpd,
    poles_from_correlations,
    ssi_cov,
    stabilisation,
)

__all__ = ["Mode", "OMAResult", "cluster_poles", "identify_modes"]


@dataclass
class Mode:
    """One identified mode.

    Attributes
    ----------
    f_hz, zeta : float
        Natural frequency [Hz] and damping ratio [-] (medians over the cluster's orders, full record).
    phi : ndarray (l,) complex
        Mode shape at the channels (largest component 1).
    f_std_hz, zeta_std : float
        Standard uncertainty (jackknife over blocks, or segment statistics; NaN if fewer than 2 replicates
        found the mode).
    n_segments : int
        Replicates (jackknife) or segments in which the mode was found.
    n_poles : int
        Poles in the cluster (one per order).
    f_spread_orders_hz : float
        Standard deviation of f across the cluster's orders (a stability measure, not an uncertainty).
    mpc, mpd : float
        Modal phase collinearity [-] and mean phase deviation [rad] of ``phi``.
    """

    f_hz: float
    zeta: float
    phi: np.ndarray
    n_poles: int
    f_spread_orders_hz: float
    mpc: float
    mpd: float
    f_std_hz: float = math.nan
    zeta_std: float = math.nan
    n_segments: int = 0
    members: np.ndarray = field(default_factory=lambda: np.zeros(0, int), repr=False)

    def to_dict(self, channels: Sequence[str]) -> dict[str, Any]:
        """JSON-ready: f [Hz], zeta, their standard uncertainties, shape (real, imag) by channel."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {"f_hz": float(self.f_hz), "f_std_hz": num(self.f_std_hz), "zeta": float(self.zeta),
                "zeta_std": num(self.zeta_std), "n_segments": int(self.n_segments),
                "n_poles": int(self.n_poles),
                "f_spread_orders_hz": float(self.f_spread_orders_hz), "mpc": float(self.mpc),
                "mpd_deg": float(np.degrees(self.mpd)),
                "shape": {c: [float(p.real), float(p.imag)] for c, p in zip(channels, self.phi)}}


@dataclass
class OMAResult:
    """Modes of a record, the poles behind them and what was dropped."""

    modes: list[Mode]
    poles: Poles
    channels: list[str]
    fs: float
    block_rows: int
    segments: int
    diagnostics: list[str] = field(default_factory=list)
    cluster_of: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    f_range: tuple[float, float] | None = None
    uncertainty: str = "jackknife"

    def to_dict(self) -> dict[str, Any]:
        return {"channels": self.channels, "fs_hz": self.fs, "block_rows": self.block_rows,
                "orders": [int(o) for o in self.poles.orders], "segments": self.segments,
                "uncertainty": ("delete-one-block jackknife over K contiguous blocks"
                                if self.uncertainty == "jackknife"
                                else "standard error over K non-overlapping segments (s / sqrt(K))"),
                "modes": [m.to_dict(self.channels) for m in self.modes], "diagnostics": self.diagnostics}


def cluster_poles(poles: Poles, d_max: float = 0.05, min_fraction: float = 0.3
                  ) -> tuple[list[Mode], np.ndarray]:
    """Group the stable poles into modes (see the module docstring, step 3).

    Parameters
    ----------
    poles : Poles
        After :func:`~.ssi.stabilisation`.
    d_max : float
        Linkage cut: relative frequency difference + (1 - MAC).
    min_fraction : float
        A cluster is a mode when its poles come from at least this fraction of the computed orders.

    Returns
    -------
    modes : list of Mode
        Sorted by frequency (uncertainties not yet set).
    cluster_of : ndarray (m,) int
        Mode index of each pole (-1: not in a mode).
    """
    cluster_of = np.full(len(poles), -1)
    idx = np.flatnonzero(poles.stable)
    if len(idx) < 2:
        return [], cluster_of
    f = poles.f_hz[idx]
    D = np.abs(f[:, None] - f[None, :]) / np.maximum(f[:, None], f[None, :]) + 1 - mac(poles.phi[:, idx],
                                                                                         poles.phi[:, idx])
    D = np.clip(0.5 * (D + D.T), 0, None)
    np.fill_diagonal(D, 0.0)
    lab = fcluster(linkage(squareform(D, checks=False), method="average"), d_max, criterion="distance")
    need = max(2, int(math.ceil(min_fraction * len(poles.orders))))
    found = []
    for c in np.unique(lab):
        mem = idx[lab == c]
        if len(np.unique(poles.order[mem])) < need:
            continue
        fm = np.median(poles.f_hz[mem])
        # one pole per order: the one nearest the median frequency
        o = poles.order[mem]
        dist = np.abs(poles.f_hz[mem] - fm)
        srt = np.lexsort((dist, o))
        first = np.concatenate([[True], o[srt][1:] != o[srt][:-1]])
        mem = mem[srt][first]
        sub = np.isin(idx, mem)
        medoid = mem[np.argmin(D[np.ix_(sub, sub)].sum(axis=1))]
        phi = poles.phi[:, medoid]
        found.append(Mode(float(np.median(poles.f_hz[mem])), float(np.median(poles.zeta[mem])), phi,
                          len(mem), float(np.std(poles.f_hz[mem])), float(mpc(phi)[0]), float(mpd(phi)[0]),
                          members=mem))
    found.sort(key=lambda m: m.f_hz)
    for k, m in enumerate(found):
        cluster_of[m.members] = k
    return found, cluster_of


def _run(y: np.ndarray, fs: float, i: int, orders: Sequence[int], f_range: tuple[float, float] | None,
         zeta_max: float, names: Sequence[str], tol: tuple[float, float, float], d_max: float,
         min_fraction: float) -> tuple[list[Mode], Poles, np.ndarray]:
    p = stabilisation(ssi_cov(y, fs, i, orders, f_range=f_range, zeta_max=zeta_max, names=names), *tol)
    modes, cl = cluster_poles(p, d_max, min_fraction)
    return modes, p, cl


def identify_modes(y: np.ndarray, fs: float, *, names: Sequence[str] | None = None,
                   block_rows: int | None = None, max_order: int = 60,
                   f_range: tuple[float, float] | None = None, zeta_max: float = 0.1,
                   tol: tuple[float, float, float] = (0.01, 0.05, 0.02), d_max: float = 0.05,
                   min_fraction: float = 0.3, segments: int = 5, uncertainty: str = "jackknife",
                   min_cycles: float = 10.0) -> OMAResult:
    """Modes of an output-only record, each with a jackknife uncertainty (module docstring).

    Parameters
    ----------
    y : ndarray, shape (n, c)
        Records on a uniform grid (accelerations [m/s^2] or any one response quantity); NaN = missing.
    fs : float
        Sample rate [Hz].
    names : sequence of str, optional
        Channel names (in the JSON and the diagnostics).
    block_rows : int, optional
        SSI block rows ``i``; default: at least 20, enough for ``max_order`` (``l (i - 1) >= max_order``) and
        lags ``2 i - 1`` that span one period of ``f_range``'s lower end (if given and > 0), at most 100.
    max_order : int
        Largest model order; orders ``2, 4, ..., max_order``.
    f_range : (float, float), optional
        Frequency band [Hz] of the poles kept.
    zeta_max : float
        Largest damping ratio kept.
    tol : (float, float, float)
        Stabilisation tolerances (frequency, damping, MAC; :func:`~.ssi.stabilisation`).
    d_max, min_fraction : float
        Clustering (:func:`cluster_poles`).
    segments : int
        K contiguous blocks (segments) of the record for the uncertainty (0 or 1: none; NaN uncertainties).
    min_cycles : float
        A mode whose period the record spans fewer times than this is dropped (and named).
    uncertainty : {"jackknife", "segments"}
        ``jackknife`` (default): delete-one-block jackknife, each replicate is the record without one block
        (module docstring, step 4); ``segments``: the standard error of the K segments' own estimates.

    Returns
    -------
    OMAResult
    """
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"sample rate must be a positive number, got {fs}")
    if max_order < 2:
        raise ValueError(f"max_order must be >= 2, got {max_order}")
    if uncertainty not in ("jackknife", "segments"):
        raise ValueError(f"uncertainty must be 'jackknife' or 'segments', got {uncertainty!r}")
    nm = _names_or_default(names, y.shape[1])
    n = y.shape[0]

    def rows(l: int) -> int:
        if block_rows is not None:
            return block_rows
        i_lag = int(math.ceil(fs / f_range[0] / 2)) if f_range is not None and f_range[0] > 0 else 0
        return max(int(math.ceil(max_order / max(l, 1))) + 1, min(100, max(i_lag, 20)))

    keep, diag = screen_channels(y, nm, min_samples=max(64, n // 10), max_lag=2 * rows(len(nm)) - 1)
    y, nm = y[:, keep], [nm[k] for k in keep]
    if not nm:
        raise ValueError("no usable channel (all dead, flat, clipped or in a wrong unit): " + "; ".join(diag))
    i = rows(len(nm))
    orders = list(range(2, max_order + 1, 2))
    seg_n = n // segments if segments > 1 else 0
    if n < 8 * i:
        raise ValueError(f"record of {n} samples ({n / fs:.1f} s) is too short for {i} block rows "
                         f"(needs {8 * i} samples)")
    modes, poles, cl = _run(y, fs, i, orders, f_range, zeta_max, nm, tol, d_max, min_fraction)
    modes, cl = _drop_short(modes, cl, n / fs, min_cycles, diag)
    if not modes:
        diag.append("no stable mode found (too short, too noisy or no resonance in the band)")
    used = 0
    if seg_n >= 8 * i and modes:
        kw = dict(f_range=f_range, zeta_max=zeta_max, tol=tol, d_max=d_max, min_fraction=min_fraction)
        rep = _replicate_fn(y, fs, i, orders, nm, segments, uncertainty, kw)
        used = _pair_replicates(modes, rep, segments, uncertainty, diag)
    elif segments > 1 and modes:
        diag.append(f"segments of {seg_n} samples are too short for {i} block rows: no uncertainty")
    return OMAResult(modes, poles, nm, float(fs), i, used, diag, cl, f_range, uncertainty)


def _names_or_default(names: Sequence[str] | None, c: int) -> list[str]:
    if names is None:
        return [f"channel {k}" for k in range(c)]
    if len(names) != c:
        raise ValueError(f"{len(names)} channel names for {c} channels")
    return [str(x) for x in names]


def _drop_short(modes: list[Mode], cl: np.ndarray, T: float, min_cycles: float, diag: list[str]
                ) -> tuple[list[Mode], np.ndarray]:
    """Drop (and name) the modes whose period a record of ``T`` [s] spans fewer than ``min_cycles`` times."""
    short = [m for m in modes if m.f_hz * T < min_cycles]
    for m in short:
        diag.append(f"{m.f_hz:.4g} Hz: dropped: the record ({T:.4g} s) spans only {m.f_hz * T:.1f} of its "
                    f"periods (< {min_cycles:g}): too short to tell a mode from noise")
    if not short:
        return modes, cl
    modes = [m for m in modes if m not in short]
    cl = np.full(len(cl), -1)
    for k, m in enumerate(modes):
        cl[m.members] = k
    return modes, cl


def _replicate_fn(y: np.ndarray, fs: float, i: int, orders: Sequence[int], names: Sequence[str],
                  segments: int, uncertainty: str, kw: dict[str, Any]) -> Callable[[int], list[Mode]]:
    """The modes of replicate k: the record without block k (jackknife) or segment k alone (segments)."""
    tol, d_max, min_fraction = kw["tol"], kw["d_max"], kw["min_fraction"]
    if uncertainty == "segments":
        seg_n = len(y) // segments

        def segment(k: int) -> list[Mode]:
            return _run(y[k * seg_n:(k + 1) * seg_n], fs, i, orders, kw["f_range"], kw["zeta_max"], names,
                        tol, d_max, min_fraction)[0]
        return segment
    S, N = block_lag_products(y, 2 * i - 1, segments)
    St, Nt = S.sum(axis=0), N.sum(axis=0)

    def without(k: int) -> list[Mode]:
        Nk = Nt - N[k]
        if np.any(Nk < 2 * (2 * i - 1)):
            raise ValueError("too few finite samples without it")
        p = stabilisation(poles_from_correlations((St - S[k]) / Nk, fs, i, orders, f_range=kw["f_range"],
                                                  zeta_max=kw["zeta_max"]), *tol)
        return cluster_poles(p, d_max, min_fraction)[0]
    return without


def _pair_replicates(modes: list[Mode], replicate: Callable[[int], list[Mode]], segments: int,
                     uncertainty: str, diag: list[str]) -> int:
    """Pair each replicate's modes with ``modes`` (within 5 %, MAC >= 0.8) and set their uncertainties
    (module docstring, step 4); returns the number of replicates identified."""
    used = 0
    fs_, zs_ = [[] for _ in modes], [[] for _ in modes]
    for k in range(segments):  # a loop over replicates (a few), each one SSI run
        try:
            sm = replicate(k)
        except ValueError as exc:  # a segment mostly in a gap
            diag.append(f"segment {k + 1}/{segments}: skipped ({exc})")
            continue
        used += 1
        if not sm:
            continue
        sf = np.array([m.f_hz for m in sm])
        M = mac(np.column_stack([m.phi for m in modes]), np.column_stack([m.phi for m in sm]))
        for j, m in enumerate(modes):
            ok = (np.abs(sf - m.f_hz) / m.f_hz <= 0.05) & (M[j] >= 0.8)
            if ok.any():
                b = np.flatnonzero(ok)[np.argmin(np.abs(sf[ok] - m.f_hz))]
                fs_[j].append(sm[b].f_hz)
                zs_[j].append(sm[b].zeta)
    for j, m in enumerate(modes):
        k_m = m.n_segments = len(fs_[j])
        if k_m >= 2:
            # jackknife: (K-1)/K sum (x_(k) - mean)^2 = (K-1)^2/K s^2; segments: s^2 / K
            scale = (k_m - 1) / math.sqrt(k_m) if uncertainty == "jackknife" else 1 / math.sqrt(k_m)
            m.f_std_hz = float(np.std(fs_[j], ddof=1) * scale)
            m.zeta_std = float(np.std(zs_[j], ddof=1) * scale)
    return used
