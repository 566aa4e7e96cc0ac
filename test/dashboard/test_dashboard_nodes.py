"""The dashboard and zenoh_bridge nodes as real processes, fed by a real rclpy publisher of the contract
topics: ROS source, the bridge's raw/summary keys and liveliness, and a dashboard fed from zenoh."""

from __future__ import annotations

import json
import re
import threading
import time

from conftest import free_port, get_json, node_args, poll_json, publisher_args
import pytest

from skewwind_ros.contract import sensor_topic

SPEC = {
    "bridge_id": "b1", "gs_azimuth_deg": 30.0, "rate_hz": 20, "duration_s": 120,
    "wind": {"A1": [3.0, 4.0, 0.0], "A2": [0.0, -8.0, 0.5]}, "turb_mps": 0.5,
    "accel": {"S1": 0.01}, "measured_accel": {"S1": 0.02}, "gnss": {"G1": 0.1},
    "polar": {"n": 36, "U0": 60.0, "U1": 20.0},
    "flutter": [{"after_s": 0, "level": 0, "margin": 2.2, "U_cr_mps": 55.0, "U_mean_mps": 25.0,
                 "direction_from_deg": 216.87, "message": "ok"},
                {"after_s": 1.5, "level": 1, "margin": 1.31, "U_cr_mps": 55.0, "U_mean_mps": 42.0,
                 "direction_from_deg": 216.87, "message": "margin low"}],
    "flutter_hz": 4.0,
    "nan_wind_once": "A1", "nan_wind_tick": 50,
    "table_block": 5,  # the batched tables too (they take precedence: no double counting)
}


def _url(proc) -> str:
    return re.search(r"http://\S+/", proc.wait_line("dashboard: serving")).group(0)


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_dashboard_node_from_ros(procs):
    dash = procs(node_args("dashboard", "--port", "0", "--window-s", "600"))
    url = _url(dash)
    pub = procs(publisher_args(SPEC))
    pub.wait_line("contract_publisher: ready")
    s = poll_json(url + "state.json", lambda s: s["wind"]["A1"]["n"] >= 60 and s["flutter"]["level"] == 1
                  and "accelerometer/S1" in s["response"] and s["polar"] is not None
                  and s["bridge"] is not None and "gnss/G1" in s["response"] and s["rejected"])
    a1 = s["wind"]["A1"]
    assert a1["mean_direction_from_deg"] == pytest.approx(216.87, abs=0.01)
    # +-0.5 m/s alternating along the mean: sigma_u -> 0.5 (n >= 20 samples: within 0.5 %)
    assert a1["sigma_u_mps"] == pytest.approx(0.5, rel=5e-3) and a1["sigma_v_mps"] < 1e-6
    assert s["wind"]["A2"]["mean_direction_from_deg"] == pytest.approx(0.0, abs=1e-6)  # blowing south
    r = s["response"]["accelerometer/S1"]
    assert r["predicted"]["std"][0] == pytest.approx(0.01, rel=5e-3)
    assert r["measured"]["std"][2] == pytest.approx(0.02, rel=5e-3)
    assert s["bridge"]["bridge_id"] == "b1" and s["polar"]["gs_azimuth_known"]
    assert [a["level_name"] for a in s["alarms"]] == ["WARN"]
    # the NaN sample was refused by name, counted, and is not in the statistics
    rej = s["rejected"][sensor_topic("anemometer", "A1")]
    assert rej["count"] == 1 and "non-finite" in rej["last"]
    assert pub.p.poll() is None and dash.p.poll() is None  # both still running


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_zenoh_bridge_node_and_remote_dashboard(procs):
    zenoh = pytest.importorskip("zenoh")
    from skewwind_ros.dashboard.config import ZenohSettings
    from skewwind_ros.dashboard.zenoh_io import open_session

    port = free_port()
    bridge = procs(node_args("zenoh_bridge", "--bridge-id", "b1", "--listen", f"tcp/127.0.0.1:{port}",
                             "--summary-period-s", "0.3", "--twin-timeout-s", "1.5"))
    bridge.wait_line("zenoh_bridge: starting")
    pub = procs(publisher_args(SPEC))
    pub.wait_line("contract_publisher: ready")
    session = open_session(ZenohSettings(listen=[], connect=[f"tcp/127.0.0.1:{port}"]))
    lock = threading.Lock()
    keys: dict[str, str] = {}
    summaries: dict[str, dict] = {}
    alive: list[tuple[str, bool]] = []

    def on_sample(s):
        with lock:
            keys[str(s.key_expr)] = str(s.encoding)
            if str(s.encoding) == "application/json":
                summaries[str(s.key_expr)] = json.loads(s.payload.to_bytes())

    try:
        sub = session.declare_subscriber("skewwind/b1/**", on_sample)
        live = session.liveliness().declare_subscriber(
            "skewwind/b1/alive/**", lambda s: alive.append((str(s.key_expr).rsplit("/", 1)[-1],
                                                            s.kind == zenoh.SampleKind.PUT)), history=True)
        # a dashboard in the "office", fed only through zenoh
        dash = procs(node_args("dashboard", "--port", "0", "--source", "zenoh", "--bridge-id", "b1",
                               "--connect", f"tcp/127.0.0.1:{port}"))
        url = _url(dash)
        # and one on a machine without ROS: it polls the bridge's state queryable
        dash2 = procs(node_args("dashboard", "--port", "0", "--source", "zenoh", "--bridge-id", "b1",
                                "--zenoh-mode", "state", "--connect", f"tcp/127.0.0.1:{port}"))
        url2 = _url(dash2)
        # (the std of the alternating +-0.5 m/s samples is 0.5 only over whole periods: waited for)
        s = poll_json(url + "state.json", lambda s: s["wind"]["A1"]["n"] >= 20 and s["flutter"]["level"] == 1
                      and s["polar"] is not None and s["bridge"] is not None
                      and s["liveliness"].get("twin") is True
                      and abs(s["wind"]["A1"]["sigma_u_mps"] - 0.5) < 2.5e-3, timeout=60)
        assert s["wind"]["A1"]["sigma_u_mps"] == pytest.approx(0.5, rel=5e-3)
        assert s["liveliness"]["zenoh_bridge"] is True
        try:
            s2 = poll_json(url2 + "state.json", lambda s: s["wind"]["A1"]["n"] >= 20
                           and s["flutter"]["level"] == 1 and s["liveliness"].get("twin") is True
                           and abs(s["wind"]["A1"]["sigma_u_mps"] - 0.5) < 2.5e-3)
        except AssertionError as exc:
            raise AssertionError(f"{exc}\nstate-mode dashboard output:\n" + "\n".join(dash2.lines)) from None
        assert s2["wind"]["A1"]["sigma_u_mps"] == pytest.approx(0.5, rel=5e-3)
        assert len(get_json(url2 + "bridge.json")["girder_en_m"]) == 51
        end = time.monotonic() + 60
        while time.monotonic() < end and "skewwind/b1/summary/wind/A1" not in summaries:
            time.sleep(0.1)
        with lock:
            assert keys["skewwind/b1/anemometer/A1"] == "application/cdr;geometry_msgs/msg/Vector3Stamped"
            assert keys["skewwind/b1/predicted/accelerometer/S1"] == "application/cdr;sensor_msgs/msg/Imu"
            assert keys["skewwind/b1/flutter/status"].endswith(";diagnostic_msgs/msg/DiagnosticArray")
            assert keys["skewwind/b1/anemometer/batch"] == "application/cdr;sensor_msgs/msg/PointCloud2"
            assert keys["skewwind/b1/predicted/sensors"] == "application/cdr;sensor_msgs/msg/PointCloud2"
            w = summaries["skewwind/b1/summary/wind/A1"]
        assert w["window_s"] == 600.0 and w["mean_direction_from_deg"] == pytest.approx(216.87, abs=0.01)
        assert ("zenoh_bridge", True) in alive and ("twin", True) in alive
        # the latest-state queryable
        st = [json.loads(r.ok.payload.to_bytes()) for r in session.get("skewwind/b1/state", timeout=30.0)
              if r.ok is not None]
        assert st and st[0]["flutter"]["level_name"] == "WARN"
        # the twin goes quiet: its liveliness token is withdrawn, the bridge's stays
        pub.kill()
        end = time.monotonic() + 60
        while time.monotonic() < end and ("twin", False) not in alive:
            time.sleep(0.1)
        assert ("twin", False) in alive and ("zenoh_bridge", False) not in alive
        poll_json(url + "state.json", lambda s: s["liveliness"]["twin"] is False)
        sub.undeclare()
        live.undeclare()
    finally:
        session.close()


