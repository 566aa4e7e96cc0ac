"""Scores of an estimate against a truth (or a held-out measurement): NRMSE, correlation, coverage."""

from __future__ import annotations

import numpy as np

__all__ = ["score_channels"]


def score_channels(est: np.ndarray, truth: np.ndarray, std: np.ndarray,
                   k: float = 2.0) -> dict[str, np.ndarray]:
    """Per-column scores of ``est`` against ``truth`` (both ``(n_t, c)``; NaN rows of truth are skipped).

    Returns
    -------
    dict of ``(c,)`` arrays: ``nrmse`` = RMS(est - truth) / std(truth) [-] (the truth's mean removed from
    both: dynamic response), ``corr`` (Pearson), ``coverage`` = fraction of samples with
    ``|est - truth| <= k std`` [-], ``rms_truth``.
    """
    e = np.asarray(est, float)
    t = np.asarray(truth, float)
    s = np.broadcast_to(np.asarray(std, float), e.shape)
    out = {"nrmse": [], "corr": [], "coverage": [], "rms_truth": []}
    for j in range(e.shape[1]):
        ok = np.isfinite(t[:, j]) & np.isfinite(e[:, j])
        if ok.sum() < 3:
            for v in out.values():
                v.append(np.nan)
            continue
        tj, ej = t[ok, j], e[ok, j]
        sd = float(np.std(tj))
        d = ej - tj
        out["nrmse"].append(float(np.sqrt(np.mean(d ** 2)) / sd) if sd > 0 else np.nan)
        out["corr"].append(float(np.corrcoef(ej, tj)[0, 1]) if sd > 0 and np.std(ej) > 0 else np.nan)
        out["coverage"].append(float(np.mean(np.abs(d) <= k * s[ok, j])))
        out["rms_truth"].append(sd)
    return {k2: np.asarray(v) for k2, v in out.items()}
