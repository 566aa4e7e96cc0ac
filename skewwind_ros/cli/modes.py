"""Modal analysis of a bridge: table of modes and a PNG of the mode shapes."""

from __future__ import annotations

from pathlib import Path
import sys

import numpy as np

from skewwind_ros.cli._args import Parser, nonneg_int, positive_int, report
from skewwind_ros.structure import DEFAULT_BRIDGE, builtin_bridges, load_bridge, modal_model

#: Kinds of mode shown in the PNG, in this order.
KINDS = ("lateral", "vertical", "torsional", "pontoon")
#: A vertical mode with more than this share of its strain energy in the pontoons' hydrostatic springs is a
#: pontoon (heave) mode.
PONTOON_SHARE = 0.5


def pontoon_strain_share(modal) -> np.ndarray:
    """Share of each mode's strain energy stored in the pontoons' hydrostatic stiffness, ``(n_modes,)`` [-].

    For mass-normalised modes the strain energy is ``omega^2 / 2``; a pontoon group stores
    ``phi_n^T K_p phi_n / 2`` at each of its nodes (``K_p`` the 6x6 hydrostatic stiffness in the group's
    frame, Gs or the local girder axes). Zero for bridges without pontoons.
    """
    br = modal.bridge
    share = np.zeros(modal.n_modes)
    if br.kind != "fe" or not br.config.pontoons:
        return share
    phi_local = modal.phi_local()
    for p in br.config.pontoons:
        x = (modal.phi if p.frame == "Gs" else phi_local)[list(p.nodes)]  # (nodes, 6, modes)
        share += np.einsum("nim,ij,njm->m", x, np.asarray(p.stiffness, float), x)
    return share / modal.omega ** 2


def mode_kinds(modal) -> np.ndarray:
    """Kind of each mode: its dominant kinetic-energy DOF in local girder axes (``modal.classes``: lateral,
    vertical, torsional, longitudinal), with a vertical mode called ``pontoon`` when more than
    :data:`PONTOON_SHARE` of its strain energy is in the pontoons' hydrostatic springs (pontoon heave)."""
    kinds = np.asarray(modal.classes).astype(object)
    kinds[(kinds == "vertical") & (pontoon_strain_share(modal) > PONTOON_SHARE)] = "pontoon"
    return kinds.astype(str)


def modes_to_plot(kinds: np.ndarray, per_kind: int = 2, n_max: int = 8) -> list[int]:
    """Indices of the lowest ``per_kind`` modes of each kind of :data:`KINDS` present (in that order), at most
    ``n_max`` in all (the kinds take turns, so a small ``n_max`` still shows every kind)."""
    by_kind = [list(np.flatnonzero(np.asarray(kinds) == k)[:per_kind]) for k in KINDS]
    out: list[int] = []
    for rank in range(per_kind):
        out += [int(ix[rank]) for ix in by_kind if rank < len(ix)]
    return out[:n_max]


