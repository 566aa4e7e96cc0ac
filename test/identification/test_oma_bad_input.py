"""Bad input never gives a made-up mode: each fault is dropped and named, or the analysis is refused with one
clear line (``identify_modes`` and ``skewwind oma``)."""

from __future__ import annotations

import json

import numpy as np
from oma_sim import chain_modes, simulate
import pytest
from scipy.signal import lfilter

from skewwind_ros.cli.main import main
from skewwind_ros.identification.oma import identify_modes
from skewwind_ros.identification.quality import G0, screen_channels

FS = 40.0
ZETA = np.array([0.02, 0.015, 0.01])


def _record(T: float = 120.0, seed: int = 5, copies: int = 2) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """3-DOF chain seen by ``3 * copies`` channels (each DOF by ``copies`` co-located sensors), axis z."""
    f, phi = chain_modes()
    y, ft, _zt = simulate(f, ZETA, np.vstack([phi] * copies), FS, T, seed)
    return y, ft, [f"s{k}/z" for k in range(y.shape[1])]


def _ok(res, ft) -> bool:
    return len(res.modes) == 3 and all(abs(m.f_hz / t - 1) < 0.005 for m, t in zip(res.modes, ft))


def test_clipped_channel_is_dropped():
    y, ft, names = _record()
    lim = 2.5 * y[:, 2].std()  # saturates 1.2 % of the samples
    y[:, 2] = np.clip(y[:, 2], -lim, lim)
    res = identify_modes(y, FS, names=names, max_order=30, segments=0)
    assert "s2/z" not in res.channels and _ok(res, ft)
    d = [d for d in res.diagnostics if d.startswith("s2/z")]
    assert d and "dropped: clipped" in d[0] and "plateau" in d[0], res.diagnostics
    # a Gaussian record has a single sample at each extreme: not clipped
    assert screen_channels(y[:, :1], names[:1], min_samples=10)[0] == [0]


@pytest.mark.parametrize("factor", [G0, 1 / G0])
def test_a_channel_in_the_wrong_unit_is_dropped(factor):
    y, ft, names = _record()
    y[:, 4] *= factor
    res = identify_modes(y, FS, names=names, max_order=30, segments=0)
    assert "s4/z" not in res.channels and _ok(res, ft), res.diagnostics
    assert any(d.startswith("s4/z: dropped: RMS") and "wrong unit (g vs m/s^2)" in d for d in res.diagnostics)
    assert not any(d.startswith(("s0/", "s1/", "s2/", "s3/", "s5/")) for d in res.diagnostics)


def test_wrong_unit_ambiguous_cases_are_named_and_kept():
    y, _ft, names = _record(copies=1)
    # two channels of an axis: which of them is off cannot be told
    _keep, diag = screen_channels(np.column_stack([y[:, 0], y[:, 0] * G0]), ["a/z", "b/z"], min_samples=10)
    assert _keep == [0, 1] and any("ambiguous" in d for d in diag), diag
    # a factor 30 is no unit factor: named, kept
    y2, _ft, names2 = _record()
    y2[:, 1] *= 30
    keep, diag = screen_channels(y2, names2, min_samples=10)
    assert 1 in keep and any(d.startswith("s1/z") and "ambiguous" in d for d in diag), diag


def test_unpairable_gaps_drop_the_channel_not_the_analysis():
    """Every other sample missing: no pair at odd lags. The old code refused the whole record."""
    y, ft, names = _record()
    y[::2, 3] = np.nan
    res = identify_modes(y, FS, names=names, max_order=30, segments=0)
    assert "s3/z" not in res.channels and _ok(res, ft)
    assert any(d.startswith("s3/z: dropped:") and "unpairable" in d for d in res.diagnostics)


def test_nan_runs_stay_gaps_and_a_dead_channel_is_dropped():
    y, ft, names = _record()
    y[1000:1400, 0] = np.nan
    y[3000:3100, 0] = np.nan
    y[:, 5] = np.nan
    res = identify_modes(y, FS, names=names, max_order=30, segments=0)
    assert res.channels == names[:5] and _ok(res, ft)
    assert any(d.startswith("s0/z: 500 missing samples kept as gaps") for d in res.diagnostics)
    assert any(d.startswith("s5/z: dropped:") and "dead channel" in d for d in res.diagnostics)


