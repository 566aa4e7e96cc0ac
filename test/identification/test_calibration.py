"""Model calibration against a truth we make: a model perturbed by known factors gives the "identified"
modes (its exact frequencies and shapes at the sensors, plus noise); calibrating the unperturbed model must
bring the factors back and the frequency errors down. Bad input: a clear message."""

from __future__ import annotations

import json
from pathlib import Path
import re

import numpy as np
import pytest

from skewwind_ros.identification.calibrated_files import write_calibrated
from skewwind_ros.identification.calibration import (
    IdentifiedModes,
    apply_factors,
    calibrate,
    load_identified,
    model_shapes,
    pair_modes,
)
from skewwind_ros.structure import load_bridge, modal_model
from skewwind_ros.structure.bridge import build_bridge
from skewwind_ros.structure.config import load_config
from skewwind_ros.structure.modal import fe_modal

# A small curved floating bridge (30 elements: dense eigensolver, ms per modal analysis), 3 pontoons, sensor
# pairs at both deck edges over each pontoon and one at mid-span between them.
SMALL = """
id: small_floating
kind: fe
description: test bridge
sources: ["test: made-up numbers of floating-bridge orders of magnitude"]
geometry: {type: arc, length_m: 600.0, radius_m: 1000.0, bulge: "+y", n_elements: 30, elevation_m: 10.0}
sections:
  - {id: g, E_Pa: 2.1e+11, G_Pa: 8.1e+10, A_m2: 0.7, Iy_m4: 8.0, Iz_m4: 25.0, J_m4: 5.0, m_kg_per_m: 10000.0,
     Im_kgm2_per_m: 1.5e+5, B_m: 11.0, H_m: 7.0, aero_section: bjornafjorden_box}
element_sections: g
supports: [{node: 0, dofs: all}, {node: -1, dofs: all}]
pontoons:
  - nodes: [8, 15, 22]
    frame: Ls
    mass: [1.7e+6, 1.7e+6, 1.7e+6, 1.7e+8, 6.0e+7, 2.2e+8]
    added_mass: [9.0e+5, 5.0e+5, 3.0e+6, 1.0e+8, 5.0e+7, 0.0]
    hydrostatic_stiffness: [0.0, 0.0, 6.8e+6, 6.6e+8, 2.3e+8, 0.0]
    radiation_damping: [0, 0, 0, 0, 0, 0]
damping: {type: modal, ratio: 0.005}
sensors:
"""
for _k, _s in enumerate((160.0, 300.0, 440.0, 230.0, 370.0)):
    SMALL += (f"  - {{id: s{_k}S, kind: accelerometer, s_m: {_s}, offset_m: [0.0, -5.5, -7.0]}}\n"
              f"  - {{id: s{_k}N, kind: accelerometer, s_m: {_s}, offset_m: [0.0, 5.5, -7.0]}}\n")

PARAMS = ["girder_vertical_stiffness", "girder_lateral_stiffness", "pontoon_heave_stiffness"]
TRUE = {"girder_vertical_stiffness": 1.6, "girder_lateral_stiffness": 0.7, "pontoon_heave_stiffness": 1.25}


@pytest.fixture
def small(tmp_path) -> Path:
    p = tmp_path / "small.yaml"
    p.write_text(SMALL)
    return p


def _channels(n_sensors: int = 5) -> list[str]:
    # the recording's names (2S ... ) map to the bridge's s2S ... by the import's ROS-name rule
    return [f"{k}{side}/{a}" for k in range(n_sensors) for side in "SN" for a in "yz"]


def _identified_json(path: Path, cfg_path: Path, factors: dict, n: int = 10, noise_f: float = 0.0,
                     noise_shape: float = 0.0, seed: int = 0, shapes: bool = True) -> Path:
    """modes.json (the format of skewwind oma) of the perturbed model's first ``n`` modes."""
    rng = np.random.default_rng(seed)
    cfg = apply_factors(load_config(cfg_path), factors)
    mm = fe_modal(build_bridge(cfg), n)
    ch = _channels()
    phi = model_shapes(mm, ch)
    modes = []
    for j in range(n):
        v = phi[:, j] / np.abs(phi[:, j]).max()
        v = v + noise_shape * (rng.standard_normal(v.size) + 0.5j * rng.standard_normal(v.size))
        f = mm.freqs_hz[j] * (1 + noise_f * rng.standard_normal())
        m = {"f_hz": float(f), "f_std_hz": float(noise_f * f) or None, "zeta": 0.01 + 0.001 * j,
             "zeta_std": None, "mpc": 1.0}
        if shapes:
            m["shape"] = {c: [float(x.real), float(x.imag)] for c, x in zip(ch, v)}
        modes.append(m)
    path.write_text(json.dumps({"channels": ch, "modes": modes}))
    return path