def plot_modes(modal, path: Path, n_plot: int = 8, per_kind: int = 2) -> Path:
    """Plan view with sensors and the lowest ``per_kind`` mode shapes of each kind (lateral, vertical,
    torsional, pontoon; at most ``n_plot``) along the girder, local axes, as PNG."""
    import matplotlib  # lazy: measured import cost (0.4 s with pyplot), only plots need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: after matplotlib.use("Agg")

    br = modal.bridge
    kinds = mode_kinds(modal)
    sel = modes_to_plot(kinds, per_kind, n_plot)
    ncol = 2
    nrow = 1 + (len(sel) + 1) // ncol
    fig = plt.figure(figsize=(12, 2.6 * nrow), layout="constrained")
    gs = fig.add_gridspec(nrow, ncol)
    _plan(fig.add_subplot(gs[0, :]), br)
    pl = modal.phi_local()
    s = br.s_nodes
    half_b = 0.5 * float(np.nanmean(br.B))
    styles = {"lateral y [m]": ("tab:blue", "-"), "vertical z [m]": ("tab:orange", "--"),
              "torsion rx * B/2 [m]": ("tab:green", "-."), "axial x [m]": ("tab:gray", ":")}
    missing = [k for k in KINDS if k not in set(kinds)]
    for n, j in enumerate(sel):
        a = fig.add_subplot(gs[1 + n // ncol, n % ncol])
        comp = dict(zip(styles, (pl[:, 1, j], pl[:, 2, j], pl[:, 3, j] * half_b, pl[:, 0, j])))
        scale = max(np.abs(v).max() for v in comp.values()) or 1.0
        for name, v in comp.items():
            if np.abs(v).max() > 1e-3 * scale:
                a.plot(s, v / scale, label=name, lw=1.2, color=styles[name][0], ls=styles[name][1])
        a.axhline(0, color="k", lw=0.5)
        a.set_ylim(-1.1, 1.1)
        f = modal.freqs_hz[j]
        a.set_title(f"mode {j + 1} ({kinds[j]}): {f:.4f} Hz (T = {1 / f:.1f} s)", fontsize=9)
        a.set_xlabel("arc length s [m]", fontsize=8)
        a.set_ylabel(f"amplitude / {scale:.2e} m [-]", fontsize=7)
        a.tick_params(labelsize=7)
        a.legend(fontsize=6, loc="upper right")
    fig.suptitle(f"lowest {per_kind} modes of each kind (of {modal.n_modes} computed); mass-normalised "
                 "shapes [m per unit modal coordinate] divided by their largest component"
                 + (f"; no {', '.join(missing)} mode among them" if missing else ""), fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plan(ax, br) -> None:
    ax.plot(br.xyz[:, 0], br.xyz[:, 1], "k-", lw=1.5, label="girder")
    if br.kind == "fe" and br.config.pontoons:
        pn = np.concatenate([p.nodes for p in br.config.pontoons])
        ax.plot(br.xyz[pn, 0], br.xyz[pn, 1], "s", ms=3, color="tab:blue", label="pontoons")
    marks = {"anemometer": ("^", "tab:green"), "accelerometer": ("o", "tab:red"), "gnss": ("D", "tab:purple"),
             "displacement": ("x", "tab:gray")}
    for kind, (m, c) in marks.items():
        ss = br.sensors_of(kind)
        if ss:
            xy = np.array([s.xyz for s in ss])
            ax.plot(xy[:, 0], xy[:, 1], m, color=c, label=f"{kind} ({len(ss)})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X_Gs [m]")
    ax.set_ylabel("Y_Gs [m]")
    az = br.gs_azimuth_deg
    ax.set_title(f"{br.id}: plan (X_Gs at azimuth {az:g} deg from north)"
                 + ("; wave loads out of scope" if br.kind == "fe" and br.config.pontoons else ""))
    ax.legend(fontsize=7, loc="best")


def main(argv: list[str] | None = None) -> int:
    ap = Parser(prog="skewwind modes", description=__doc__)
    ap.add_argument("bridge", nargs="?", default=DEFAULT_BRIDGE,
                    help=f"built-in bridge name ({', '.join(builtin_bridges())}) or a YAML file "
                         f"(default {DEFAULT_BRIDGE})")
    ap.add_argument("-n", "--n-modes", type=positive_int, default=None,
                    help="number of modes (default 100 for FE bridges, the twin's response basis; all for "
                         "imported / section models)")
    ap.add_argument("--png", type=Path, default=None, help="PNG path (default modes_<bridge>.png)")
    ap.add_argument("--plot", type=nonneg_int, default=8, help="mode shapes to plot at most (default 8)")
    ap.add_argument("--per-kind", type=positive_int, default=2,
                    help="lowest modes of each kind (lateral, vertical, torsional, pontoon) plotted "
                         "(default 2)")
    ap.add_argument("--no-png", action="store_true", help="table only")
    args = ap.parse_args(argv)
    try:
        br = load_bridge(args.bridge)
        n = args.n_modes if args.n_modes is not None else (100 if br.kind == "fe" else None)
        modal = modal_model(br, n)
    except ValueError as exc:
        return report("skewwind modes", exc)
    print(f"bridge {br.id} ({br.kind}): {br.n_nodes} nodes, {br.n_el} elements, "
          f"girder length {br.length:.1f} m")
    if br.kind == "fe" and br.config.pontoons:
        print("note: floating bridge; wave loads are out of scope (wind only)")
    print(modal.table())
    if not args.no_png:
        path = args.png or Path(f"modes_{br.id}.png")
        plot_modes(modal, path, args.plot, args.per_kind)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
