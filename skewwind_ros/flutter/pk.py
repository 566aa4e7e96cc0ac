"""Section flutter by the p-k method (iterative complex eigenvalue) with mode tracking.

At each wind speed U and for each aeroelastic mode, guess ``omega``, evaluate the real
``M_a, C_a(omega), K_a(omega)``, solve the quadratic eigenvalue problem
``(s^2 (M - M_a) + s (C - C_a) + (K - K_a)) x = 0``, take the eigenvalue ``s`` of the tracked mode and set
``omega = Im s``; repeat until ``omega`` is stationary. The damping ratio is ``zeta = -Re s / |s|``;
flutter is the lowest U where a mode's zeta crosses zero (refined by Brent's method). At zeta = 0 the
converged p-k point is an exact harmonic solution, so U_cr does not depend on the real/complex formulation.
The model is a :class:`~skewwind_ros.flutter.model.SectionModel` (or anything with its ``eig``,
``structural_modes``, ``aero``, ``M``, ``K``, ``B``, ``dof_names`` and ``n``: the bridge's modal model).
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from skewwind_ros.flutter.model import SectionModel, qep_newton
from skewwind_ros.flutter.result import FlutterResult, classify_mode

__all__ = ["solve_pk"]


def _pk_point(
    model, U: float, s_prev: complex, x_prev: np.ndarray, tol: float, max_iter: int, omega_ref: float,
    slope: float = np.nan,
):
    """Converge one tracked mode at speed U (see :func:`_pk_batch`); returns scalars for that mode."""
    s, x, ok, it, ch, cost, sl = _pk_batch(
        model, U, np.array([s_prev]), x_prev[:, None], tol, max_iter, np.array([omega_ref]), np.array([slope])
    )
    return s[0], x[:, 0], bool(ok[0]), int(it[0]), float(ch[0]), float(cost[0]), float(sl[0])


def _pk_batch(
    model, U: float, s_prev: np.ndarray, x_prev: np.ndarray, tol: float, max_iter: int, omega_ref: np.ndarray,
    slope: np.ndarray | None = None,
):
    """Converge several tracked modes at speed U together (one batched eigen-solution per iteration).

    Each mode j starts from its eigenpair (s_prev[j], x_prev[:, j]) at a nearby speed. At each iteration
    the eigenvalue kept for a mode is the one closest to its previous eigenvalue in the complex plane whose
    eigenvector best matches (MAC): continuity of both, so a mode does not jump onto a neighbouring branch.
    The frequency update is a secant step on ``f(omega) = Im s(omega) - omega`` (falling back to the plain
    fixed-point step). A mode whose frequency collapses to zero (static-divergence branch, overdamped pair)
    converges to a non-oscillatory root evaluated at ``omega -> 0``. ``slope`` (m,): ``df/domega`` of each
    mode from a nearby speed (NaN: unknown), for a secant-like first step instead of the fixed-point one.

    Returns (s (m,), x (n, m), converged (m,), iterations (m,), last relative change (m,), match cost (m,),
    slope (m,): the last secant slope ``df/domega``, or the one given).
    """
    nmode = s_prev.size
    omega_ref = np.maximum(np.asarray(omega_ref, float), 1e-12)
    freq_dep = getattr(model.aero, "frequency_dependent", True)
    newton = _NEWTON and freq_dep and hasattr(model, "qep")
    # results of every mode, written when a mode converges (or at the iteration limit)
    s_out = np.array(s_prev, complex)
    x_out = np.array(x_prev, complex)
    c_out = np.full(nmode, np.inf)
    ch_out = np.full(nmode, np.inf)
    it_out = np.zeros(nmode, int)
    ok_out = np.zeros(nmode, bool)
    # the state of the modes still iterating, compressed whenever some converge (rows: modes)
    a = np.arange(nmode)
    low = 1e-3 * omega_ref
    floor = 1e-6 * omega_ref
    om = np.maximum(np.abs(s_prev.imag), floor)
    match = _Match(np.array(s_prev, complex), x_out.T, np.maximum(np.abs(s_prev), low), omega_ref)
    s = s_out.copy()
    x = np.array(x_out.T)  # (m, n)
    c = np.full(nmode, np.inf)
    om_old = np.full(nmode, np.nan)
    f_old = np.full(nmode, np.nan)
    n_real = np.zeros(nmode, int)
    ch = np.full(nmode, np.inf)
    sl = np.full(nmode, np.nan) if slope is None else np.array(slope, float)
    sl_out = sl.copy()
    tol_n = max(1e-3 * tol, 1e-13)
    it = 0
    s_old, x_old = s.copy(), x.copy()
    rate = np.full(nmode, np.nan)
    ch_old = si_old = np.full(nmode, np.nan)
    for it in range(1, max_iter + 1):
        s, x, c = _select(model, U, om, s, x, c, match, low, newton, tol_n, rate)
        si = np.abs(s.imag)
        g = np.maximum(si, floor)
        f = g - om
        ch = np.abs(f) / np.maximum(om, low)
        with np.errstate(divide="ignore", invalid="ignore"):
            sec = (f - f_old) / (om - om_old)
        sl = np.where(np.isfinite(sec), sec, sl)
        # a non-oscillatory root (overdamped or divergent branch) has no p-k frequency: accept it once it has
        # stayed real for three iterations
        n_real = np.where(si < low, n_real + 1, 0)
        conv = (ch < tol) | (not freq_dep) | (n_real >= 3)
        if conv.all():
            s_out[a], x_out[:, a], c_out[a], ch_out[a], it_out[a], ok_out[a], sl_out[a] = (
                s, x.T, c, ch, it, True, sl)
            return s_out, x_out, ok_out, it_out, ch_out, c_out, sl_out
        new, secant = _next_omega(it, om, g, f, om_old, f_old, sl)
        if _EXTRAPOLATE and it > 1:
            ext = ~conv & secant & (ch * ch_old < tol) & (si >= low) & (si_old >= low)
            if ext.any():
                s, x, ext = _extrapolate(ext, new, om, om_old, s, s_old, x, x_old, tol)
                conv = conv | ext
        if conv.any():
            d = a[conv]
            s_out[d], x_out[:, d], c_out[d], ch_out[d], it_out[d], ok_out[d], sl_out[d] = (
                s[conv], x[conv].T, c[conv], ch[conv], it, True, sl[conv])
            if conv.all():
                return s_out, x_out, ok_out, it_out, ch_out, c_out, sl_out
            st = ~conv
            a, s, x, c, om, f, ch, sl, si = a[st], s[st], x[st], c[st], om[st], f[st], ch[st], sl[st], si[st]
            n_real, low, floor, new, rate = n_real[st], low[st], floor[st], new[st], rate[st]
            match = match.take(st)
        s_old, x_old, ch_old, si_old = s.copy(), x.copy(), ch, si
        om_old, f_old, om = om, f, np.maximum(new, floor)
    # the iteration limit: the modes still iterating keep their last eigenpair, not converged
    s_out[a], x_out[:, a], c_out[a], ch_out[a], it_out[a], sl_out[a] = s, x.T, c, ch, it, sl
    return s_out, x_out, ok_out, it_out, ch_out, c_out, sl_out


def _extrapolate(cand, new, om, om_old, s, s_old, x, x_old, tol: float):
    """The eigenpairs extrapolated linearly in omega to the secant's frequency ``new`` from the last two
    iterates (``om_old`` -> ``om``), for the candidates ``cand`` (modes whose last two frequency changes
    multiply to below tol): the secant's frequency and this eigenpair are second-order accurate, taken
    instead of one more iteration where the step contracts (|t| <= 1/2) and the correction is below tol
    relative. Returns (s, x, taken)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (new - om) / (om - om_old)
        ds = t * (s - s_old)
    ext = cand & (np.abs(t) <= 0.5) & (np.abs(ds) <= tol * np.abs(s))
    if not ext.any():
        return s, x, ext
    xe = x + t[:, None] * (x - x_old)
    return (np.where(ext, s + ds, s),
            np.where(ext[:, None], xe / np.linalg.norm(xe, axis=1, keepdims=True), x), ext)


