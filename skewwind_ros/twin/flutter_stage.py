"""Flutter stage of the twin: running mean-wind statistics and the current flutter margin.

From the element wind table the stage keeps a sliding window (``twin.flutter.window_s`` of data time, default
600 s: the 10-minute mean of wind engineering) of the girder-averaged wind vector; a row that failed the
plausibility gate is left out, and a past fault leaves the window ``window_s`` after its last row, so an
alarm it raised clears by itself. Once per simulated second it reports

* ``U_mean_mps``: the window mean of ``U + u`` averaged over the elements [m/s];
* ``direction_from_deg``: meteorological direction of that mean wind;
* ``U_cr_mps``, ``f_cr_hz``: the critical speed for that direction, interpolated on the U_cr(beta_G) polar
  that the flutter package computes for the bridge at start-up (and again when the configuration changes);
* ``margin`` = U_cr / U_mean (homogeneous wind), ``critical_damping_ratio`` of the critical mode at the
  current
  speed, ``applicable`` = U_mean >= ``min_speed_mps``;
* level OK / WARN (margin < warn_margin) / ERROR (margin < error_margin).

Beside it, the *measured* margin (:class:`MeasuredStage`): the modal tracker's OMA windows (their JSON
documents) go into a sliding :class:`~skewwind_ros.flutter.measured.MarginHistory`; after each window the
critical mode's damping (or the coupled pair's Zimmerman-Weissenburger margin) of the windows within a
direction sector around the newest window's direction is extrapolated to its zero crossing
(:func:`~skewwind_ros.flutter.measured.measured_margin`, regression ``twin.flutter.measured_method``) and
compared with the predicted U_cr of the polar in that direction: they *disagree* when the measured interval
and the prediction's band (``rel_tolerance``) do not overlap. The history slides, so a disagreement clears by
itself once newer windows agree.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
import hashlib
import math
from pathlib import Path

import numpy as np

import skewwind_ros.flutter as flutter_pkg
from skewwind_ros.flutter.bridge import ModalData, select_modes
from skewwind_ros.flutter.margin import MarginThresholds, flutter_margin_from_wind
from skewwind_ros.flutter.measured import MarginHistory, MeasuredMargin, WindowEstimate
from skewwind_ros.flutter.measured_methods import margin_method, resolve_method
from skewwind_ros.flutter.sweep import direction_sweep
import skewwind_ros.structure as structure_pkg
from skewwind_ros.structure.bridge import resolve_bridge_path
from skewwind_ros.theory.frames import T_EnuGs, T_GwGs
from skewwind_ros.theory.sections import coefficient_dirs
from skewwind_ros.twin.cache import cache_dir, hash_sources, load_arrays, save_arrays
from skewwind_ros.twin.config import TwinConfig
from skewwind_ros.twin.layout import Layout
from skewwind_ros.twin.load_stage import coefficients_for, normal_coefficients_for
from skewwind_ros.twin.structure_stage import modal_model_of
from skewwind_ros.wind.directions import beta_G_from_meteo, meteo_from_enu_vector

__all__ = ["FlutterStage", "FlutterStatus", "MeasuredStage", "MEASURED_FIELDS", "FLUTTER_MIN_MODES",
           "section_models", "flutter_modal_data",
           "flutter_margin_now", "flutter_polar"]


class FlutterStatus(dict):
    """A status report: keys of /skewwind/flutter/status (docs/topics.md) plus ``level`` and ``message``."""


class FlutterStage:
    """Mean-wind statistics -> flutter margin (see module doc).

    Parameters
    ----------
    cfg : TwinConfig
    layout : Layout
    polar : tuple (beta_G, U_cr_3d, U_cr_2d, f_cr), optional
        Precomputed polar; default: computed with the flutter package.
    background : bool
        Re-solve the margin in a worker thread (live mode): the statuses in between keep the last solve, so
        a solve (0.1-0.3 s of CPU) never holds up the caller's other work, at the price of determinism (the
        solve is used when it is done). The first solve is always made in the call. Default False:
        lockstep runs are bit-identical.
    """

    def __init__(self, cfg: TwinConfig, layout: Layout, polar=None, *, background: bool = False):
        self.cfg, self.layout = cfg, layout
        self.fc = cfg.flutter
        self.per_s = max(1, int(round(1.0 / cfg.dt)))
        self.win = max(1, int(round(self.fc.window_s / cfg.dt)))
        self.sum_u: deque[tuple[int, float, float, float]] = deque()  # (step, girder-mean wind in Gs)
        self.acc = np.zeros(3)  # running sum of the window's wind vectors
        if polar is None:
            polar = self._compute_polar()
        self.beta_G, self.U_cr_3d, self.U_cr_2d, self.f_cr = (np.asarray(p, float) for p in polar)
        self._last = None  # (U, beta_G, FlutterMargin) of the last solve
        self.measured: MeasuredStage | None = None  # set by the owner: its numbers join the status
        self._k_solved = 0
        self._pool = None
        self._future = None
        if background:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="flutter-solve")

    def close(self) -> None:
        """Stop the background solver (if any)."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None

    def _solve(self, U: float, beta: float):
        E = self.layout.n_elements
        fm = flutter_margin_now(self.cfg, self.layout, np.full(E, U), np.full(E, beta), np.zeros(E))
        return U, beta, fm

    def _compute_polar(self):
        return flutter_polar(self.cfg, self.layout)

    def polar(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(beta_G [rad], U_cr_3d [m/s], U_cr_2d [m/s]) with +inf where no flutter below U_max."""
        return self.beta_G, self.U_cr_3d, self.U_cr_2d

    def update(self, t0_ns: int, elem: np.ndarray, dt_ns: int,
               ok: np.ndarray | None = None) -> list[tuple[int, FlutterStatus]]:
        """Feed an element table block (n, E, 6); returns the statuses due in it (one per simulated s).

        ``ok`` (n,) bool: rows to use (default all); the others (failed the plausibility gate) are left out of
        the statistics but keep their place in time. The window holds the used rows of the last
        ``window_s`` of data time (sliding: a fault is forgotten ``window_s`` after its last row); no status
        while it holds none. The step of a row is its stamp rounded to the nearest step.
        """
        out = []
        n = elem.shape[0]
        ok = np.ones(n, bool) if ok is None else np.asarray(ok, bool)
        k0 = (t0_ns + dt_ns // 2) // dt_ns
        vbar = None
        if ok.any():
            # girder-averaged wind vector in Gs: (U + u) along X_u, v along Y_v, w along Z_w of each Gw
            r = int(np.argmax(ok))
            T = np.asarray(T_GwGs(elem[r, :, 4], elem[r, :, 5]))             # (E, 3, 3) Gs -> Gw
            vw = np.concatenate([(elem[..., 3] + elem[..., 0])[..., None], elem[..., 1:3]], -1)
            vbar = np.einsum("eji,tej->ti", T, vw) / elem.shape[1]           # (n, 3) in Gs
        # the running sum in Python floats (the same IEEE additions, in the same order, as on a (3,) array;
        # a per-row numpy call cost more than the sums), the window's rows as (step, x, y, z)
        rows = vbar.tolist() if vbar is not None else []
        okl = ok.tolist()
        sx, sy, sz = self.acc.tolist()
        win, per_s, sum_u = self.win, self.per_s, self.sum_u
        for i in range(n):
            k = k0 + i
            if okl[i]:
                x, y, z = rows[i]
                sum_u.append((k, x, y, z))
                sx, sy, sz = sx + x, sy + y, sz + z
            while sum_u and sum_u[0][0] <= k - win:
                _k, x, y, z = sum_u.popleft()
                sx, sy, sz = sx - x, sy - y, sz - z
            if (k + 1) % per_s == 0 and sum_u:
                self._k = k
                self.acc = np.array([sx, sy, sz])
                out.append((k * dt_ns, self.status(self.acc / len(sum_u))))
        self.acc = np.array([sx, sy, sz])
        return out

    def status(self, v_mean_Gs: np.ndarray) -> FlutterStatus:
        """Status for a mean wind vector (3,) in Gs [m/s] (homogeneous along the girder).

        The flutter package's margin (``flutter_margin_from_wind``) is re-solved when the mean speed moved by
        more than 2 % or the direction by more than 2 deg since the last solve (at most every 10 s of data
        time); in between, for a homogeneous field, ``U_cr`` and the critical mode's damping are those of the
        last solve and the margin is ``U_cr / U_mean`` (exact in the speed for a fixed direction).
        """
        if getattr(self, "_T_EnuGs", None) is None:  # the bridge's Gs -> ENU rotation, once
            self._az = math.radians(float(self.layout.bridge.gs_azimuth_deg))
            self._T_EnuGs = np.asarray(T_EnuGs(self._az))
        az = self._az
        v_enu = self._T_EnuGs @ v_mean_Gs
        U, d_from, incl = (float(np.asarray(x).reshape(-1)[0]) for x in meteo_from_enu_vector(v_enu))
        beta = float(beta_G_from_meteo(d_from, az))
        applicable = U >= self.fc.min_speed_mps
        U_cr = zeta = f_cr = math.nan
        if applicable:
            if self._future is not None and self._future.done():  # a background re-solve has finished
                self._last, self._future = self._future.result(), None
            last = self._last
            k = getattr(self, "_k", 0)
            moved = last is not None and (abs(U / last[0] - 1) > 0.02 or abs(
                (beta - last[1] + math.pi) % (2 * math.pi) - math.pi) > math.radians(2.0))
            # re-solve at most every 10 s of data time (a solve is ~0.1-0.3 s of CPU; deterministic unless
            # ``background``)
            if last is None or (moved and k - self._k_solved >= 10 * self.per_s and self._future is None):
                self._k_solved = k
                if last is None or self._pool is None:
                    self._last = last = self._solve(U, beta)
                else:
                    self._future = self._pool.submit(self._solve, U, beta)
            fm = last[2]
            U_cr = fm.U_cr if math.isfinite(fm.margin) else math.inf
            zeta, f_cr = fm.zeta_now, fm.f_cr
        margin = U_cr / U if applicable else math.inf
        if not applicable:
            level, msg = "OK", f"not applicable: mean speed {U:.1f} m/s below {self.fc.min_speed_mps} m/s"
        elif margin < self.fc.error_margin:
            level, msg = "ERROR", f"flutter margin {margin:.2f} below {self.fc.error_margin}"
        elif margin < self.fc.warn_margin:
            level, msg = "WARN", f"flutter margin {margin:.2f} below {self.fc.warn_margin}"
        elif math.isinf(margin):
            level, msg = "OK", "no flutter below the solver's search limit"
        else:
            level, msg = "OK", f"flutter margin {margin:.2f}"
        clean = lambda x: x if (isinstance(x, float) and not math.isnan(x)) else -1.0  # noqa: E731
        return FlutterStatus(level=level, message=msg, margin=margin, U_cr_mps=U_cr, U_mean_mps=U,
                             direction_from_deg=math.degrees(d_from) % 360.0,
                             critical_damping_ratio=clean(zeta), f_cr_hz=clean(f_cr), applicable=applicable,
                             **(self.measured.values() if self.measured is not None else {}))


#: the values of /skewwind/flutter/measured (std_msgs/Float64MultiArray, in this order; docs/topics.md)
MEASURED_FIELDS = ("U_cr_mps", "U_lo_mps", "U_hi_mps", "U_cr_predicted_mps", "windows", "U_data_max_mps",
                   "direction_from_deg", "agree")


class MeasuredStage:
    """OMA windows -> the measured flutter margin beside the predicted one (module docstring).

    Parameters
    ----------
    stage : FlutterStage
        Its polar gives the predicted U_cr per direction.
    model_modes : sequence of int
        The model modes (the tracker's pairing indices) of the critical mode (1: its damping) or of the
        coupled pair (2: their ZW margin).
    sector_deg : float
        Half width of the direction sector around the newest window's direction [deg].
    min_speed_mps : float
        Windows below this mean speed are left out [m/s].
    max_windows, max_age_s :
        The sliding history (:class:`~skewwind_ros.flutter.measured.MarginHistory`).
    level : float
        Confidence level of the measured interval.
    rel_tolerance : float
        Relative band around the predicted U_cr (the model's own uncertainty) for the agreement test.
    method : str, optional
        The named regression (:data:`~skewwind_ros.flutter.measured_methods.MARGIN_METHODS`); default the
        stage's ``twin.flutter.measured_method``. ValueError when it does not fit the number of modes.
    """

    def __init__(self, stage: FlutterStage, model_modes, *, sector_deg: float = 30.0,
                 min_speed_mps: float = 5.0,
                 max_windows: int = 500, max_age_s: float = 30 * 86400.0, level: float = 0.95,
                 rel_tolerance: float = 0.1, method: str | None = None):
        self.stage = stage
        self.modes = tuple(int(m) for m in model_modes)
        if len(self.modes) not in (1, 2):
            raise ValueError(f"measured margin: one critical mode or a pair, got {self.modes}")
        self.method = resolve_method(stage.cfg.flutter.measured_method if method is None else method,
                                     len(self.modes))
        try:
            margin_method(self.method, len(self.modes))
        except ValueError as exc:
            raise ValueError(f"{exc} (twin.flutter.measured_method; critical modes {list(self.modes)})") \
                from None
        self.sector = math.radians(sector_deg)
        self.min_speed, self.level, self.tol = float(min_speed_mps), float(level), float(rel_tolerance)
        self.history = MarginHistory(max_windows, max_age_s)
        self.last: MeasuredMargin | None = None
        self.last_direction = math.nan

    def predicted(self, direction_from: float) -> float:
        """The polar's U_cr (3D) for a wind from ``direction_from`` [rad] (inf: none below U_max) [m/s]."""
        st = self.stage
        beta = float(beta_G_from_meteo(direction_from, math.radians(float(st.layout.bridge.gs_azimuth_deg))))
        b = (np.asarray(st.beta_G) + np.pi) % (2 * np.pi) - np.pi
        o = np.argsort(b)
        u = np.asarray(st.U_cr_3d)[o]
        if not np.isfinite(u).any():
            return math.inf
        # nearest neighbours on the circle (an inf neighbour stays inf: no interpolation across "none")
        bb = np.concatenate([b[o] - 2 * np.pi, b[o], b[o] + 2 * np.pi])
        uu = np.concatenate([u, u, u])
        q = (beta + np.pi) % (2 * np.pi) - np.pi
        k = int(np.searchsorted(bb, q, side="right"))  # bb[k - 1] <= q < bb[k]
        lo, hi = uu[k - 1], uu[k]
        x = (q - bb[k - 1]) / (bb[k] - bb[k - 1])
        if x <= 1e-12:  # on a direction of the polar
            return float(lo)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            return math.inf
        return float(lo + x * (hi - lo))

    def add(self, doc) -> dict:
        """One window document in; the measured margin of the sector now, as a report dict: ``level``
        (OK/WARN), ``message``, ``usable`` and the :data:`MEASURED_FIELDS` values. ValueError (with the
        reason) for a document that cannot be used (no wind tag, malformed)."""
        w = WindowEstimate.from_dict(doc)
        self.history.add(w)
        d = w.direction_from
        sector = (d, self.sector) if math.isfinite(d) else None
        r = self.history.estimate(model_modes=self.modes, sector=sector, U_min=self.min_speed,
                                  level=self.level, method=self.method)
        self.last, self.last_direction = r, d
        U_pred = self.predicted(d) if math.isfinite(d) else math.inf
        out = {"usable": r.usable, "level": "OK", "windows": r.n_windows, "indicator": r.indicator,
               "method": self.method}
        where = f" (wind from {math.degrees(d) % 360:.0f} +- {math.degrees(self.sector):.0f} deg)" \
            if math.isfinite(d) else ""
        if not r.usable:
            out["message"] = f"no measured margin by {self.method}{where}: {r.reason}"
            return out
        if not math.isfinite(d):  # no direction: no sector, no prediction to compare with
            agree = None
        elif math.isfinite(U_pred):
            agree = U_pred * (1 + self.tol) >= r.U_lo and U_pred * (1 - self.tol) <= r.U_hi
        else:
            agree = False
        out.update(U_cr_mps=r.U_cr, U_lo_mps=r.U_lo, U_hi_mps=r.U_hi,
                   U_cr_predicted_mps=U_pred if math.isfinite(U_pred) else -1.0,
                   U_data_max_mps=r.U_data_max, direction_from_deg=math.degrees(d) % 360 if math.isfinite(d)
                   else -1.0, agree=-1.0 if agree is None else float(agree))
        text = (f"measured U_cr {r.U_cr:.1f} m/s [{r.U_lo:.1f}, {r.U_hi:.1f}] ({100 * r.level:.0f} %, "
                f"{r.n_windows} windows up to {r.U_data_max:.1f} m/s, {self.method}){where}; predicted "
                + (f"{U_pred:.1f} m/s" if math.isfinite(U_pred) else "none below the solver's limit"))
        if agree is None:
            out["message"] = text + ": the windows carry no wind direction: not compared"
        elif agree:
            out["message"] = text + ": they agree"
        else:
            out["level"] = "WARN"
            out["message"] = text + (f": they disagree beyond their uncertainty (prediction "
                                     f"+-{100 * self.tol:.0f} %)")
        return out

    def values(self) -> dict:
        """The last measured numbers for the flutter status (``-1.0`` where unknown: never NaN) and the
        regression's name."""
        r = self.last
        ok = r is not None and r.usable
        return {"measured_U_cr_mps": r.U_cr if ok else -1.0, "measured_U_lo_mps": r.U_lo if ok else -1.0,
                "measured_U_hi_mps": r.U_hi if ok else -1.0,
                "measured_windows": r.n_windows if r is not None else 0, "measured_method": self.method}


def section_models(layout: Layout):
    """(3D coefficient model, normal-wind model or None) of the girder's (first) aerodynamic section."""
    br = layout.bridge
    sec = str(br.aero_section[0])
    return coefficients_for(sec), normal_coefficients_for(sec)


@lru_cache(maxsize=4)
def flutter_modal_data(bridge_id: str, n_modes: int):
    """The flutter package's modal data for the twin's modal model.

    For an FE bridge the flutter basis is chosen by kind (``flutter.bridge.select_modes``: the lowest
    lateral, vertical and torsional modes), not "the first n": a floating bridge's first tens of modes are
    lateral and pontoon-heave modes, and a basis without a torsional mode cannot flutter at all. A basis with
    no torsional mode raises, so the margin is never reported as "no flutter" for that reason.
    """
    mm = modal_model_of(bridge_id, n_modes)
    sel = None
    if mm.source == "fe":
        if n_modes < FLUTTER_MIN_MODES:  # the flutter basis does not depend on the response truncation
            mm = modal_model_of(bridge_id, FLUTTER_MIN_MODES)
        sel = select_modes(mm.classes, mm.freqs_hz)
    if "torsional" not in set(np.asarray(mm.classes)[sel if sel is not None else slice(None)]):
        raise ValueError(f"bridge {bridge_id!r}: the modal model ({mm.n_modes} modes) has no torsional mode, "
                         "so flutter cannot be assessed; raise twin.n_modes")
    return ModalData.from_modal_model(mm, sel)


#: modes computed for the flutter basis of an FE bridge (then selected by kind), whatever twin.n_modes is.
FLUTTER_MIN_MODES = 100


def flutter_margin_now(cfg: TwinConfig, layout: Layout, U: np.ndarray, beta_G: np.ndarray,
                       theta_G: np.ndarray):
    """The flutter package's live margin (``flutter.margin.flutter_margin_from_wind``) for a mean wind field
    given per element (U [m/s], beta_G, theta_G [rad]); thresholds from ``cfg.flutter``."""
    f = cfg.flutter
    th = MarginThresholds(warn=f.warn_margin, error=f.error_margin, U_min=max(f.min_speed_mps, 1e-6))
    c3, _ = section_models(layout)
    br = layout.bridge
    return flutter_margin_from_wind(flutter_modal_data(cfg.bridge, cfg.n_modes), br.T_LsGs, br.B, c3, U,
                                    beta_G, theta_G, thresholds=th)


def _polar_cache_file(cfg: TwinConfig, layout: Layout, n_dir: int, U_max: float) -> Path:
    h = hashlib.sha256()
    h.update(Path(resolve_bridge_path(cfg.bridge)).read_bytes())
    sec = str(layout.bridge.aero_section[0])
    for d in coefficient_dirs():
        for name in (f"{sec}.csv", f"{sec}_normal.csv"):
            if (d / name).exists():
                h.update((d / name).read_bytes())
    hash_sources(h, structure_pkg, flutter_pkg)  # a cached polar must not outlive the code that computed it
    h.update(f"{cfg.n_modes}|{n_dir}|{U_max}|polar-v2".encode())
    return cache_dir() / f"polar-{h.hexdigest()[:20]}.npz"


def flutter_polar(cfg: TwinConfig, layout: Layout, n_dir: int = 36, U_max: float = 150.0,
                  cache: bool = True):
    """U_cr(beta_G) polar from the flutter package's direction sweep (3D quasi-steady skew-wind forces and,
    when the section has normal-wind data, the 2D normal-projection approach).

    Returns (beta_G (D,) [rad], U_cr_3d (D,), U_cr_2d (D,), f_cr_3d (D,) [Hz]); U_cr = min(flutter,
    divergence), ``+inf`` where none below ``U_max`` or where the 2D approach is not available.
    The result is cached on disk (``$SKEWWIND_CACHE_DIR`` or ``~/.cache/skewwind``) under a hash of the
    bridge file, the coefficient files and the sweep settings, so a restarted node starts at once.
    """
    path = _polar_cache_file(cfg, layout, n_dir, U_max) if cache else None
    cached = load_arrays(path, ("beta_G", "U3", "U2", "f3")) if path is not None else None
    if cached is not None:
        return cached
    c3, normal = section_models(layout)
    br = layout.bridge
    betas = np.arange(n_dir) * (360.0 / n_dir)
    r = direction_sweep(flutter_modal_data(cfg.bridge, cfg.n_modes), br.T_LsGs, br.B, br.H, coeffs=c3,
                        normal=normal, beta_G_deg=betas, U_max=U_max)
    inf = lambda x: np.where(np.isfinite(x), x, np.inf)  # noqa: E731
    u3 = inf(r.critical("3D"))
    u2 = inf(r.critical("2D")) if "2D" in r.U_flutter else np.full(n_dir, np.inf)
    b = (np.deg2rad(betas) + np.pi) % (2 * np.pi) - np.pi
    f3 = inf(r.f_cr["3D"])
    if path is not None:
        save_arrays(path, beta_G=b, U3=u3, U2=u2, f3=f3)
    return b, u3, u2, f3
