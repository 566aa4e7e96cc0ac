"""Channel screening before operational modal analysis: what a record must not feed into SSI.

ROS-free (numpy). :func:`screen_channels` returns the channels to keep and one diagnostic line per finding,
each starting with the channel's name. A channel is **dropped** (never a mode made up from it) when it is:

* dead: fewer finite samples than ``min_samples``;
* flat: zero variance over its finite samples, or a standard deviation below ``1e-9`` of its mean absolute
  level (a constant with rounding noise);
* unpairable: its NaN gaps leave, at some lag up to ``max_lag``, fewer than a quarter of its finite samples
  with a finite partner (e.g. every other sample missing): its correlations would rest on a handful of pairs;
* clipped: a plateau at its extremes (a saturated sensor): at least ``clip_fraction`` (0.5 %) and 5 of its
  samples within ``1e-6`` of its range at its maximum or minimum. A Gaussian record has one sample at each
  extreme; clipping at 3 standard deviations puts 0.13 % at each;
* in a wrong unit: the RMS of a channel is ``9.81^(+-1)`` (within a factor 1.6) times the median RMS of the
  other channels of its axis group (names ``<sensor>/<axis>``; at least 2 others), and divided (or
  multiplied) by 9.81 it falls inside their range: ``g`` taken for ``m/s^2`` or the reverse. A channel off
  by more than a factor 5 that this rule does not explain is kept and named (``ambiguous``: a position near a
  support or a node of the modes is off as much), and so is a channel off by 9.81 whose group is too small to
  tell.

NaN gaps inside a kept channel stay gaps (named with their count).

Public names: :func:`screen_channels`.
"""

from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np

__all__ = ["screen_channels", "G0"]

G0 = 9.80665  # standard gravity [m/s^2]: the factor between g and m/s^2


def _lag_pair_fraction(fin: np.ndarray, max_lag: int) -> np.ndarray:
    """Smallest, over lags 1 .. max_lag, fraction of each channel's finite samples with a finite partner."""
    n, c = fin.shape
    f = fin.astype(np.float32)
    cnt = np.maximum(f.sum(axis=0), 1)
    worst = np.ones(c)
    for k in range(1, min(max_lag, n - 1) + 1):  # a loop over lags (<= a few hundred), each an (n, c) product
        worst = np.minimum(worst, (f[k:] * f[:-k]).sum(axis=0) / cnt)
    return worst


def screen_channels(y: np.ndarray, names: Sequence[str], *, min_samples: int, max_lag: int = 0,
                    clip_fraction: float = 0.005) -> tuple[list[int], list[str]]:
    """Channels of ``y (n, c)`` fit for SSI, and the diagnostics (module docstring).

    Parameters
    ----------
    y : ndarray, shape (n, c)
        Records on a uniform grid [unit]; NaN = missing.
    names : sequence of str
        Channel names (``<sensor>/<axis>`` groups the unit check).
    min_samples : int
        Fewer finite samples: dead.
    max_lag : int
        Largest correlation lag the analysis will use [samples] (0: no pairing check).
    clip_fraction : float
        Plateau fraction at the extremes from which a channel counts as clipped.

    Returns
    -------
    keep : list of int
        Indices of the kept channels.
    diagnostics : list of str
        One line per finding, starting with the channel's name.
    """
    y = np.asarray(y, float)
    n, c = y.shape
    fin = np.isfinite(y)
    n_fin = fin.sum(axis=0)
    diag: list[str] = []
    keep: list[int] = []
    with np.errstate(invalid="ignore"):
        mean = np.array([np.mean(y[fin[:, k], k]) if n_fin[k] else math.nan for k in range(c)])
        sd = np.array([np.std(y[fin[:, k], k]) if n_fin[k] else math.nan for k in range(c)])
    pairs = _lag_pair_fraction(fin, max_lag) if max_lag > 0 else np.ones(c)
    for k, nm in enumerate(names):  # a loop over channels (tens), each a few reductions
        x = y[fin[:, k], k]
        if n_fin[k] < min_samples:
            diag.append(f"{nm}: dropped: {int(n_fin[k])} finite samples of {n} (dead channel)")
            continue
        if not sd[k] > 1e-9 * abs(mean[k]) or not np.max(x) > np.min(x):
            diag.append(f"{nm}: dropped: flat record (zero variance)")
            continue
        if pairs[k] < 0.25:
            diag.append(f"{nm}: dropped: its gaps leave {100 * pairs[k]:.0f} % of its samples with a partner "
                        f"at some lag <= {max_lag} (unpairable gaps, e.g. every other sample missing)")
            continue
        hi, lo = np.max(x), np.min(x)
        tol = 1e-6 * (hi - lo)
        n_hi, n_lo = int(np.sum(x >= hi - tol)), int(np.sum(x <= lo + tol))
        worst = max(n_hi, n_lo)
        if worst >= 5 and worst >= clip_fraction * n_fin[k]:
            at = f"{hi:.4g}" if n_hi >= n_lo else f"{lo:.4g}"
            diag.append(f"{nm}: dropped: clipped: {100 * worst / n_fin[k]:.1f} % of its samples on a plateau "
                        f"at its extreme {at} (a saturated sensor)")
            continue
        if n_fin[k] < n:
            diag.append(f"{nm}: {int(n - n_fin[k])} missing samples kept as gaps")
        keep.append(k)
    keep, unit_diag = _unit_check(keep, [names[k] for k in keep], sd[keep] if keep else sd[:0])
    return keep, diag + unit_diag


def _unit_check(keep: list[int], names: list[str], rms: np.ndarray) -> tuple[list[int], list[str]]:
    """The wrong-unit rule of the module docstring over the kept channels."""
    axis = np.array([n.rsplit("/", 1)[-1] if "/" in n else "" for n in names])
    drop: set[int] = set()
    out: list[str] = []
    for a in np.unique(axis):
        if a == "":
            continue  # no axis in the name: no group to compare with
        g = np.flatnonzero(axis == a)
        for j in g:
            others = np.setdiff1d(g, [j])
            if len(others) == 0:
                continue
            ref = float(np.median(rms[others]))
            r = rms[j] / ref
            lo_o, hi_o = float(rms[others].min()), float(rms[others].max())
            for fac in (G0, 1 / G0):
                near = fac / 1.6 <= r <= fac * 1.6
                if near and len(others) >= 2 and lo_o / 1.6 <= rms[j] / fac <= hi_o * 1.6:
                    drop.add(j)
                    out.append(f"{names[j]}: dropped: RMS {r:.3g} x the median of the other '{a}' channels, "
                               f"and {'/' if fac > 1 else 'x'} 9.81 it fits them: a wrong unit (g vs m/s^2)")
                    break
                if near:
                    out.append(f"{names[j]}: RMS {r:.3g} x the other '{a}' channel's: a wrong unit (g vs "
                               "m/s^2)? ambiguous with this few channels: kept")
                    break
            else:
                if r > 5 or r < 0.2:
                    out.append(f"{names[j]}: RMS {r:.3g} x the median of the other '{a}' channels: not a "
                               "factor 9.81 (ambiguous: a sensor near a support or a node?): kept, check its "
                               "unit")
    return [k for j, k in enumerate(keep) if j not in drop], out