def test_exact_modes_pair_with_themselves(small):
    mm = modal_model(load_bridge(small), 12)
    ch = _channels()
    phi = model_shapes(mm, ch)
    p = pair_modes(mm.freqs_hz, phi, mm.freqs_hz[:8], phi[:, :8].astype(complex))
    assert p.model.tolist() == list(range(8)) and np.allclose(p.mac, 1.0) and np.allclose(p.df, 0.0)


def test_known_factors_come_back(small, tmp_path):
    """Exact modal data of the perturbed model (0.1 % frequency noise, 2 % shape noise): every factor within
    3 % of the truth, the RMS frequency error from > 10 % to < 0.3 %, MAC of every pair > 0.95."""
    ident = load_identified(_identified_json(tmp_path / "modes.json", small, TRUE, n=10, noise_f=1e-3,
                                             noise_shape=0.02, seed=3))
    res = calibrate(small, ident, PARAMS, n_modes=20)
    got = dict(zip(res.names, res.factors))
    for name, a in TRUE.items():
        assert got[name] == pytest.approx(a, rel=0.03), (name, got)
    rms = lambda p: float(np.sqrt(np.mean(p.df ** 2)))  # noqa: E731
    assert rms(res.before) > 0.10 and rms(res.after) < 0.003, (rms(res.before), rms(res.after))
    assert len(res.after) == 10 and res.after.mac.min() > 0.95
    assert not res.at_bound
    s = res.summary()
    assert s["after"]["rms_freq_error"] < s["before"]["rms_freq_error"]
    assert json.dumps(s)  # JSON-ready


def test_written_files_load_and_reproduce_the_calibration(small, tmp_path):
    ident = load_identified(_identified_json(tmp_path / "modes.json", small, TRUE, n=10))
    res = calibrate(small, ident, PARAMS, n_modes=20)
    modal_yaml, npz, fe_yaml = write_calibrated(res, tmp_path / "out" / "cal.yaml")
    # physical level: the fe file with the factors gives the optimiser's final model
    fe = modal_model(load_bridge(fe_yaml), 20)
    assert np.allclose(fe.freqs_hz, res.modal_after.freqs_hz, rtol=1e-9)
    # modal level: paired frequencies and damping ratios are the identified ones
    mod = modal_model(load_bridge(modal_yaml))
    assert mod.source == "imported" and mod.n_modes == 100  # (the twin's default n_modes)
    fe100 = modal_model(load_bridge(fe_yaml), 100)  # the unpaired (higher) modes are the calibrated model's
    assert np.allclose(mod.freqs_hz[50:], fe100.freqs_hz[50:], rtol=1e-9)
    for k in res.after.ident:
        i = int(np.argmin(np.abs(mod.freqs_hz - ident.f_hz[k])))
        assert mod.freqs_hz[i] == pytest.approx(ident.f_hz[k], rel=1e-12)
        assert mod.zeta[i] == pytest.approx(ident.zeta[k], rel=1e-12)
    assert "CALIBRATED" in " ".join(load_config(modal_yaml).sources)


def test_bergsoysund_model_lists_its_modes():
    mm = modal_model(load_bridge("bergsoysund"), 20)
    assert mm.n_modes == 20 and np.all(np.diff(mm.freqs_hz) >= 0)
    assert {"lateral", "vertical"} <= set(mm.classes.tolist())
    assert len(mm.bridge.sensors_of("accelerometer")) == 10


def test_modes_without_shapes_are_refused(small, tmp_path):
    p = _identified_json(tmp_path / "modes.json", small, TRUE, shapes=False)
    with pytest.raises(ValueError, match="has no mode shape"):
        load_identified(p)


def test_a_shape_entry_that_is_not_a_number_is_named(tmp_path):
    (tmp_path / "m.json").write_text(json.dumps({"modes": [
        {"f_hz": 0.5, "zeta": 0.01, "shape": {"0S/z": [1.0, 0.0]}},
        {"f_hz": 0.7, "zeta": 0.01, "shape": {"0S/z": [None, 0.0]}}]}))
    with pytest.raises(ValueError, match=r"modes\[1\] has a value that is not a number"):
        load_identified(tmp_path / "m.json")


def test_no_pairable_mode_is_named(small, tmp_path):
    """Shapes on an axis no model mode moves at those sensors (x only, of a far-off frequency): no pair."""
    ch = ["0S/x", "1S/x"]
    (tmp_path / "m.json").write_text(json.dumps({"channels": ch, "modes": [
        {"f_hz": 40.0, "zeta": 0.01, "shape": {"0S/x": [1.0, 0.0], "1S/x": [-1.0, 0.0]}}]}))
    with pytest.raises(ValueError, match="no identified mode pairs with a mode of 'small_floating'"):
        calibrate(small, load_identified(tmp_path / "m.json"), PARAMS)