def _select(model, U, om, s, x, c, match, low, newton: bool, tol_n: float, rate):
    """The eigenpair of each mode at (U, om) continuing its current one ``(s, x)``: by inverse iteration
    from it, and where that is not a clear continuation of the previous eigenpair (poor match,
    non-oscillatory, not converged) by the full eigen-solution and the best match. ``rate``: the modes'
    inverse-iteration convergence constants (in/out, :func:`~skewwind_ros.flutter.model.qep_newton`).
    Returns (s, x, cost)."""
    redo = None
    if newton:
        sn, xn, okn = qep_newton(*model.qep(U, om), s, x, tol=tol_n, rate=rate if _RATE else None)
        cn = match.cost1(sn, xn)
        keep = okn & (cn < _NEWTON_COST) & (np.abs(sn.imag) >= low)
        if keep.all():
            return sn, xn, cn
        s, x, c = s.copy(), x.copy(), c.copy()
        s[keep], x[keep], c[keep] = sn[keep], xn[keep], cn[keep]
        redo = np.flatnonzero(~keep)
    else:
        redo = np.arange(s.size)
    if redo.size:
        sf, X = model.eig(U, om[redo])  # (r, 2n), (r, n, 2n)
        cost = match.cost(sf, X, redo)
        i = np.argmin(cost, axis=1)
        ar = np.arange(redo.size)
        s, x, c = s.copy(), x.copy(), c.copy()
        s[redo], x[redo], c[redo] = sf[ar, i], X[ar, :, i], cost[ar, i]
    return s, x, c


