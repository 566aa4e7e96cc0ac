"""Field-data import: units, wind conventions, frames, NaN gaps, CSV/NPZ/MAT, the real Bergsoysund file."""

from __future__ import annotations

import json
import math
from pathlib import Path

from cli_helpers import cli_in_process
import numpy as np
import pytest

pytest.importorskip("rclpy")

from skewwind_ros.bag.import_field import G0, import_field, wind_vector_enu  # noqa: E402
from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.contract import DESCRIPTION_TOPIC, ros_name, sensor_topic

BERG = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "bergsoysund"
BERG_NPZ = BERG / "NTNU142M-2014-11-16_11-02-45_low.npz"


def _sidecar(tmp_path, **extra):
    sc = {
        "recording": "synthetic", "bridge_id": "testbridge", "gs_azimuth_deg": 30.0,
        "start_time_utc": "2020-01-02T03:04:05Z", "time_key": "t",
        "channels": [
            {"key": "ax", "sensor": "S1", "quantity": "acceleration", "component": "x", "unit": "g",
             "position_m": [1.0, 2.0, 3.0], "transformation_matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
            {"key": "az", "sensor": "S1", "quantity": "acceleration", "component": "z", "unit": "g"},
            {"key": "ws", "sensor": "A1", "quantity": "wind_speed", "unit": "km/h"},
            {"key": "wd", "sensor": "A1", "quantity": "wind_direction", "unit": "deg"},
            {"key": "u2", "sensor": "A2", "quantity": "wind_velocity", "component": "u", "unit": "m/s",
             "frame": "bridge"},
            {"key": "v2", "sensor": "A2", "quantity": "wind_velocity", "component": "v", "unit": "m/s",
             "frame": "bridge"},
            {"key": "w2", "sensor": "A2", "quantity": "wind_velocity", "component": "w", "unit": "m/s",
             "frame": "bridge"},
            {"key": "gz", "sensor": "G1", "quantity": "displacement", "component": "z", "unit": "mm"},
        ]}
    sc.update(extra)
    p = tmp_path / "sidecar.json"
    p.write_text(json.dumps(sc))
    return p


def _data(n=200, seed=3):
    rng = np.random.default_rng(seed)
    d = {"t": np.arange(n) * 0.05, "ax": rng.normal(0, 0.01, n), "az": rng.normal(0, 0.02, n),
         "ws": rng.uniform(10, 60, n), "wd": rng.uniform(0, 360, n), "u2": rng.normal(10, 1, n),
         "v2": rng.normal(0, 1, n), "w2": rng.normal(0, 0.5, n), "gz": rng.normal(0, 50, n)}
    d["az"][20:25] = np.nan  # a 5-sample dropout on one axis of S1
    d["ws"][n // 2] = np.nan
    return d


def _write_csv(path, d):
    keys = list(d)
    rows = np.stack([d[k] for k in keys], 1)
    with open(path, "w") as f:
        f.write(",".join(keys) + "\n")
        for r in rows:
            f.write(",".join("" if np.isnan(x) else repr(float(x)) for x in r) + "\n")


@pytest.mark.parametrize("fmt", ["csv", "npz", "mat"])
def test_synthetic_import_converts_units_frames_and_keeps_gaps(tmp_path, fmt):
    d = _data()
    data = tmp_path / f"rec.{fmt}"
    if fmt == "csv":
        _write_csv(data, d)
    elif fmt == "npz":
        np.savez(data, **d)
    else:
        from scipy.io import savemat

        savemat(data, d)
    rep = import_field(data, _sidecar(tmp_path), tmp_path / "bag")
    r = BagReader(tmp_path / "bag")
    assert r.report.intact
    t0 = 1577934245 * 10**9  # 2020-01-02T03:04:05Z
    # accelerometer: g -> m/s^2, unmeasured y axis flagged, the 5 NaN samples are a gap
    acc = [r.decode(m) for m in r.messages([sensor_topic("accelerometer", "S1")])]
    good = np.isfinite(d["az"])
    assert len(acc) == good.sum() == 195
    ax = np.array([m.linear_acceleration.x for m in acc])
    np.testing.assert_allclose(ax, d["ax"][good] * G0, rtol=1e-12)
    assert all(m.linear_acceleration_covariance[4] == -1.0 and m.linear_acceleration_covariance[0] == 0.0
               for m in acc)
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in acc]
    assert stamps[:2] == [t0, t0 + 50_000_000] and stamps[20] == t0 + 25 * 50_000_000
    g = rep.gaps["S1"]
    assert g["samples_missing"] == 5 and g["nan_per_channel"] == {"ax": 0, "az": 5}
    assert g["intervals_s"] == [[pytest.approx(1.0), pytest.approx(1.2)]]
    assert g["finite_values_withheld"] == 5  # the x values at those times are not published either
    # anemometer A1: km/h + met. direction -> ENU vector the air moves to
    a1 = [r.decode(m) for m in r.messages([sensor_topic("anemometer", "A1")])]
    ok = np.isfinite(d["ws"])
    assert len(a1) == ok.sum() == 199 and rep.gaps["A1"]["intervals_s"] == [[5.0, 5.0]]  # sample 100
    U, th = d["ws"][ok] / 3.6, np.radians(d["wd"][ok])
    v = np.array([[m.vector.x, m.vector.y, m.vector.z] for m in a1])
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]), U, rtol=1e-12)
    np.testing.assert_allclose(v[:, 0], -U * np.sin(th), atol=1e-9)  # from the north (0 deg) -> moves south
    # anemometer A2: bridge-frame u, v, w rotated to ENU (Gs X at azimuth 30 deg east of north)
    a2 = np.array([[m.vector.x, m.vector.y, m.vector.z] for m in map(r.decode, r.messages(
        [sensor_topic("anemometer", "A2")]))])
    a = math.radians(30.0)
    X, Y = np.array([math.sin(a), math.cos(a), 0]), np.array([-math.cos(a), math.sin(a), 0])
    expect = d["u2"][:, None] * X + d["v2"][:, None] * Y + d["w2"][:, None] * np.array([0, 0, 1])
    np.testing.assert_allclose(a2, expect, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(a2, axis=1), np.sqrt(d["u2"]**2 + d["v2"]**2 + d["w2"]**2))
    # GNSS mm -> m
    gz = [r.decode(m).point.z for m in r.messages([sensor_topic("gnss", "G1")])]
    np.testing.assert_allclose(gz, d["gz"] * 1e-3)
    desc = json.loads(r.decode(next(r.messages([DESCRIPTION_TOPIC]))).data)
    assert desc["bridge_id"] == "testbridge"
    assert {s["id"] for s in desc["sensors"]} == {"S1", "A1", "A2", "G1"}
    assert "transient_local" in r.topics[DESCRIPTION_TOPIC].qos_yaml
    assert json.loads((tmp_path / "bag" / "import_report.json").read_text())["gaps"]["S1"]


