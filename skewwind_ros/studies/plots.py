"""Study figures (matplotlib Agg, imported lazily): sigma and expected maximum versus direction (polar, 3D and
2D+1D), the N-year response versus return period, a direction x speed map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from skewwind_ros.studies.longterm import ResponseModel, n_year_value
from skewwind_ros.studies.report import study_tables

__all__ = ["plot_study"]

_NAMES = {"y": "lateral sigma_y [m]", "z": "vertical sigma_z [m]", "rx": "torsion sigma_rx [rad]"}


def _plt():
    import matplotlib  # lazy: plots only

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after matplotlib.use("Agg")

    return plt


def plot_study(spec, store, out_dir: str | Path) -> list[Path]:
    """Write the study's PNGs into ``out_dir``; returns their paths."""
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = study_tables(spec, store)
    paths = []
    by_bridge: dict = {}
    for (br, ap, I), tab in t["groups"].items():
        by_bridge.setdefault((br, I), {})[ap] = tab
    for (br, I), aps in by_bridge.items():
        qs = [q for q in ("y", "z", "rx") if all(f"sigma_{q}" in tab for tab in aps.values())]
        alld = np.unique(np.concatenate([tab["dirs"] for tab in aps.values()]))
        fig = plt.figure(figsize=(4.2 * len(qs), 5.0))
        styles = {"3d": ("C0", 2.2), "2d": ("C3", 1.2)}
        for k, q in enumerate(qs):
            ax = fig.add_subplot(1, len(qs), k + 1, projection="polar")
            for ap, tab in sorted(aps.items()):
                j = tab["U"].size - 1  # the highest speed
                col, lw = styles.get(ap, ("C2", 1.2))
                for name, ls in ((f"sigma_{q}", "-"), (f"max_{q}", ":")):
                    v = np.full(alld.size, np.nan)  # a direction without a stored case is a gap, not a chord
                    v[np.searchsorted(alld, tab["dirs"])] = tab[name][:, j]
                    th = np.deg2rad(np.append(alld, alld[0]))
                    ax.plot(th, np.append(v, v[0]), ls, color=col, marker=".", ms=3, lw=lw,
                            label=f"{ap.upper()} {'sigma' if name.startswith('sigma') else 'expected max'}")
            ax.set_theta_zero_location("N")
            ax.set_theta_direction(-1)
            ax.tick_params(labelsize=7)
            ax.set_title(f"{_NAMES[q]}, U = {tab['U'][-1]:g} m/s", fontsize=9, pad=14)
            if k == 0:
                handles, labels = ax.get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
        fig.suptitle(f"{br}, I_u = {I:g}: response vs direction beta_G, 3D vs 2D+1D (gaps: 2D+1D undefined)",
                     fontsize=10)
        fig.tight_layout(rect=(0, 0.07, 1, 0.95))
        p = out / f"polar_{br}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        paths.append(p)
        for ap, tab in aps.items():
            fig, ax = plt.subplots(figsize=(6, 4))
            im = ax.pcolormesh(tab["U"], tab["dirs"], tab["sigma_z"], shading="nearest")
            fig.colorbar(im, ax=ax, label="sigma_z [m]")
            ax.set_xlabel("U [m/s]")
            ax.set_ylabel("beta_G [deg]")
            ax.set_title(f"{br}, {ap.upper()}: sigma_z over direction x speed", fontsize=9)
            fig.tight_layout()
            p = out / f"map_{br}_{ap}.png"
            fig.savefig(p, dpi=100)
            plt.close(fig)
            paths.append(p)
    if spec.climate is not None:
        fig, ax = plt.subplots(figsize=(6, 4))
        N = np.geomspace(1.0, 1e4, 12)
        drawn = False
        for (br, ap, _), tab in sorted(t["groups"].items()):
            if tab["U"].size < 2 or np.isnan(tab["sigma_z"]).any():
                continue
            m = ResponseModel(tab["dirs"], tab["U"], tab["sigma_z"], tab["nu_z"])
            try:
                x = [n_year_value(n, m, spec.climate, spec.settings.duration_s, spec.longterm.short_term)[0]
                     for n in N]
            except ValueError:  # a climate sector without a stored direction (failed cases): see the report
                continue
            ax.semilogx(N, x, marker=".", label=f"{br} {ap.upper()}")
            drawn = True
        if drawn:
            ax.set_xlabel("return period [years]")
            ax.set_ylabel("N-year vertical response (envelope) [m]")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
            fig.tight_layout()
            p = out / "return_period.png"
            fig.savefig(p, dpi=100)
            paths.append(p)
        plt.close(fig)
    return paths