def _next_omega(it: int, om, g, f, om_old, f_old, slope):
    """The p-k frequency update: the secant step on ``f(omega) = Im s(omega) - omega`` from the last two
    iterates (at the first iteration: with the slope ``df/domega`` known from a nearby speed, if any) where
    it is finite and stays within a factor 2 of the iterate, else the fixed-point value ``g``; relaxed steps
    after 15 iterations (slow or cycling iterations of strongly coupled branches). Returns (the new
    frequencies, where the secant step was taken)."""
    new = g.copy()
    with np.errstate(divide="ignore", invalid="ignore"):
        sec = om - f * (om - om_old) / (f - f_old)
        if it == 1 and _SLOPE:
            sec = om - f / slope
    good = np.isfinite(sec) & (sec > 0.5 * np.minimum(om, g)) & (sec < 2.0 * np.maximum(om, g))
    new[good] = sec[good]
    if it > 15:
        return om + (0.5 if it % 2 else 0.3) * f, np.zeros(om.shape, bool)
    return new, good


#: Accept the secant-extrapolated eigenpair once two successive changes are small enough (False: before).
_EXTRAPOLATE = True
#: Carry each mode's inverse-iteration convergence constant between p-k iterations (False: before).
_RATE = True
#: Carry each mode's secant slope to the next speed (False: a fixed-point first step, the behaviour before).
_SLOPE = True
#: Start each refinement point from the nearest two converged ones (False: from the bracket's ends, before).
_WARM = True
#: Match cost below which an inverse-iteration eigenpair is accepted without the full eigen-solution.
_NEWTON_COST = 0.1
#: Use inverse iteration (:func:`~skewwind_ros.flutter.model.qep_newton`) for frequency-dependent forces
#: (False: a full eigen-solution at every p-k iteration, the behaviour before issue 16; tests compare both).
_NEWTON = True


