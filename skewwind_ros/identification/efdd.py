"""Enhanced frequency-domain decomposition (EFDD): natural frequency and damping of a mode from the SDOF bell
of the first singular value around its peak. The OMA layer's cross-check of SSI-cov.

ROS-free (numpy, scipy). Method (Brincker, Ventura and Andersen 2001, "Damping estimation by frequency domain
decomposition", Proc. IMAC XIX, 698-703; the steps and defaults of pyOMA2's ``EFDD``: MAC threshold 0.85,
3 extrema skipped, at most 20 used):

1. the cross-spectral density matrix ``G(f)`` of the channels (:func:`~.fdd.csd_matrix`, Hann windows) and its
   SVD at every frequency: first singular value ``s1(f)``, first singular vector ``u1(f)``;
2. the peak: the largest ``s1`` within a few bins of the frequency asked for; its ``u1`` is the mode shape;
3. the SDOF bell: the contiguous bins around the peak whose ``u1`` has ``MAC >= mac_min`` with the peak's;
   ``s1`` there, zero elsewhere;
4. back to the time domain: the bell's inverse FFT is the mode's (normalised) correlation function
   ``r(tau) ~ exp(-zeta w tau) cos(w_d tau)``. A Welch estimate is the true spectrum convolved with the
   window's spectrum, so its correlation is the true one times the window's normalised autocorrelation
   ``c_w(tau)``; ``r`` is divided by ``c_w`` (kept where ``c_w >= 0.2``), which removes the damping bias of
   short windows;
5. frequency from the zero crossings of ``r`` (a least-squares line through the crossing times, half a
   damped period apart) and damping from the logarithmic decrement of its extrema (a least-squares line
   through ``ln |r_k|``, ``delta`` per period): ``zeta = delta / sqrt(4 pi^2 + delta^2)``,
   ``f = f_d / sqrt(1 - zeta^2)``. The first ``skip`` extrema (the bell's truncation ripple) are skipped, and
   extrema below ``r_min`` of the first kept one (noise) are not used.

Public names: :class:`EFDDMode`, :func:`efdd_from_spectra`, :func:`efdd`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np
from scipy.signal import find_peaks
from scipy.signal.windows import hann

from skewwind_ros.identification.fdd import csd_matrix

__all__ = ["EFDDMode", "efdd_from_spectra", "efdd"]


@dataclass
class EFDDMode:
    """One EFDD estimate.

    Attributes
    ----------
    f_hz, zeta : float
        Natural frequency [Hz] and damping ratio [-] (NaN when the bell gave too few extrema: see ``note``).
    f_peak_hz : float
        Frequency of the s1 peak [Hz].
    phi : ndarray (c,) complex
        First singular vector at the peak (largest component 1).
    n_bins : int
        Bins in the SDOF bell.
    n_extrema : int
        Extrema of the correlation function used.
    note : str
        Empty, or why there is no estimate.
    """

    f_hz: float
    zeta: float
    f_peak_hz: float
    phi: np.ndarray
    n_bins: int
    n_extrema: int
    note: str = ""


def _window_autocorrelation(window: np.ndarray, n_lags: int) -> np.ndarray:
    """``c_w(k) = sum_t w(t) w(t+k) / sum_t w(t)^2`` for k = 0 .. n_lags - 1 (0 beyond the window)."""
    w = np.asarray(window, float)
    full = np.correlate(w, w, mode="full")[len(w) - 1:]
    out = np.zeros(n_lags)
    out[:min(n_lags, len(full))] = full[:n_lags] / full[0]
    return out


def _crossings(x: np.ndarray) -> np.ndarray:
    """Fractional indices where ``x`` changes sign (linear interpolation)."""
    k = np.flatnonzero(np.signbit(x[:-1]) != np.signbit(x[1:]))
    return k + x[k] / (x[k] - x[k + 1])


def efdd_from_spectra(f: np.ndarray, G: np.ndarray, f_peaks: Sequence[float], *,
                      window: np.ndarray | None = None, mac_min: float = 0.85, skip: int = 3,
                      n_extrema: int = 20, r_min: float = 0.1, search_bins: int = 3,
                      pad: int = 8) -> list[EFDDMode]:
    """EFDD of given spectra (module docstring).

    Parameters
    ----------
    f : ndarray (nf,)
        One-sided frequency grid from 0 to the Nyquist frequency, uniform [Hz] (an rFFT grid).
    G : ndarray (nf, c, c) complex
        Cross-spectral density matrix [unit^2/Hz] (Hermitian in the last two axes).
    f_peaks : sequence of float
        Frequencies [Hz] near which a mode is sought (e.g. SSI or FDD peaks).
    window : ndarray, optional
        The Welch window ``G`` was estimated with (its autocorrelation is divided out, step 4); None for
        exact spectra.
    mac_min : float
        MAC threshold of the SDOF bell.
    skip, n_extrema : int
        Extrema of the correlation function skipped at the start, and the most used.
    r_min : float
        Extrema below this fraction of the first kept one are not used.
    search_bins : int
        The peak is the largest s1 within this many bins of each ``f_peaks`` entry.
    pad : int
        Zero padding of the inverse FFT (time resolution ``1 / (pad fs)``).

    Returns
    -------
    list of EFDDMode
        One per ``f_peaks`` entry, in its order.
    """
    f = np.asarray(f, float)
    G = np.asarray(G)
    nf = len(f)
    if G.shape[0] != nf or G.ndim != 3 or G.shape[1] != G.shape[2]:
        raise ValueError(f"G must be (nf, c, c) with nf = {nf}, got {G.shape}")
    if nf < 8 or not np.all(np.isfinite(G)):
        raise ValueError("spectra must have at least 8 finite frequency bins")
    df = f[1] - f[0]
    fs = 2 * f[-1]
    lam, U = np.linalg.eigh(G)  # ascending; Hermitian PSD: eigen = singular values
    s1 = lam[:, -1].real
    u1 = U[:, :, -1]
    n_time = pad * 2 * (nf - 1)
    dt = 1.0 / (pad * fs)
    n_lags = 2 * (nf - 1)  # one period of the correlation at the original sample rate
    if window is not None:
        cw = _window_autocorrelation(window, n_lags)
    out = []
    for fp in f_peaks:  # a loop over the modes asked for (few), each one inverse FFT
        k = int(np.clip(round(fp / df), 1, nf - 2))
        lo, hi = max(1, k - search_bins), min(nf - 1, k + search_bins + 1)
        k0 = lo + int(np.argmax(s1[lo:hi]))
        phi = u1[k0] / u1[k0][np.argmax(np.abs(u1[k0]))]
        macs = np.abs(u1.conj() @ u1[k0]) ** 2  # unit vectors: MAC = |u^H u0|^2
        bad = macs < mac_min
        left = k0 - (np.flatnonzero(bad[:k0][::-1])[0] if bad[:k0].any() else k0)
        right = k0 + (np.flatnonzero(bad[k0:])[0] if bad[k0:].any() else nf - k0)
        bell = np.zeros(nf)
        bell[left:right] = s1[left:right]
        r = np.fft.irfft(bell, n=n_time)[:n_time // 2]
        r = r / r[0]
        t = np.arange(len(r)) * dt
        if window is not None:  # divide the window's autocorrelation out (step 4), where it is >= 0.2
            c = np.interp(t * fs, np.arange(n_lags), cw)
            keep = c >= 0.2
            r, t = r[keep] / c[keep], t[keep]
        ext = np.sort(np.concatenate([find_peaks(r)[0], find_peaks(-r)[0]]))
        ext = ext[skip:]
        if len(ext):
            a = np.abs(r[ext])
            below = np.flatnonzero(a < r_min * a[0])
            ext = ext[:below[0]] if len(below) else ext
        ext = ext[:n_extrema]
        base = EFDDMode(math.nan, math.nan, float(f[k0]), phi, int(right - left), len(ext))
        if len(ext) < 4:
            base.note = (f"only {len(ext)} usable extrema of the correlation function (the SDOF bell of "
                         f"{right - left} bins is too narrow or the record too short)")
            out.append(base)
            continue
        # zero crossings between the first and last extremum used: half a damped period apart
        zc = _crossings(r[ext[0]:ext[-1] + 1]) + ext[0]
        tz = np.interp(zc, np.arange(len(t)), t)
        half = np.polyfit(np.arange(len(tz)), tz, 1)[0]
        fd = 1.0 / (2 * half)
        # logarithmic decrement: ln|r_k| falls by delta / 2 per extremum (half a period)
        slope = np.polyfit(np.arange(len(ext)), np.log(np.abs(r[ext])), 1)[0]
        delta = -2.0 * slope
        zeta = delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)
        base.f_hz = float(fd / math.sqrt(1 - zeta ** 2)) if abs(zeta) < 1 else math.nan
        base.zeta = float(zeta)
        if not zeta > 0:
            base.note = "the correlation function does not decay (no damping estimate)"
            base.zeta = base.f_hz = math.nan
        out.append(base)
    return out


def efdd(y: np.ndarray, fs: float, f_peaks: Sequence[float], *, nperseg: int = 1024, overlap: float = 0.5,
         **kw) -> list[EFDDMode]:
    """EFDD of records ``y (n, c)`` [unit] at sample rate ``fs`` [Hz] (NaN = missing: gap-free Welch windows
    of ``nperseg`` samples, :func:`~.fdd.csd_matrix`), near the frequencies ``f_peaks`` [Hz]; channels are
    scaled to unit standard deviation first (equal weight). Keywords as :func:`efdd_from_spectra`."""
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    short = np.flatnonzero(np.isfinite(y).sum(axis=0) < nperseg)
    if len(short):
        raise ValueError(f"no gap-free stretch of {nperseg} samples for EFDD in channel {int(short[0])}")
    sd = np.nanstd(y, axis=0)
    x = y / np.where(sd > 0, sd, 1.0)
    f, G, nw = csd_matrix(x, fs, nperseg, overlap)
    if nw == 0:
        raise ValueError(f"no gap-free stretch of {nperseg} samples for EFDD")
    return efdd_from_spectra(f, G, f_peaks, window=hann(nperseg, sym=False), **kw)
