"""Wind stage of the twin: design-storm turbulence at the anemometers and at every girder element.

Element table rows (one per sample) are ``(E, 6)``: ``u, v, w`` turbulence in each element's Gw axes [m/s] and
``U, beta_G, theta_G`` its mean speed [m/s], global mean yaw and inclination [rad] (paper eq. 10). The
anemometer rows are ``(A, 3)``: the total wind velocity (mean + turbulence, the direction the air moves to)
in ENU [m/s], as a sonic anemometer reports it.

Simulation: the wind package's unbounded stream (:class:`skewwind_ros.wind.streaming.WindStream`) over
anemometer + element points, seeded from the twin config; the same seed gives the same stream whatever the
block sizes, so lockstep (blocks) and live (one sample) runs see the same turbulence.
"""

from __future__ import annotations

import bisect
from collections import deque
from dataclasses import dataclass, field
import queue
import threading

import numpy as np

from skewwind_ros.theory.frames import T_EnuGw
from skewwind_ros.twin.config import TwinConfig
from skewwind_ros.twin.gates import Limits, SpikeFilter, ahead_s, wind_samples
from skewwind_ros.twin.layout import Layout
from skewwind_ros.wind.conditional import ConditionalStream
from skewwind_ros.wind.config import storm_from_dict
from skewwind_ros.wind.directions import beta_G_from_meteo, meteo_from_enu_vector
from skewwind_ros.wind.streaming import WindStream

__all__ = ["WindStage", "MeasuredBuffer", "storm_of"]


def storm_of(cfg: TwinConfig, layout: Layout):
    """The wind package's Storm for this twin: seed, sample rate and the bridge's Gs azimuth imposed."""
    raw = dict(cfg.wind)
    if "U" not in raw:
        raise ValueError(f"{cfg.source}: wind.U (mean speed [m/s]) is required")
    raw["seed"] = int(cfg.seed)
    raw["sample_rate_hz"] = 1.0 / cfg.dt
    raw["azimuth_X_deg"] = float(layout.bridge.gs_azimuth_deg)
    return storm_from_dict(raw, cfg.source)


