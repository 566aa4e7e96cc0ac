"""Bounded time histories for the dashboard's charts (ROS-free; numpy only).

A :class:`Series` keeps ``k`` channels of one stream (wind speed and ENU components, a sensor's three axes,
the flutter margin, U_cr and U_mean) at several resolutions, each a fixed-size ring, so memory is bounded
whatever the run length:

* the newest ``raw_cap`` samples as they came (the zoomed-in view of the last minutes);
* bins of 1 s, 10 s and 60 s (by default 30 min, 3 h and 24 h of them), each holding per channel the sample
  count, minimum, maximum and sum, so a decimated view keeps the envelope (min / max) and the mean of every
  sample it covers. A sample goes into the open 1 s bin only; a closed bin is merged into the open bin of the
  next coarser tier (O(1) per sample, plain Python floats).

:meth:`Series.query` answers ``[t0, t1]`` from the finest tier that still reaches back to ``t0`` and merges
neighbouring bins until at most ``max_points`` remain (min of mins, max of maxes, summed sums and counts).
NaN marks a missing value of a channel (not counted); ``+inf`` (no flutter below the solver's search limit)
is kept and makes its bin's mean and maximum ``+inf``. Times are message stamps [s]; a stamp before the
newest one restarts the series (a replay jumped back), as the window statistics do. A coarser tier holds
the finer tier's closed bins only, so a query answered from it lags the newest sample by at most one finer
bin (1 s at the 10 s tier, 11 s at the 60 s tier).
"""

from __future__ import annotations

from collections import deque
import math
from typing import Any

import numpy as np

from skewwind_ros.dashboard.stats import CALM_SPEED_MPS, direction_from_deg, jsonable

#: Default tiers: (bin width [s], number of bins kept): 30 min of 1 s, 3 h of 10 s, 24 h of 60 s bins.
DEFAULT_TIERS: tuple[tuple[float, int], ...] = ((1.0, 1800), (10.0, 1080), (60.0, 1440))
#: Default number of raw samples kept (the newest).
DEFAULT_RAW = 4096
#: Largest ``max_points`` a query may ask for.
MAX_POINTS = 5000


class _Tier:
    """A ring of closed bins (columns ``t0, n[k], min[k], max[k], sum[k]``) and the open bin's sums."""

    def __init__(self, width: float, cap: int, k: int):
        self.width, self.cap, self.k = float(width), int(cap), k
        self.a = np.empty((self.cap, 1 + 4 * k))
        self.head = 0  # next write row
        self.count = 0
        self.evicted = False
        self.open: list | None = None  # [bin index, n[k], mn[k], mx[k], s[k]]

    def _new(self, idx: int) -> list:
        k = self.k
        return [idx, [0] * k, [math.inf] * k, [-math.inf] * k, [0.0] * k]

    def add_bin(self, t: float, n, mn, mx, s) -> tuple | None:
        """Merge one bin (or sample: n = 1, mn = mx = s = value) starting at ``t``; returns the bin this
        closed, as ``(t0, n, mn, mx, s)``, or None."""
        idx = math.floor(t / self.width)
        closed = None
        o = self.open
        if o is None or idx != o[0]:
            if o is not None:
                closed = self._close(o)
            o = self.open = self._new(idx)
        on, omn, omx, os_ = o[1], o[2], o[3], o[4]
        for c in range(self.k):
            if n[c]:
                on[c] += n[c]
                if mn[c] < omn[c]:
                    omn[c] = mn[c]
                if mx[c] > omx[c]:
                    omx[c] = mx[c]
                os_[c] += s[c]
        return closed

    def _close(self, o: list) -> tuple:
        row = (o[0] * self.width, o[1], o[2], o[3], o[4])
        self.a[self.head, 0] = row[0]
        k = self.k
        self.a[self.head, 1:1 + k] = row[1]
        self.a[self.head, 1 + k:1 + 2 * k] = row[2]
        self.a[self.head, 1 + 2 * k:1 + 3 * k] = row[3]
        self.a[self.head, 1 + 3 * k:] = row[4]
        self.head = (self.head + 1) % self.cap
        if self.count == self.cap:
            self.evicted = True
        else:
            self.count += 1
        return row

    def rows(self) -> np.ndarray:
        """Closed bins, oldest first, plus the open one."""
        if self.count < self.cap:
            out = self.a[:self.count]
        else:
            out = np.concatenate([self.a[self.head:], self.a[:self.head]])
        if self.open is not None:
            o = self.open
            out = np.vstack([out, np.concatenate([[o[0] * self.width], o[1], o[2], o[3], o[4]])])
        return out

    def oldest(self) -> float | None:
        if self.count == 0:
            return None if self.open is None else self.open[0] * self.width
        return float(self.a[self.head if self.count == self.cap else 0, 0])


