"""Rolling-window modal tracking: SSI-cov OMA on every window of a stream of accelerations, the identified
modes paired with a model's, tracked across windows with drift statistics, each window tagged with its wind.

ROS-free (numpy, scipy). The stream is pushed in pieces (:meth:`ModalTracker.push`: sample times [s] and
values on the channels, NaN = missing); a window of ``window_s`` closes every ``hop_s`` of stream time
(plus ``late_s`` for the last samples of slower channels) and is handed out as a :class:`WindowData` (a
copy, cheap); :meth:`ModalTracker.analyse` runs the OMA on it (the expensive part: a node runs it in a worker
thread) and updates the tracks. :meth:`ModalTracker.process` does both, for offline use.

Defaults and their rule (:meth:`TrackerConfig.for_first_period`): a window of 18 first periods ``T1`` of the
bridge (whole minutes, at least 10 min) and a hop of a sixth of it: on the default bridge (``T1`` about
100 s) 30 min windows every 5 min, every sample in 6 windows. Damping scatter falls only with the record
length (roughly ``1 / sqrt(zeta omega T)``): short windows track frequencies well and damping poorly.

Per window (:meth:`ModalTracker.analyse`):

1. decimation by an integer factor ``q`` to about ``2.5 f_max`` (FIR low-pass, :func:`scipy.signal.upfirdn`;
   a decimated sample whose filter support touches a gap is a gap: NaN stays NaN, nothing is filled);
2. channels with less than ``min_coverage`` finite samples are left out (named); then
   :func:`~.oma.identify_modes` (which drops dead and flat channels with a diagnostic and raises on a record
   too short for its block rows: a diagnostic here, never a made-up mode). Block rows: lags spanning one
   period of ``f_min`` when ``l i <= max_toeplitz_rows`` allows (else capped, and said);
3. pairing with the model's modes (:class:`ReferenceModes`) by ``cost = |df| / f_model + (1 - MAC)`` on the
   channels both have, one-to-one (:func:`scipy.optimize.linear_sum_assignment`), a pair kept only within
   ``pair_rel_df_max`` and ``pair_mac_min``;
4. tracking: the window's modes are associated one-to-one with the existing tracks the same way (gates
   ``track_rel_df_max``, ``track_mac_min``, against each track's last estimate); a mode without a track
   starts one;
5. drift: each track keeps a reference (f, zeta and their uncertainties: the mean of its first
   ``confirm_windows`` windows, or of the windows it was re-based on; :mod:`~.tracks`). A window's
   estimate *drifts* when ``|f - f_ref| > drift_k sqrt(s^2 + s_ref^2)``
   and ``|f - f_ref| / f_ref > drift_min_rel_f`` (or the same for zeta with ``drift_min_rel_zeta``, when it
   is > 0: off by default, a window's damping scatters by tens of per cent and re-bases on a noisy value); a
   drift that persists for ``confirm_windows`` windows re-bases the reference on the new value (the track
   follows the new value, the drift and the re-basing are events of the track). A window without an
   uncertainty (fewer than 2 segments found the mode) is not tested;
6. wind: the mean of the anemometer samples (:meth:`ModalTracker.push_wind`, velocity vectors in ENU [m/s],
   the direction the air moves to) within the window: ``U_mps`` = length of the mean horizontal vector,
   ``direction_from`` = meteorological direction it comes from [rad, clockwise from north].

The wind tag waits for the wind (anemometers on their own topics may lag the accelerations, by stream time
or by delivery order): when a wind stream is expected (``wind=True``) or has begun, a window whose
accelerations are in is held until a wind sample at or after its end has come, so it carries every wind
sample of the window; at most until the acceleration stream is ``wind_wait_s`` (0: a hop) past the window's
closing (stamps, not wall time): then it goes with the wind it has and a diagnostic saying what is missing
(no sample at all, or the stream's last one). A wind sample older than every window still waiting for its
wind is counted (``late_wind_samples``), never silently lost.

Public names: :class:`TrackerConfig`, :class:`ReferenceModes`, :class:`WindowData`, :class:`WindowResult`,
:class:`Track`, :class:`ModalTracker`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
import math
import time
from typing import Any

import numpy as np
from scipy.signal import firwin, upfirdn

from skewwind_ros.identification.oma import Mode, identify_modes
from skewwind_ros.identification.tracks import Track, TrackSet, assign, mac_masked

__all__ = ["TrackerConfig", "ReferenceModes", "WindowData", "WindowResult", "Track", "ModalTracker"]


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)

@dataclass(frozen=True)
class TrackerConfig:
    """Settings of :class:`ModalTracker` (validated; a bad value is a ValueError naming it).

    Attributes
    ----------
    window_s, hop_s : float
        Window length and hop [s] of stream time (``hop_s <= window_s``).
    wind_wait_s : float
        The longest a window waits for its wind [s of acceleration stream past its closing]; 0: ``hop_s``
        (module docstring).
    late_s : float
        A window closes when the stream has reached ``late_s`` [s] past its end (the last samples of slower
        channels still make it).
    f_min_hz, f_max_hz : float
        Band of the modes [Hz]; ``f_max_hz = 0``: 0.4 x the sample rate (no decimation).
    max_order : int
        Largest SSI model order (orders 2, 4, ..., max_order).
    max_toeplitz_rows : int
        Cap on ``l i`` (channels x block rows): the cost of a window is one SVD of that size.
    segments : int
        Segments of a window for the uncertainty (:func:`~.oma.identify_modes`).
    zeta_max : float
        Largest damping ratio kept.
    min_coverage : float
        A channel with a smaller fraction of finite samples in a window is left out of it.
    pair_rel_df_max, pair_mac_min : float
        Gates of the pairing with the model's modes.
    track_rel_df_max, track_mac_min : float
        Gates of the association of a window's modes with the tracks.
    drift_k, drift_min_rel_f, drift_min_rel_zeta : float
        Drift test (module docstring, step 5).
    confirm_windows : int
        Consecutive drifting windows that re-base a track's reference.
    forget_windows : int
        A track seen in only one window and missed this many windows since is forgotten (a spurious mode).
    """

    window_s: float = 1800.0
    hop_s: float = 300.0
    late_s: float = 10.0
    f_min_hz: float = 0.0
    f_max_hz: float = 0.0
    max_order: int = 40
    max_toeplitz_rows: int = 600
    segments: int = 5
    zeta_max: float = 0.1
    min_coverage: float = 0.5
    pair_rel_df_max: float = 0.15
    pair_mac_min: float = 0.5
    track_rel_df_max: float = 0.1
    track_mac_min: float = 0.8
    drift_k: float = 4.0
    drift_min_rel_f: float = 0.01
    drift_min_rel_zeta: float = 0.0
    confirm_windows: int = 3
    forget_windows: int = 6
    wind_wait_s: float = 0.0

    def __post_init__(self) -> None:
        pos = ("window_s", "hop_s", "drift_k", "pair_rel_df_max", "track_rel_df_max", "zeta_max")
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"tracker: {f.name} must be a finite number, got {v!r}")
            if v < 0 or (f.name in pos and v <= 0):
                raise ValueError(f"tracker: {f.name} must be {'> 0' if f.name in pos else '>= 0'}, got {v!r}")
        if self.hop_s > self.window_s:
            raise ValueError(f"tracker: hop_s ({self.hop_s}) must be <= window_s ({self.window_s})")
        if self.f_max_hz and self.f_max_hz <= self.f_min_hz:
            raise ValueError(f"tracker: f_max_hz ({self.f_max_hz}) must be > f_min_hz ({self.f_min_hz})")
        if self.max_order < 2:
            raise ValueError(f"tracker: max_order must be >= 2, got {self.max_order}")
        for nm in ("min_coverage", "pair_mac_min", "track_mac_min"):
            if getattr(self, nm) > 1:
                raise ValueError(f"tracker: {nm} must be in [0, 1], got {getattr(self, nm)}")
        if self.confirm_windows < 1:
            raise ValueError(f"tracker: confirm_windows must be >= 1, got {self.confirm_windows}")

    @staticmethod
    def window_rule(first_period_s: float) -> tuple[float, float]:
        """(window_s, hop_s) for a bridge of first period ``first_period_s`` [s]: 18 periods rounded up to
        whole minutes, at least 600 s, and a sixth of that (100 s -> 1800 s, 300 s)."""
        if not (math.isfinite(first_period_s) and first_period_s > 0):
            raise ValueError(f"tracker: first period must be a positive number of seconds, got "
                             f"{first_period_s}")
        w = max(600.0, 60.0 * math.ceil(18.0 * first_period_s / 60.0 - 1e-9))
        return w, w / 6.0

    @classmethod
    def for_first_period(cls, first_period_s: float, **kw: Any) -> TrackerConfig:
        """The defaults of :meth:`window_rule` (and ``f_min_hz`` = half the first frequency unless given)."""
        w, h = cls.window_rule(first_period_s)
        kw.setdefault("f_min_hz", 0.5 / first_period_s)
        return cls(window_s=w, hop_s=h, **kw)


@dataclass(frozen=True)
class ReferenceModes:
    """A model's modes at the tracker's channels.

    Attributes
    ----------
    f_hz : ndarray (m,)
        Natural frequencies [Hz] (in-wind ones if the model knows them).
    phi : ndarray (c, m)
        Mode shapes at ``channels`` (real or complex; any scale).
    channels : list of str
        Channel names of the rows of ``phi`` (``<sensor>/<axis>``, as the tracker's).
    zeta : ndarray (m,), optional
        Damping ratios [-].
    labels : list of str, optional
        A name per mode (default ``mode <k>``, 1-based).
    """

    f_hz: np.ndarray
    phi: np.ndarray
    channels: list[str]
    zeta: np.ndarray | None = None
    labels: list[str] | None = None

    def __post_init__(self) -> None:
        f = np.asarray(self.f_hz, float)
        phi = np.asarray(self.phi)
        if f.ndim != 1 or phi.shape != (len(self.channels), len(f)):
            raise ValueError(f"reference modes: phi of shape {phi.shape} for {len(self.channels)} channels "
                             f"and {f.shape} frequencies")
        if not (np.all(np.isfinite(f)) and np.all(f > 0) and np.all(np.isfinite(phi))):
            raise ValueError("reference modes: frequencies must be positive and shapes finite")
        object.__setattr__(self, "f_hz", f)
        object.__setattr__(self, "phi", phi)
        if self.labels is None:
            object.__setattr__(self, "labels", [f"mode {k + 1}" for k in range(len(f))])


@dataclass
class WindowData:
    """One closed window: samples (n, c) on the stream's grid (NaN = missing), its times [s]."""

    index: int
    t_start_s: float
    t_end_s: float
    y: np.ndarray
    wind: np.ndarray  # (k, 4): t [s], ve, vn, vu [m/s] within the window
    wind_note: str = ""  # what of the expected wind is missing ('' = all of it came, or none expected)


@dataclass
class WindowResult:
    """What one window gave: its modes, their pairing and tracks, the drift flags, its wind."""

    index: int
    t_start_s: float
    t_end_s: float
    channels: list[str]
    modes: list[Mode]
    pairs: list[dict[str, Any] | None]
    track_ids: list[int]
    drift: list[dict[str, Any]]
    wind: dict[str, float] | None
    diagnostics: list[str]
    fs_hz: float
    compute_s: float = 0.0
    wind_note: str = ""  # WindowData.wind_note

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (docs/topics.md, ``/skewwind/modal/modes``)."""
        modes = []
        for m, p, tid in zip(self.modes, self.pairs, self.track_ids):
            d = m.to_dict(self.channels)
            d["track"] = tid
            d["model"] = p
            modes.append(d)
        wind = None
        if self.wind is not None:
            wind = {"U_mps": self.wind["U_mps"], "samples": self.wind["samples"],
                    "direction_from_deg": math.degrees(self.wind["direction_from"])}
        return {"window": self.index, "t_start_s": self.t_start_s, "t_end_s": self.t_end_s,
                "fs_hz": self.fs_hz, "channels": self.channels, "modes": modes, "wind": wind,
                "drift": self.drift, "diagnostics": self.diagnostics, "compute_s": round(self.compute_s, 4)}


def decimate(y: np.ndarray, q: int) -> np.ndarray:
    """Low-pass (FIR, cut-off 0.8 of the new Nyquist) and keep every ``q``-th sample; a gap stays a gap: an
    output sample whose filter support touches a NaN is NaN; those whose support runs past the record's ends
    are left out. y (n, c) -> (n // q - 8, c)."""
    if q <= 1:
        return y
    h = firwin(8 * q + 1, 0.8 / q)
    bad = ~np.isfinite(y)
    x = upfirdn(h, np.where(bad, 0.0, y), 1, q, axis=0)
    b = upfirdn(np.ones(len(h)), bad.astype(float), 1, q, axis=0) > 0.5
    d = (len(h) - 1) // 2
    lo = -(-d // q)  # output j is centred on input j q - d: keep the centred part
    n_out = len(y) // q
    x, b = x[lo:lo + n_out], b[lo:lo + n_out]
    edge = -(-d // q)  # outputs whose support runs past the record's ends: left out (not made gaps)
    return np.where(b, np.nan, x)[edge:max(edge, len(x) - edge)]


class ModalTracker:
    """Rolling-window OMA over a stream (module docstring).

    Parameters
    ----------
    channels : sequence of str
        Channel names (``<sensor>/<axis>``), the columns of the pushed samples.
    fs_hz : float
        Sample rate of the stream [Hz].
    config : TrackerConfig, optional
    reference : ReferenceModes, optional
        The model's modes to pair with.
    wind : bool
        A wind stream is expected (:meth:`push_wind`): windows wait for it from the first one (module
        docstring); without, they wait only once it has begun.
    """

    def __init__(self, channels: Sequence[str], fs_hz: float, config: TrackerConfig | None = None,
                 reference: ReferenceModes | None = None, wind: bool = False):
        if not (math.isfinite(fs_hz) and fs_hz > 0):
            raise ValueError(f"tracker: sample rate must be a positive number, got {fs_hz}")
        self.channels = [str(c) for c in channels]
        if not self.channels or len(set(self.channels)) != len(self.channels):
            raise ValueError(f"tracker: channel names must be unique and at least one, got {self.channels}")
        self.fs = float(fs_hz)
        self.cfg = config or TrackerConfig()
        self.c = len(self.channels)
        self.nw = int(round(self.cfg.window_s * self.fs))
        self.nh = max(1, int(round(self.cfg.hop_s * self.fs)))
        self.nlate = int(round(self.cfg.late_s * self.fs))
        f_max = self.cfg.f_max_hz or 0.4 * self.fs
        if f_max >= 0.5 * self.fs:
            raise ValueError(f"tracker: f_max_hz ({f_max}) must be below the Nyquist frequency "
                             f"({0.5 * self.fs})")
        self.f_band = (self.cfg.f_min_hz, f_max)
        self.q = max(1, int(self.fs // (2.5 * f_max)))
        if self.nw // self.q < 64:
            raise ValueError(f"tracker: a window of {self.cfg.window_s} s has {self.nw // self.q} samples "
                             "after decimation: too short for an OMA (>= 64)")
        self.reference = reference
        self._ref_rows = None
        if reference is not None:
            idx = {c: k for k, c in enumerate(reference.channels)}
            rows = np.full((self.c, len(reference.f_hz)), np.nan, complex)
            for k, ch in enumerate(self.channels):
                if ch in idx:
                    rows[k] = reference.phi[idx[ch]]
            self._ref_rows = rows
        self.L = self.nw + self.nlate + self.nh
        self.buf = np.full((self.L, self.c), np.nan)
        self.k0: int | None = None      # absolute sample index of buffer row 0 (the next window's start)
        self.t_origin: float | None = None
        self.k_latest = -1
        self.windows_closed = 0
        self.late_samples = 0
        self.empty_windows = 0
        self.trackset = TrackSet(self.cfg)
        self._wind: list[np.ndarray] = []
        self._t_wind: float | None = None  # latest anemometer sample time [s] (None: no wind stream)
        self.wind_expected = bool(wind)
        self.nwait = int(round((self.cfg.wind_wait_s or self.cfg.hop_s) * self.fs))
        self._held: list[WindowData] = []  # closed for the accelerations, waiting for their wind
        self.late_wind_samples = 0
        self.windows_short_of_wind = 0

    # ------------------------------------------------------------------------------------------ buffering
    def _k(self, t: np.ndarray) -> np.ndarray:
        if self.t_origin is None:
            self.t_origin = float(np.min(t))
            self.k0 = 0
        return np.rint((np.asarray(t, float) - self.t_origin) * self.fs).astype(np.int64)

    def push(self, t_s: Sequence[float], y: np.ndarray, columns: Sequence[int] | None = None
             ) -> list[WindowData]:
        """Add samples; return the windows this closed (oldest first).

        Parameters
        ----------
        t_s : (n,) sample times [s] (any order; rounded to the grid of ``fs_hz``).
        y : (n, k) values [m/s^2] of ``columns`` (default all channels); NaN = missing.
        columns : indices of the channels ``y`` holds.

        A sample older than the window being filled is dropped and counted (``late_samples``); a non-finite
        time is dropped the same way.
        """
        t = np.asarray(t_s, float).ravel()
        if len(t) == 0:
            return []
        y = np.asarray(y, float).reshape(len(t), -1)
        cols = np.arange(self.c) if columns is None else np.asarray(columns, int)
        if y.shape[1] != len(cols):
            raise ValueError(f"tracker: {y.shape[1]} values per sample for {len(cols)} columns")
        ok_t = np.isfinite(t)
        if not ok_t.all():
            self.late_samples += int((~ok_t).sum())
            t, y = t[ok_t], y[ok_t]
        if len(t) == 0:
            return []
        k = self._k(t)
        out: list[WindowData] = []
        order = np.argsort(k, kind="stable")
        k, y = k[order], y[order]
        start = 0
        while start < len(k):
            rel = k[start:] - self.k0
            fit = int(np.searchsorted(rel, self.L))  # samples that fit the buffer now
            self._write(rel[:fit], cols, y[start:start + fit])
            if fit:
                self.k_latest = max(self.k_latest, int(k[start + fit - 1]))
            start += fit
            out += self._close(upto=int(k[start]) if start < len(k) else None)
        return out

    def _write(self, rel: np.ndarray, cols: np.ndarray, y: np.ndarray) -> None:
        late = rel < 0
        if late.any():
            self.late_samples += int(late.sum())
            rel, y = rel[~late], y[~late]
        if len(rel):  # NaN = missing: never overwrites a value another push wrote for the same sample
            r, c = np.nonzero(np.isfinite(y))
            self.buf[rel[r], cols[c]] = y[r, c]

    def _close(self, upto: int | None) -> list[WindowData]:
        """Close every window the stream has passed; ``upto``: a sample index that must fit afterwards."""
        out: list[WindowData] = []
        if self.k0 is None:
            return out
        while self.k_latest - self.k0 >= self.nw + self.nlate or \
                (upto is not None and upto - self.k0 >= self.L):
            if upto is not None and upto - self.k0 >= self.L + self.nw + self.nh and \
                    not np.isfinite(self.buf).any():  # a long jump over an empty buffer: skip ahead
                hops = (upto - self.k0 - self.nw) // self.nh
                self.k0 += hops * self.nh
                self.empty_windows += hops
                continue
            w = self._window()
            if w is not None:
                self._held.append(w)
            self.buf[:-self.nh] = self.buf[self.nh:]
            self.buf[-self.nh:] = np.nan
            self.k0 += self.nh
        return self._release(max(self.k_latest, -1 if upto is None else upto))

    def _release(self, k_now: int) -> list[WindowData]:
        """The held windows (oldest first) whose wind is in, or that waited their longest (module docstring),
        tagged with their wind; ``k_now``: the acceleration stream's sample index."""
        out: list[WindowData] = []
        waits = self.wind_expected or self._t_wind is not None
        while self._held:
            w = self._held[0]
            k_end = int(round((w.t_end_s - self.t_origin) * self.fs))
            passed = self._t_wind is not None and self._t_wind >= w.t_end_s - 1.0 / self.fs
            if waits and not passed and k_now - k_end < self.nlate + self.nwait:
                break
            out.append(self._held.pop(0))
            self._tag(w, passed or not waits)
        return out

    def _tag(self, w: WindowData, complete: bool) -> None:
        """Attach the wind samples within ``w`` (a note when some are missing) and forget those no later
        window needs."""
        if self._wind:
            W = np.concatenate(self._wind)
            w.wind = W[(W[:, 0] >= w.t_start_s) & (W[:, 0] < w.t_end_s)]
            self._wind = [W[W[:, 0] >= w.t_start_s + self.nh / self.fs]]
        if complete:
            return
        self.windows_short_of_wind += 1
        wait = f"waited {(self.nlate + self.nwait) / self.fs:g} s of stream past the window's end"
        if not len(w.wind):
            began = "has not begun" if self._t_wind is None else f"ends at {self._t_wind:.1f} s"
            w.wind_note = f"wind: no anemometer sample within the window (the wind stream {began}; {wait})"
        else:
            w.wind_note = (f"wind: the anemometer samples end at {self._t_wind:.1f} s, before the window's "
                           f"end ({w.t_end_s:.1f} s): the mean of {len(w.wind)} samples ({wait})")

    def _window(self) -> WindowData | None:
        y = self.buf[:self.nw].copy()
        idx = self.windows_closed
        self.windows_closed += 1
        if not np.isfinite(y).any():
            self.empty_windows += 1
            return None
        t0 = self.t_origin + self.k0 / self.fs
        t1 = t0 + self.nw / self.fs
        return WindowData(idx, t0, t1, y, np.zeros((0, 4)))

    def push_wind(self, t_s: Sequence[float], v_enu: np.ndarray) -> list[WindowData]:
        """Add anemometer samples: times [s] (n,), wind velocity vectors (n, 3) East/North/Up [m/s] (the
        direction the air moves to); non-finite samples are left out. Returns the windows these samples let
        go (oldest first: they waited for their wind, module docstring); a sample older than every window
        still waiting for its wind is counted (``late_wind_samples``) and left out."""
        t = np.asarray(t_s, float).ravel()
        v = np.asarray(v_enu, float).reshape(len(t), 3)
        ok = np.isfinite(t) & np.all(np.isfinite(v), axis=1)
        if self.t_origin is not None:
            t_first = self._held[0].t_start_s if self._held else self.t_origin + self.k0 / self.fs
            late = ok & (t < t_first)
            self.late_wind_samples += int(late.sum())
            ok &= ~late
        if ok.any():
            self._wind.append(np.column_stack([t[ok], v[ok]]))
            self._t_wind = max(self._t_wind or -math.inf, float(t[ok].max()))
        return self._close(upto=None)

    # ------------------------------------------------------------------------------------------- analysis
    def analyse(self, w: WindowData) -> WindowResult:
        """OMA of one window, pairing, tracking, drift (module docstring, steps 1-6)."""
        t_start = time.perf_counter()
        diag: list[str] = [w.wind_note] if w.wind_note else []
        fs = self.fs / self.q
        y = decimate(w.y, self.q)
        cov = np.isfinite(y).mean(axis=0)
        keep = np.flatnonzero(cov >= max(self.cfg.min_coverage, 1e-12))
        for k in np.flatnonzero(cov < max(self.cfg.min_coverage, 1e-12)):
            diag.append(f"{self.channels[k]}: left out: {100 * cov[k]:.0f} % of the window's samples "
                        f"(< {100 * self.cfg.min_coverage:.0f} %)")
        modes: list[Mode] = []
        used: list[int] = []
        if len(keep):
            l = len(keep)
            f_lo = self.f_band[0]
            i_lag = int(math.ceil(fs / f_lo / 2)) if f_lo > 0 else 20
            i_min = int(math.ceil(self.cfg.max_order / l)) + 1
            i_cap = max(i_min, self.cfg.max_toeplitz_rows // l)
            i = max(i_min, min(max(i_lag, 20), i_cap, 100))  # >= 20 as identify_modes' own rule
            if i < i_lag and f_lo > 0:
                diag.append(f"block rows capped at {i} (channels x rows <= {self.cfg.max_toeplitz_rows}): "
                            f"lags span {(2 * i - 1) / fs:.0f} s, less than one period of f_min "
                            f"({1 / f_lo:.0f} s)")
            try:
                res = identify_modes(y[:, keep], fs, names=[self.channels[k] for k in keep], block_rows=i,
                                     max_order=min(self.cfg.max_order, l * (i - 1)),
                                     f_range=(f_lo, self.f_band[1]),
                                     zeta_max=self.cfg.zeta_max, segments=self.cfg.segments)
                diag += res.diagnostics
                modes = res.modes
                name_to_k = {c: k for k, c in enumerate(self.channels)}
                used = [name_to_k[c] for c in res.channels]
            except ValueError as exc:
                diag.append(f"no OMA on this window: {exc}")
        else:
            diag.append("no OMA on this window: no channel with enough samples")
        shapes = np.full((self.c, len(modes)), np.nan, complex)
        for j, m in enumerate(modes):
            shapes[used, j] = m.phi
        pairs = self._pair(modes, shapes)
        tids, drift = self.trackset.update(w.index, 0.5 * (w.t_start_s + w.t_end_s), modes, shapes, pairs)
        wind = None
        if len(w.wind):
            vh = w.wind[:, 1:3].mean(axis=0)
            wind = {"U_mps": float(np.hypot(*vh)),
                    "direction_from": float(math.atan2(-vh[0], -vh[1]) % (2 * math.pi)),
                    "samples": int(len(w.wind))}
        for tr in self.tracks:
            if tr.history and wind is not None and tr.history[-1].get("window") == w.index:
                tr.history[-1]["U_mps"] = wind["U_mps"]
                tr.history[-1]["direction_from"] = wind["direction_from"]
        return WindowResult(w.index, w.t_start_s, w.t_end_s, [self.channels[k] for k in used], modes, pairs,
                            tids, drift, wind, diag, fs, time.perf_counter() - t_start, w.wind_note)

    def _pair(self, modes: list[Mode], shapes: np.ndarray) -> list[dict[str, Any] | None]:
        out: list[dict[str, Any] | None] = [None] * len(modes)
        ref = self.reference
        if ref is None or not modes:
            return out
        M, n = mac_masked(shapes, self._ref_rows)
        use_mac = n >= 2
        f_id = np.array([m.f_hz for m in modes])
        ok = np.where(use_mac, M >= self.cfg.pair_mac_min, True)
        M_eff = np.where(use_mac, M, 1.0)
        for a, b, _rel in assign(f_id, ref.f_hz, M_eff, ok, self.cfg.pair_rel_df_max):
            out[a] = {"mode": b, "label": ref.labels[b], "f_model_hz": float(ref.f_hz[b]),
                      "rel_error": float((f_id[a] - ref.f_hz[b]) / ref.f_hz[b]),
                      "mac": float(M[a, b]) if use_mac[a, b] else None,
                      "zeta_model": None if ref.zeta is None else float(ref.zeta[b])}
        return out

    def process(self, t_s: Sequence[float], y: np.ndarray, columns: Sequence[int] | None = None
                ) -> list[WindowResult]:
        """:meth:`push` then :meth:`analyse` of every window it closed."""
        return [self.analyse(w) for w in self.push(t_s, y, columns)]

    @property
    def windows_waiting(self) -> int:
        """Windows closed for the accelerations and still waiting for their wind (module docstring)."""
        return len(self._held)

    @property
    def tracks(self) -> list[Track]:
        """The tracks (:class:`~.tracks.Track`), oldest first."""
        return self.trackset.tracks

    def tracks_dict(self) -> dict[str, Any]:
        """JSON-ready state of every track (docs/topics.md, ``/skewwind/modal/tracks``)."""
        return {"tracks": [tr.to_dict() for tr in self.tracks], "windows": self.windows_closed,
                "empty_windows": self.empty_windows, "late_samples": self.late_samples,
                "late_wind_samples": self.late_wind_samples,
                "windows_short_of_wind": self.windows_short_of_wind}
