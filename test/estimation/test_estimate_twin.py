"""The estimator on the twin's own data (known truth everywhere): girder-node displacements from the default
sensor layout, and ``skewwind estimate`` (leave-one-out) on a short sample bag."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skewwind_ros.estimation import SteadyStateFilter, score_channels
from skewwind_ros.estimation.build import base_load_model, model_factory
from skewwind_ros.estimation.model import twin_parts
from skewwind_ros.twin import Twin, load_twin_config
from skewwind_ros.twin.wind_stage import storm_of

NOISE = {"accelerometer": 0.002, "gnss": 0.01}


@pytest.mark.timeout(600)
def test_lateral_displacement_at_unmeasured_girder_nodes():
    """Default bridge, 10 accelerometers + 3 GNSS at 20 Hz, 400 s after spin-up: the smoothed lateral
    (local y) dynamic displacement at every node more than 100 m from a sensor within 10 % NRMSE and at
    least 90 % of the truth inside +-2 sigma."""
    cfg = load_twin_config().replace(duration=400.0, spinup=200.0)
    tw = Twin(cfg, with_flutter=False)
    nodes, acc, disp = [], [], []
    k = 0
    while k < cfg.n_steps:
        n = min(tw.block, cfg.n_steps - k)
        _a, _w, o, _f = tw.advance(n)
        nodes.append(np.asarray(o.nodes)[..., :3])
        acc.append(o.sensor_accel_local)
        disp.append(o.sensors[..., 3:])
        k += n
    sl = slice(cfg.n_spinup, None)
    nodes, acc, disp = (np.concatenate(a)[sl] for a in (nodes, acc, disp))
    L, st = tw.layout, tw.structure
    ids = [s.id for s in L.sensors]
    sensors = [s for s in L.bridge.sensors if s.id in ids]
    parts = twin_parts(st)
    make = model_factory(parts, base_load_model(parts, storm_of(cfg, L)), sensors, cfg.dt, NOISE)
    model = make(1.0)
    rng = np.random.default_rng(5)
    cols = []
    for s in sensors:
        j = ids.index(s.id)
        v = acc[:, j] if s.kind == "accelerometer" else disp[:, j] - st.mean_disp[j]
        cols.append(v + rng.normal(0.0, NOISE[s.kind], v.shape))
    y = np.concatenate(cols, axis=1)
    kf = SteadyStateFilter(model)
    res = kf.smooth(y)
    br = L.bridge
    s_sens = np.array([s.s_m for s in sensors])
    far = np.flatnonzero(np.min(np.abs(br.s_nodes[:, None] - s_sens[None]), 1) > 100)
    far = far[(far > 0) & (far < br.n_nodes - 1)]  # the abutments do not move
    assert far.size > 100
    rows = model.node_rows("displacement", "Ls")[far * 6 + 1]
    TL = np.swapaxes(br.T_GsLs_nodes, 1, 2)
    truth = np.einsum("nij,tnj->tni", TL, nodes)[:, far, 1]
    cut = slice(int(60 / cfg.dt), -int(60 / cfg.dt))  # the filter's start-up and the smoother's end
    sc = score_channels((res.x @ rows.T)[cut], truth[cut], kf.std(rows, smoothed=True))
    assert sc["nrmse"].max() <= 0.10, sc["nrmse"].max()
    assert sc["coverage"].min() >= 0.90, sc["coverage"].min()


@pytest.fixture(scope="module")
def sample_bag(tmp_path_factory):
    pytest.importorskip("rclpy")
    from skewwind_ros.bag.sample import generate_sample_bag  # lazy: needs rclpy (skipped without it)

    out = tmp_path_factory.mktemp("est") / "bag"
    generate_sample_bag(out, duration_s=300.0, spinup_s=150.0, rate_hz=5.0, seed=3)
    return out


@pytest.mark.timeout(900)
def test_estimate_cli_leave_one_out_on_a_sample_bag(sample_bag, tmp_path, capsys):
    from skewwind_ros.cli.main import main  # lazy: the CLI imports rclpy-backed bag readers

    out = tmp_path / "est"
    assert main(["estimate", str(sample_bag), "--hold-out", "A2W", "-o", str(out), "--json"]) == 0
    summ = json.loads(capsys.readouterr().out)
    assert json.loads((out / "estimate.json").read_text())["hold_out"][0]["sensor"] == "A2W"
    assert (out / "timeseries_A2W.png").stat().st_size > 10_000 and (out / "psd_A2W.png").exists()
    r = summ["hold_out"][0]
    assert r["kind"] == "accelerometer"
    assert [c["channel"] for c in r["channels"]] == ["A2W/x", "A2W/y", "A2W/z"]
    for c in r["channels"]:
        assert 0 < c["nrmse"] < 0.6 and c["corr"] > 0.8 and 0.85 <= c["coverage_2sigma"] <= 1.0
        assert c["nrmse_vs_predicted"] is not None
    # a sensor that is not in the bag: one line, exit 2
    assert main(["estimate", str(sample_bag), "--hold-out", "NOPE", "-o", str(out)]) == 2
    assert "--hold-out NOPE: not a live measured sensor" in capsys.readouterr().err
