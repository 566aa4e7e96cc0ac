"""Plausibility gates of the twin's inputs and outputs: physical ranges, spikes and stamps (ROS-free).

A value can be finite and still impossible: a sonic anemometer that reports 10 km/s, a force table of
1e190 N/m, a sample stamped a day ahead. Such a value must never reach the physics (it would raise deep in a
coefficient table, or be integrated into predictions of 1e194 m). The gates below decide, vectorised over
samples and channels, which samples are plausible; the caller drops the others, counts them and names them on
/diagnostics (the nodes do, see docs/twin.md "Fault policies").

Rules
-----
range
    each quantity against a physical limit (:class:`Limits`; the node parameters ``gate_*`` of
    config/nodes/*.yaml carry the same numbers);
spike
    a Hampel identifier per channel (Hampel 1974; Davies & Gather 1993, J. Am. Stat. Assoc. 88(423)): over a
    sliding window of the channel's last ``window`` samples, a new sample ``x`` is a spike when
    ``|x - median| > max(k * 1.4826 * MAD, floor)``. ``1.4826 MAD`` is the standard deviation of a normal
    distribution estimated from the median absolute deviation, so ``k`` is a robust z-score; ``floor`` keeps a
    quiet channel (tiny MAD) from flagging ordinary changes. Every sample that passed the range gate enters
    the window, spikes included: an isolated spike is rejected, while a sustained change of level becomes
    the new median after half a window and is accepted from then on (a spike is an outlier of less than half
    a window). No test before ``window // 4`` samples (at least 5) are in the window.
stamps
    a stamp more than a tolerance ahead of the reference clock is in the future (:func:`ahead_s`).

Units: SI throughout; the only angle is in radians.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

__all__ = ["Limits", "Verdict", "SpikeFilter", "wind_samples", "wind_table", "loads", "loads_key",
           "responses", "ahead_s", "hold_last"]


@dataclass(frozen=True)
class Limits:
    """Physical limits of the gated quantities (defaults: sources in the attribute notes).

    Attributes
    ----------
    wind_speed_mps : float
        Largest total wind speed [m/s] (anemometer sample, element mean + turbulence). Default 113.2 m/s, the
        highest 3-s surface gust on record (Barrow Island, 10 April 1996, tropical cyclone Olivia; WMO
        Archive of Weather and Climate Extremes).
    wind_vertical_mps : float
        Largest vertical component [m/s] (ENU up of a sample; ``w`` in Gw of a table). Default 40 m/s: ~17 x
        the vertical turbulence std of the twin's N400 design storm (I_w 0.08 at 30 m/s: 2.4 m/s) and a
        third of the speed limit; vertical winds of that size near the ground occur only in tornadoes.
    wind_inclination_rad : float
        Largest |theta_G| of a table's mean wind [rad]. Default 30 deg: the coefficient tables shipped cover
        +-30 deg; measured mean inclinations at bridge decks, even over steep fjord terrain, stay within about
        +-15 deg.
    acceleration_mps2 : float
        Largest dynamic acceleration of a predicted (or measured) sensor [m/s^2]. Default 50 m/s^2 (5.1 g):
        above the largest peak ground acceleration ever recorded (2.7 g, K-NET Tsukidate, Tohoku 2011) and
        two orders above the storm response of any bridge deck (comfort limits ~0.5 m/s^2).
    displacement_m : float
        Largest total displacement (mean + dynamic) of a sensor from its position in ``bridge`` [m].
        Default 100 m: several times the design lateral displacement of the longest suspension and floating
        spans (metres to a few tens of metres).
    force_npm : float
        Largest force per unit length of an element [N/m] (each Gs component). Default 2e6 N/m: the
        quasi-steady load 1/2 rho U^2 B C at the speed limit (rho 1.25 kg/m^3, U 113.2 m/s) on a 40 m wide
        girder with a force coefficient of 5 is 1.6e6 N/m (shipped tables: |C| < 2).
    moment_nmpm : float
        Largest moment per unit length [N m/m] (each Gs component). Default 1e8 N m/m: the same load with
        B^2 (40 m) and a moment coefficient of 5 is 6.4e7 N m/m.
    spike_window_s : float
        Length of the spike detector's sliding window [s]. Default 2 s (40 samples at 20 Hz): short against
        the integral time scale of storm turbulence (L_u / U ~ 5 s), long against a sonic anemometer's
        single-sample spikes.
    spike_k : float
        Robust z-score above which a sample is a spike [-]. Default 8 (a normal sample exceeds 8 std with
        probability 1e-15; turbulence within a 2-s window is not normal, so no smaller value).
    spike_floor_mps : float
        Smallest deviation from the window median that counts as a wind spike [m/s]. Default 10 m/s (2.4
        std of u in the design storm, reached within a second only by a spike).
    """

    wind_speed_mps: float = 113.2
    wind_vertical_mps: float = 40.0
    wind_inclination_rad: float = math.radians(30.0)
    acceleration_mps2: float = 50.0
    displacement_m: float = 100.0
    force_npm: float = 2.0e6
    moment_nmpm: float = 1.0e8
    spike_window_s: float = 2.0
    spike_k: float = 8.0
    spike_floor_mps: float = 10.0

    def __post_init__(self) -> None:
        for k, v in self.__dict__.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"gate limit {k} must be a finite number > 0, got {v!r}")


@dataclass(frozen=True)
class Verdict:
    """Which of n samples passed a gate.

    Attributes
    ----------
    ok : (n,) bool
        True where the sample is plausible.
    reason : str
        What is wrong with the first failing sample ('' if all passed).
    """

    ok: np.ndarray
    reason: str = ""

    @property
    def n_bad(self) -> int:
        return int(self.ok.size - np.count_nonzero(self.ok))

    @property
    def all_ok(self) -> bool:
        return bool(self.ok.all())


def _verdict(n: int, checks: list[tuple[np.ndarray, np.ndarray, str]]) -> Verdict:
    """Combine checks ``(bad (n, ...) bool, value (n, ...) float, text)``; text formats {v} (value) and {i}
    (index within the sample)."""
    ok = np.ones(n, bool)
    first, reason = n, ""
    for bad, val, text in checks:
        rows = bad.reshape(n, -1)
        row_bad = rows.any(axis=1)
        if row_bad.any():
            ok &= ~row_bad
            r = int(np.argmax(row_bad))
            if r < first:
                i = int(np.argmax(rows[r]))
                first, reason = r, text.format(v=float(val.reshape(n, -1)[r, i]), i=i)
    if first < n:
        reason = f"{reason} (sample {first} of {n}" + (f", {int(n - ok.sum())} failing)" if n > 1 else ")")
    return Verdict(ok, reason)


def _within(x: np.ndarray, limit: float) -> bool:
    """``|x| <= limit`` everywhere, by two reductions (no temporary array); False on NaN, inf or an empty
    ``x`` (then the full check decides)."""
    if not x.size:
        return False
    hi, lo = x.max(), x.min()
    return bool(hi <= limit and -lo <= limit)


def _squares_below(s: np.ndarray, limit: float) -> bool:
    """``sqrt(s) <= limit`` everywhere for a sum of squares ``s``, with a margin of 1e-12 (the float
    square root cannot then exceed ``limit``); False on NaN, inf or empty (the full check decides)."""
    return bool(s.size and s.max() <= limit * limit * (1.0 - 1e-12))


#: the all-passed verdict per row count (read-only ``ok``, shared): the common case of every gate, built
#: once per count instead of per call (up to 256 counts kept)
_ALL_PASSED: dict[int, Verdict] = {}


def _all_passed(n: int) -> Verdict:
    v = _ALL_PASSED.get(n)
    if v is None:
        ok = np.ones(n, bool)
        ok.flags.writeable = False
        v = Verdict(ok, "")
        if len(_ALL_PASSED) < 256:
            _ALL_PASSED[n] = v
    return v


def _nonfinite(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    return ~np.isfinite(a), np.where(np.isfinite(a), 0.0, np.nan), "non-finite value"


def wind_samples(V_enu: np.ndarray, lim: Limits) -> Verdict:
    """Gate anemometer samples ``V_enu`` (n, 3) [m/s] (total wind, ENU): finite, speed, vertical."""
    V = np.asarray(V_enu, float).reshape(-1, 3)
    with np.errstate(invalid="ignore", over="ignore"):
        speed = np.linalg.norm(V, axis=-1)
        up = np.abs(V[:, 2])
    return _verdict(V.shape[0], [
        _nonfinite(V),
        (speed > lim.wind_speed_mps, speed, "wind speed {v:.4g} m/s above the limit "
         f"{lim.wind_speed_mps:g} m/s"),
        (up > lim.wind_vertical_mps, up, "vertical wind {v:.4g} m/s above the limit "
         f"{lim.wind_vertical_mps:g} m/s"),
    ])


def wind_table(W: np.ndarray, lim: Limits) -> Verdict:
    """Gate element wind rows ``W`` (n, E, 6) (u, v, w [m/s] in Gw; U [m/s], beta_G, theta_G [rad]).

    A row fails when any element has: a non-finite value, a negative mean speed, a total speed
    ``|(U + u, v, w)|`` above the speed limit, ``|w|`` above the vertical limit, ``|theta_G|`` above the
    inclination limit, or ``|beta_G| > 2 pi`` (not an angle).
    """
    W = np.asarray(W, float)
    n = W.shape[0]
    with np.errstate(invalid="ignore", over="ignore"):
        # fast path (the common case, every row plausible): reductions only, the same verdict; NaN or inf
        # anywhere fails a comparison and falls through to the full check
        s = (W[..., 3] + W[..., 0]) ** 2 + W[..., 1] ** 2 + W[..., 2] ** 2
        if (_squares_below(s, lim.wind_speed_mps) and W[..., 3].min() >= 0
                and _within(W[..., 2], lim.wind_vertical_mps) and _within(W[..., 5], lim.wind_inclination_rad)
                and _within(W[..., 4], 2 * np.pi)):
            return _all_passed(n)
        total = np.sqrt((W[..., 3] + W[..., 0]) ** 2 + W[..., 1] ** 2 + W[..., 2] ** 2)
        w = np.abs(W[..., 2])
        th = np.abs(W[..., 5])
        b = np.abs(W[..., 4])
    return _verdict(n, [
        _nonfinite(W),
        (W[..., 3] < 0, W[..., 3], "negative mean speed {v:.4g} m/s at element {i}"),
        (total > lim.wind_speed_mps, total, "wind speed {v:.4g} m/s at element {i} above the limit "
         f"{lim.wind_speed_mps:g} m/s"),
        (w > lim.wind_vertical_mps, w, "vertical turbulence {v:.4g} m/s at element {i} above the limit "
         f"{lim.wind_vertical_mps:g} m/s"),
        (th > lim.wind_inclination_rad, np.degrees(th), "mean inclination {v:.4g} deg at element {i} above "
         f"the limit {math.degrees(lim.wind_inclination_rad):g} deg"),
        (b > 2 * np.pi, b, "mean yaw {v:.4g} rad at element {i} is not an angle"),
    ])


def loads(F: np.ndarray, lim: Limits) -> Verdict:
    """Gate element load rows ``F`` (n, E, 6) per unit length in Gs: forces [N/m] (0:3), moments [N m/m]
    (3:6)."""
    F = np.asarray(F, float)
    # fast path, as above: every component within the smaller of the two limits (contiguous reductions)
    if F.ndim == 3 and F.shape[2] == 6 and _within(F, min(lim.force_npm, lim.moment_nmpm)):
        return _all_passed(F.shape[0])
    with np.errstate(invalid="ignore"):
        f, m = np.abs(F[..., :3]), np.abs(F[..., 3:6])
    return _verdict(F.shape[0], [
        _nonfinite(F),
        (f > lim.force_npm, f, "force {v:.4g} N/m above the limit " + f"{lim.force_npm:g} N/m"),
        (m > lim.moment_nmpm, m, "moment {v:.4g} N m/m above the limit " + f"{lim.moment_nmpm:g} N m/m"),
    ])


def loads_key(lim: Limits) -> tuple:
    """What a load table that passed :func:`loads` under ``lim`` carries to a consumer in the same process
    (``msgs.LocalTable.passed``): equal keys, equal verdict, so the consumer need not gate it again."""
    return ("loads", lim.force_npm, lim.moment_nmpm)


def responses(S: np.ndarray, lim: Limits) -> Verdict:
    """Gate sensor response rows ``S`` (n, S, 6): dynamic acceleration [m/s^2] (0:3) and total displacement
    [m] (3:6) in Gs (the layout of /skewwind/predicted/sensors)."""
    S = np.asarray(S, float)
    with np.errstate(invalid="ignore", over="ignore"):
        if S.ndim == 3 and S.shape[2] == 6 and S.size:  # fast path, as above: both sums of squares at once
            sq = S * S
            mx = sq.reshape(S.shape[:2] + (2, 3)).sum(-1).max(axis=(0, 1))  # [acceleration^2, displacement^2]
            if _squares_below(mx[:1], lim.acceleration_mps2) and _squares_below(mx[1:], lim.displacement_m):
                return _all_passed(S.shape[0])
        a = np.linalg.norm(S[..., :3], axis=-1)
        d = np.linalg.norm(S[..., 3:6], axis=-1)
    return _verdict(S.shape[0], [
        _nonfinite(S),
        (a > lim.acceleration_mps2, a, "acceleration {v:.4g} m/s^2 at sensor {i} above the limit "
         f"{lim.acceleration_mps2:g} m/s^2"),
        (d > lim.displacement_m, d, "displacement {v:.4g} m at sensor {i} above the limit "
         f"{lim.displacement_m:g} m"),
    ])


class SpikeFilter:
    """Streaming Hampel identifier over ``channels`` channels (rule in the module doc).

    Parameters
    ----------
    channels : int
        Channels tested together (e.g. 3 wind components); a sample is a spike if any channel is.
    window : int
        Samples in the sliding window (>= 4).
    k : float
        Robust z-score threshold [-].
    floor : float
        Smallest deviation that counts (unit of the channel).
    """

    def __init__(self, channels: int, window: int, k: float, floor: float):
        if window < 4:
            raise ValueError(f"spike window must hold >= 4 samples, got {window}")
        self.buf = np.empty((int(window), int(channels)))
        self.k, self.floor = float(k), float(floor)
        self.n = 0          # samples seen (the ring holds min(n, window) of them)
        self.min_n = max(5, int(window) // 4)

    def check(self, x: np.ndarray) -> tuple[bool, str]:
        """Test sample ``x`` (channels,) then add it to the window; (True, '') if not a spike."""
        x = np.asarray(x, float)
        m = min(self.n, self.buf.shape[0])
        ok, why = True, ""
        if m >= self.min_n:
            win = self.buf[:m]
            med = np.median(win, axis=0)
            mad = np.median(np.abs(win - med), axis=0)
            dev = np.abs(x - med)
            thr = np.maximum(self.k * 1.4826 * mad, self.floor)
            bad = dev > thr
            if bad.any():
                c = int(np.argmax(bad))
                ok, why = False, (f"spike: channel {c} = {x[c]:.4g}, {dev[c]:.3g} from the median "
                                  f"{med[c]:.4g} of the last {m} samples (threshold {thr[c]:.3g})")
        self.buf[self.n % self.buf.shape[0]] = x
        self.n += 1
        return ok, why

    def reset(self) -> None:
        self.n = 0


def hold_last(X: np.ndarray, ok: np.ndarray, last: np.ndarray | None) -> np.ndarray | None:
    """``X`` (n, ...) with each row where ``ok`` is False replaced by the latest plausible row before it
    (``last``, the stream's last plausible row, before the first; else the first plausible row of ``X``).
    None when there is no plausible row at all."""
    ok = np.asarray(ok, bool)
    if not ok.any() and last is None:
        return None
    n = X.shape[0]
    idx = np.maximum.accumulate(np.where(ok, np.arange(n), -1))  # latest plausible row at or before i
    fill = last if last is not None else X[int(np.argmax(ok))]
    mask = (idx >= 0).reshape((n,) + (1,) * (X.ndim - 1))
    return np.where(mask, X[np.maximum(idx, 0)], fill)


def ahead_s(t_ns: int, ref_ns: int) -> float:
    """How far [s] stamp ``t_ns`` is ahead of the reference clock ``ref_ns`` (negative: behind)."""
    return (int(t_ns) - int(ref_ns)) * 1e-9