class Series:
    """Time history of ``k`` channels at several resolutions (module docstring).

    Parameters
    ----------
    k : int
        Number of channels.
    raw_cap : int
        Newest samples kept as they came.
    tiers : sequence of (bin width [s], bins kept)
        Bin widths must grow; each must be a multiple of the previous one.
    """

    def __init__(self, k: int, raw_cap: int = DEFAULT_RAW,
                 tiers: tuple[tuple[float, int], ...] = DEFAULT_TIERS):
        if k < 1 or raw_cap < 1 or not tiers:
            raise ValueError(f"a series needs k >= 1 channels ({k}), raw_cap >= 1 ({raw_cap}) and a tier")
        for (w0, _), (w1, _) in zip(tiers, tiers[1:]):
            if not (w1 > w0 and abs(w1 / w0 - round(w1 / w0)) < 1e-9):
                raise ValueError(f"tier widths must grow by integer factors, got {w0} then {w1}")
        self.k, self.raw_cap, self.tier_spec = int(k), int(raw_cap), tuple(tiers)
        self._ones = (1,) * self.k
        self.reset()

    def reset(self) -> None:
        """Forget everything (a replay restarted)."""
        self.raw: deque[tuple] = deque(maxlen=self.raw_cap)
        self.tiers = [_Tier(w, c, self.k) for w, c in self.tier_spec]
        self.t_latest: float | None = None
        self.n_total = 0

    def add(self, t: float, values) -> None:
        """One sample at stamp ``t`` [s]: ``k`` floats (NaN = this channel unknown)."""
        if self.t_latest is not None and t < self.t_latest:
            self.reset()
        vals = tuple(values)
        if len(vals) != self.k:
            raise ValueError(f"a sample of this series has {self.k} values, got {len(vals)}")
        self.t_latest = t
        self.n_total += 1
        self.raw.append((t, *vals))
        tot = sum(vals)
        if tot == tot:  # no NaN (NaN != NaN; a NaN makes the sum NaN): the common case, no per-channel lists
            row: tuple | None = (t, self._ones, vals, vals, vals)
        else:
            row = (t, [0 if v != v else 1 for v in vals], vals, vals, [v if v == v else 0.0 for v in vals])
        for tier in self.tiers:
            row = tier.add_bin(row[0], row[1], row[2], row[3], row[4])
            if row is None:
                break

    def _raw_rows(self) -> np.ndarray:
        r = np.asarray(self.raw, float).reshape(-1, 1 + self.k)
        v = r[:, 1:]
        ok = ~np.isnan(v)
        return np.hstack([r[:, :1], ok.astype(float), v, v, np.where(ok, v, 0.0)])

    def query(self, t0: float, t1: float, max_points: int = 600) -> dict:
        """Samples or bins with stamps in ``[t0, t1]``, merged to at most ``max_points``.

        Returns
        -------
        dict
            ``t`` (bin starts or sample stamps) [s], ``mean``, ``min``, ``max`` (lists of ``k`` lists; None
            where a channel had no value), ``resolution_s`` (0 for raw samples, else the bin width after
            merging) and ``n`` (samples covered).
        """
        if not (math.isfinite(t0) and math.isfinite(t1) and t1 >= t0):
            raise ValueError(f"history range must be finite with t1 >= t0, got [{t0}, {t1}]")
        if not 1 <= max_points <= MAX_POINTS:
            raise ValueError(f"max_points must be in 1..{MAX_POINTS}, got {max_points}")
        rows, width = self._finest(t0)
        if rows.size:
            # a bin that starts before t0 but reaches into the range counts
            sel = (rows[:, 0] + width >= t0) & (rows[:, 0] <= t1) if width else \
                (rows[:, 0] >= t0) & (rows[:, 0] <= t1)
            rows = rows[sel]
        g = max(1, math.ceil(rows.shape[0] / max_points))
        if g > 1:
            rows = _merge(rows, g, self.k)
            width = (width or self._raw_spacing()) * g
        k = self.k
        n = rows[:, 1:1 + k]
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = rows[:, 1 + 3 * k:] / n
        mn, mx = rows[:, 1 + k:1 + 2 * k], rows[:, 1 + 2 * k:1 + 3 * k]
        empty = n == 0

        def col(a: np.ndarray) -> list[list]:
            return [[None if e else jsonable(x) for x, e in zip(a[:, c], empty[:, c])] for c in range(k)]

        return {"t": [float(x) for x in rows[:, 0]], "mean": col(mean), "min": col(mn), "max": col(mx),
                "resolution_s": float(width), "n": int(n.max(axis=1).sum()) if rows.size else 0}

    def _finest(self, t0: float) -> tuple[np.ndarray, float]:
        """Rows of the finest tier reaching back to ``t0`` (raw first), and its bin width (0 = raw)."""
        if self.raw and (self.raw[0][0] <= t0 or self.n_total <= self.raw_cap):
            return self._raw_rows(), 0.0
        for tier in self.tiers:
            old = tier.oldest()
            if not tier.evicted or (old is not None and old <= t0):
                return tier.rows(), tier.width
        last = self.tiers[-1]
        return last.rows(), last.width

    def _raw_spacing(self) -> float:
        if len(self.raw) < 2:
            return 0.0
        return (self.raw[-1][0] - self.raw[0][0]) / (len(self.raw) - 1)