def test_wind_vector_conventions():
    np.testing.assert_allclose(wind_vector_enu(np.array([10.0]), np.array([math.pi / 2])), [[-10, 0, 0]],
                               atol=1e-12)  # a westward-moving east wind
    np.testing.assert_allclose(wind_vector_enu(np.array([10.0]), np.array([0.0]), "to"), [[0, 10, 0]],
                               atol=1e-12)
    with pytest.raises(ValueError, match="sideways"):
        wind_vector_enu(np.array([1.0]), np.array([0.0]), "sideways")


def test_bad_sidecars_and_data_are_named(tmp_path):
    d = _data(40)
    data = tmp_path / "rec.npz"
    np.savez(data, **d)
    sc = json.loads(_sidecar(tmp_path).read_text())
    sc["channels"][0]["unit"] = "furlong/s^2"
    (tmp_path / "bad_unit.json").write_text(json.dumps(sc))
    with pytest.raises(ValueError, match=r"'ax'.*furlong"):
        import_field(data, tmp_path / "bad_unit.json", tmp_path / "b1")
    sc = json.loads(_sidecar(tmp_path).read_text())
    sc["channels"][1]["key"] = "nope"
    (tmp_path / "missing.json").write_text(json.dumps(sc))
    with pytest.raises(ValueError, match="nope"):
        import_field(data, tmp_path / "missing.json", tmp_path / "b2")
    sc = json.loads(_sidecar(tmp_path).read_text())
    sc["channels"][0]["component"] = "q"
    (tmp_path / "comp.json").write_text(json.dumps(sc))
    with pytest.raises(ValueError, match="component"):
        import_field(data, tmp_path / "comp.json", tmp_path / "b3")
    dd = dict(d)
    dd["t"] = dd["t"][::-1].copy()
    np.savez(tmp_path / "back.npz", **dd)
    with pytest.raises(ValueError, match="increasing"):
        import_field(tmp_path / "back.npz", _sidecar(tmp_path), tmp_path / "b4")
    with pytest.raises(ValueError, match="unsupported"):
        import_field(tmp_path / "rec.xlsx", _sidecar(tmp_path), tmp_path / "b5")


