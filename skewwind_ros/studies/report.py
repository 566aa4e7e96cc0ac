"""Study report: sigma per direction and speed, 3D vs 2D+1D ratios, flutter U_cr, long-term N-year values.

Reads only the store (the consolidated index) and the study's climate; groups the FD cases by (bridge,
approach, I_u) (the long-term statistics use those); TD cases are listed on their own, each beside the FD
case of the same parameters. The long-term part needs a climate in the study file and at least two speeds
per direction.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from skewwind_ros.studies.longterm import ResponseModel, direction_n_year, iform_value, n_year_value

__all__ = ["study_tables", "study_report"]


def study_tables(spec, store) -> dict:
    """``{"groups": {(bridge, approach, I_u): {"dirs", "U", "sigma_<q>", "nu_<q>", "err_<q>"}}, "flutter":
    {(bridge, approach): {direction: U_cr}}, "longterm": {...}, "ratio": {...}}``."""
    rows = store.consolidate()
    groups: dict = defaultdict(list)
    flutter: dict = defaultdict(dict)
    td = []
    for r in rows:
        if r["key"].startswith("flutter-"):
            flutter[(r["bridge"], r["approach"])][r["direction_deg"]] = r["U_cr"]
        elif r.get("domain", "fd") == "td":
            td.append(r)
        else:
            groups[(r["bridge"], r["approach"], r["I_u"])].append(r)
    fd_of = {(r["bridge"], r["approach"], r["U_mps"], r["direction_deg"], r["I_u"]): r
             for g in groups.values() for r in g}
    td_rows = [{**r, "fd": fd_of.get((r["bridge"], r["approach"], r["U_mps"], r["direction_deg"], r["I_u"]))}
               for r in sorted(td, key=lambda r: (r["bridge"], r["approach"], r["direction_deg"],
                                                  r["U_mps"]))]
    qs = spec.longterm.quantities
    out_g = {}
    for g, rs in groups.items():
        dirs = sorted({r["direction_deg"] for r in rs})
        Us = sorted({r["U_mps"] for r in rs})
        tab = {"dirs": np.array(dirs), "U": np.array(Us)}
        look = {(r["direction_deg"], r["U_mps"]): r for r in rs}
        for q in (*qs, "acc_z"):
            names = (f"sigma_{q}",) if q == "acc_z" else (f"sigma_{q}", f"nu_{q}", f"err_{q}", f"max_{q}")
            for name in names:
                a = np.full((len(dirs), len(Us)), np.nan)
                for i, d in enumerate(dirs):
                    for j, u in enumerate(Us):
                        if (d, u) in look:
                            a[i, j] = look[(d, u)][name]
                tab[name] = a
        out_g[g] = tab
    lt: dict = {}
    notes: list[str] = []
    T = spec.settings.duration_s
    if spec.climate is not None:
        for g, tab in out_g.items():
            if tab["U"].size < 2:
                continue
            for q in qs:
                if np.isnan(tab[f"sigma_{q}"]).any():
                    notes.append(f"{g[0]} {g[1].upper()} I_u={g[2]:g} {q}: no long-term value (cases missing "
                                 "in the direction x speed grid)")
                    continue
                m = ResponseModel(tab["dirs"], tab["U"], tab[f"sigma_{q}"], tab[f"nu_{q}"])
                try:
                    spec.climate.direction_weights(m.directions_deg)
                except ValueError as exc:
                    why = getattr(exc, "why", str(exc))
                    notes.append(f"{g[0]} {g[1].upper()} I_u={g[2]:g} {q}: no long-term value ({why}: failed "
                                 "cases?)")
                    continue
                for N in spec.longterm.return_period_yr:
                    x, share = n_year_value(N, m, spec.climate, T, spec.longterm.short_term)
                    xi, xi_d = iform_value(N, m, spec.climate, T, spec.longterm.short_term)
                    xd = direction_n_year(N, m, spec.climate, T, spec.longterm.short_term)
                    lt[(g, q, N)] = {"x_N": x, "design_direction": float(tab["dirs"][int(np.argmax(share))]),
                                     "share": share, "iform": xi, "iform_dir": xi_d, "x_N_dir": xd}
    ratio: dict = {}
    for (br, ap, I), tab in out_g.items():
        if ap != "3d" or (br, "2d", I) not in out_g:
            continue
        t2 = out_g[(br, "2d", I)]
        if not np.array_equal(t2["U"], tab["U"]):
            continue
        common = np.intersect1d(tab["dirs"], t2["dirs"])
        i3, i2 = np.searchsorted(tab["dirs"], common), np.searchsorted(t2["dirs"], common)
        for q in (*qs, "acc_z"):
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio[(br, I, q)] = (common, tab[f"sigma_{q}"][i3] / t2[f"sigma_{q}"][i2])
    return {"groups": out_g, "flutter": dict(flutter), "longterm": lt, "ratio": ratio, "notes": notes,
            "td": td_rows}


def study_report(spec, store) -> str:
    """The text report (module docstring)."""
    t = study_tables(spec, store)
    L = [f"study {spec.settings.name!r}: config hash {spec.config_hash}, {len(spec.cases)} cases, "
         f"{len(spec.flutter)} flutter tasks; store {store.root} (code {store.meta.get('code_version')})"]
    fails = store.failures()
    if fails:
        L.append(f"{len(fails)} failed task(s) (retried by the next run):")
        L += [f"  {f['key']}: {f['error']}" for f in fails[:10]]
    unit = {"y": "m", "z": "m", "rx": "rad", "acc_z": "m/s2"}
    for (br, ap, I), tab in sorted(t["groups"].items()):
        L.append(f"\n{br}, {ap.upper()}, I_u = {I:g}: sigma (max over the girder) [y m, z m, rx rad] per "
                 "direction (rows) and U (columns); worst estimated grid error in brackets")
        L.append("  dir [deg] " + " ".join(f"{'U=' + format(u, 'g'):>26}" for u in tab["U"]))
        for i, d in enumerate(tab["dirs"]):
            cells = []
            for j in range(tab["U"].size):
                s = [tab[f"sigma_{q}"][i, j] for q in ("y", "z", "rx") if f"sigma_{q}" in tab]
                e = np.nanmax([tab[f"err_{q}"][i, j] for q in ("y", "z", "rx") if f"err_{q}" in tab])
                cells.append(" ".join(f"{v:.3g}" for v in s) + f" ({100 * e:.1g}%)")
            L.append(f"  {d:9.1f} " + " ".join(f"{c:>26}" for c in cells))
    for (br, I, q), (dirs, r) in sorted(t["ratio"].items()):
        L.append(f"\n3D / 2D+1D ratio of sigma_{q} [{unit[q]}], {br}, I_u = {I:g} (rows direction, "
                 "columns U):")
        for i, d in enumerate(dirs):
            L.append(f"  {d:9.1f} " + " ".join(f"{v:8.3f}" for v in r[i]))
    if t["td"]:
        L.append("\nTD cases (in-process twin): sigma (max over the girder) +- its statistical 1-sigma "
                 "error; TD / FD ratio where the FD case is stored")
    for r in t["td"]:
        cells = []
        for q in ("y", "z", "rx"):
            c = f"{q} {r[f'sigma_{q}']:.3g} +-{100 * r[f'err_{q}']:.0f}%"
            if r["fd"] is not None:
                c += f" (TD/FD {r[f'sigma_{q}'] / r['fd'][f'sigma_{q}']:.3f})"
            cells.append(c)
        L.append(f"  {r['bridge']} {r['approach'].upper()} U={r['U_mps']:g} dir={r['direction_deg']:g} "
                 f"I_u={r['I_u']:g}: " + ", ".join(cells))
    for (br, ap), fl in sorted(t["flutter"].items()):
        L.append(f"\nflutter U_cr = min(flutter, divergence) [m/s], {br}, {ap.upper()}: " + ", ".join(
            f"{d:g} deg: {u:.1f}" for d, u in sorted(fl.items())))
    if spec.climate is None:
        L.append("\nno climate in the study file: no long-term statistics")
    L += [f"\nnote: {n}" for n in t["notes"]]
    for ((br, ap, I), q, N), v in sorted(t["longterm"].items(), key=lambda kv: str(kv[0])):
        L.append(f"\n{N:g}-year {q} [{unit[q]}], {br}, {ap.upper()}, I_u = {I:g}: full long-term "
                 f"{v['x_N']:.4g}, IFORM {v['iform']:.4g} ({100 * (v['iform'] / v['x_N'] - 1):+.1f} %), "
                 "design "
                 f"direction {v['design_direction']:g} deg (share {100 * v['share'].max():.0f} %)")
    return "\n".join(L)