class _Match:
    """Cost of candidate eigenpairs as continuations of the previous ones ``(s_prev (m,), x_prev (m, n))``:
    ``1 - MAC + min(|s - s_prev| / scale, 5)``, plus 10 for a root in the lower half plane; the parts that
    do not change between iterations computed once."""

    def __init__(self, s_prev, x_prev, scale, omega_ref):
        self.sp, self.cx, self.scale = s_prev, np.conj(x_prev), scale
        self.den = np.maximum(np.einsum("ai,ai->a", self.cx, x_prev).real, 1e-300)
        self.low = -1e-9 * omega_ref

    def take(self, rows) -> _Match:
        m = object.__new__(_Match)
        m.sp, m.cx, m.scale, m.den, m.low = (self.sp[rows], self.cx[rows], self.scale[rows], self.den[rows],
                                             self.low[rows])
        return m

    def cost(self, s, X, rows):
        """Candidates ``s (r, k)``, ``X (r, n, k)`` for the modes ``rows`` -> (r, k)."""
        mac = np.abs(np.einsum("ai,aik->ak", self.cx[rows], X)) ** 2 / self.den[rows, None]
        dist = np.abs(s - self.sp[rows, None]) / self.scale[rows, None]
        return (1.0 - mac) + np.minimum(dist, 5.0) + np.where(s.imag < self.low[rows, None], 10.0, 0.0)

    def cost1(self, s, x):
        """One candidate per mode, ``s (m,)``, ``x (m, n)`` -> (m,)."""
        mac = np.abs(np.einsum("ai,ai->a", self.cx, x)) ** 2 / self.den
        dist = np.abs(s - self.sp) / self.scale
        return (1.0 - mac) + np.minimum(dist, 5.0) + np.where(s.imag < self.low, 10.0, 0.0)


#: Relative frequency tolerance of the p-k points on the damping curves (the critical point itself is refined
#: with the caller's ``tol``).
_CURVE_TOL = 1e-5
#: Match cost (1 - MAC + relative eigenvalue jump) above which a speed step is halved.
_TRACK_COST = 0.35
#: Damping ratios within this of the stability limit count as neutral (round-off of exactly undamped DOFs).
_ZETA_TOL = 1e-9


def _zeta(s: complex) -> float:
    return float(-s.real / abs(s)) if abs(s) > 0 else 0.0


def solve_pk(
    model: SectionModel,
    U_max: float,
    n_speeds: int = 80,
    U_min: float | None = None,
    tol: float = 1e-9,
    max_iter: int = 60,
    modes: list[int] | None = None,
    zeta_flutter: float = 0.0,
    beyond: float | None = 0.25,
) -> FlutterResult:
    """Flutter of a section by the p-k method with mode tracking (module docstring).

    Parameters
    ----------
    model : SectionModel
    U_max : float
        Highest wind speed searched [m/s], > 0.
    n_speeds : int
        Grid points for the damping curves (the crossing is then refined by Brent's method).
    U_min : float, optional
        First speed (default ``U_max / n_speeds``).
    tol : float
        Relative frequency tolerance of the p-k iteration.
    max_iter : int
        Iteration limit; a point that does not converge is reported in ``diagnostics`` (not raised).
    modes : list of int, optional
        Tracked modes (indices into the structural modes sorted by frequency); default all.
    zeta_flutter : float
        Damping ratio defining the stability limit (0: neutral stability).
    beyond : float or None
        Once a mode is unstable, continue the damping curves only up to ``(1 + beyond)`` times that speed
        (None: always up to U_max).

    Returns
    -------
    FlutterResult
    """
    if not (U_max > 0 and np.isfinite(U_max)):
        raise ValueError(f"solve_pk: U_max must be finite and > 0, got {U_max!r}")
    if n_speeds < 2:
        raise ValueError(f"solve_pk: n_speeds must be >= 2, got {n_speeds!r}")
    U0 = U_min if U_min is not None else U_max / n_speeds
    if not 0 < U0 < U_max:
        raise ValueError(f"solve_pk: U_min must lie in (0, U_max), got {U0!r}")
    Us_all = np.linspace(U0, U_max, n_speeds)
    w0, V0 = model.structural_modes()
    idx = list(range(model.n)) if modes is None else list(modes)
    tracker = _ModeTracker(model, idx, w0, tol, max_iter)
    zeta, freq, conv, vecs = tracker.damping_curves(_still_air_states(model, idx, w0, V0), Us_all,
                                                    zeta_flutter, beyond)
    Us = Us_all[:zeta.shape[0]]
    diags = tracker.diags
    res = FlutterResult(U_max=float(U_max), U=Us, zeta=zeta, freq=freq, converged=conv, diagnostics=diags)
    # static divergence: smallest U where det(K - K_a(omega -> 0)) changes sign
    res.U_div = _divergence_speed(model, Us_all)
    # flutter: first grid interval where some mode's zeta goes below zeta_flutter
    # a neutrally stable mode (zeta = 0 to round-off, e.g. an undamped DOF without aerodynamic forces)
    # is not flutter: the crossing must go below -_ZETA_TOL
    g = zeta - zeta_flutter + _ZETA_TOL
    first = _first_crossing(g, freq)
    if g[0].min() <= 0 and first is None:
        j = int(np.argmin(g[0]))
        diags.append(f"mode {idx[j] + 1} already unstable at the first speed U={Us[0]:.4g} m/s")
    if first is None and g[0].min() <= 0:
        res.status = "unstable at U_min"
        return res
    if first is None:
        res.status = "none below U_max"
        if np.isfinite(res.U_div):
            res.status = "divergence first"
        return res
    iu, j = first
    return _refine_crossing(model, res, Us[iu - 1:iu + 1], vecs[iu - 1][j], vecs[iu][j], idx[j], w0[idx[j]],
                            zeta_flutter, tol, max_iter, tracker.slope[j] if _SLOPE else np.nan)


