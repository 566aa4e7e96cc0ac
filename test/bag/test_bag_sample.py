"""The shipped sample bag (bags/sample): readable everywhere, and its validation has a known answer."""

from __future__ import annotations

import json
import math
from pathlib import Path

from cli_helpers import cli_in_process
import numpy as np
import pytest

pytest.importorskip("rclpy")

from skewwind_ros.bag.series import read_series, to_grid  # noqa: E402
from skewwind_ros.contract import DESCRIPTION_TOPIC, sensor_topic  # noqa: E402
from skewwind_ros.identification import validate_arrays  # noqa: E402

SAMPLE = Path(__file__).resolve().parents[2] / "bags" / "sample"
PARAMS = json.loads((SAMPLE / "sample_parameters.json").read_text())


@pytest.fixture(scope="module")
def series():
    return read_series(SAMPLE)


def test_sample_bag_is_what_its_readme_says(series):
    from rosbags.highlevel import AnyReader

    assert series.report.intact and series.report.recovered == PARAMS["messages"]
    assert PARAMS["duration_s"] >= 600 and PARAMS["rate_hz"] > 0
    size = sum(f.stat().st_size for f in SAMPLE.glob("*.mcap"))
    assert size < 8e6  # a few MB
    acc = series.ids("accelerometer")
    assert len(acc) == 10 and series.ids("anemometer") == ["W1", "W2", "W3"]
    assert series.ids("accelerometer", predicted=True) == acc
    for s in series.measured.values():
        assert len(s.t_ns) == PARAMS["samples"]
        assert (s.t_ns[-1] - s.t_ns[0]) / 1e9 == pytest.approx(PARAMS["duration_s"] - 1 / PARAMS["rate_hz"])
    assert series.description["bridge_id"] == PARAMS["bridge_id"]
    assert series.provenance["seed"] == str(PARAMS["seed"])
    readme = (SAMPLE.parent / "README.md").read_text()
    for topic in (sensor_topic("anemometer", "W1"), sensor_topic("accelerometer", "A1W"),
                  sensor_topic("accelerometer", "", predicted=True), sensor_topic("gnss", "G1"),
                  DESCRIPTION_TOPIC):
        assert topic in readme
    with AnyReader([SAMPLE]) as ar:
        assert sum(1 for _ in ar.messages()) == PARAMS["messages"]


def test_known_answer_std_ratio_coherence_and_frequencies(series):
    """measured = predicted + white noise of known std: the ratio and coherence follow from the statistics."""
    sig = PARAMS["noise_std"]["accelerometer"]
    s0 = series.measured[("accelerometer", "A1W")]
    t0, dt = int(s0.t_ns[0]), int(np.median(np.diff(s0.t_ns)))
    n = PARAMS["samples"]
    meas, pred = {}, {}
    for sid in series.ids("accelerometer"):
        m = to_grid(series.measured[("accelerometer", sid)], t0, dt, n)
        p = to_grid(series.predicted[("accelerometer", sid)], t0, dt, n)
        for a, ax in enumerate("xyz"):
            meas[f"{sid}/{ax}"], pred[f"{sid}/{ax}"] = m[:, a], p[:, a]
    rep = validate_arrays(np.arange(n) * dt / 1e9, meas, pred,
                          model_frequencies=PARAMS["model_frequencies_hz"], n_id=4)
    assert rep["summary"]["channels_compared"] == 30
    for name, ch in rep["channels"].items():
        sp = ch["std_predicted"]
        var_m = ch["std_measured"] ** 2
        # measured variance = sp^2 + sig^2 + e, e from the noise's own sample variance and its sample
        # covariance with the signal: std(e) = sqrt(2 sig^4 / n + 4 sig^2 sp^2 / n)
        se = math.sqrt(2 * sig ** 4 / n + 4 * sig ** 2 * sp ** 2 / n)
        assert abs(var_m - (sp ** 2 + sig ** 2)) < 5 * se, name
        assert ch["std_ratio"] == pytest.approx(sp / math.sqrt(sp ** 2 + sig ** 2), rel=5 * se / var_m)
        # coherence where the structure dominates the noise (near the peak of the predicted PSD) is high
        f = np.asarray(ch["f"])
        Pp = np.asarray(ch["psd_predicted"])
        k = int(np.argmax(Pp[1:])) + 1
        noise_psd = 2 * sig ** 2 / PARAMS["rate_hz"]
        expected = Pp[k] / (Pp[k] + noise_psd)
        assert ch["coherence"][k] == pytest.approx(expected, abs=0.15), (name, f[k])
    # identified frequencies sit on model natural frequencies (within two frequency bins)
    ident = rep["identification"]
    assert len(ident["frequencies"]) >= 3
    for m in rep["frequency_match"]:
        assert abs(m["f_identified"] - m["f_model"]) <= 2 * ident["resolution_hz"], m


