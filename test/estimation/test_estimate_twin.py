"""The estimator on the twin's own data (known truth everywhere): girder-node displacements from the default
sensor layout, and ``skewwind estimate`` (leave-one-out) on a short sample bag."""

from __future__ import annotations

import json

import numpy as np
import pytest

from skewwind_ros.estimation import SteadyStateFilter, make_sensor, score_channels
from skewwind_ros.estimation.build import base_load_model, model_factory
from skewwind_ros.estimation.kalman import START_UP_S
from skewwind_ros.estimation.model import twin_parts
from skewwind_ros.twin import Twin, load_twin_config
from skewwind_ros.twin.wind_stage import storm_of

NOISE = {"accelerometer": 0.002, "gnss": 0.01, "displacement": 0.01}
#: Frequency bands of the vertical and torsional scores [Hz]: below the vertical modes (quasi-static), the
#: modes (the pontoons' heave at 0.157-0.159 Hz in the fourth), above.
BANDS_HZ = ((0.0, 0.05), (0.05, 0.1), (0.1, 0.15), (0.15, 0.17), (0.17, 0.25), (0.25, 0.41), (0.41, 1.0))


@pytest.mark.timeout(900)
def test_girder_node_displacement_lateral_met_vertical_and_torsion_limited_by_the_layout():
    """Default bridge, 10 accelerometers + 3 GNSS at 20 Hz, 400 s after spin-up, every node more than 100 m
    from a sensor (docs/estimation.md, "Twin-generated data"):

    * lateral (local y): smoothed dynamic displacement within 10 % NRMSE, median coverage of +-2 sigma
      80-99 % (90-94 % on 640-1640 s records; 400 s of the low lateral modes is few independent samples);
    * vertical (z) and torsion (rx): not to 10 %, and that is the sensor layout, not the model: the 13
      vertical channels see only 7 independent vertical shapes (7 stations) of the 48 vertical modes below
      0.41 Hz; the filter's own sigma says so (sigma / prior sigma >= 0.5) and the error is what the sigma
      states (NRMSE / (sigma / prior) within 0.8-1.5, median coverage 88-99 %); with 40 virtual vertical
      displacement sensors along the girder the same model estimates the vertical displacement to 10 %.
    """
    cfg = load_twin_config().replace(duration=400.0, spinup=200.0)
    tw = Twin(cfg, with_flutter=False)
    nodes, acc, disp = [], [], []
    k = 0
    while k < cfg.n_steps:
        n = min(tw.block, cfg.n_steps - k)
        _a, _w, o, _f = tw.advance(n)
        nodes.append(np.asarray(o.nodes))
        acc.append(o.sensor_accel_local)
        disp.append(o.sensors[..., 3:])
        k += n
    sl = slice(cfg.n_spinup, None)
    nodes, acc, disp = (np.concatenate(a)[sl] for a in (nodes, acc, disp))
    L, st = tw.layout, tw.structure
    ids = [s.id for s in L.sensors]
    sensors = [s for s in L.bridge.sensors if s.id in ids]
    parts = twin_parts(st)
    # the filter carries exactly the twin's self-excited terms of the mean wind
    assert np.array_equal(parts["K_ae"], st.Kae) and np.array_equal(parts["C_ae"], st.Cae)
    load = base_load_model(parts, storm_of(cfg, L))
    model = model_factory(parts, load, sensors, cfg.dt, NOISE)(1.0)
    rng = np.random.default_rng(5)
    cols = []
    for s in sensors:
        j = ids.index(s.id)
        v = acc[:, j] if s.kind == "accelerometer" else disp[:, j] - st.mean_disp[j]
        cols.append(v + rng.normal(0.0, NOISE[s.kind], v.shape))
    y = np.concatenate(cols, axis=1)
    br = L.bridge
    s_sens = np.array([s.s_m for s in sensors])
    far = np.flatnonzero(np.min(np.abs(br.s_nodes[:, None] - s_sens[None]), 1) > 100)
    far = far[(far > 0) & (far < br.n_nodes - 1)]  # the abutments do not move
    assert far.size > 100
    TL = np.swapaxes(br.T_GsLs_nodes, 1, 2)
    truth_L = np.concatenate([np.einsum("nij,tnj->tni", TL, nodes[..., :3]),
                              np.einsum("nij,tnj->tni", TL, nodes[..., 3:])], axis=-1)  # (t, N, 6) Ls
    cut = slice(int(60 / cfg.dt), -int(60 / cfg.dt))  # the filter's start-up and the smoother's end
    kf0 = SteadyStateFilter(model)
    _start_up_within_the_stationary_error(kf0, model, y, truth_L, far, cfg.dt)

    def scores(m, yy, dof):
        kf = kf0 if m is model else SteadyStateFilter(m)
        rows = m.node_rows("displacement", "Ls")[far * 6 + dof]
        sd = kf.std(rows, smoothed=True)
        prior = np.sqrt(np.einsum("ij,jk,ik->i", rows, m.prior_covariance(), rows))
        sc = score_channels((kf.smooth(yy).x @ rows.T)[cut], truth_L[cut, far, dof], sd)
        return sc, float(np.median(sd / prior))

    sc, _ = scores(model, y, 1)
    assert sc["nrmse"].max() <= 0.10, sc["nrmse"].max()
    # the +-2 sigma band: neither conservative (the old fit band [f/3, 3f]: 100 %) nor far too narrow
    assert 0.80 <= np.median(sc["coverage"]) <= 0.99, np.median(sc["coverage"])
    for dof in (2, 3):  # vertical, torsion
        sc, ratio = scores(model, y, dof)
        med = float(np.median(sc["nrmse"]))
        assert ratio >= 0.5, (dof, ratio)
        assert 0.8 <= med / ratio <= 1.5, (dof, med, ratio)
        assert 0.88 <= np.median(sc["coverage"]) <= 0.99, (dof, np.median(sc["coverage"]))
    # no frequency band is a lever: the quasi-static part below the vertical modes (seen by 3 GNSS only)
    # and each resonant band are estimated as poorly as the whole (docs/estimation.md, "Why, measured")
    xs = kf0.smooth(y).x[cut]
    f = np.fft.rfftfreq(xs.shape[0], cfg.dt)
    for dof in (2, 3):
        tr = truth_L[cut, far, dof]
        tr = tr - tr.mean(0)
        est = xs @ model.node_rows("displacement", "Ls")[far * 6 + dof].T
        E = np.fft.rfft(est - est.mean(0) - tr, axis=0)  # the dynamic response: record means removed
        T = np.fft.rfft(tr, axis=0)
        for lo, hi in BANDS_HZ:
            b = (f >= lo) & (f < hi)
            share = float(np.median((np.abs(T[b]) ** 2).sum(0) / (np.abs(T[1:]) ** 2).sum(0)))
            nr = float(np.median(np.sqrt((np.abs(E[b]) ** 2).sum(0) / (np.abs(T[b]) ** 2).sum(0))))
            print(f"dof {dof}, {lo:g}-{hi:g} Hz: {share:.3f} of the variance, NRMSE {nr:.3f}")
            assert nr >= 0.3, (dof, lo, hi, nr)
    # the spatial rank of the vertical channels over the vertical modes below 0.41 Hz
    nm = model.nm
    f = np.asarray(st.modal.freqs_hz)
    dom = (np.asarray(st.modal.phi_local()) ** 2).sum(0).argmax(0)
    vert = np.flatnonzero((dom == 2) & (f < 0.41))
    zc = [i for i, c in enumerate(model.channels) if c.axis == 2]
    Sz = model.rows(sensors, "displacement", frame="Ls")[zc][:, vert]
    sv = np.linalg.svd(Sz / np.linalg.norm(Sz, axis=0), compute_uv=False)
    assert vert.size >= 40 and len(zc) == 13 and int((sv > 0.05 * sv[0]).sum()) == 7, (vert.size, sv)
    # the same model with 40 virtual vertical displacement sensors: the vertical displacement to 10 %
    extra = [make_sensor(br, f"V{i}", "displacement", s)
             for i, s in enumerate(np.linspace(0.0, br.length, 42)[1:-1])]
    model_x = model_factory(parts, load, sensors + extra, cfg.dt, NOISE)(1.0)
    q = np.linalg.lstsq(st.modal.phi_dof, nodes.reshape(nodes.shape[0], -1).T, rcond=None)[0].T
    v = q @ model_x.rows(extra, "measured")[:, :nm].T
    sc, _ = scores(model_x, np.concatenate([y, v + rng.normal(0.0, NOISE["displacement"], v.shape)], 1), 2)
    assert np.median(sc["nrmse"]) <= 0.10, np.median(sc["nrmse"])