@pytest.mark.skipif(not BERG_NPZ.exists(), reason="Bergsoysund field recording not available")
@pytest.mark.timeout(120)
def test_bergsoysund_recording(tmp_path, capsys):
    """The real recording: one live sensor and the two dead ones (6S, 6N: NaN throughout). import and
    validate run in this process (their ``main``: what they compute is the test)."""
    out = tmp_path / "berg"
    res = cli_in_process(["import", BERG_NPZ, "-o", out, "--utc-offset-hours", "1", "--sensors", "3N", "6S",
                          "6N", "--json"], capsys)
    assert res.returncode == 0, res.stderr
    assert "%" in res.stderr  # progress display
    rep = json.loads(res.stdout)
    side = json.loads(BERG_NPZ.with_suffix(".json").read_text())
    n = side["n_samples"]
    dead = {c["sensor"] for c in side["channels"] if c["n_nan"] == n}
    assert dead == {"6S", "6N"}
    assert set(rep["gaps"]) == dead and all(rep["gaps"][s]["samples_missing"] == n for s in dead)
    assert all(rep["gaps"][s]["intervals_s"] == [[0.0, pytest.approx(side["duration_s"], abs=0.2)]]
               for s in dead)
    assert rep["messages"] == n + 1 and rep["topics"][sensor_topic("accelerometer", ros_name("3N"))] == n
    r = BagReader(out)
    assert r.report.intact and r.message_count == rep["messages"]
    # a dead sensor has no messages, only a gap report
    assert sensor_topic("accelerometer", ros_name("6S")) not in r.topics
    z = np.load(BERG_NPZ)
    msgs = [r.decode(m) for m in r.messages([sensor_topic("accelerometer", ros_name("3N"))])]
    for ax in "xyz":
        got = np.array([getattr(m.linear_acceleration, ax) for m in msgs])
        np.testing.assert_array_equal(got, z[f"acc_3N_{ax}"])  # already m/s^2 in the file: unchanged
    # 16/11/2014 11:02:45.005 local (CET, UTC+1) = 10:02:45.005 UTC
    assert (msgs[0].header.stamp.sec, msgs[0].header.stamp.nanosec) == (1416132165, 5_000_000)
    assert msgs[1].header.stamp.nanosec == 105_000_000  # dt = 0.1 s
    desc = json.loads(r.decode(next(r.messages([DESCRIPTION_TOPIC]))).data)
    s3n = next(s for s in desc["sensors"] if s["source_name"] == "3N")
    assert s3n["position_m"] == next(c["position_m"] for c in side["channels"] if c["sensor"] == "3N")
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as ar:
        assert sum(1 for _ in ar.messages()) == rep["messages"]
    # identification only (no anemometers, no predictions): FDD peaks of the real pontoon accelerations
    val = cli_in_process(["validate", out, "-o", tmp_path / "val", "--n-id", "4", "--fmax-id", "2.0",
                          "--json"], capsys)
    assert val.returncode == 0, val.stderr
    summ = json.loads(val.stdout)
    assert summ["predictions"] == "none" and summ["channels_compared"] == 0
    assert len(summ["identified_hz"]) == 4 and all(0 < f <= 2.0 for f in summ["identified_hz"])
    assert (tmp_path / "val" / "identification.png").exists()
