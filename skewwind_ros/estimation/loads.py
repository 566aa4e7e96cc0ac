"""Modal load models of the estimator: the process noise, from the twin's own buffeting-load spectra.

Every mode ``i`` carries a load state ``p_i`` (modal force [N m per unit q], unit modal masses) driven by
white noise, a first-order (Gauss-Markov) shaping filter::

    p' = -diag(a) p + w,        E[w(t) w(s)^T] = Qw delta(t - s)

whose single-sided PSD per Hz is ``S_p,ii(f) = 2 Qw_ii / ((2 pi f)^2 + a_i^2)`` and whose variance is
``Qw_ii / (2 a_i)``. With the load as a state, an accelerometer reads a function of the state
(``q'' = p - C q' - K q``): there is no white-noise feedthrough into the accelerations, which a white-noise
load model has (its variance there would be ``Qw / dt``, dominated by the large low-frequency loads of the
first modes, while the true load at the Nyquist frequency is tiny).

The rules (:class:`LoadModel` says which one built it):

``buffeting`` (:func:`buffeting_load_model`, the default; tuned by physics, not by hand)
    The modal buffeting-load cross-spectra ``S_QQ(f) = W S_aa(f) W^T`` (eq. 139: the modal load matrix of
    :func:`~skewwind_ros.structure.aeroelastic.modal_buffeting_matrix` and the turbulence cross-spectra of
    :func:`~skewwind_ros.wind.coherence.cross_spectral_blocks` at the current mean wind) on a log grid; for
    each mode the first-order spectrum is fitted to ``S_QQ,ii`` over ``[f_i / 10, 3 f_i]`` (least squares in
    log S, over ``a_i`` on a log grid, ``Qw_ii`` in closed form), i.e. the load PSD **where each mode's
    response is made** (the resonant peak and the background below it) sets the white-noise intensity. With
    the band ``[f_i / 3, 3 f_i]`` the fit of the lightly damped lateral modes ran to ``a_i = 0.02 omega_i``
    (an ``f^-2`` spectrum down to ``f_i / 50``): 2-10 x the true load at ``f_i / 10``, their response
    variance overstated about 2 x, and the lateral sigma conservative (err/sigma 0.53-0.61,
    docs/estimation.md). Cross-intensities: ``Qw_ij = rho_ij sqrt(Qw_ii
    Qw_jj)`` with ``rho_ij`` the co-coherence ``Re S_ij / sqrt(S_ii S_jj)`` at the grid frequency nearest
    ``sqrt(f_i f_j)``, projected on the positive semidefinite correlation matrices (eigenvalues clipped at
    zero, unit diagonal restored).
``flat`` (:func:`flat_load_model`)
    No wind (or no load model): the same load PSD ``level`` at every mode's frequency, ``a_i = omega_i``;
    the level is unknown and is fitted to the data (:func:`skewwind_ros.estimation.kalman.fit_load_scale`,
    the innovation likelihood).
``unknown-input`` (:func:`unknown_input_load_model`)
    The augmented (joint input-state) filter for unknown loads (waves on a floating bridge): the loads as
    (leaky) random walks, ``a_i = 1 / tau`` (``tau = inf``: a pure random walk), with the base model's PSD
    at each mode's frequency kept. Its limits (detectability of the augmented pair) are checked by
    :func:`skewwind_ros.estimation.model.check_detectability`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skewwind_ros.structure.aeroelastic import modal_buffeting_matrix
from skewwind_ros.wind.coherence import cross_spectral_blocks

__all__ = ["LoadModel", "buffeting_load_model", "flat_load_model", "unknown_input_load_model",
           "modal_load_spectra"]


@dataclass(frozen=True)
class LoadModel:
    """First-order modal load model ``p' = -diag(a) p + w``, ``E[w w^T] = Qw delta``.

    Attributes
    ----------
    a : (nm,) decay rates [1/s] (0: random walk).
    Qw : (nm, nm) white-noise intensity [(N m)^2/s per unit q^2], symmetric positive semidefinite.
    rule : str
        ``buffeting``, ``flat`` or ``unknown-input`` (module docstring).
    psd_at_modes : (nm,) the load PSD at each mode's frequency the model reproduces [(N m)^2/Hz].
    """

    a: np.ndarray
    Qw: np.ndarray
    rule: str
    psd_at_modes: np.ndarray

    def scaled(self, factor: float) -> LoadModel:
        """The same model with the intensity (and the PSD) times ``factor``."""
        return LoadModel(self.a, self.Qw * float(factor), self.rule, self.psd_at_modes * float(factor))


def _psd_correlation(R: np.ndarray) -> np.ndarray:
    """Nearest (eigenvalue-clipped) positive semidefinite matrix with unit diagonal."""
    R = 0.5 * (R + R.T)
    w, V = np.linalg.eigh(R)
    R = (V * np.maximum(w, 0.0)) @ V.T
    d = np.sqrt(np.maximum(np.diag(R), np.finfo(float).tiny))
    return R / d[:, None] / d[None, :]


def modal_load_spectra(modal, P_el, points, storm, freqs_hz, chunk: int = 8) -> np.ndarray:
    """Real part of the modal buffeting-load cross-spectra ``Re S_QQ(f)`` (n_f, nm, nm) (eq. 139).

    Parameters
    ----------
    modal : ModalModel
    P_el : (n_el, 6, 3) buffeting matrices in Gs (Gs loads per unit length per Gw turbulence u, v, w).
    points : (n_el, 3) element midpoints in Gs [m]; storm : wind.config.Storm (the current mean wind).
    freqs_hz : (n_f,) frequencies > 0 [Hz].

    Returns
    -------
    (n_f, nm, nm) single-sided [(N m)^2/Hz]; ``W`` is real, so ``Re(W S W^T) = W Re(S) W^T``.
    """
    W = modal_buffeting_matrix(modal, P_el)  # (nm, n_el, 3)
    Wc = np.ascontiguousarray(np.moveaxis(W, -1, 0))  # (3, nm, n_el)
    f = np.asarray(freqs_hz, float)
    out = np.empty((f.size, modal.n_modes, modal.n_modes))
    for i0 in range(0, f.size, chunk):
        S = cross_spectral_blocks(f[i0:i0 + chunk], points, storm).real  # (3, nc, n_el, n_el)
        out[i0:i0 + chunk] = np.einsum("cie,cfeg,cjg->fij", Wc, S, Wc, optimize=True)
    return out


def buffeting_load_model(modal, P_el, points, storm, n_grid: int = 48, band: float = 3.0,
                         band_low: float | None = 10.0) -> LoadModel:
    """The ``buffeting`` rule of the module docstring: first-order load spectra fitted near each mode.

    Parameters
    ----------
    modal : ModalModel
    P_el, points, storm : as :func:`modal_load_spectra`.
    n_grid : int
        Points of the log frequency grid from ``f_1 / (2 band)`` to ``2 band f_max``.
    band : float
        Upper factor of the fitting band ``[f_i / band_low, band f_i]``.
    band_low : float, optional
        Lower factor (default 10: the background part of the response; ``None``: ``band``).
    """
    f_m = np.asarray(modal.freqs_hz, float)
    om_m = 2 * np.pi * f_m
    lo = band if band_low is None else float(band_low)
    f = np.geomspace(f_m.min() / (2 * max(band, lo)), f_m.max() * 2 * band, n_grid)
    S = modal_load_spectra(modal, P_el, points, storm, f)
    Sd = np.maximum(np.einsum("fii->fi", S), 0.0)  # (n_f, nm)
    floor = 1e-12 * max(float(Sd.max()), np.finfo(float).tiny)
    logS = np.log(Sd + floor)
    om = 2 * np.pi * f
    inband = (f[:, None] >= f_m[None] / lo) & (f[:, None] <= f_m[None] * band)  # (n_f, nm)
    a_try = om_m[None, :] * np.geomspace(0.02, 50.0, 64)[:, None]  # (n_a, nm)
    # log S ~ log(2 Qw) - log(om^2 + a^2): for each a the best log(2 Qw) is the in-band mean of the residual
    L = np.log(om[None, :, None] ** 2 + a_try[:, None, :] ** 2)  # (n_a, n_f, nm)
    r = logS[None] + L
    wts = inband[None].astype(float)
    c = (r * wts).sum(1) / wts.sum(1)  # (n_a, nm)
    err = (((r - c[:, None, :]) ** 2) * wts).sum(1)
    best = np.argmin(err, axis=0)
    nm = f_m.size
    a = a_try[best, np.arange(nm)]
    Qii = 0.5 * np.exp(c[best, np.arange(nm)])
    k_pair = np.abs(np.log(f)[:, None, None] - 0.5 * np.log(f_m[:, None] * f_m[None, :])[None]).argmin(0)
    Sp = S[k_pair, np.arange(nm)[:, None], np.arange(nm)[None, :]]  # (nm, nm) at the pair frequency
    dd = np.sqrt(np.maximum(Sd[k_pair, np.arange(nm)[:, None]] * Sd[k_pair, np.arange(nm)[None, :]], floor))
    rho = _psd_correlation(np.where(np.eye(nm, dtype=bool), 1.0, Sp / dd))
    sq = np.sqrt(Qii)
    Qw = rho * sq[:, None] * sq[None, :]
    psd = 2 * Qii / (om_m**2 + a**2)
    return LoadModel(a=a, Qw=Qw, rule="buffeting", psd_at_modes=psd)


def flat_load_model(modal, level: float = 1.0) -> LoadModel:
    """The ``flat`` rule: load PSD ``level`` [(N m)^2/Hz] at every mode's frequency, ``a_i = omega_i``,
    independent modal loads (scale it with :func:`~skewwind_ros.estimation.kalman.fit_load_scale`)."""
    om = np.asarray(modal.omega, float)
    Qii = 0.5 * level * (om**2 + om**2)
    return LoadModel(a=om.copy(), Qw=np.diag(Qii), rule="flat", psd_at_modes=np.full(om.size, float(level)))


def unknown_input_load_model(base: LoadModel, modal, tau_s: float = np.inf) -> LoadModel:
    """The ``unknown-input`` rule: the base model's load PSD at each mode's frequency, as leaky random walks.

    Parameters
    ----------
    base : LoadModel (its ``psd_at_modes`` and correlations are kept).
    modal : ModalModel
    tau_s : float
        Time constant of the random walk [s] (``a = 1 / tau``); ``inf`` is a pure random walk, which only
        displacement-type sensors make detectable
        (:func:`~skewwind_ros.estimation.model.check_detectability`).
    """
    if not tau_s > 0:
        raise ValueError(f"tau_s must be > 0 (inf: a pure random walk), got {tau_s!r}")
    om = np.asarray(modal.omega, float)
    a = np.full(om.size, 0.0 if np.isinf(tau_s) else 1.0 / float(tau_s))
    d = np.sqrt(np.maximum(np.diag(base.Qw), np.finfo(float).tiny))
    rho = base.Qw / d[:, None] / d[None, :]
    Qii = 0.5 * base.psd_at_modes * (om**2 + a**2)
    sq = np.sqrt(Qii)
    return LoadModel(a=a, Qw=rho * sq[:, None] * sq[None, :], rule="unknown-input",
                     psd_at_modes=base.psd_at_modes.copy())