def _still_air_states(model, idx: list[int], w0: np.ndarray, V0: np.ndarray) -> list:
    """Start of each tracked mode (s, x): the zero-wind (damped) structural eigenpair closest to its undamped
    mode."""
    s_st, X_st = _still_air_eig(model)
    V = V0[:, idx].astype(complex)  # (n, k)
    m = np.abs(np.conj(V).T @ X_st) ** 2 / (np.sum(np.abs(V) ** 2, axis=0)[:, None]
                                            * np.sum(np.abs(X_st) ** 2, axis=0)[None, :])  # MAC (k, 2n)
    w = w0[idx][:, None]
    cost = (1 - m) + np.abs(np.abs(s_st.imag)[None, :] - w) / np.maximum(w, 1e-12) + (s_st.imag < 0) * 10
    best = np.argmin(cost, axis=1)
    return [(s_st[i], X_st[:, i]) for i in best]


def _still_air_eig(model):
    """Eigenvalues (2n,) and unit displacement eigenvectors (n, 2n) at zero wind: in closed form for
    uncoupled DOFs (diagonal M, C, K with every damping ratio below 1, e.g. modal coordinates:
    ``s = omega (-zeta +- i sqrt(1 - zeta^2))`` on unit vectors), else the full eigen-solution."""
    M, C, K = model.M, model.C, model.K
    m, c, k = np.diagonal(M), np.diagonal(C), np.diagonal(K)
    if all(np.array_equal(A, np.diag(d)) for A, d in ((M, m), (C, c), (K, k))) and np.all(m > 0) \
            and np.all(k > 0):
        w = np.sqrt(k / m)
        z = c / (2.0 * np.sqrt(k * m))
        if np.all(z < 1.0):
            wd = w * np.sqrt(1.0 - z * z)
            s = np.concatenate([-z * w + 1j * wd, -z * w - 1j * wd])
            eye = np.eye(m.size, dtype=complex)
            return s, np.concatenate([eye, eye], axis=1)
    return model.eig(0.0, 1.0)


def _first_crossing(g: np.ndarray, freq: np.ndarray) -> tuple[int, int] | None:
    """(speed index, mode) of the first grid interval where ``g`` (damping above the limit) turns <= 0."""
    n_speeds, nm = g.shape
    first = None
    for iu in range(1, n_speeds):
        for j in range(nm):
            if g[iu - 1, j] > 0 >= g[iu, j] and freq[iu, j] > 0:
                if first is None or iu < first[0]:
                    first = (iu, j)
        if first is not None:
            break
    return first


