"""Modal time integration of eq. 131 (with the aeroelastic terms of eqs. 132-133 on the left-hand side).

Modal equations (unit modal masses)::

    q'' + (C_modal + C_extra) q' + (K_modal + K_extra) q = Q(t)

``K_extra``/``C_extra`` are modal aeroelastic matrices (e.g. from
:func:`~skewwind_ros.structure.aeroelastic.modal_aero_matrices`), added with the sign of eqs. 132-133.

Methods
-------
'exact'
    Exact discretisation of the state-space form ``x' = A x + B Q`` (matrix exponential of an augmented
    matrix, Van Loan 1978). ``hold='zoh'``: Q constant over the step (the value passed to ``step``);
    ``hold='foh'``: Q linear between the previous call's value and the one passed (exact for piecewise-linear
    loads).
'newmark'
    Newmark-beta average acceleration (gamma = 1/2, beta = 1/4, Newmark 1959), unconditionally stable,
    written as one linear map of the state (q, q', q'') so a step is two small matrix-vector products.

In both, ``step(force)`` advances the state from t to t + dt where ``force`` is the load at t + dt (FOH and
Newmark) or over [t, t + dt) (ZOH); accelerations are those at t + dt from the equation of motion.

Force input to ``step``/``run``: modal forces ``(nm,)`` [N m per unit q]; element loads per unit length
``(n_el, 6)`` in Gs [N/m]; or nodal loads ``(n_nodes, 6)`` in Gs [N, N m] (see aeroelastic.py for the rule).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from skewwind_ros.structure.aeroelastic import load_projection, project_loads


class ModalState:
    """Modal state at time ``t`` [s]: ``q``, ``qd``, ``qdd`` of shape ``(nm,)`` (``(n_t, nm)`` from run).

    A plain slotted record (cheap to create on every step); treat it as read-only.
    """

    __slots__ = ("t", "q", "qd", "qdd")

    def __init__(self, t, q, qd, qdd):
        self.t, self.q, self.qd, self.qdd = t, q, qd, qdd

    def __repr__(self) -> str:
        return f"ModalState(t={self.t!r}, q.shape={np.shape(self.q)})"


def _matrices(modal, K_extra, C_extra):
    nm = modal.n_modes
    K = np.array(modal.K_modal, dtype=float)
    C = np.array(modal.C_modal, dtype=float)
    for name, X, tgt in (("K_extra", K_extra, K), ("C_extra", C_extra, C)):
        if X is None:
            continue
        X = np.asarray(X)
        if X.shape != (nm, nm):
            raise ValueError(f"{name}: expected shape ({nm}, {nm}), got {X.shape}")
        if np.iscomplexobj(X):
            raise ValueError(f"{name}: must be real in the time domain (got complex)")
        if not np.all(np.isfinite(X)):
            raise ValueError(f"{name}: contains NaN/inf")
        tgt += X
    return K, C


def exact_discretisation(K: np.ndarray, C: np.ndarray, dt: float):
    """Discrete-time matrices of ``q'' + C q' + K q = Q`` (unit mass).

    Returns
    -------
    Ad : (2nm, 2nm) state transition ``expm(A dt)``, state x = [q, q'].
    G0 : (2nm, nm) ZOH input matrix.
    G1 : (2nm, nm) FOH ramp matrix: ``x1 = Ad x0 + G0 Q0 + G1 (Q1 - Q0)``.
    """
    nm = K.shape[0]
    A = np.zeros((2 * nm, 2 * nm))
    A[:nm, nm:] = np.eye(nm)
    A[nm:, :nm] = -K
    A[nm:, nm:] = -C
    B = np.zeros((2 * nm, nm))
    B[nm:] = np.eye(nm)
    n = 2 * nm
    Maug = np.zeros((n + 2 * nm, n + 2 * nm))
    Maug[:n, :n] = A * dt
    Maug[:n, n:n + nm] = B * dt
    Maug[n:n + nm, n + nm:] = np.eye(nm)
    E = sla.expm(Maug)
    return E[:n, :n], E[:n, n:n + nm], E[:n, n + nm:]


def newmark_map(K: np.ndarray, C: np.ndarray, dt: float, gamma: float = 0.5, beta: float = 0.25):
    """Newmark-beta as a linear map ``y1 = A y0 + B Q1`` of y = [q, q', q''] (unit mass)."""
    nm = K.shape[0]
    I, Z = np.eye(nm), np.zeros((nm, nm))
    Lm = np.block([[I, Z, -beta * dt**2 * I], [Z, I, -gamma * dt * I], [K, C, I]])
    Rm = np.block([[I, dt * I, (0.5 - beta) * dt**2 * I], [Z, I, (1 - gamma) * dt * I], [Z, Z, Z]])
    S = np.vstack([Z, Z, I])
    lu = sla.lu_factor(Lm)
    return sla.lu_solve(lu, Rm), sla.lu_solve(lu, S)


class ModalIntegrator:
    """Streaming modal integrator (construct once, then ``step`` at fixed ``dt``).

    Parameters
    ----------
    modal : ModalModel
    dt : float
        Time step [s], > 0.
    method : 'exact' | 'newmark'
    hold : 'foh' | 'zoh'
        Load interpolation of the exact method (ignored by Newmark).
    K_extra, C_extra : (nm, nm), optional
        Real modal aeroelastic stiffness / damping added to the structural ones (eqs. 132-133).
    q0, qd0 : (nm,), optional initial modal displacement and velocity (zero).
    force0 : optional load at t = 0 (same forms as ``step``), for FOH and for the initial acceleration.
    projection_dtype : numpy dtype
        Precision of the element-load -> modal-force product inside ``step`` (the largest product per step).
        ``np.float32`` halves its memory traffic (relative error ~1e-7, far below load uncertainties); the
        state recursion is always float64.

    Examples
    --------
    >>> from skewwind_ros.structure import load_bridge, modal_model
    >>> modal = modal_model(load_bridge("section_2dof"))   # 2 modes, 1 element
    >>> integ = ModalIntegrator(modal, dt=0.05)
    >>> f_el = np.zeros((len(modal.bridge.L), 6))
    >>> f_el[:, 2] = 100.0                                  # (n_el, 6) N/m in Gs: a steady lift
    >>> state = integ.step(f_el)
    >>> state.q.shape, bool(state.q[0] > 0)
    ((2,), True)
    >>> integ.nodal(state, "acceleration", frame="Ls").shape   # (n_nodes, 6)
    (2, 6)
    """

    def __init__(self, modal, dt: float, method: str = "exact", hold: str = "foh", K_extra=None,
                 C_extra=None, q0=None, qd0=None, force0=None, projection_dtype=np.float64):
        if not (isinstance(dt, (int, float)) and np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
        if method not in ("exact", "newmark"):
            raise ValueError(f"method must be 'exact' or 'newmark', got {method!r}")
        if hold not in ("foh", "zoh"):
            raise ValueError(f"hold must be 'foh' or 'zoh', got {hold!r}")
        self.modal, self.dt, self.method, self.hold = modal, float(dt), method, hold
        nm = modal.n_modes
        self.nm = nm
        self._Phi, self._L = load_projection(modal)  # Q = Phi^T (L f).ravel(), aeroelastic.project_loads
        self._shape_el = (modal.bridge.n_el, 6)
        self._shape_nodes = (modal.bridge.n_nodes, 6)
        self._pdt = np.dtype(projection_dtype)
        if self._pdt not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise ValueError(f"projection_dtype must be float64 or float32, got {projection_dtype!r}")
        self._Phi_p = self._Phi if self._pdt == np.float64 else self._Phi.astype(self._pdt)
        self._Lf = np.empty(self._shape_el, dtype=self._pdt)  # work array of step's L f
        self._shape_modal = (nm,)
        self._build(K_extra, C_extra)
        self.reset(q0, qd0, force0)

    def _build(self, K_extra, C_extra) -> None:
        self.K, self.C = _matrices(self.modal, K_extra, C_extra)
        self._KC = np.ascontiguousarray(np.hstack([self.K, self.C]))
        if self.method == "exact":
            Ad, G0, G1 = exact_discretisation(self.K, self.C, self.dt)
            self._Ad = np.ascontiguousarray(Ad)
            if self.hold == "zoh":
                self._Gp, self._Gn = None, np.ascontiguousarray(G0)
            else:
                self._Gp, self._Gn = np.ascontiguousarray(G0 - G1), np.ascontiguousarray(G1)
            # one product per step: [Ad | Gn | Gp] @ [x; Q_new; Q_prev] (ZOH: [Ad | Gn] @ [x; Q])
            self._AG = np.ascontiguousarray(np.hstack([Ad, self._Gn] + ([] if self._Gp is None
                                                                           else [self._Gp])))
            self._z = np.zeros(self._AG.shape[1])
            self._GnGpT = None if self._Gp is None else np.ascontiguousarray(self._AG[:, 2 * self.nm:].T)
        else:
            A, B = newmark_map(self.K, self.C, self.dt)
            self._Ad, self._Gn, self._Gp = np.ascontiguousarray(A), np.ascontiguousarray(B), None
        self._rho = None

    @property
    def spectral_radius(self) -> float:
        """Largest |eigenvalue| of the one-step state map; > 1 means the (aeroelastic) system is unstable
        (e.g. beyond flutter with these K_extra/C_extra): free responses grow by this factor per step."""
        if self._rho is None:
            self._rho = float(np.abs(np.linalg.eigvals(self._Ad)).max())
        return self._rho

    def reset(self, q0=None, qd0=None, force0=None, t0: float = 0.0) -> None:
        """Restart from modal displacement ``q0``, velocity ``qd0`` (zero) and load ``force0`` at ``t0``."""
        nm = self.nm
        q = np.zeros(nm) if q0 is None else self._vec("q0", q0)
        qd = np.zeros(nm) if qd0 is None else self._vec("qd0", qd0)
        f0 = np.zeros(nm) if force0 is None else self.modal_force(force0)
        qdd = f0 - self.C @ qd - self.K @ q
        self.t = float(t0)
        self._f_prev = f0
        self._x = np.concatenate([q, qd] if self.method == "exact" else [q, qd, qdd])
        self._qdd = qdd

    def update_matrices(self, K_extra=None, C_extra=None) -> None:
        """Replace the aeroelastic matrices (e.g. a new 10-minute mean wind), keeping the current state.

        Costs one matrix exponential (tens of ms for 100 modes); the state (q, q') carries over and, for
        Newmark, the acceleration is re-evaluated from the equation of motion with the new matrices.
        """
        nm = self.nm
        q, qd = self._x[:nm].copy(), self._x[nm:2 * nm].copy()
        self._build(K_extra, C_extra)
        qdd = self._f_prev - self.C @ qd - self.K @ q
        self._x = np.concatenate([q, qd] if self.method == "exact" else [q, qd, qdd])
        self._qdd = qdd

    def _vec(self, name, v) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        if v.shape != (self.nm,) or not np.all(np.isfinite(v)):
            raise ValueError(f"{name}: expected {self.nm} finite values, got shape {v.shape}")
        return v

    def modal_force(self, force) -> np.ndarray:
        """Modal force ``(..., nm)`` from modal ``(..., nm)``, element ``(..., n_el, 6)`` or nodal
        ``(..., n_nodes, 6)`` loads (Gs)."""
        f = np.asarray(force, dtype=float)
        if f.shape[-2:] == self._shape_el and f.ndim >= 2:
            out = project_loads(self._Phi, self._L, f)
        elif f.shape[-2:] == self._shape_nodes and f.ndim >= 2:
            out = f.reshape(*f.shape[:-2], -1) @ self.modal.phi_dof
        elif f.shape[-1:] == (self.nm,):
            out = f
        else:
            raise ValueError(f"force: shape {f.shape} is none of modal (..., {self.nm}), element "
                             f"(..., {self._shape_el[0]}, 6) or nodal (..., {self._shape_nodes[0]}, 6)")
        if not np.all(np.isfinite(out)):
            raise ValueError("force: contains NaN/inf")
        return out

    @property
    def state(self) -> ModalState:
        """The current state."""
        nm = self.nm
        return ModalState(self.t, self._x[:nm].copy(), self._x[nm:2 * nm].copy(), self._qdd.copy())

    def step(self, force) -> ModalState:
        """Advance one step ``dt``; ``force`` as in :meth:`modal_force`. Returns the new state.

        Cost: one (nm x 6 n_el) product for element loads, then one (2nm x 4nm) product (exact FOH: [Ad | Gn |
        Gp] @ [x; Q_new; Q_prev]) and one (nm x 2nm) for the accelerations.
        """
        f = np.asarray(force, dtype=float)
        if f.shape == self._shape_el:
            fm = project_loads(self._Phi_p, self._L, f, out=self._Lf)
            if fm.dtype != np.float64:
                fm = fm.astype(np.float64)
        elif f.shape == self._shape_modal:
            fm = f.copy()  # kept as the previous load: never alias the caller's buffer
        else:
            fm = self.modal_force(f)
        if not np.isfinite(fm.sum()):  # NaN/inf anywhere propagates into the sum
            raise ValueError(f"force: contains NaN/inf at step t = {self.t + self.dt:.6g} s")
        nm = self.nm
        if self.method == "exact":
            z = self._z
            z[:2 * nm] = self._x
            z[2 * nm:3 * nm] = fm
            if self._Gp is not None:
                z[3 * nm:] = self._f_prev
            x = self._AG @ z
        else:
            x = self._Ad @ self._x
            x += self._Gn @ fm
        self._x = x
        self._f_prev = fm
        self.t += self.dt
        if self.method == "newmark":
            qdd = x[2 * nm:]
        else:
            qdd = fm - self._KC @ x
        self._qdd = qdd
        return ModalState(self.t, x[:nm], x[nm:2 * nm], qdd)

    def run(self, forces) -> ModalState:
        """Integrate a whole load history ``forces (n_t, ...)`` (forms of :meth:`modal_force`).

        Returns a :class:`ModalState` with ``t (n_t,)`` and ``q, qd, qdd (n_t, nm)``: the states after each
        step (same as calling ``step`` n_t times).
        """
        F = self.modal_force(forces)
        if F.ndim != 2:
            raise ValueError(f"forces: expected a time axis first, got modal shape {F.shape}")
        n_t, nm = F.shape
        Ad, Gn, Gp = self._Ad, self._Gn, self._Gp
        # the load terms of every step in one product: [Q_k, Q_(k-1)] @ [Gn | Gp]^T (ZOH/Newmark: Q_k @ Gn^T)
        if Gp is not None:
            FF = np.empty((n_t, 2 * nm))
            FF[:, :nm] = F
            FF[0, nm:] = self._f_prev
            FF[1:, nm:] = F[:-1]
            X = FF @ self._GnGpT
        else:
            X = F @ Gn.T
        # the state recursion x_k = Ad x_(k-1) + g_k in place: row k of X holds g_k, then x_k
        tmp = np.empty(self._x.size)
        np.matmul(Ad, self._x, out=tmp)
        X[0] += tmp
        for k in range(1, n_t):
            np.matmul(Ad, X[k - 1], out=tmp)
            X[k] += tmp
        self._x = X[-1].copy()
        self._f_prev = F[-1].copy()
        t = self.t + self.dt * np.arange(1, n_t + 1)
        self.t = float(t[-1])
        q, qd = X[:, :nm], X[:, nm:2 * nm]
        qdd = X[:, 2 * nm:] if self.method == "newmark" else F - X[:, :2 * nm] @ self._KC.T
        self._qdd = qdd[-1].copy()
        return ModalState(t, q, qd, qdd)

    # ---------------------------------------------------------------- outputs
    def nodal(self, state: ModalState, quantity: str = "displacement", frame: str = "Gs") -> np.ndarray:
        """Response at the girder nodes ``(..., n_nodes, 6)`` in Gs or in the nodes' local axes ('Ls').

        ``quantity``: 'displacement' [m, rad], 'velocity' [m/s, rad/s] or 'acceleration' [m/s^2, rad/s^2].
        """
        return nodal_response(self.modal, _pick(state, quantity), frame)


def _pick(state: ModalState, quantity: str) -> np.ndarray:
    try:
        return {"displacement": state.q, "velocity": state.qd, "acceleration": state.qdd}[quantity]
    except KeyError:
        raise ValueError(f"quantity must be displacement/velocity/acceleration, got {quantity!r}") from None


def nodal_response(modal, q: np.ndarray, frame: str = "Gs") -> np.ndarray:
    """``Phi q`` at the nodes, ``(..., n_nodes, 6)``, in 'Gs' or local node axes 'Ls'."""
    br = modal.bridge
    u = (np.asarray(q) @ modal.phi_dof.T).reshape(*np.shape(q)[:-1], br.n_nodes, 6)
    if frame == "Gs":
        return u
    if frame != "Ls":
        raise ValueError(f"frame must be 'Gs' or 'Ls', got {frame!r}")
    TL = np.swapaxes(br.T_GsLs_nodes, 1, 2)
    out = np.empty_like(u)
    out[..., :3] = np.einsum("nij,...nj->...ni", TL, u[..., :3])
    out[..., 3:] = np.einsum("nij,...nj->...ni", TL, u[..., 3:])
    return out
