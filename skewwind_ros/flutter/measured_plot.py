"""The plot of a measured flutter margin (:class:`~skewwind_ros.flutter.measured.MeasuredMargin`): the
indicator versus the mean speed with its error bars, the weighted fit and its confidence band, the measured
interval and the predicted U_cr. matplotlib (Agg) is imported when a plot is made."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["plot_measured"]


def plot_measured(r: Any, png: str, U_cr_predicted: float | None = None) -> None:
    """Write the plot of ``r`` (a MeasuredMargin) to ``png``; ``U_cr_predicted`` [m/s] as a dashed line."""
    import matplotlib  # lazy: plotting only

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: plotting only

    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.errorbar(r.U, r.y, yerr=r.y_std, fmt="o", ms=3, lw=0.8, label="OMA windows")
    hi = max(r.U_data_max, r.U_hi if r.usable else 0.0,
             U_cr_predicted if U_cr_predicted and math.isfinite(U_cr_predicted) else 0.0) * 1.1
    if len(r.coef) and math.isfinite(hi):
        g = np.linspace(min(r.U.min(), 0.5 * r.U.min()), hi, 300)
        yh, sh = r.curve(g)
        tq = r.t_quantile if math.isfinite(r.t_quantile) else 2.0
        ax.plot(g, yh, "k-", lw=1.0, label="weighted fit")
        ax.fill_between(g, yh - tq * sh, yh + tq * sh, color="0.8",
                        label=f"{100 * r.level:.0f} % band")
    ax.axhline(0.0, color="0.4", lw=0.6)
    if r.usable:
        ax.axvspan(r.U_lo, r.U_hi, color="tab:orange", alpha=0.25, label="measured U_cr interval")
        ax.axvline(r.U_cr, color="tab:orange", lw=1.2, label=f"measured U_cr {r.U_cr:.1f} m/s")
    if U_cr_predicted is not None and math.isfinite(U_cr_predicted):
        ax.axvline(U_cr_predicted, color="tab:red", ls="--", lw=1.2,
                   label=f"predicted U_cr {U_cr_predicted:.1f} m/s")
    ax.set_xlabel("mean wind speed U [m/s]")
    ax.set_ylabel({"damping": "damping ratio [-]", "decay_rate": "decay rate zeta omega [1/s]",
                   "zw": "ZW flutter margin F [rad^4/s^4]"}[r.indicator])
    ax.set_title(r.summary() if len(r.summary()) < 90 else r.summary()[:87] + "...", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