def _refine_crossing(model, res: FlutterResult, U_pair, left, right, mode: int, w_ref: float,
                     zeta_flutter: float, tol: float, max_iter: int, slope: float = np.nan) -> FlutterResult:
    """Refine the crossing of ``mode`` between the speeds ``U_pair`` by Brent's method and fill ``res``.

    ``left``, ``right``: the mode's eigenpairs (s, x) at the two speeds; ``w_ref`` its still-air frequency;
    ``slope`` its p-k secant slope from the damping curves (NaN: unknown).
    """
    diags = res.diagnostics
    sL, xL = left
    sR, _ = right
    UL, UR = float(U_pair[0]), float(U_pair[1])
    U_max = res.U_max

    def start(U):
        # start from the eigenvalue interpolated between the bracketing speeds (fewer p-k iterations)
        t = (U - UL) / (UR - UL)
        s0 = sL + t * (sR - sL)
        return s0 if abs(s0 - sL) < 0.5 * abs(sL) else sL

    seen: dict = {}

    def warm(U):
        # Brent's later points lie close to earlier ones: start from the line through the two nearest
        # converged points (and the nearest one's eigenvector), far closer than the bracket's ends
        near = sorted((abs(U - Ui), Ui) for Ui, r in seen.items() if r[2])[:2]
        if len(near) < 2:
            return start(U), xL, slope
        (_, Ua), (_, Ub) = near
        sa, sb = seen[Ua][0], seen[Ub][0]
        s0 = sa + (U - Ua) / (Ub - Ua) * (sb - sa)
        return (s0 if abs(s0 - sa) < 0.5 * abs(sa) else sa), seen[Ua][1], seen[Ua][6]

    def point(U):
        # the p-k points are kept: Brent's root is a point it evaluated, whose eigenpair is then taken as it
        # is (the same computation, not repeated)
        if U not in seen:
            s0, x0, sl = warm(U) if _WARM else (start(U), xL, np.nan)
            seen[U] = _pk_point(model, U, s0, x0, tol, max_iter, w_ref, sl)
        return seen[U]

    def zeta_at(U):
        s, x, ok, it, ch, _, _ = point(U)
        if not ok:
            diags.append(f"p-k not converged while refining: U={U:.6g} m/s, {it} iterations, change {ch:.2e}")
        return _zeta(s) - zeta_flutter + _ZETA_TOL

    try:
        U_cr = optimize.brentq(zeta_at, UL, UR, xtol=1e-9 * U_max, rtol=1e-11)
    except ValueError as exc:
        diags.append(f"refinement of the crossing between U={UL:.4g} and {UR:.4g} failed: {exc}")
        res.status = "not converged"
        return res
    s, x, ok, _, _, _, _ = point(U_cr)
    res.U_cr, res.f_cr = float(U_cr), float(abs(s.imag) / (2 * np.pi))
    res.K_cr = float(model.B * abs(s.imag) / U_cr)
    res.mode = x / x[np.argmax(np.abs(x))]
    res.critical_mode = mode
    res.found = True
    res.status = "flutter" if ok else "not converged"
    res.kind = classify_mode(res.mode, model.M, model.K, model.dof_names)
    if np.isfinite(res.U_div) and res.U_div < res.U_cr:
        res.status = "divergence first"
    return res