def test_flat_and_nearly_flat_channels_are_dropped():
    y, ft, names = _record()
    y[:, 1] = 0.3
    y[:, 2] = 1e5 + 1e-9 * np.random.default_rng(0).standard_normal(len(y))  # a constant with rounding noise
    res = identify_modes(y, FS, names=names, max_order=30, segments=0)
    assert "s1/z" not in res.channels and "s2/z" not in res.channels and _ok(res, ft)
    assert sum("flat record" in d for d in res.diagnostics) == 2
    with pytest.raises(ValueError, match="no usable channel"):
        identify_modes(np.full((4800, 2), 0.5), FS)


def test_short_records_give_no_mode_they_cannot_resolve():
    # a record too short for the block rows is refused
    y, _ft, names = _record(T=3.0)
    with pytest.raises(ValueError, match="too short for 20 block rows"):
        identify_modes(y, FS, names=names, max_order=30)
    # a mode the record spans only 7.5 periods of (0.5 Hz in 15 s) is dropped and named (old code: reported)
    w = 2 * np.pi * np.array([0.5, 6.0])
    rng = np.random.default_rng(0)
    lam = np.exp((-0.01 * w + 1j * w * np.sqrt(1 - 0.01 ** 2)) / FS)
    q = np.column_stack([lfilter([1.0], [1, -2 * p.real, abs(p) ** 2], rng.standard_normal(4600))[4000:]
                         for p in lam])
    q[:, 0] *= 30 * q[:, 1].std() / q[:, 0].std()
    yy = q @ np.array([[1.0, 0.5, -0.3], [0.4, -1.0, 0.7]]) + 0.01 * rng.standard_normal((600, 3))
    kw = dict(names=["a/z", "b/z", "c/z"], block_rows=40, max_order=30, segments=0)
    assert any(abs(m.f_hz / 0.5 - 1) < 0.2 for m in identify_modes(yy, FS, min_cycles=0, **kw).modes)
    res = identify_modes(yy, FS, **kw)
    assert all(m.f_hz * 15.0 >= 10 for m in res.modes), [m.f_hz for m in res.modes]
    assert any(d.endswith("spans only 7.5 of its periods (< 10): too short to tell a mode from noise")
               for d in res.diagnostics), res.diagnostics


def test_cli_names_the_dropped_channels(tmp_path, capsys):
    y, _ft, _names = _record(T=300.0, seed=11)
    n = len(y)
    cols = {"t": np.arange(n) / FS}
    chans = []
    y[:, 1] *= G0  # in m/s^2 while the sidecar says g
    lim = 2.5 * y[:, 2].std()
    y[:, 2] = np.clip(y[:, 2], -lim, lim)
    for k in range(y.shape[1]):
        cols[f"a{k}"] = y[:, k] / G0
        chans.append({"key": f"a{k}", "sensor": f"S{k}", "quantity": "acceleration", "unit": "g",
                      "component": "z", "position_m": [10.0 * k, 0.0, 0.0]})
    np.savez(tmp_path / "rec.npz", **cols)
    (tmp_path / "rec.json").write_text(json.dumps({"channels": chans, "samplerate_Hz": FS}))
    out = tmp_path / "oma"
    assert main(["oma", str(tmp_path / "rec.npz"), "-o", str(out), "--axes", "z", "--max-order", "30"]) == 0
    res = json.loads((out / "modes.json").read_text())
    assert "S1/z" not in res["channels"] and "S2/z" not in res["channels"] and len(res["modes"]) == 3
    assert any(d.startswith("S1/z: dropped: RMS") for d in res["diagnostics"])
    assert any(d.startswith("S2/z: dropped: clipped") for d in res["diagnostics"])
    text = capsys.readouterr().out
    assert "note: S1/z: dropped" in text and "note: S2/z: dropped" in text