class WindStage:
    """Streams blocks of (anemometer, element) wind.

    Parameters
    ----------
    cfg : TwinConfig
    layout : Layout
    ahead : int
        Segment hops of the stream made ahead in a background thread while earlier hops' samples are handed
        out (:class:`~skewwind_ros.wind.streaming.WindStream` ``ahead``; the same values): a lockstep run
        does not stop for ~0.3-0.4 s of turbulence synthesis every ``stream_hop_s`` of data (the anemometer
        node uses 1). Default 0, inline: a short run (tests, studies, hindcasts) would make a hop in vain.
        Memory: one (hop, points, 3) float64 array per hop ahead (29 MB on the default twin).
    """

    def __init__(self, cfg: TwinConfig, layout: Layout, ahead: int = 0):
        self.cfg, self.layout = cfg, layout
        self.storm = storm_of(cfg, layout)
        A = len(layout.anemometers)
        pts = np.vstack([np.array([s.xyz for s in layout.anemometers]).reshape(A, 3), layout.element_mid])
        self.A, self.E = A, layout.n_elements
        self.pts = pts
        self.stream = WindStream(pts, self.storm, sample_rate=1.0 / cfg.dt, hop_s=cfg.stream_hop_s,
                                 rng=np.random.default_rng(cfg.seed), ahead=ahead)
        self.mean = self.stream.mean
        self._T_EnuGw = T_EnuGw(self.mean.beta_G[:A], self.mean.theta_G[:A], self.storm.azimuth_X)  # (A,3,3)
        self._mean_cols = np.stack([self.mean.U[A:], self.mean.beta_G[A:], self.mean.theta_G[A:]], -1)

    @property
    def element_mean(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mean (U [m/s], beta_G [rad], theta_G [rad]) per element, each (E,)."""
        A = self.A
        return self.mean.U[A:], self.mean.beta_G[A:], self.mean.theta_G[A:]

    def start_prefetch(self, chunk: int = 200, depth: int = 3) -> None:
        """Generate the stream ahead in a background thread (live mode).

        The stream's segment hops cost ~1 s of CPU every ``stream_hop_s``; generated inline they would stall a
        wall-clock sample timer. A single producer thread calls the stream sequentially in ``chunk``-sample
        blocks and keeps up to ``depth`` of them queued, so the values are exactly those of the inline stream
        (the stream is independent of block sizes); numpy's FFT/BLAS release the GIL while it works.
        """
        self._q: queue.Queue = queue.Queue(maxsize=depth)
        self._buf = np.empty((0, self.stream.n_points, 3))
        self._stop = threading.Event()

        def work() -> None:
            while not self._stop.is_set():
                blk = self.stream.next_block(chunk)
                while not self._stop.is_set():
                    try:
                        self._q.put(blk, timeout=0.2)
                        break
                    except queue.Full:
                        continue

        self._thread = threading.Thread(target=work, name="wind-prefetch", daemon=True)
        self._thread.start()

    def stop_prefetch(self) -> None:
        """Stop the prefetch thread (if any) and the stream's hop ahead."""
        if getattr(self, "_thread", None) is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
            self._thread = None
        self.stream.close()

    def _uvw(self, n: int) -> np.ndarray:
        if getattr(self, "_thread", None) is None:
            return self.stream.next_block(n)
        parts = [self._buf]
        have = self._buf.shape[0]
        while have < n:
            b = self._q.get()
            parts.append(b)
            have += b.shape[0]
        allp = np.concatenate(parts) if len(parts) > 1 else self._buf
        out, self._buf = allp[:n], allp[n:]
        return out

    def next_block(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The next ``n`` samples: anemometers (n, A, 3) ENU [m/s] and elements (n, E, 6) (module doc)."""
        if n < 1:
            raise ValueError(f"block length n must be >= 1, got {n}")
        uvw = self._uvw(n)  # (n, A+E, 3) in each point's Gw
        A = self.A
        tot = uvw[:, :A].copy()
        tot[..., 0] += self.mean.U[:A]
        anem = np.einsum("aij,taj->tai", self._T_EnuGw, tot)
        elem = np.empty((n, self.E, 6))
        elem[..., :3] = uvw[:, A:]
        elem[..., 3:] = self._mean_cols
        return anem, elem

    def held_field(self, n: int) -> np.ndarray:
        """Element table (n, E, 6) of the configured mean wind with no turbulence (the held field)."""
        out = np.zeros((n, self.E, 6))
        out[..., 3], out[..., 4], out[..., 5] = self.element_mean
        return out

    def measured_buffer(self, ids: list[str], silent_steps: int = 20, **kw) -> MeasuredBuffer:
        """A buffer for measured anemometer samples (fault policy and keywords: :class:`MeasuredBuffer`)."""
        return MeasuredBuffer(list(ids), silent_steps=silent_steps, dt_s=self.cfg.dt, **kw)

    def field_from_measured(self, buf: MeasuredBuffer, t0_ns: int, n: int, dt_ns: int, health) -> np.ndarray:
        """Element table (n, E, 6) for steps starting at ``t0_ns`` from the healthy measured sensors.

        The mean speed and direction of the element field are those measured (vector average of the healthy
        anemometers over the buffer, converted to beta_G); the turbulence at the elements is the spatial
        average of the healthy sensors' fluctuations projected on each element's Gw axes (a degraded
        reconstruction until the wind package's conditional simulation is wired in: it reproduces the
        measured fluctuation where sensors are and is documented as such in docs/twin.md). No healthy sensor:
        mean wind of the config, zero turbulence, and an ERROR on /diagnostics.
        """
        V, ok = buf.take(t0_ns, n, dt_ns, health)  # (n, A, 3), (A,)
        out = np.empty((n, self.E, 6))
        if not ok.any():
            health.fault("field", "no healthy anemometer: element field held at the configured mean wind, "
                         "no turbulence", error=True)
            return self.held_field(n)
        health.ok("field", f"{int(ok.sum())}/{len(ok)} anemometers used")
        Vm = V[:, ok].mean(axis=1)  # (n, 3) ENU
        mean_vec, U, bG, thG, T = _gw_frame(buf, ok, self.storm.azimuth_X)
        fl = (Vm - mean_vec) @ T  # (n, 3) Gw fluctuations (T^T v)
        out[..., :3] = fl[:, None, :]
        out[..., 3], out[..., 4], out[..., 5] = U, bG, thG
        return out


def _gw_frame(buf, ok, azimuth_X):
    """Mean wind of the healthy sensors: vector (3,) ENU, U [m/s] (>= 0.1), beta_G, theta_G [rad], T_EnuGw."""
    mean_vec = buf.mean_vector(ok)
    U, dir_from, incl = (float(np.asarray(x).reshape(-1)[0]) for x in meteo_from_enu_vector(mean_vec))
    bG = float(beta_G_from_meteo(dir_from, azimuth_X))
    T = np.asarray(T_EnuGw(np.array([bG]), np.array([incl]), azimuth_X))[0]  # Gw -> ENU
    return mean_vec, max(U, 0.1), bG, incl, T


class ConditionalField:
    """Element field from the healthy measured anemometers by the wind package's conditional simulation
    (:class:`skewwind_ros.wind.conditional.ConditionalStream`: measured points reproduced, the rest with the
    target cross-spectra), for ``reconstruction: conditional``.

    The stream needs a whole segment (2 ``hop_s``) of measurements before it can emit, so the field is
    published for the time it describes, up to ``2 hop_s`` behind the newest sample (``latency_s``). When the
    set of healthy sensors changes, the stream is rebuilt for the new set (the field restarts after a new
    warm-up; downstream sees a stamp jump, flagged as a gap).
    """

    def __init__(self, stage: WindStage, hop_s: float = 60.0, long_hop_s: float = 3600.0):
        self.stage, self.hop_s, self.long_hop_s = stage, float(hop_s), float(long_hop_s)
        self.cs = None
        self.ids: tuple = ()
        self.t0 = 0
        self.out_count = 0

    def push(self, buf: MeasuredBuffer, t0_ns: int, n: int, dt_ns: int, health):
        """Feed the measurements of steps t0.. t0+(n-1)dt; returns (t_first_ns, table (m, E, 6)) or None."""
        st = self.stage
        V, ok = buf.take(t0_ns, n, dt_ns, health)
        if not ok.any():
            health.fault("field", "no healthy anemometer: no conditional field (waiting)", error=True)
            self.cs, self.ids = None, ()
            return None
        ids = tuple(np.array(buf.ids)[ok])
        if ids != self.ids or self.cs is None:
            pts = np.array([s.xyz for s in st.layout.anemometers])[ok]
            self.cs = ConditionalStream(pts, st.layout.element_mid, st.storm, hop_s=self.hop_s,
                                        long_hop_s=self.long_hop_s, sample_rate=1.0 / st.cfg.dt,
                                        rng=np.random.default_rng(st.cfg.seed))
            self.ids, self.t0, self.out_count = ids, t0_ns, 0
            health.fault("field", f"conditional stream (re)started with {len(ids)} anemometers {list(ids)}: "
                         f"field follows after {self.cs.latency_s:.0f} s of measurements")
        mean_vec, U, bG, th, T = _gw_frame(buf, ok, st.storm.azimuth_X)
        x = (V[:, ok] - mean_vec) @ T  # (n, k, 3) u, v, w in Gw
        out = self.cs.push(x)
        if out.shape[0] == 0:
            return None
        tab = np.empty((out.shape[0], st.E, 6))
        tab[..., :3] = out
        tab[..., 3], tab[..., 4], tab[..., 5] = U, bG, th
        t_first = self.t0 + self.out_count * dt_ns
        self.out_count += out.shape[0]
        health.ok("field", f"conditional field from {len(self.ids)}/{len(buf.ids)} anemometers "
                  f"({self.cs.latency_s:.0f} s behind the measurements)")
        return t_first, tab


@dataclass
class _SensorState:
    t: list = field(default_factory=list)      # accepted stamps [ns], increasing (the last ``window``)
    v: list = field(default_factory=list)      # their samples (3,) ENU [m/s]
    last_t: int | None = None                  # high-water mark: newest accepted stamp
    last_good: np.ndarray | None = None
    mean_q: deque = field(default_factory=deque)   # (t, v) within the mean window
    mean_sum: np.ndarray = field(default_factory=lambda: np.zeros(3))
    spikes: SpikeFilter | None = None
    dropped: dict = field(default_factory=dict)    # reason kind -> samples dropped


class MeasuredBuffer:
    """Measured anemometer samples, checked one by one (policy: docs/twin.md, "Fault policies").

    * NaN/inf value -> dropped, counted, named; the last good value is held;
    * stamp more than ``future_tolerance_s`` ahead of the caller's clock (``now_ns``) -> dropped; it never
      becomes the sensor's high-water mark, so the next sane stamp is accepted at once;
    * duplicate or out-of-order stamp -> dropped;
    * wrong frame_id (not ``enu``) -> dropped;
    * implausible value (speed or vertical component beyond ``limits``, :func:`twin.gates.wind_samples`) or
      a spike (Hampel rule over ``limits.spike_window_s``, :class:`twin.gates.SpikeFilter`) -> dropped;
    * silent sensor (no accepted sample within ``silent_steps`` steps of the step being built; a sensor whose
      samples are all dropped is silent) -> excluded (degrade to fewer sensors) until it reports again.

    The mean wind of a sensor is the vector mean of its accepted samples over the last ``mean_window_s`` of
    its own stamps (a sliding window: a past fault is forgotten after that long).

    Parameters
    ----------
    ids : list of str
    silent_steps : int
    window : int
        Accepted samples kept per sensor for the step lookups.
    limits : twin.gates.Limits, optional
        Plausibility limits (default: the physical defaults).
    dt_s : float
        Nominal sample period [s] (sizes the spike window).
    mean_window_s : float
        Length of the mean-wind window [s] (default 600 s, the 10-minute mean of wind engineering).
    future_tolerance_s : float
        How far a stamp may lead ``now_ns`` [s].
    """

    def __init__(self, ids: list[str], silent_steps: int = 20, window: int = 12000,
                 limits: Limits | None = None, dt_s: float = 0.05, mean_window_s: float = 600.0,
                 future_tolerance_s: float = 1.0):
        self.ids = ids
        self.limits = limits or Limits()
        spike_n = max(4, int(round(self.limits.spike_window_s / dt_s)))
        lim = self.limits
        self.state = {i: _SensorState(spikes=SpikeFilter(3, spike_n, lim.spike_k, lim.spike_floor_mps))
                      for i in ids}
        self.silent_steps = silent_steps
        self.window = window
        self.mean_window_ns = int(round(mean_window_s * 1e9))
        self.future_ns = int(round(future_tolerance_s * 1e9))
        self.accepted = np.zeros(len(ids), np.int64)

    def _drop(self, st: _SensorState, item: str, kind: str, message: str, t_ns: int, health) -> bool:
        st.dropped[kind] = st.dropped.get(kind, 0) + 1
        health.fault(item, message, {"stamp_ns": int(t_ns), "reason": kind, "dropped": st.dropped[kind],
                                     "dropped_total": sum(st.dropped.values())})
        return False

    def add(self, sid: str, t_ns: int, frame: str, v: np.ndarray, health, now_ns: int | None = None) -> bool:
        """Check and keep one sample (ENU [m/s]) stamped ``t_ns``; ``now_ns``: the caller's clock for the
        future-stamp check (None: not checked). False if dropped (named on ``health``)."""
        st = self.state.get(sid)
        item = f"anemometer/{sid}"
        if st is None:
            health.fault("anemometer", f"sample from unknown anemometer {sid!r}: dropped")
            return False
        if frame != "enu":
            return self._drop(st, item, "frame", f"wrong frame {frame!r} (expected 'enu'): sample dropped",
                              t_ns, health)
        v = np.asarray(v, float)
        if v.shape != (3,):
            return self._drop(st, item, "size", f"sample of shape {v.shape} (expected (3,)) at {t_ns} ns: "
                              "dropped", t_ns, health)
        if not np.all(np.isfinite(v)):
            return self._drop(st, item, "non-finite", f"non-finite sample {v.tolist()} at {t_ns} ns: "
                              "dropped, last good value held", t_ns, health)
        if now_ns is not None and t_ns - max(now_ns, st.last_t or 0) > self.future_ns:
            now_ns = max(now_ns, st.last_t or 0)  # the clock, or the sensor's own newest stamp if later
            return self._drop(st, item, "future", f"stamp {t_ns} ns is {ahead_s(t_ns, now_ns):.6g} s "
                              f"ahead of the node clock (tolerance {self.future_ns * 1e-9:g} s): sample "
                              "dropped", t_ns, health)
        if st.last_t is not None and t_ns <= st.last_t:
            kind = "duplicate" if t_ns == st.last_t else "out-of-order"
            return self._drop(st, item, kind, f"{kind} stamp {t_ns} ns (last {st.last_t} ns): sample dropped",
                              t_ns, health)
        gate = wind_samples(v, self.limits)
        if not gate.all_ok:
            return self._drop(st, item, "range", f"implausible sample at {t_ns} ns: {gate.reason}: dropped",
                              t_ns, health)
        ok, why = st.spikes.check(v)
        if not ok:
            return self._drop(st, item, "spike", f"sample at {t_ns} ns dropped: {why}", t_ns, health)
        v = np.array(v, float)
        st.last_t = t_ns
        st.last_good = v
        st.t.append(t_ns)
        st.v.append(v)
        if len(st.t) > 2 * self.window:
            del st.t[:-self.window], st.v[:-self.window]
        st.mean_q.append((t_ns, v))
        st.mean_sum += v
        while st.mean_q and st.mean_q[0][0] <= t_ns - self.mean_window_ns:
            st.mean_sum -= st.mean_q.popleft()[1]
        self.accepted[self.ids.index(sid)] += 1
        return True

    def behind(self, t_ns: int) -> list[str]:
        """Sensors without an accepted sample at or after ``t_ns`` (never reported, late or silent)."""
        return [i for i in self.ids if self.state[i].last_t is None or self.state[i].last_t < t_ns]

    def mean_vector(self, ok: np.ndarray) -> np.ndarray:
        """Vector-mean wind (3,) ENU [m/s] of the healthy sensors, each over its last ``mean_window_s``."""
        means = [self.state[i].mean_sum / max(len(self.state[i].mean_q), 1)
                 for i, good in zip(self.ids, ok) if good]
        return np.mean(means, axis=0)

    def take(self, t0_ns: int, n: int, dt_ns: int, health) -> tuple[np.ndarray, np.ndarray]:
        """Samples for steps t0 .. t0+(n-1)dt: (n, A, 3) values (nearest earlier sample; hold) and (A,) ok."""
        V = np.zeros((n, len(self.ids), 3))
        ok = np.zeros(len(self.ids), bool)
        t_end = t0_ns + (n - 1) * dt_ns
        steps = t0_ns + np.arange(n, dtype=np.int64) * dt_ns
        for j, sid in enumerate(self.ids):
            st = self.state[sid]
            item = f"anemometer/{sid}"
            if st.last_t is None or t_end - st.last_t > self.silent_steps * dt_ns:
                health.fault(item, "silent: no valid sample for "
                             + ("ever" if st.last_t is None else f"{(t_end - st.last_t) * 1e-9:.2f} s")
                             + "; excluded from the field (degraded to fewer sensors)")
                continue
            ok[j] = True
            lo = max(bisect.bisect_right(st.t, t0_ns) - 1, 0)   # stamps are increasing: bisect the block
            hi = bisect.bisect_right(st.t, t_end)
            i = np.searchsorted(np.asarray(st.t[lo:hi], np.int64), steps, side="right") - 1 + lo
            V[:, j] = [st.v[k] if k >= 0 else st.last_good for k in i]
            if health.level(item) not in ("", "OK"):
                health.ok(item, "reporting")
        return V, ok