class _ModeTracker:
    """Follows the tracked aeroelastic modes along increasing speed (the damping curves of :func:`solve_pk`).

    Each accepted speed step must match every mode's previous eigenpair well (MAC and eigenvalue continuity,
    cost below :data:`_TRACK_COST`), else the step is halved (up to 5 times); what stays ambiguous is
    reported in ``diags``. ``hist`` holds the last two accepted speeds for the eigenvalue predictor.
    """

    def __init__(self, model, idx: list[int], w0: np.ndarray, tol: float, max_iter: int) -> None:
        self.model, self.idx, self.w0, self.tol, self.max_iter = model, idx, w0, tol, max_iter
        self.nm = len(idx)
        self.freq_dep = getattr(model.aero, "frequency_dependent", True)
        self.hist = {"U0": None, "s0": None, "U1": 0.0}
        self.slope = np.full(self.nm, np.nan)  # each mode's last p-k secant slope df/domega
        self.diags: list[str] = []

    def advance(self, states, U_to: float, ok_out: list) -> tuple[list, float]:
        """The tracked eigenpairs at ``U_to`` from ``states`` at a nearby speed, and the worst match cost."""
        model, idx, w0, nm = self.model, self.idx, self.w0, self.nm
        new = []
        if not self.freq_dep:
            # frequency-independent forces: one eigen-solution serves every mode; assign eigenpairs to the
            # tracked modes jointly (Hungarian algorithm on MAC + eigenvalue continuity): no two modes can
            # take the same branch
            s, X = model.eig(U_to, 1.0)
            Xp = np.stack([x for _, x in states], axis=1)
            sp = np.array([sv for sv, _ in states])
            m = np.abs(np.conj(Xp).T @ X) ** 2  # unit-norm vectors
            scale = np.maximum(np.abs(sp), 1e-3 * w0[idx])[:, None]
            cost = (1.0 - m) + np.minimum(np.abs(s[None, :] - sp[:, None]) / scale, 5.0)
            cost = cost + np.where(s.imag[None, :] < -1e-9 * w0[idx][:, None], 10.0, 0.0)
            r, c = optimize.linear_sum_assignment(cost)
            i = c[np.argsort(r)]
            jj = np.arange(nm)
            d = np.minimum(np.abs(s[i] - sp) / scale[:, 0], 5.0)
            # a rotated eigenvector inside a (nearly) degenerate cluster is harmless when the eigenvalue is
            # continuous: the vector mismatch only counts in proportion to the eigenvalue jump
            quality = d + (1.0 - m[jj, i]) * np.minimum(1.0, d / 0.02)
            for j in range(nm):
                new.append((s[i[j]], X[:, i[j]]))
                ok_out.append((True, 1, 0.0))
            return new, float(np.max(quality))
        sp = np.array([sv for sv, _ in states])
        Xp = np.stack([x for _, x in states], axis=1)
        # predictor: linear extrapolation of each eigenvalue from the last two accepted speeds
        hist = self.hist
        if hist["U0"] is not None and hist["U1"] > hist["U0"]:
            t = (U_to - hist["U1"]) / (hist["U1"] - hist["U0"])
            pred = sp + t * (sp - hist["s0"])
            sp = np.where(np.abs(pred - sp) < 0.5 * np.abs(sp), pred, sp)
        s, x, ok, it, ch, cost, self.slope = _pk_batch(model, U_to, sp, Xp, max(self.tol, _CURVE_TOL),
                                                       self.max_iter, w0[idx], self.slope)
        for j in range(nm):
            ok_out.append((bool(ok[j]), int(it[j]), float(ch[j])))
            new.append((s[j], x[:, j]))
        return new, float(np.max(cost))

    def _went_real(self, trial, states) -> list[int]:
        """Modes (1-based) that turn non-oscillatory between ``states`` and ``trial``."""
        return [self.idx[j] + 1 for j in range(self.nm)
                if abs(trial[j][0].imag) < 1e-3 * self.w0[self.idx[j]] <= abs(states[j][0].imag)]

    def march(self, states, U_from: float, U_to: float) -> tuple[list, list]:
        """March from ``U_from`` to ``U_to``; halve the step (up to 5 times) while the best match is poor.

        Returns the eigenpairs at ``U_to`` and the (converged, iterations, change) of its last step per mode.
        """
        U_a = U_from
        while U_a < U_to:
            h = U_to - U_a
            for _ in range(6):
                oks: list = []
                trial, worst = self.advance(states, U_a + h, oks)
                turns_real = bool(self._went_real(trial, states))
                if worst < _TRACK_COST or h < (U_to - U_from) / 32 or turns_real:
                    break
                h /= 2
            if worst >= _TRACK_COST:
                went_real = self._went_real(trial, states)
                if went_real:
                    self.diags.append(
                        f"mode(s) {went_real} turn non-oscillatory (overdamped or divergent) near "
                        f"U={U_a + h:.4g} m/s"
                    )
                else:
                    self.diags.append(
                        f"mode tracking ambiguous near U={U_a + h:.4g} m/s (match cost {worst:.2f})")
            self.hist["U0"], self.hist["s0"] = self.hist["U1"], np.array([sv for sv, _ in states])
            states, U_a = trial, U_a + h
            self.hist["U1"] = U_a
        return states, oks

    def damping_curves(self, states, Us: np.ndarray, zeta_flutter: float, beyond: float | None):
        """Damping ratio, frequency [Hz], convergence and eigenpairs per speed of ``Us`` and tracked mode.

        The curves stop ``beyond`` (relative) above the first speed where a mode turns unstable.
        """
        n_speeds, nm = Us.size, self.nm
        zeta = np.full((n_speeds, nm), np.nan)
        freq = np.full((n_speeds, nm), np.nan)
        conv = np.zeros((n_speeds, nm), bool)
        vecs = [[None] * nm for _ in range(n_speeds)]
        U_prev = 0.0
        n_last = None
        for iu, U in enumerate(Us):
            states, oks = self.march(states, U_prev, U)
            for j in range(nm):
                ok, it, ch = oks[j]
                if not ok:
                    self.diags.append(
                        f"p-k not converged: U={U:.4g} m/s, mode {self.idx[j] + 1}, {it} iterations, "
                        f"last relative frequency change {ch:.2e}"
                    )
                s, x = states[j]
                zeta[iu, j], freq[iu, j], conv[iu, j] = _zeta(s), abs(s.imag) / (2 * np.pi), ok
                vecs[iu][j] = (s, x)
            U_prev = U
            below = zeta[iu] < zeta_flutter - _ZETA_TOL
            crossed = iu > 0 and np.any(below & (zeta[iu - 1] > zeta_flutter - _ZETA_TOL))
            if beyond is not None and crossed and n_last is None:
                n_last = int(np.searchsorted(Us, U * (1.0 + beyond), side="right"))
            if n_last is not None and iu + 1 >= n_last:
                break
        keep = iu + 1
        return zeta[:keep], freq[:keep], conv[:keep], vecs[:keep]