def _start_up_within_the_stationary_error(kf, model, y, truth_L, far, dt):
    """The warm start (docs/estimation.md, "Start-up of the batch filter"): from START_UP_S on, the RMS
    error / stated sigma over the rest of the first 100 s (median over the far nodes) is within k, the
    largest of the 5 s windows' of the stationary part (100 s to the smoother's last 60 s), for the
    smoothed and the filtered estimate and every DOF. From x = 0 (the old start, computed here too) it is
    not, and its first second is hundreds of stated sigma off. The smoothed estimate's last 60 s (where its
    stated sigma is the smoothed one and the true one the filter's) are within k too. Prints the docs' table
    (``pytest -s``; last column: the last 60 s)."""
    w, i100, i_end = int(round(5 / dt)), int(round(100 / dt)), y.shape[0] - int(round(60 / dt))
    i_su, i1 = int(round(START_UP_S / dt)), int(round(1 / dt))
    for smoothed in (True, False):
        for warm in (True, False):
            res = kf.smooth(y, warm_start=warm) if smoothed else kf.filter(y, warm_start=warm)
            cells = []
            for dof in (1, 2, 3):
                rows = model.node_rows("displacement", "Ls")[far * 6 + dof]
                z2 = ((res.x @ rows.T - truth_L[:, far, dof]) / kf.std(rows, smoothed=smoothed)) ** 2
                k = max(np.sqrt(np.median(z2[i:i + w].mean(0))) for i in range(i100, i_end - w + 1, w))
                cells.append((float(np.sqrt(z2[:i1].max())), float(np.sqrt(np.median(z2[:i100].mean(0)))),
                              float(np.sqrt(np.median(z2[i_su:i100].mean(0)))), float(k),
                              float(np.sqrt(np.median(z2[i_end:].mean(0))))))
            print(f"{'smoothed' if smoothed else 'filtered'}, {'warm' if warm else 'x0 = 0'}: " + " | ".join(
                " / ".join(f"{c[i]:.{2 if i else 0}f}" for c in cells) for i in range(5)))
            within = [c[2] <= c[3] for c in cells]
            if smoothed:  # the smoother's end (its last 60 s) needs no exclusion either
                assert all(c[4] <= c[3] for c in cells), cells
            assert all(within) if warm else not all(within), (smoothed, warm, cells)