def _merge(rows: np.ndarray, g: int, k: int) -> np.ndarray:
    """Merge every ``g`` consecutive rows: first t0, summed counts and sums, min of mins, max of maxes."""
    starts = np.arange(0, rows.shape[0], g)
    out = np.empty((starts.size, rows.shape[1]))
    out[:, 0] = rows[starts, 0]
    out[:, 1:1 + k] = np.add.reduceat(rows[:, 1:1 + k], starts, axis=0)
    mn = np.where(rows[:, 1:1 + k] > 0, rows[:, 1 + k:1 + 2 * k], np.inf)
    mx = np.where(rows[:, 1:1 + k] > 0, rows[:, 1 + 2 * k:1 + 3 * k], -np.inf)
    out[:, 1 + k:1 + 2 * k] = np.minimum.reduceat(mn, starts, axis=0)
    out[:, 1 + 2 * k:1 + 3 * k] = np.maximum.reduceat(mx, starts, axis=0)
    with np.errstate(invalid="ignore"):
        out[:, 1 + 3 * k:] = np.add.reduceat(rows[:, 1 + 3 * k:], starts, axis=0)
    return out


# ------------------------------------------------------------------ history queries as the charts draw them
def wind_history(q: dict[str, Any]) -> dict[str, Any]:
    """An anemometer's history query (channels speed, v_E, v_N) as speed mean/min/max and the direction FROM
    of each bin's mean vector [deg] (None when the mean horizontal speed is below CALM_SPEED_MPS)."""
    d = []
    for e, n in zip(q["mean"][1], q["mean"][2]):
        ok = e is not None and n is not None and math.hypot(e, n) >= CALM_SPEED_MPS
        d.append(direction_from_deg(e, n) if ok else None)
    return {"t": q["t"], "resolution_s": q["resolution_s"], "n": q["n"],
            "speed_mps": {"mean": q["mean"][0], "min": q["min"][0], "max": q["max"][0]},
            "direction_from_deg": d}


def estimate_history(q: dict[str, Any]) -> dict[str, Any]:
    """An estimate's history query (channels: 3 axes, then their stds) as ``mean``/``min``/``max`` of the
    estimate per axis and ``std`` (each bin's mean std) per axis."""
    return {"t": q["t"], "resolution_s": q["resolution_s"], "n": q["n"], "mean": q["mean"][:3],
            "min": q["min"][:3], "max": q["max"][:3], "std": q["mean"][3:]}
