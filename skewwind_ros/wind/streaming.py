"""Unbounded turbulence stream for a live anemometer node: overlap-add of power-complementary windows.

Construction: independent stationary segments ``x_m`` of ``B + V`` samples (each a full
:class:`~skewwind_ros.wind.simulate.FieldSimulator` realisation with the target cross-spectra), hop ``B``,
overlap ``V = overlap * B`` samples (default 1/4), windowed with a power-complementary taper ``w``: rising
``sin(pi/2 (n + 1/2) / V)`` over the first V samples, 1 in between, falling ``cos(pi/2 (n + 1/2) / V)`` over
the last V samples, and added::

    y[t] = sum_m w[t - m B] x_m[t - m B]

Proof of "no variance dip, no jump" (all points and components at once, R(tau) the target covariance matrix):

* In an overlap ``w_fall[n]^2 + w_rise[n]^2 = cos^2 + sin^2 = 1`` exactly, elsewhere one segment has weight
  1, so at EVERY sample ``E[y[t] y[t]^T] = sum_m w[t - m B]^2 R(0) = R(0)``: the full zero-lag covariance
  matrix (variances of u, v, w and their cross-covariances between points) is the target one at joins as
  inside segments.
* The taper is continuous and ~0 at both segment ends (``sin(pi / 4V)``), so no segment starts or stops
  with a jump: ``y`` is as smooth as the segments (increments across an overlap have the covariance
  ``2 R(0) - 2 rho R(dt)``, ``rho = cos(pi / 2V)`` within 1e-5 of one for V >= 300).
* Lagged covariances are exact inside the flat parts and multiplied by ``rho(t, tau) = sum_m w w`` <= 1
  (``1 - O((tau/V)^2)``) in the overlaps: the spectra are smoothed by a kernel ~1/(B+V) wide while every
  variance is preserved; the same window multiplies all points and components, so coherences are smoothed
  identically.
* The stream starts with the falling part of a "virtual" previous segment, so the first sample already has
  full variance. Block sizes asked by the caller are independent of B: the same seed gives the same stream
  whatever the sequence of ``next_block`` sizes.
* Low frequencies: a segment only holds frequencies >= 1/((B+V) dt). The band below that split is a
  second, independent overlap-add stream of LONG segments (hop ``long_hop_s``, default 1 h, 50 % sine
  overlap, segments 2 h) that contain only the few frequencies ``(k + 1/2) / (2 B_L dt) <= 1 / (2 (B+V) dt)``
  (the main band's first bin stands for [1/2, 3/2] / ((B+V) dt): no frequency is counted twice); it is
  evaluated directly as a sum of cosines at the output samples (exact Cholesky of the coherence at those few
  frequencies). The same window argument holds for it, so the total variance is the band-limited target over
  both grids (:meth:`WindStream.target_std`), missing only f < 1/(2 B_L dt) (1/7200 Hz by default).

Cost: one (B+V)-sample field per B output samples ((1 + overlap) x the batch cost per sample), plus the low
band (a (n, K) x (K, 3 n_p) product, K ~ long_hop_s / (B+V) dt); see ``skewwind bench wind``.
"""

from __future__ import annotations

import queue
import threading
import weakref

import numpy as np

from skewwind_ros.wind.config import Storm
from skewwind_ros.wind.mean import MeanWind
from skewwind_ros.wind.simulate import FieldSimulator

__all__ = ["WindStream", "LowBand", "sine_window", "taper"]


def sine_window(B: int) -> np.ndarray:
    """Power-complementary window of 2 B samples: ``w[n]^2 + w[n+B]^2 = 1`` for n < B."""
    return np.sin(np.pi * (np.arange(2 * B) + 0.5) / (2 * B))


def taper(V: int) -> tuple[np.ndarray, np.ndarray]:
    """Rising and falling halves (V,) of the power-complementary taper: ``rise^2 + fall^2 = 1``."""
    a = 0.5 * np.pi * (np.arange(V) + 0.5) / V
    return np.sin(a), np.cos(a)