def test_unknown_sensor_and_parameter_are_named(small, tmp_path):
    (tmp_path / "m.json").write_text(json.dumps({"modes": [
        {"f_hz": 0.5, "zeta": 0.01, "shape": {"9X/z": [1.0, 0.0]}}]}))
    with pytest.raises(ValueError, match=r"sensors \['9X'\] are not sensors of bridge"):
        calibrate(small, load_identified(tmp_path / "m.json"), PARAMS)
    ident = load_identified(_identified_json(tmp_path / "modes.json", small, TRUE, n=4))
    with pytest.raises(ValueError, match="unknown calibration parameter"):
        calibrate(small, ident, ["girder_stifness"])


def test_bounds_hit_is_reported(small, tmp_path):
    """The truth asks for 1.6 x E Iy; bounds up to 1.2 stop it there and say so."""
    ident = load_identified(_identified_json(tmp_path / "modes.json", small, TRUE, n=10))
    res = calibrate(small, ident, PARAMS, bounds=(0.5, 1.2), n_modes=20)
    assert "girder_vertical_stiffness" in res.at_bound
    assert any("ended on its bound" in d for d in res.diagnostics)
    assert res.summary()["at_bound"] == res.at_bound


def test_cli_writes_loadable_files_and_reports(small, tmp_path, capsys):
    from skewwind_ros.cli.main import main

    modes = _identified_json(tmp_path / "modes.json", small, TRUE, n=10, noise_f=1e-3, seed=1)
    out = tmp_path / "cal" / "small_cal.yaml"
    rc = main(["calibrate", str(small), str(modes), "-o", str(out), "--params", ",".join(PARAMS), "-n", "20"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "RMS frequency error" in text
    factor = float(re.search(r"girder_vertical_stiffness x ([0-9.]+)", text).group(1))
    assert factor == pytest.approx(TRUE["girder_vertical_stiffness"], rel=0.03)
    rep = json.loads((tmp_path / "cal" / "small_cal_report.json").read_text())
    assert rep["after"]["rms_freq_error"] < 0.01 < rep["before"]["rms_freq_error"]
    assert len(rep["modes"]) == 10 and rep["modes"][0]["before"]["mac"] > 0.9
    for f in (out, tmp_path / "cal" / "small_cal_fe.yaml"):
        assert modal_model(load_bridge(f), 10).n_modes == 10


def test_fewer_pairs_than_parameters_is_refused(small, tmp_path):
    ident = load_identified(_identified_json(tmp_path / "modes.json", small, TRUE, n=2))
    with pytest.raises(ValueError, match="2 paired mode"):
        calibrate(small, ident, PARAMS)


def test_validation_scores_the_model_before_and_after_as_the_calibration_does(small, tmp_path):
    """score_model (skewwind validate --bridge) of the initial model and of both written levels: the
    calibration's own before/after pairs, errors and MACs; the modal level carries the identified
    frequencies. A bridge without the identified sensors is named."""
    from skewwind_ros.identification.validation import score_model

    ident = load_identified(_identified_json(tmp_path / "modes.json", small, TRUE, n=10, noise_f=1e-3,
                                             noise_shape=0.02, seed=3))
    res = calibrate(small, ident, PARAMS, n_modes=20)
    modal_yaml, _npz, fe_yaml = write_calibrated(res, tmp_path / "out" / "cal.yaml")
    s = res.summary()
    before = score_model(modal_model(load_bridge(small), 20), ident, df_max=0.5)
    after = score_model(modal_model(load_bridge(fe_yaml), 20), ident, df_max=0.5)
    modal = score_model(modal_model(load_bridge(modal_yaml), 20), ident, label="modal level", df_max=0.5)
    for got, want, p in ((before, s["before"], res.before), (after, s["after"], res.after)):
        assert got["n_pairs"] == want["n_pairs"] == 10
        assert got["rms_freq_error"] == pytest.approx(want["rms_freq_error"], rel=1e-9)
        assert got["mean_mac"] == pytest.approx(want["mean_mac"], rel=1e-9)
        assert [m["model"]["mode"] - 1 for m in got["modes"]] == p.model.tolist()
    assert modal["bridge"] == "modal level" and modal["rms_freq_error"] < 1e-9
    assert modal["paired_model_hz"] == pytest.approx(sorted(ident.f_hz))
    assert json.dumps(before)  # JSON-ready
    elsewhere = IdentifiedModes(f_hz=np.array([0.5]), zeta=np.array([0.01]), f_std_hz=np.array([np.nan]),
                                shapes=np.ones((2, 1), complex), channels=["Q1/y", "Q2/z"])
    with pytest.raises(ValueError, match="none of the identified channels' sensors"):
        score_model(modal_model(load_bridge(small), 5), elsewhere)