@pytest.mark.ros
@pytest.mark.timeout(30)
def test_bad_config_exits_with_a_named_error(procs, tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("zenoh_bridge:\n  zenoh:\n    listen: [udp]\n")
    p = procs(node_args("zenoh_bridge", "--config", str(cfg)))
    p.wait_line("configuration error")
    assert p.p.wait(timeout=10) == 2
    assert any("zenoh_bridge.zenoh.listen = 'udp'" in ln for ln in p.lines)
    d = procs(node_args("dashboard", "--host", "example.org"))
    d.wait_line("dashboard.host = 'example.org'")
    assert d.p.wait(timeout=10) == 2


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_dashboard_node_from_batched_tables_only(procs):
    """The twin's default output: only /skewwind/anemometer/batch and /skewwind/predicted/sensors."""
    spec = {"bridge_id": "b1", "rate_hz": 20, "duration_s": 60, "wind": {"A1": [3.0, 4.0, 0.0]},
            "turb_mps": 0.5, "accel": {"S1": 0.01}, "gnss": {"G1": 0.1}, "table_block": 5,
            "per_sample": False, "sensor_yaw_deg": 90.0}
    dash = procs(node_args("dashboard", "--port", "0"))
    url = _url(dash)
    procs(publisher_args(spec)).wait_line("contract_publisher: ready")
    s = poll_json(url + "state.json", lambda s: s["wind"]["A1"]["n"] >= 30
                  and s["response"]["accelerometer/S1"]["predicted"]["n"] >= 30
                  and "gnss/G1" in s["response"])
    a1 = s["wind"]["A1"]
    assert a1["mean_direction_from_deg"] == pytest.approx(216.87, abs=0.01)
    assert a1["sigma_u_mps"] == pytest.approx(0.5, rel=5e-3)
    assert a1["span_s"] == pytest.approx((a1["n"] - 1) * 0.05, rel=0.2)  # rows dt_s = 0.05 apart in blocks
    acc = s["response"]["accelerometer/S1"]["predicted"]
    # +-0.01 on every SENSOR axis, published in Gs through the 90 deg yawed axes and turned back
    assert acc["std"] == pytest.approx([0.01, 0.01, 0.01], rel=5e-3)
    assert acc["latest"][0] == pytest.approx(acc["latest"][1])
    assert s["response"]["gnss/G1"]["predicted"]["std"][2] == pytest.approx(0.1, rel=5e-3)
    assert s["rejected"] == {}