@pytest.fixture(scope="module")
def sample_bag(tmp_path_factory):
    pytest.importorskip("rclpy")
    from skewwind_ros.bag.sample import generate_sample_bag  # lazy: needs rclpy (skipped without it)

    out = tmp_path_factory.mktemp("est") / "bag"
    # zstd level 3, not the shipped bag's 19: the same messages, written in 2.9 instead of 13 CPU s (the
    # level only sets how small the file is; these tests read the bag back)
    generate_sample_bag(out, duration_s=300.0, spinup_s=150.0, rate_hz=5.0, seed=3, zstd_level=3)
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
    # the twin's own data: no problem named
    assert not [w for w in r["warnings"] if "anti-correlated" in w or "disagree" in w], r["warnings"]


def _window_scores(series, lo: float, hi: float | None = None):
    """score_channels of a held-out run's (est, sd, truth, dt) from ``lo`` to ``hi`` seconds."""
    est, sd, truth, dt = series
    sl = slice(int(round(lo / dt)), None if hi is None else int(round(hi / dt)))
    return score_channels(est[sl], truth[sl], sd)


@pytest.mark.timeout(900)
def test_estimate_cli_scores_from_the_first_sample_in_any_working_directory(sample_bag, tmp_path,
                                                                           monkeypatch):
    """The warm start (docs/estimation.md, "Start-up of the batch filter"): the leave-one-out scores with
    and without the old 100 s start-up exclusion agree within the spread of the same scores between the
    record's two stationary halves after 100 s (the old start from x = 0 does not: its first seconds are
    hundreds of stated sigma off). Run from another working directory: the bag's twin config is found by
    its share-relative provenance label, not silently replaced by the bridge without wind (the old CLI)."""
    from skewwind_ros.cli import estimate  # lazy: the CLI imports rclpy-backed bag readers

    series = []
    monkeypatch.setattr(estimate, "_plots", lambda _out, r: series.append(r["_series"]))
    monkeypatch.chdir(tmp_path)
    args = estimate._parser().parse_args([str(sample_bag), "--hold-out", "A4", "--skip-start-s", "0",
                                          "-o", str(tmp_path / "est")])
    summ = estimate.run(args)
    assert summ["model"].startswith("twin config") and summ["load_rule"] != "flat", summ["model"]
    assert not summ["notes"], summ["notes"]
    (s,) = series
    t_end = s[0].shape[0] * s[3]
    full, after = _window_scores(s, 0.0), _window_scores(s, 100.0)
    mid = 100.0 + 0.5 * (t_end - 100.0)
    h1, h2 = _window_scores(s, 100.0, mid), _window_scores(s, mid)
    for key in ("nrmse", "coverage"):
        spread = np.max(np.abs(h1[key] - h2[key]))
        assert np.all(np.abs(full[key] - after[key]) <= spread), (key, full[key], after[key], spread)
    assert summ["hold_out"][0]["skipped_start_s"] == 0.0


@pytest.mark.timeout(900)
def test_estimate_cli_names_a_sensor_with_a_wrong_sign(sample_bag, tmp_path, monkeypatch, capsys):
    """A held-out accelerometer mounted upside down in z: its estimate from the others is anti-correlated
    with it, and the run says so (bad input: a wrong sign or axis is named, not only scored)."""
    from skewwind_ros.cli import estimate  # lazy: the CLI imports rclpy-backed bag readers

    measurements = estimate._measurements

    def flipped(model, data):
        y = measurements(model, data)
        y[:, [c.name for c in model.channels].index("A2W/z")] *= -1.0
        return y

    monkeypatch.setattr(estimate, "_measurements", flipped)
    out = tmp_path / "est"
    assert estimate.main([str(sample_bag), "--hold-out", "A2W", "--no-plots", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "A2W/z: anti-correlated with its estimate from the other sensors" in text, text
    r = json.loads((out / "estimate.json").read_text())["hold_out"][0]
    assert [w for w in r["warnings"] if w.startswith("A2W/z: anti-correlated")]
    assert not [w for w in r["warnings"] if w.startswith(("A2W/x", "A2W/y"))], r["warnings"]
