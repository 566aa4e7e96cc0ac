"""The rolling-window modal tracker (identification/tracker.py) on simulated records with known modes: modes
tracked across windows, paired with a model, a frequency step mid-record caught as a drift and the new value
tracked; gaps, dead channels, short windows and wind tags."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.signal import lfilter

from skewwind_ros.identification import ModalTracker, ReferenceModes, TrackerConfig
from skewwind_ros.identification.tracker import decimate

FS = 10.0
PHI = np.array([[1.0, 0.5], [0.6, -1.0], [-0.4, 0.8]])  # (channels, modes)
NAMES = ["a/z", "b/z", "c/z"]


def _modal(f_hz: float, zeta: float, x: np.ndarray, zi=None):
    w = 2 * np.pi * f_hz
    lam = np.exp((-zeta * w + 1j * w * math.sqrt(1 - zeta ** 2)) / FS)
    a = [1.0, -2 * lam.real, abs(lam) ** 2]
    if zi is None:
        zi = np.zeros(2)
    return lfilter([1.0, 0.3], a, x, zi=zi)


def record(T: float, seed: int, f1=(1.0, 1.0), t_step: float | None = None, zeta=0.02):
    """(t, y) of 2 modes (f1 and 2.3 Hz, zeta 2 %) on 3 channels; mode 1 steps from f1[0] to f1[1] at
    ``t_step`` (its modal state carried across), 5 % measurement noise."""
    rng = np.random.default_rng(seed)
    n = int(T * FS)
    k_step = n if t_step is None else int(t_step * FS)
    x1, x2 = rng.standard_normal(n + 1000), rng.standard_normal(n + 1000)
    qa, zf = _modal(f1[0], zeta, x1[:1000 + k_step])
    qb, _ = _modal(f1[1], zeta, x1[1000 + k_step:], zi=zf)
    q1 = np.concatenate([qa, qb])[1000:]
    q2 = 2.0 * _modal(2.3, zeta, x2)[0][1000:]  # comparable accelerations of both modes
    y = np.column_stack([q1, q2]) @ PHI.T
    y += 0.05 * y.std(axis=0) * rng.standard_normal(y.shape)
    return np.arange(n) / FS, y


#: 300 s windows: zeta w T = 38 for the first mode (at 200 s the OMA misses one of the modes in 1 of 16
#: windows)
CFG = TrackerConfig(window_s=300.0, hop_s=50.0, f_min_hz=0.5, f_max_hz=4.0, max_order=20)


def test_window_rule_of_the_default_bridge():
    assert TrackerConfig.window_rule(100.0) == (1800.0, 300.0)
    assert TrackerConfig.window_rule(1.0) == (600.0, 100.0)
    with pytest.raises(ValueError, match="first period"):
        TrackerConfig.window_rule(0.0)
    with pytest.raises(ValueError, match="hop_s"):
        TrackerConfig(window_s=60.0, hop_s=120.0)
    with pytest.raises(ValueError, match="window_s must be a finite number"):
        TrackerConfig(window_s=float("nan"))


def test_stationary_record_tracks_both_modes_pairs_them_and_raises_no_drift():
    t, y = record(1000.0, seed=1)
    ref = ReferenceModes(np.array([1.02, 2.25]), PHI, NAMES, zeta=np.array([0.02, 0.02]))
    tr = ModalTracker(NAMES, FS, CFG, ref)
    res = []
    for k in range(0, len(t), 137):  # pushed in uneven pieces, as messages come
        res += tr.process(t[k:k + 137], y[k:k + 137])
    assert len(res) == (1000 - 300) // 50  # the last window needs late_s more of stream
    for r in res:
        fs = sorted(m.f_hz for m in r.modes)
        # f scatters by about 0.4 % per window
        assert len(fs) == 2 and abs(fs[0] - 1.0) < 0.015 and abs(fs[1] - 2.3) < 0.035, (r.index, fs)
        assert sorted(p["mode"] for p in r.pairs) == [0, 1]
        assert all(p["mac"] > 0.99 for p in r.pairs)
        assert r.drift == []
    long = [x for x in tr.tracks if len(x.history) == len(res)]
    assert len(long) == 2 and all(x.events == [] and x.status == "tracking" for x in long)
    assert sorted(x.model_index for x in long) == [0, 1]
    zeta = long[0].series("zeta")
    assert np.all(np.abs(zeta - 0.02) < 0.01)


def test_frequency_step_fires_a_drift_then_the_new_value_is_tracked():
    t, y = record(1600.0, seed=2, f1=(1.0, 1.06), t_step=800.0)
    tr = ModalTracker(NAMES, FS, CFG)
    res = tr.process(t, y)
    mode1 = [x for x in tr.tracks if abs(x.history[0]["f_hz"] - 1.0) < 0.01]
    assert len(mode1) == 1, [x.to_dict()["f_hz_series"] for x in tr.tracks]
    m = mode1[0]
    kinds = [e["kind"] for e in m.events]
    assert "drift" in kinds and "rebased" in kinds, m.events
    first = next(e for e in m.events if e["kind"] == "drift")
    assert first["t_s"] > 800.0 - 100.0 and abs(first["f_ref_hz"] - 1.0) < 0.005
    assert abs(m.f_hz - 1.06) < 0.016 and abs(m.f_ref - 1.06) < 0.016 and m.status == "tracking"
    assert any(d["kind"] == "drift" and d["track"] == m.id for r in res for d in r.drift)
    # the other mode did not move: no event
    mode2 = [x for x in tr.tracks if abs(x.f_hz - 2.3) < 0.02 and len(x.history) > 10]
    assert len(mode2) == 1 and mode2[0].events == []


def test_gaps_dead_channel_and_wind_tag():
    t, y = record(500.0, seed=3)
    y = np.column_stack([y, np.full(len(t), np.nan)])  # a dead 4th channel
    y[1000:1100, 0] = np.nan                            # a 10 s dropout
    tr = ModalTracker([*NAMES, "d/z"], FS, CFG)
    wind_t = np.arange(0.0, 500.0, 0.5)
    v = np.tile([3.0, 4.0, 0.1], (len(wind_t), 1))      # air moving to the north-east: from 216.87 deg
    v[5] = np.nan
    tr.push_wind(wind_t, v)
    res = tr.process(t, y)
    assert res
    for r in res:
        assert r.channels == NAMES
        assert any("d/z: left out" in d for d in r.diagnostics)
        assert r.modes and all(min(abs(m.f_hz / f - 1) for f in (1.0, 2.3)) < 0.02 for m in r.modes)
        d = r.to_dict()
        assert d["wind"]["U_mps"] == pytest.approx(5.0)
        assert d["wind"]["direction_from_deg"] == pytest.approx(math.degrees(math.atan2(-3, -4)) % 360)


def test_a_window_waits_for_the_wind_stream():
    """Anemometers on their own topics may lag the accelerations: a window whose accelerations are all in
    closes only when the wind has passed its end too (then it carries every wind sample of the window); a
    wind stream that stops does not hold the windows for more than a hop."""
    t, y = record(600.0, seed=3)
    tr = ModalTracker(NAMES, FS, CFG)
    assert tr.push_wind([0.0], [[3.0, 4.0, 0.0]]) == []
    assert tr.push(t[:3200], y[:3200]) == []          # 320 s in: window 0 (0..300 s) waits for the wind
    wind_t = np.arange(0.5, 400.0, 0.5)
    closed = tr.push_wind(wind_t, np.tile([3.0, 4.0, 0.0], (len(wind_t), 1)))
    assert [w.index for w in closed] == [0]
    assert len(closed[0].wind) == 600                 # t = 0, 0.5, .. 299.5 s
    # the wind stops at 399.5 s: each later window closes a hop (50 s) after its time, with the wind it has
    more = tr.push(t[3200:], y[3200:])
    assert [w.index for w in more] == [1, 2, 3, 4]
    assert [len(w.wind) for w in more] == [600, 600, 500, 400]


def test_a_window_holds_for_wind_that_comes_after_its_accelerations():
    """A tracker that expects wind (the node with anemometers) holds a window whose accelerations are all in
    until its wind has come, even when no wind sample came before (the old tracker closed it without wind):
    delivery order forced here, every acceleration before any wind. Bounded by stamps: a window goes without
    wind only after ``wind_wait_s`` more of acceleration stream, then says so; late wind is counted."""
    t, y = record(600.0, seed=3)
    wind_t = np.arange(0.0, 700.0, 0.5)
    wind_v = np.tile([3.0, 4.0, 0.0], (len(wind_t), 1))
    tr = ModalTracker(NAMES, FS, CFG, wind=True)
    assert tr.push(t[:3400], y[:3400]) == []        # 340 s in: window 0 (0..300 s) is in, its wind is not
    got = tr.push_wind(wind_t[:800], wind_v[:800])  # the wind up to 399.5 s comes after
    assert [w.index for w in got] == [0] and len(got[0].wind) == 600 and got[0].wind_note == ""
    assert tr.push_wind([10.0], [[3.0, 4.0, 0.0]]) == [] and tr.late_wind_samples == 1  # no window needs it
    assert tr.tracks_dict()["late_wind_samples"] == 1

    # wind_wait_s bounds the wait: 400 s of it hold every window of a 600 s stream until the wind comes
    wait = ModalTracker(NAMES, FS, dataclasses.replace(CFG, wind_wait_s=400.0), wind=True)
    assert wait.push(t, y) == []
    got = wait.push_wind(wind_t, wind_v)
    assert [w.index for w in got] == [0, 1, 2, 3, 4, 5] and {len(w.wind) for w in got} == {600}
    assert not any(w.wind_note for w in got) and wait.windows_short_of_wind == 0

    # the wind never comes: each window goes a hop (the default wind_wait_s) after it closed, saying so
    none = ModalTracker(NAMES, FS, CFG, wind=True)
    got = none.push(t, y)
    assert [w.index for w in got] == [0, 1, 2, 3, 4] and none.windows_short_of_wind == 5
    assert all(len(w.wind) == 0 and "no anemometer sample" in w.wind_note and "has not begun" in w.wind_note
               for w in got)
    res = none.analyse(got[0])
    assert res.wind is None and res.wind_note in res.diagnostics and res.to_dict()["wind"] is None


def test_flat_channels_and_noise_give_a_diagnostic_never_a_mode():
    n = 4000
    t = np.arange(n) / FS
    tr = ModalTracker(NAMES, FS, CFG)
    res = tr.process(t, np.ones((n, 3)))
    assert res and all(r.modes == [] and any("no OMA" in d for d in r.diagnostics) for r in res)
    rng = np.random.default_rng(0)
    tr = ModalTracker(NAMES, FS, CFG)
    res = tr.process(t, rng.standard_normal((n, 3)))
    assert res and all(r.modes == [] for r in res)
    with pytest.raises(ValueError, match="too short"):
        ModalTracker(NAMES, FS, TrackerConfig(window_s=5.0, hop_s=1.0))


def test_late_and_jumping_samples_are_counted_not_misplaced():
    t, y = record(600.0, seed=4)
    tr = ModalTracker(NAMES, FS, CFG)
    out = tr.push(t[:4000], y[:4000])
    n_closed = len(out)
    tr.push(t[:10], y[:10])  # far too old
    assert tr.late_samples == 10
    out = tr.push(t[4000:] + 1e5, y[4000:])  # a long jump ahead: empty windows are skipped, not analysed
    assert tr.empty_windows > 0
    assert all(np.isfinite(w.y).any() for w in out)  # only windows with data are handed out
    assert n_closed >= 1


def test_decimation_keeps_gaps_and_low_frequencies():
    n = 4000
    x = np.sin(2 * np.pi * 0.5 * np.arange(n) / FS)[:, None]
    x[2000:2010] = np.nan
    d = decimate(x, 2)
    assert d.shape == (2000 - 8, 1)  # 4 outputs at each end would reach past the record: left out
    assert np.isnan(d[1000 - 4]).all() and np.isfinite(d[:990]).all()
    ok = np.isfinite(d[:, 0])
    ref = np.sin(2 * np.pi * 0.5 * (np.arange(2000 - 8) + 4) * 2 / FS)
    assert np.max(np.abs(d[ok, 0] - ref[ok])) < 0.02


def test_sensors_pushed_apart_and_a_single_channel_window():
    """Each sensor's samples pushed on their own (NaN elsewhere: never overwrites another's), and a window
    left with one channel identifies without an error (MPD of a one-channel shape failed on the old code)."""
    t, y = record(400.0, seed=6)
    tr = ModalTracker(NAMES, FS, CFG)
    res = []
    for k in range(0, len(t), 50):
        for j in range(3):
            part = np.full((len(t[k:k + 50]), 3), np.nan)
            part[:, j] = y[k:k + 50, j]
            res += tr.process(t[k:k + 50], part)
    assert res and all(r.channels == NAMES and r.modes for r in res)
    y1 = y.copy()
    y1[:, 1:] = np.nan
    res = ModalTracker(NAMES, FS, CFG).process(t, y1)
    assert res and all(r.channels == ["a/z"] for r in res)


def test_tracker_bench_runs(capsys):
    """The tracker benchmark (skewwind bench tracker) runs and finds modes (no wall-clock assertion)."""
    from skewwind_ros.bench import tracker as bench

    assert bench.main(["--quick", "--channels", "6", "--no-node"]) == 0
    out = capsys.readouterr().out
    assert "x real time" in out and "modes per window [" in out, out


@pytest.mark.ros
@pytest.mark.timeout(600)
def test_tracker_node_bench_runs():
    """The node part of the benchmark (its own process and ROS domain: replays into the sinks and the node)
    takes in every sample of both bags and prints its figures (no wall-clock assertion)."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "skewwind_ros.bench.tracker", "--quick", "--channels", "6"],
                       capture_output=True, text=True, timeout=580)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    lines = [ln for ln in r.stdout.splitlines() if "x real time (runs" in ln]
    assert len(lines) == 4 and all(ln.endswith("every sample in") for ln in lines), r.stdout
    assert "0 windows analysed, 0 skipped" in r.stdout and "target >= 50x: Imu" in r.stdout, r.stdout