@pytest.mark.timeout(120)
def test_validate_cli_on_the_sample_bag(tmp_path, capsys):
    out = tmp_path / "val"
    res = cli_in_process(["validate", SAMPLE, "-o", out, "--max-plots", "2", "--json"], capsys)
    assert res.returncode == 0, res.stderr
    summ = json.loads(res.stdout)
    assert summ["predictions"] == "recorded" and summ["channels_compared"] == 39
    assert 0.5 < summ["std_ratio_median"] <= 1.0
    rep = json.loads((out / "report.json").read_text())
    assert set(rep["channels"]) >= {"A1W/z", "G1/dz"}
    page = (out / "index.html").read_text()
    assert "identification.png" in page and (out / "identification.png").exists()
    assert "[validate" in res.stderr  # progress display


@pytest.mark.timeout(180)
def test_validate_cli_drives_the_in_process_twin(tmp_path, capsys):
    """--predictions twin: the twin runs on the bag's anemometer samples and predicts every sensor."""
    pytest.importorskip("skewwind_ros.twin")
    out = tmp_path / "val"
    res = cli_in_process(["validate", SAMPLE, "--predictions", "twin", "--duration-s", "30", "--spinup-s",
                          "5", "--max-plots", "1", "-o", out, "--json"], capsys)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "twin step" in res.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["info"]["predictions"] == "twin" and rep["info"]["missing_anemometers"] == []
    assert rep["info"]["spinup_discarded_s"] == pytest.approx(5.0)
    assert rep["summary"]["channels_compared"] == 39
    assert rep["n_samples"] == int(25 * PARAMS["rate_hz"])
    for name, ch in rep["channels"].items():
        assert ch["std_predicted"] is not None and ch["std_predicted"] > 0, name
    # the model frequencies come from the twin's modal model (ascending, positive, one per kept mode); they
    # equal the bag's recorded ones only while the bridge model is unchanged (then: regenerate the bag)
    # (all of them in model_frequencies_all; model_frequencies keeps the ones the identified modes matched)
    fm = np.asarray(rep.get("model_frequencies_all", rep["model_frequencies"]))
    assert len(fm) >= 10 and np.all(fm > 0) and np.all(np.diff(fm) >= 0)
    assert set(rep["model_frequencies"]) <= set(fm.tolist())


@pytest.mark.timeout(120)
def test_validate_reports_the_bag_loss(tmp_path, capsys):
    """A sample bag cut inside its file: validate analyses what is intact and says what was lost, with the
    same account as the reader (exact here: metadata.yaml declares every topic's count)."""
    import shutil

    from skewwind_ros.bag.reader import BagReader

    bad = tmp_path / "cut"
    shutil.copytree(SAMPLE, bad)
    f = bad / "sample_0.mcap"
    f.write_bytes(f.read_bytes()[: int(f.stat().st_size * 0.7)])
    truth = BagReader(bad).report.loss
    res = cli_in_process(["validate", bad, "-o", tmp_path / "val", "--max-plots", "1"], capsys)
    assert res.returncode == 0, res.stderr
    assert truth.exact and truth.lost > 0
    assert f"bag: lost: {truth.lost} messages (exact, from metadata.yaml)" in res.stdout
    rep = json.loads((tmp_path / "val" / "report.json").read_text())
    assert rep["bag_loss"]["lost"] == truth.lost and rep["bag_loss"]["by_topic"] == truth.by_topic


def _no_machine_paths(text: str) -> None:
    root = str(Path(__file__).resolve().parents[2])
    assert root not in text and "/home/" not in text and "/work/" not in text, "a machine-specific path"


def test_sample_bag_names_its_config_without_a_machine_path(tmp_path):
    """The generator records the config relative to the package share folder (+ its SHA-256), so the
    shipped bag's metadata is the same on every machine; the sample bag carries /tf_static too."""
    from rosbags.highlevel import AnyReader

    from skewwind_ros.bag.sample import generate_sample_bag
    from skewwind_ros.contract import TF_STATIC_TOPIC

    params = generate_sample_bag(tmp_path / "s", duration_s=2.0, spinup_s=0.0)
    assert params["twin_config"] == "config/twin.yaml"
    for f in ("metadata.yaml", "sample_parameters.json"):
        _no_machine_paths((tmp_path / "s" / f).read_text())
    with AnyReader([tmp_path / "s"]) as ar:
        tf = [c for c in ar.connections if c.topic == TF_STATIC_TOPIC]
        assert [c.msgtype for c in tf] == ["tf2_msgs/msg/TFMessage"]
        (msg,) = [ar.deserialize(raw, c.msgtype) for c, _t, raw in ar.messages(connections=tf)]
    children = {t.child_frame_id: t.header.frame_id for t in msg.transforms}
    assert children["bridge"] == "enu"
    assert children["A1W"] == children["girder_node_0"] == "bridge"


def test_shipped_sample_bag_has_no_machine_path_and_has_tf_static():
    assert PARAMS["twin_config"] == "config/twin.yaml"
    _no_machine_paths((SAMPLE / "metadata.yaml").read_text())
    _no_machine_paths((SAMPLE / "sample_parameters.json").read_text())
    assert "/tf_static" in (SAMPLE / "metadata.yaml").read_text()