class WindStream:
    """Block generator of u, v, w in Gw at fixed points, for ever, with the target statistics.

    Parameters
    ----------
    points : array_like (n_p, 3)
        Points in Gs [m].
    storm : Storm
        Storm; ``storm.sample_rate`` [Hz] unless ``sample_rate`` is given; ``storm.seed`` unless ``rng``.
    hop_s : float
        Hop B of the main band [s]; segments are ``B + V`` long.
    overlap : float
        Overlap V as a fraction of B, in ]0, 1] (1 = 50 % sine window).
    long_hop_s : float
        Hop of the low-frequency band [s] (>= hop_s); frequencies below 1/(2 long_hop_s) are not simulated.
    rng : Generator or int, optional
        Random source; default ``np.random.default_rng(storm.seed)``.
    simulator : FieldSimulator, optional
        Reuse a prebuilt simulator (same points/storm).
    ahead : int
        Segment hops made ahead in a background thread (the first at construction, then the next ones while
        fewer than this many wait to be taken), so that a caller asking for blocks at a steady pace does not
        wait for a whole hop (~0.3-0.4 s of CPU for 200 points x 6000 samples) every ``hop_s``; the hops are
        made one at a time in order, so the stream is the same, bit for bit, as without. Default 0: every
        hop inline, in the caller's thread. :meth:`close` stops the worker.

    Examples
    --------
    >>> points = np.column_stack([np.linspace(0.0, 200.0, 5), np.zeros(5), np.full(5, 20.0)])  # Gs [m]
    >>> s = WindStream(points, Storm(U=20.0, seed=1))
    >>> block = s.next_block(200)                # 200 samples at 10 Hz: u, v, w in Gw [m/s]
    >>> block.shape, bool(np.isfinite(block).all())
    ((200, 5, 3), True)
    """

    def __init__(self, points: np.ndarray, storm: Storm, *, sample_rate: float | None = None,
                 hop_s: float = 300.0, overlap: float = 0.25, long_hop_s: float = 3600.0,
                 rng: np.random.Generator | int | None = None,
                 simulator: FieldSimulator | None = None, ahead: int = 0) -> None:
        self.sim = simulator or FieldSimulator(points, storm, sample_rate=sample_rate)
        self.fs = self.sim.fs
        if not np.isfinite(hop_s) or hop_s <= 0:
            raise ValueError(f"hop_s must be finite and > 0 s, got {hop_s!r}")
        self.B = max(8, int(round(hop_s * self.fs)))
        if not (np.isfinite(overlap) and 0 < overlap <= 1):
            raise ValueError(f"overlap must lie in ]0, 1], got {overlap!r}")
        self.V = max(4, min(self.B, int(round(overlap * self.B))))
        self.seg_len = self.B + self.V
        rise, fall = taper(self.V)
        self._rise, self._fall = rise[:, None, None], fall[:, None, None]
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(
            storm.seed if rng is None else rng)
        self._rng, self._rng_low = rng.spawn(2)
        self._low = LowBand(self.sim, self.seg_len, long_hop_s, self._rng_low)
        self._hop_index = 0
        self._tail = self._segment()[self.B:] * self._fall  # falling part of a virtual previous segment
        self._buf = np.empty((0, self.sim.n_points, 3))
        self.samples_emitted = 0
        self._ahead: tuple | None = None  # (worker thread, queue of made hops, free slots, stop event)
        self._ahead_left: list[tuple[str, object]] = []
        #: with ``ahead``: no hop is made ahead that starts at or after this sample (a finite run's end);
        #: asked for anyway, it is made inline
        self.ahead_until: int | None = None
        if ahead:  # the first hop inline (it is wanted first), the next ones by the worker
            self._ahead_left.append(("hop", self._hop()))
            self._start_ahead(int(ahead))

    def target_std(self) -> np.ndarray:
        """Band-limited target std (n_p, 3) [m/s] of the stream: both frequency grids, see module doc."""
        df = self.fs / self.seg_len
        f = np.arange(1, (self.seg_len + 1) // 2) * df
        S = self.sim.target_spectra(f)
        var = S.sum(axis=0) * df
        if self._low.K:
            var = var + self.sim.target_spectra(self._low.f).sum(axis=0) * self._low.df
        return np.sqrt(var)

    @property
    def mean(self) -> MeanWind:
        """Mean wind per point (U, beta_G, theta_G, sigma)."""
        return self.sim.mean

    @property
    def n_points(self) -> int:
        return self.sim.n_points

    def _segment(self) -> np.ndarray:
        # = irfft(sim.coefficients(seg_len, rng), axis=0), bit for bit: the same draws, the inverse FFT of
        # each point over contiguous memory (FieldSimulator.simulate)
        return self.sim.simulate(self.seg_len, self._rng).uvw

    def _hop(self) -> np.ndarray:
        x = self._segment()  # (B + V, n_p, 3), a new array: its first B samples become the hop in place
        self._tail, tail = self._fall * x[self.B:], self._tail
        out = x[: self.B]
        out[: self.V] *= self._rise
        out[: self.V] += tail
        start = self._hop_index * self.B
        self._hop_index += 1
        out += self._low.evaluate(start, self.B)
        return out

    def _start_ahead(self, depth: int) -> None:
        """A worker that makes the next hops, in order, while fewer than ``depth`` of them wait to be taken;
        the only caller of ``_hop`` until :meth:`close` (:func:`_make_hops_ahead`)."""
        q: queue.SimpleQueue = queue.SimpleQueue()
        slots, stop = threading.Semaphore(depth), threading.Event()
        th = threading.Thread(target=_make_hops_ahead, args=(weakref.ref(self), q, slots, stop),
                              name="wind-hop-ahead", daemon=True)
        self._ahead = (th, q, slots, stop)
        th.start()

    def _next_hop(self) -> np.ndarray:
        if self._ahead_left:  # made ahead (the first hop, or the hops left by close())
            item = self._ahead_left.pop(0)
        elif self._ahead is None:
            return self._hop()
        else:
            th, q, slots, _ = self._ahead
            while True:
                try:
                    item = q.get(timeout=0.1)
                    break
                except queue.Empty:
                    if not th.is_alive() and q.empty():  # past ``ahead_until``, or closed by another thread
                        self._ahead = None
                        return self._next_hop()
            slots.release()
        if item[0] == "error":  # the stream's state is that of a failed hop: no further hops ahead
            self.close()
            raise item[1]
        return item[1]

    def close(self) -> None:
        """Stop making hops ahead (``ahead``): wait for the hop in progress; the stream then goes on inline,
        unchanged (the hops already made are used first)."""
        if self._ahead is None:
            return
        th, q, _, stop = self._ahead
        stop.set()
        th.join()
        while not q.empty():
            self._ahead_left.append(q.get_nowait())
        self._ahead = None

    def next_block(self, n_samples: int) -> np.ndarray:
        """The next ``n_samples`` samples, shape (n_samples, n_p, 3), u, v, w in Gw [m/s]."""
        n = int(n_samples)
        if n < 0 or n != n_samples:
            raise ValueError(f"n_samples must be a non-negative integer, got {n_samples!r}")
        parts = [self._buf]
        have = self._buf.shape[0]
        while have < n:
            h = self._next_hop()
            parts.append(h)
            have += h.shape[0]
        allp = np.concatenate(parts, axis=0) if len(parts) > 1 else self._buf
        out, self._buf = allp[:n], allp[n:]
        self.samples_emitted += n
        return out

    @property
    def time(self) -> float:
        """Time [s] of the next sample to be emitted (from 0 at construction)."""
        return self.samples_emitted / self.fs


def _make_hops_ahead(ref: weakref.ref, q: queue.SimpleQueue, slots: threading.Semaphore,
                     stop: threading.Event) -> None:
    """Worker of ``WindStream(ahead=...)``: a hop per free slot into ``q`` until stopped, past the stream's
    ``ahead_until``, after a failed hop (handed over in ``q``) or once the stream is no longer used anywhere
    (it holds the stream only while making a hop, so an abandoned stream is freed and its worker ends)."""
    def done(s) -> bool:  # abandoned, closed, or no sample of the next hop wanted (a finite run's end)
        return s is None or stop.is_set() or (s.ahead_until is not None
                                              and s._hop_index * s.B >= s.ahead_until)

    while not done(ref()):
        if not slots.acquire(timeout=0.2):
            continue
        s = ref()
        if done(s):
            return
        try:
            q.put(("hop", s._hop()))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller in WindStream._next_hop
            q.put(("error", exc))
            return
        finally:
            del s


class LowBand:
    """Overlap-add stream of the frequencies below a main band's first bin (module doc, "Low frequencies").

    Long segment m covers samples [(m - 1) B_L, (m + 1) B_L) (segment 0 is the virtual previous one) and
    holds ``K`` frequencies ``f_j = j fs / (2 B_L)`` with ``(j + 1/2) fs / (2 B_L) <= fs / (2 seg_len)``, with
    complex amplitudes (K, n_p, 3) ``sqrt(2 S df_L) D L exp(i phi)``.

    Parameters
    ----------
    sim : FieldSimulator
        Gives fs, and (by default) the spectra, coherence factors and quad phase of all its points.
    seg_len : int
        Main-band segment length [samples].
    long_hop_s : float
        Long hop [s].
    rng : Generator
    factors, spectra, phase : callables of f (K,), optional
        Override for a subset of points (the conditional stream's Schur complements):
        ``factors(f) -> (3, K, m, m)``, ``spectra(f) -> (K, m, 3)``, ``phase(f) -> (K, m) | None``.
    """

    def __init__(self, sim: FieldSimulator, seg_len: int, long_hop_s: float, rng: np.random.Generator,
                 factors=None, spectra=None, phase=None) -> None:
        if not np.isfinite(long_hop_s) or long_hop_s * sim.fs < seg_len:
            raise ValueError(f"long_hop_s = {long_hop_s!r} must be finite and >= the segment length")
        self.BL = int(round(long_hop_s * sim.fs))
        self.fs = sim.fs
        # main-band bin k >= 1 stands for [(k - 1/2) df, (k + 1/2) df], df = fs / seg_len: the low band takes
        # the bins j df_L whose [(j - 1/2) df_L, (j + 1/2) df_L] lie below df / 2 (no double counting)
        self.df = sim.fs / (2 * self.BL)
        j_max = int(np.floor((sim.fs / seg_len) / (2 * self.df) - 0.5 + 1e-9))
        self.f = np.arange(1, j_max + 1) * self.df
        self.K = self.f.size
        self.rng = rng
        self._amp: dict[int, np.ndarray] = {}
        self._next_m = 0
        self.m = sim.n_points
        if self.K:
            if factors is None:
                def factors(f: np.ndarray) -> np.ndarray:
                    eye = 1e-12 * np.eye(sim.n_points)
                    return np.stack([np.linalg.cholesky(sim.model.coherence(f, c) + eye) for c in range(3)])

                spectra, phase = sim.target_spectra, sim.model.phase
            self._L = factors(self.f)  # (3, K, m, m)
            self.m = self._L.shape[-1]
            self._a = np.sqrt(2.0 * spectra(self.f) * self.df)  # (K, m, 3)
            self._D = phase(self.f)

    def _segment_amplitudes(self, m: int) -> np.ndarray:
        while self._next_m <= m:  # draw segments strictly in order (reproducible)
            A = np.empty((self.K, self.m, 3), dtype=complex)
            for c in range(3):
                phi = self.rng.uniform(0.0, 2.0 * np.pi, size=(self.K, self.m))
                A[:, :, c] = np.einsum("kij,kj->ki", self._L[c], np.exp(1j * phi)) * self._a[:, :, c]
                if self._D is not None:
                    A[:, :, c] *= self._D
            self._amp[self._next_m] = A
            self._next_m += 1
        for old in [k for k in self._amp if k < m - 1]:
            del self._amp[old]
        return self._amp[m]

    def evaluate(self, start: int, n: int, rows: int = 512) -> np.ndarray:
        """Low-band field at samples start .. start + n - 1, shape (n, m, 3).

        Each segment overlapping the samples adds ``w[tau] Re(exp(2 pi i tau f / fs) @ A)`` over a contiguous
        slice, in chunks of ``rows`` samples into one reused complex buffer (no (n, 3 m) complex temporary, no
        boolean-mask copies). The values are those of one ``(n, K) @ (K, 3 m)`` complex product per segment
        and do not depend on ``rows`` or on the split of samples into calls (up to BLAS edge-kernel rounding).
        """
        out = np.zeros((n, self.m * 3))
        if not self.K or n <= 0:
            return out.reshape(n, self.m, 3)
        stop = start + n
        for m in range(start // self.BL, (stop - 1) // self.BL + 2):
            lo, hi = max(start, (m - 1) * self.BL), min(stop, (m + 1) * self.BL)  # samples in segment m
            if hi <= lo:
                continue
            A = self._segment_amplitudes(m).reshape(self.K, -1)
            buf = np.empty((min(rows, hi - lo), A.shape[1]), dtype=complex)
            for a in range(lo, hi, rows):
                b = min(a + rows, hi)
                tau = np.arange(a, b) - (m - 1) * self.BL  # local sample index in segment m
                w = np.sin(np.pi * (tau + 0.5) / (2 * self.BL))
                E = np.exp(2j * np.pi * np.outer(tau / self.fs, self.f))  # (b - a, K)
                p = buf[: b - a]
                np.matmul(E, A, out=p)
                re = p.real
                re *= w[:, None]
                out[a - start: b - start] += re
        return out.reshape(n, self.m, 3)
