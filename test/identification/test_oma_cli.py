"""skewwind oma on a field recording (NPZ + sidecar) with known modes: modes.json, plots, one-line errors."""

from __future__ import annotations

import json

import numpy as np
from oma_sim import chain_modes, simulate
import pytest

from skewwind_ros.cli.main import main

FS = 40.0


@pytest.fixture
def recording(tmp_path):
    f, phi = chain_modes()
    y, ft, zt = simulate(f, np.array([0.02, 0.015, 0.01]), phi, FS, 300.0, 11)
    n = len(y)
    cols = {"t": np.arange(n) / FS}
    chans = []
    for k, sid in enumerate(["1A", "2A", "3A", "9X"]):  # names that start with digits; 9X is dead
        cols[f"acc_{sid}_z"] = y[:, k] / 9.80665 if k < 3 else np.full(n, np.nan)  # in g
        chans.append({"key": f"acc_{sid}_z", "sensor": sid, "quantity": "acceleration", "unit": "g",
                      "component": "z", "position_m": [100.0 * k, 0.0, 0.0]})
    cols["acc_2A_z"][500:700] = np.nan  # a dropout
    np.savez(tmp_path / "rec.npz", **cols)
    (tmp_path / "rec.json").write_text(json.dumps({"channels": chans, "samplerate_Hz": FS}))
    return tmp_path / "rec.npz", ft, zt, phi


def test_oma_of_a_recording_writes_modes_and_plots(recording, tmp_path, capsys):
    src, ft, zt, phi = recording
    out = tmp_path / "oma"
    assert main(["oma", str(src), "-o", str(out), "--axes", "z", "--max-order", "30"]) == 0
    text = capsys.readouterr().out
    assert "3 modes from 3 channels at 40 Hz" in text
    res = json.loads((out / "modes.json").read_text())
    assert res["channels"] == ["1A/z", "2A/z", "3A/z"]
    assert any(d.startswith("9X/z: dropped") for d in res["diagnostics"])
    assert any(d.startswith("2A/z: 200 missing samples kept as gaps") for d in res["diagnostics"])
    for m, f, z, j in zip(res["modes"], ft, zt, range(3)):
        assert abs(m["f_hz"] / f - 1) < 0.005 and abs(m["zeta"] / z - 1) < 0.25
        assert m["f_std_hz"] > 0 and m["zeta_std"] > 0 and m["n_segments"] >= 3
        assert m["fdd_nearest_hz"] == pytest.approx(f, rel=0.02)
        e = m["efdd"]  # the EFDD cross-check beside the SSI values
        assert e["agrees"] and abs(e["df_rel"]) <= 0.01 and e["mac_ssi"] >= 0.9, e
        assert e["f_hz"] == pytest.approx(f, rel=0.005) and e["zeta"] == pytest.approx(z, rel=0.35)
        shape = np.array([complex(*m["shape"][c]) for c in res["channels"]])
        mac = abs(np.vdot(phi[:, j], shape)) ** 2 / (np.vdot(shape, shape).real * phi[:, j] @ phi[:, j])
        assert mac > 0.99
    assert res["sensors"]["1A"]["position_m"] == [0.0, 0.0, 0.0]
    assert res["efdd"]["agreeing"] == 3 == res["efdd"]["modes"] and "EFDD" in text
    assert (out / "stabilisation.png").stat().st_size > 10_000 and (out / "mode_shapes.png").exists()


@pytest.mark.parametrize("argv, text", [
    (["--axes", "q"], "--axes 'q': use one or more of the letters x, y, z"),
    (["--fmin", "30"], "band 30 .. 19.8 Hz: needs fmin < fmax <= fs/2 = 20 Hz"),
    (["--fmax", "25"], "needs fmin < fmax <= fs/2 = 20 Hz"),
    (["--block-rows", "2000"], "too short for 2000 block rows"),
    (["--sidecar", "nosuch.json"], "nosuch.json: cannot read JSON"),
])
def test_oma_errors_are_one_line_exit_2(recording, argv, text, capsys):
    src = recording[0]
    axes = [] if "--axes" in argv else ["--axes", "z"]
    assert main(["oma", str(src), *axes, *argv]) == 2
    err = capsys.readouterr().err
    assert text in err and len(err.strip().splitlines()) == 1, err