def _divergence_speed(model: SectionModel, Us: np.ndarray) -> float:
    """Smallest U (refined) where a REAL eigenvalue of K^-1 (K - K_a(U, omega -> 0)) crosses zero.

    ``sign(det) * min |lambda|`` is continuous through such a crossing and starts at +1 for U = 0.
    """
    w0, _ = model.structural_modes()
    om = 1e-6 * max(w0.min(), 1e-6)
    Kinv = np.linalg.inv(model.K)

    def measure(lam):
        return np.sign(np.prod(lam, axis=-1).real) * np.min(np.abs(lam), axis=-1)

    def dmin(U):
        _, _, Ka = model.aero.real_matrices(U, om)
        return float(measure(np.linalg.eigvals(Kinv @ (model.K - Ka))))

    # the scan in one batched call where the aerodynamic model gives K_a at many speeds at once (the root
    # is refined with dmin alone, so only the bracket comes from here)
    many = getattr(model.aero, "stiffness_at_speeds", None)
    if many is not None:
        vals = measure(np.linalg.eigvals(Kinv @ (model.K - many(Us, om))))
    else:
        vals = np.array([dmin(U) for U in Us])
    bad = np.flatnonzero(vals <= 0)
    if bad.size == 0:
        return float("nan")
    i = int(bad[0])
    if i == 0:
        return float(Us[0])
    return float(optimize.brentq(dmin, Us[i - 1], Us[i]))
