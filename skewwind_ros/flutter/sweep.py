"""Direction sweep: U_cr(beta_G) over 360 deg, 3D quasi-steady skew-wind vs 2D normal projection.

For every global mean-wind direction ``beta_G`` (and a fixed inclination ``theta_G``) the self-excited
element matrices are rebuilt from the coefficient model (3D approach: eqs. 59-64 with the full C(beta, theta);
2D(+1D) approach: sec. 4, the normal-wind projection that generalises the cosine rule) and the critical speed
is solved with :func:`~skewwind_ros.flutter.bridge.critical_speed_fast` (frequency-independent forces). The
"critical speed" of a direction is the lower of the flutter and the static-divergence speed (both are
reported). This is the comparison the skew-wind paper argues for: the 2D projection drops the yaw
dependence of the coefficients and their beta-derivatives.

Work (the same numbers as one ``critical_speed_fast`` per direction): the element matrices of all directions
in one vectorised theory call per approach and one batched modal projection; the eigenvalue scan of all
directions in one batched eigenvalue call per speed; a direction whose modal system is an earlier one's up to
the signs of the modes (``K1' = S K1 S``, ``C1' = S C1 S``, S = diag(+-1), checked to 1e-6 of the largest
entry: the mirror image of a direction on a symmetric bridge) has the same eigenvalues at every speed and
takes that direction's result instead of a second solve.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np

from skewwind_ros.flutter.bridge import (
    ModalData,
    _check_U_max,
    fast_from_modal,
    quasi_steady_2d,
    quasi_steady_3d,
    scan_many,
)
from skewwind_ros.flutter.self_excited import _wind_frames, axial_elements, axial_note

__all__ = ["SweepResult", "direction_sweep"]


@dataclass
class SweepResult:
    """U_cr versus direction.

    Attributes
    ----------
    beta_G_deg : (n_dir,) global wind directions [deg] (the paper's beta_G, eq. 10: 0 = wind along +Y).
    U_flutter, U_div, f_cr : dict approach -> (n_dir,) flutter speed [m/s], divergence speed [m/s],
        flutter frequency [Hz]; NaN where none below U_max.
    kind : dict approach -> list of str (coupled / single-mode ...).
    U_max : float, searched range [m/s].
    notes : list of str.
    seconds : wall time of the sweep [s].
    solved : dict approach -> number of directions solved (the others took a mirror image's solution).
    """

    beta_G_deg: np.ndarray
    U_flutter: dict = field(default_factory=dict)
    U_div: dict = field(default_factory=dict)
    f_cr: dict = field(default_factory=dict)
    kind: dict = field(default_factory=dict)
    U_max: float = float("nan")
    notes: list = field(default_factory=list)
    seconds: float = 0.0
    solved: dict = field(default_factory=dict)

    def critical(self, approach: str) -> np.ndarray:
        """min(flutter, divergence) per direction [m/s] (NaN if neither below U_max)."""
        a, b = self.U_flutter[approach], self.U_div[approach]
        return np.fmin(a, b)

    def table(self) -> str:
        names = list(self.U_flutter)
        head = "beta_G [deg] " + " ".join(f"{n + ' U_cr':>14} {n + ' U_div':>14}" for n in names)
        lines = [head]
        for i, b in enumerate(self.beta_G_deg):
            cells = " ".join(f"{self.U_flutter[n][i]:14.2f} {self.U_div[n][i]:14.2f}" for n in names)
            lines.append(f"{b:12.1f} {cells}")
        return "\n".join(lines)

    def plot_polar(self, path, title: str = "") -> None:
        """Polar PNG of the critical speed per direction for each approach (matplotlib Agg, lazy import)."""
        import matplotlib  # lazy: measured import cost (0.4 s with pyplot), only plots need it

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # lazy: after matplotlib.use("Agg")

        fig = plt.figure(figsize=(6.5, 6.5))
        ax = fig.add_subplot(projection="polar")
        th = np.deg2rad(np.append(self.beta_G_deg, self.beta_G_deg[0]))
        for name, style in zip(self.U_flutter, ("-", "--", ":", "-.")):
            u = self.critical(name)
            ax.plot(th, np.append(u, u[0]), style, lw=1.6, label=f"{name}: min(flutter, divergence)")
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)
        ax.set_title(
            title or f"critical wind speed [m/s] vs beta_G (searched up to {self.U_max:.0f} m/s)", fontsize=9
        )
        ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.14), fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


def direction_sweep(
    modal: ModalData,
    T_LsGs,
    B,
    H=None,
    coeffs=None,
    normal=None,
    C_x=None,
    beta_G_deg=None,
    theta_G: float = 0.0,
    U_max: float = 150.0,
    rho: float = 1.25,
    n_speeds: int = 12,
    xtol: float = 1e-5,
    progress=None,
    reuse_mirror: bool = True,
) -> SweepResult:
    """Critical speeds for every direction, for the 3D approach (``coeffs``) and/or the 2D one (``normal``).

    Parameters
    ----------
    modal : ModalData
    T_LsGs : (n_el, 3, 3) element frames; B, H : deck width and depth [m] (scalar or (n_el,)).
    coeffs : 3D coefficient model (``partials(beta, theta)``) or None to skip the 3D approach.
    normal : normal-wind coefficient model (``partials(theta_yz)``) or None to skip the 2D approach.
    C_x : optional axial coefficient for the +1D part of the 2D approach.
    beta_G_deg : (n_dir,) directions [deg]; default 0, 5, ..., 355 (72 directions).
    theta_G : mean inclination [rad].
    U_max : highest speed searched [m/s].
    n_speeds, xtol : scan points and relative tolerance of the refinement (see
        :func:`~skewwind_ros.flutter.bridge.critical_speed_fast`).
    progress : optional callable(i, n) for long sweeps.
    reuse_mirror : a direction whose modal system equals an earlier one's up to mode signs takes its solution
        (module docstring); False solves every direction.
    """
    if coeffs is None and normal is None:
        raise ValueError("direction_sweep: give coeffs (3D approach) and/or normal (2D approach)")
    if normal is not None and H is None:
        raise ValueError("direction_sweep: the 2D approach needs the deck depth H")
    betas = np.arange(0.0, 360.0, 5.0) if beta_G_deg is None else np.asarray(beta_G_deg, float)
    if betas.ndim != 1 or betas.size == 0 or not np.all(np.isfinite(betas)):
        raise ValueError(
            f"direction_sweep: beta_G_deg must be a non-empty finite 1-D array, got {beta_G_deg!r}"
        )
    t0 = time.perf_counter()
    _check_U_max(U_max)
    approaches = []
    if coeffs is not None:
        approaches.append(("3D", coeffs))
    if normal is not None:
        approaches.append(("2D", normal))
    out = SweepResult(beta_G_deg=betas, U_max=float(U_max))
    b_rad = np.deg2rad(betas)
    systems = {}
    for a, model in approaches:
        K1s, C1s, notes, B_mean = _modal_self_excited(modal, a, T_LsGs, model, b_rad, theta_G, B, H, rho, C_x)
        src = _mirror_sources(K1s, C1s) if reuse_mirror else np.full(betas.size, -1)
        own = np.flatnonzero(src < 0)
        out.solved[a] = int(own.size)
        scans = dict(zip(own.tolist(), scan_many(modal, K1s[own], C1s[own], U_max, n_speeds)))
        systems[a] = (K1s, C1s, notes, B_mean, src, scans, {})
        out.U_flutter[a] = np.full(betas.size, np.nan)
        out.U_div[a] = np.full(betas.size, np.nan)
        out.f_cr[a] = np.full(betas.size, np.nan)
        out.kind[a] = [""] * betas.size
    for i, bd in enumerate(betas):
        for a, _ in approaches:
            K1s, C1s, notes, B_mean, src, scans, solved = systems[a]
            out.notes.extend(f"beta_G={bd:g} deg: {n}" for n in notes[i])
            j = i if src[i] < 0 else int(src[i])
            if j not in solved:
                solved[j] = fast_from_modal(modal, K1s[j], C1s[j], 1.0, B_mean, notes[j], U_max, n_speeds,
                                            xtol, scan=scans[j])
            r = solved[j]
            if r.found:
                out.U_flutter[a][i], out.f_cr[a][i], out.kind[a][i] = r.U_cr, r.f_cr, r.kind
            elif r.status == "unstable at U_min":
                out.notes.append(f"beta_G={bd:g} deg, {a}: unstable already at the lowest speed searched")
            out.U_div[a][i] = r.U_div
        if progress is not None:
            progress(i + 1, betas.size)
    out.seconds = time.perf_counter() - t0
    return out


#: directions x elements per stacked theory call (bounds the memory of long sweeps: ~0.1 GB)
STACK_ELEMENTS = 20000


def _modal_self_excited(modal: ModalData, approach: str, T_LsGs, model, betas: np.ndarray, theta_G, B, H,
                        rho: float, C_x):
    """Modal quasi-steady self-excited matrices of every direction (unit speed, U_ref = 1 m/s):
    ``(K1s, C1s (n_dir, nm, nm), notes per direction, mean deck width [m])``. One theory call per block of
    directions stacked along the element axis (:data:`STACK_ELEMENTS`), one projection per direction."""
    n_el = np.asarray(T_LsGs).shape[0]
    step = max(1, STACK_ELEMENTS // max(n_el, 1))
    parts = [_stacked_block(modal, approach, T_LsGs, model, betas[i:i + step], theta_G, B, H, rho, C_x)
             for i in range(0, betas.size, step)]
    B_mean = float(np.mean(np.broadcast_to(np.asarray(B, float), (n_el,))))
    return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
            [n for p in parts for n in p[2]], B_mean)


def _stacked_block(modal: ModalData, approach: str, T_LsGs, model, betas: np.ndarray, theta_G, B, H,
                   rho: float, C_x):
    """:func:`_modal_self_excited` for one block of directions: (K1s, C1s, notes)."""
    T = np.asarray(T_LsGs, float)
    n_el, n_dir = T.shape[0], betas.size
    Tt = np.broadcast_to(T, (n_dir, n_el, 3, 3)).reshape(-1, 3, 3)
    bG = np.repeat(betas, n_el)

    def tile(x):
        if x is None:
            return None
        x = np.asarray(x, float)
        return x if x.ndim == 0 else np.tile(np.broadcast_to(x, (n_el,)), n_dir)

    tG = tile(theta_G)
    if approach == "3D":
        se = quasi_steady_3d(Tt, model, 1.0, bG, tG, tile(B), rho)
        notes = [()] * n_dir
    else:
        se = quasi_steady_2d(Tt, model, 1.0, bG, tG, tile(B), tile(H), rho, tile(C_x))
        counts = axial_elements(_wind_frames(Tt, 1.0, bG, tG)[3]).reshape(n_dir, n_el).sum(axis=1)
        notes = [(axial_note(int(c)),) if c else () for c in counts]
    shape = (n_dir, n_el, 6, 6)
    # one projection per direction: 2.5x faster than numpy's broadcast matmul over (n_dir, n_q) 6x6 blocks
    K1s = np.stack([modal.project(k) for k in se.K1.reshape(shape)])
    C1s = np.stack([modal.project(c) for c in se.C1.reshape(shape)])
    return K1s, C1s, notes


#: a direction reuses an earlier one's solution when its modal system equals it up to mode signs to this
#: fraction of the largest entry: on the default bridge mirrored directions agree to 4e-8 (the symmetry of
#: the sparse eigensolver's mode shapes) and their independently solved U_cr to 1.3e-10, far inside the
#: sweep's xtol
MIRROR_RTOL = 1e-6


def _mirror_sources(K1s: np.ndarray, C1s: np.ndarray, rtol: float = MIRROR_RTOL) -> np.ndarray:
    """(n_dir,) for each direction the index of an earlier, solved one with ``K1 = S K1' S``, ``C1 = S C1'
    S`` (S = diag(+-1): the same eigenvalues at every speed), else -1."""
    n = K1s.shape[0]
    src = np.full(n, -1)
    aK, aC = np.abs(K1s), np.abs(C1s)
    tiny = np.finfo(float).tiny
    sK = np.maximum(aK.max(axis=(1, 2)), tiny)
    sC = np.maximum(aC.max(axis=(1, 2)), tiny)
    for i in range(1, n):
        own = np.flatnonzero(src[:i] < 0)
        dK = np.abs(aK[own] - aK[i]).max(axis=(1, 2)) / sK[i]
        d = dK + np.abs(aC[own] - aC[i]).max(axis=(1, 2)) / sC[i]
        k = int(np.argmin(d))
        if d[k] <= 2 * rtol and _same_up_to_signs(K1s[own[k]], C1s[own[k]], K1s[i], C1s[i], rtol):
            src[i] = own[k]
    return src


def _same_up_to_signs(Kj: np.ndarray, Cj: np.ndarray, Ki: np.ndarray, Ci: np.ndarray, rtol: float) -> bool:
    """Whether ``Ki = S Kj S`` and ``Ci = S Cj S`` for some S = diag(+-1) (signs propagated along the
    couplings from one mode of each coupled group, then every entry checked)."""
    tiny = np.finfo(float).tiny
    sK, sC = max(np.abs(Kj).max(), tiny), max(np.abs(Cj).max(), tiny)
    rK, rC = np.abs(Kj) / sK, np.abs(Cj) / sC
    use_K = rK >= rC
    sign = np.where(use_K, np.sign(Ki * Kj), np.sign(Ci * Cj))
    strong = np.maximum(rK, rC) > 1e3 * rtol
    nm = Kj.shape[0]
    s = np.zeros(nm)
    for root in range(nm):
        if s[root]:
            continue
        s[root] = 1.0
        stack = [root]
        while stack:
            a = stack.pop()
            for b in np.flatnonzero(strong[a] & (s == 0)):
                s[b] = s[a] * sign[a, b]
                stack.append(b)
    if np.any(s == 0):
        return False
    ss = s[:, None] * s[None, :]
    return bool(np.abs(Ki - ss * Kj).max() <= rtol * sK and np.abs(Ci - ss * Cj).max() <= rtol * sC)
