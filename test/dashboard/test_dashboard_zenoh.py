"""The zenoh layer with a real session pair on loopback (one listens on tcp/127.0.0.1:PORT, the other
connects; multicast scouting off): key expressions, CDR/JSON payloads, latest-state queryable, liveliness,
summaries, and refusal of bad remote input."""

from __future__ import annotations

import json
import math
import socket
import threading
import time
import uuid

import numpy as np
import pytest

zenoh = pytest.importorskip("zenoh")
serialization = pytest.importorskip("rclpy.serialization")

from skewwind_ros import msgs as sm  # noqa: E402
from skewwind_ros.contract import (  # noqa: E402
    DESCRIPTION_TOPIC,
    DIAGNOSTICS_TOPIC,
    FLUTTER_POLAR_TOPIC,
    NAMESPACE,
    SENSORS_TOPIC,
    sensor_topic,
)
from skewwind_ros.dashboard.config import ZenohSettings  # noqa: E402
from skewwind_ros.dashboard.state import DashboardState  # noqa: E402
from skewwind_ros.dashboard.topics import message_class  # noqa: E402
from skewwind_ros.dashboard.zenoh_io import (  # noqa: E402
    BridgePublisher,
    ZenohSource,
    open_session,
    parse_encoding,
    raw_key,
    split_snapshot,
    topic_of_key,
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _decode(type_name, payload):
    return serialization.deserialize_message(payload, message_class(type_name))


def wait_for(pred, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.02)
    return pred()


def wait_routed(a, b, timeout: float = 60.0) -> None:
    """Until a sample put on ``a`` reaches a subscriber declared on ``b`` now: declarations travel in order on
    the link, so every subscriber ``b`` declared before has then reached ``a`` too (no fixed sleep: under load
    that takes seconds)."""
    key = f"test/probe/{uuid.uuid4().hex}"
    got = threading.Event()
    sub = b.declare_subscriber(key, lambda _s: got.set())
    try:
        end = time.monotonic() + timeout
        while not got.is_set():
            assert time.monotonic() < end, "zenoh peers not connected"
            a.put(key, b"probe")
            got.wait(0.05)
    finally:
        sub.undeclare()


@pytest.fixture
def pair():
    port = free_port()
    a = open_session(ZenohSettings(listen=[f"tcp/127.0.0.1:{port}"], connect=[]))
    b = open_session(ZenohSettings(listen=[], connect=[f"tcp/127.0.0.1:{port}"]))
    wait_routed(a, b)
    yield a, b
    b.close()
    a.close()


def test_key_mapping_round_trips_and_refuses_reserved_chunks():
    for topic in (sensor_topic("anemometer", "A1"), sensor_topic("accelerometer", "S3", predicted=True),
                  DIAGNOSTICS_TOPIC,
                  FLUTTER_POLAR_TOPIC):
        key = raw_key("b1", topic)
        assert key.startswith("skewwind/b1/") and topic_of_key("b1", key) == topic
    assert raw_key("b1", sensor_topic("anemometer", "A1")) == "skewwind/b1/anemometer/A1"
    assert topic_of_key("b1", "skewwind/b1/summary/wind/A1") is None
    assert topic_of_key("b2", "skewwind/b1/anemometer/A1") is None
    with pytest.raises(ValueError, match="reserved key chunk 'summary'"):
        raw_key("b1", NAMESPACE + "summary/x")
    with pytest.raises(ValueError, match="not bridged"):
        raw_key("b1", "/tf")
    with pytest.raises(ValueError, match="invalid bridge id"):
        raw_key("b/*", DIAGNOSTICS_TOPIC)


@pytest.mark.timeout(60)
def test_raw_cdr_reaches_a_remote_dashboard_state(pair):
    a, b = pair
    bridge = BridgePublisher(a, "b1", DashboardState())
    remote = DashboardState()
    got = []
    src = ZenohSource(b, "b1", remote, _decode, on_update=lambda: got.append(1))
    sub_enc = []
    probe = b.declare_subscriber("skewwind/b1/anemometer/*", lambda s: sub_enc.append(str(s.encoding)))
    wait_routed(a, b)  # the subscribers above have reached the publishing peer
    t0 = 1_700_000_000_000_000_000
    for k in range(20):
        msg = sm.vector3_stamped([3.0 + (-1) ** k * 0.5, 4.0, 0.0], t0 + k * 50_000_000, "enu")
        bridge.publish_raw(raw_key("b1", sensor_topic("anemometer", "A1")),
                           "geometry_msgs/msg/Vector3Stamped",
                           serialization.serialize_message(msg))
    assert wait_for(lambda: remote.snapshot()["wind"].get("A1", {}).get("n") == 20)
    w = remote.snapshot()["wind"]["A1"]
    assert w["U_mean_mps"] == pytest.approx(5.0, rel=1e-12)
    assert w["t"] == pytest.approx(t0 * 1e-9 + 19 * 0.05)
    assert sub_enc[0] == "application/cdr;geometry_msgs/msg/Vector3Stamped"
    assert parse_encoding(sub_enc[0]) == ("application/cdr", "geometry_msgs/msg/Vector3Stamped")
    probe.undeclare()
    src.close()
    bridge.close()


@pytest.mark.timeout(60)
def test_queryable_serves_latest_samples_and_state_to_late_joiners(pair):
    a, b = pair
    st = DashboardState()
    bridge = BridgePublisher(a, "b1", st)
    beta = np.linspace(-np.pi, np.pi, 8, endpoint=False)
    polar = sm.polar_cloud(beta, 50 + 10 * np.cos(beta), 55 + 10 * np.cos(beta), 5)
    bridge.publish_raw(raw_key("b1", FLUTTER_POLAR_TOPIC), "sensor_msgs/msg/PointCloud2",
                       serialization.serialize_message(polar))
    desc = sm.json_string({"bridge_id": "b1", "gs_azimuth_deg": 15.0, "sensors": []})
    bridge.publish_raw(raw_key("b1", DESCRIPTION_TOPIC), "std_msgs/msg/String",
                       serialization.serialize_message(desc))
    st.add_wind("A1", 1.0, [0.0, 9.0, 0.0])
    # a dashboard that starts now missed both latched samples: prime() fetches them
    remote = DashboardState()
    src = ZenohSource(b, "b1", remote, _decode)
    assert wait_for(lambda: src.prime() >= 3, timeout=10.0)
    snap = remote.snapshot()
    assert snap["bridge"]["gs_azimuth_deg"] == 15.0
    assert len(snap["polar"]["beta_G_deg"]) == 8
    replies = [r.ok for r in b.get("skewwind/b1/state", timeout=30.0) if r.ok is not None]
    assert len(replies) == 1 and str(replies[0].encoding) == "application/json"
    state = json.loads(replies[0].payload.to_bytes())
    assert state["wind"]["A1"]["direction_from_deg"] == pytest.approx(180.0)
    # read-only: a query carrying a payload is answered with an error
    errs = [r.err for r in b.get("skewwind/b1/state", payload=b"set margin=9", timeout=30.0) if r.err]
    assert errs and b"read-only" in errs[0].payload.to_bytes()
    src.close()
    bridge.close()


@pytest.mark.timeout(60)
def test_liveliness_tokens_for_bridge_and_twin(pair):
    a, b = pair
    seen: list[tuple[str, bool]] = []
    ls = b.liveliness().declare_subscriber(
        "skewwind/b1/alive/**", lambda s: seen.append((str(s.key_expr), s.kind == zenoh.SampleKind.PUT)),
        history=True)
    bridge = BridgePublisher(a, "b1")
    assert wait_for(lambda: ("skewwind/b1/alive/zenoh_bridge", True) in seen)
    bridge.set_twin_alive(True)
    assert wait_for(lambda: ("skewwind/b1/alive/twin", True) in seen)
    bridge.set_twin_alive(False)
    assert wait_for(lambda: ("skewwind/b1/alive/twin", False) in seen)
    bridge.close()
    assert wait_for(lambda: ("skewwind/b1/alive/zenoh_bridge", False) in seen)
    ls.undeclare()


@pytest.mark.timeout(60)
def test_summaries_are_json_decimated_and_only_resent_on_change(pair):
    a, b = pair
    st = DashboardState(window_s=600.0)
    bridge = BridgePublisher(a, "b1", st)
    got: dict[str, list] = {}
    sub = b.declare_subscriber("skewwind/b1/summary/**",
                               lambda s: got.setdefault(str(s.key_expr), []).append(
                                   (str(s.encoding), json.loads(s.payload.to_bytes()))))
    wait_routed(a, b)  # the subscribers above have reached the publishing peer
    for k in range(100):
        st.add_wind("A1", k * 0.05, [6.0 + (0.8 if k % 2 else -0.8), 8.0 * (1 + 0.0), 0.0])
        st.add_response("accelerometer", "predicted", "S1", k * 0.05, [0.01 * (-1) ** k, 0.0, 0.0])
    st.set_flutter(5.0, 2, "flutter", {"margin": "0.909", "U_cr_mps": "40", "U_mean_mps": "44"})
    assert bridge.publish_summaries() == 3
    assert bridge.publish_summaries() == 0  # nothing changed: nothing re-sent
    assert wait_for(lambda: len(got) == 3)
    enc, w = got["skewwind/b1/summary/wind/A1"][0]
    assert enc == "application/json"
    # +-0.8 m/s along x of a (6, 8) mean: sigma_u = 0.8 * 6/10 (projection on the mean direction)
    assert w["U_mean_mps"] == pytest.approx(10.0) and w["sigma_u_mps"] == pytest.approx(0.48, rel=1e-9)
    _, r = got["skewwind/b1/summary/response/accelerometer/S1"][0]
    assert r["predicted"]["std"][0] == pytest.approx(0.01)
    _, f = got["skewwind/b1/summary/flutter"][0]
    assert f["status"]["level_name"] == "ERROR" and f["alarms"][0]["level_name"] == "ERROR"
    sub.undeclare()
    bridge.close()


@pytest.mark.timeout(60)
def test_bad_remote_input_is_counted_not_applied(pair):
    a, b = pair
    remote = DashboardState()
    src = ZenohSource(b, "b1", remote, _decode, max_payload_bytes=200)
    wait_routed(a, b)  # the subscribers above have reached the publishing peer
    good = serialization.serialize_message(sm.vector3_stamped([1.0, 0.0, 0.0], 1, "enu"))
    nan = serialization.serialize_message(sm.vector3_stamped([math.nan, 0.0, 0.0], 2, "enu"))
    a.put("skewwind/b1/anemometer/A1", good, encoding=zenoh.Encoding.APPLICATION_JSON)  # wrong encoding
    a.put("skewwind/b1/anemometer/A2", good,
          encoding=zenoh.Encoding.APPLICATION_CDR.with_schema("sensor_msgs/msg/Imu"))  # wrong type
    a.put("skewwind/b1/anemometer/A3", b"\x00\x01garbage",
          encoding=zenoh.Encoding.APPLICATION_CDR.with_schema("geometry_msgs/msg/Vector3Stamped"))
    a.put("skewwind/b1/anemometer/A4", nan,
          encoding=zenoh.Encoding.APPLICATION_CDR.with_schema("geometry_msgs/msg/Vector3Stamped"))
    a.put("skewwind/b1/flutter/polar", b"\x00" * 500,
          encoding=zenoh.Encoding.APPLICATION_CDR.with_schema("sensor_msgs/msg/PointCloud2"))
    assert wait_for(lambda: len(remote.snapshot()["rejected"]) == 5)
    rej = remote.snapshot()["rejected"]
    assert "not application/cdr" in rej["zenoh skewwind/b1/anemometer/A1"]["last"]
    assert "not a contract topic" in rej["zenoh skewwind/b1/anemometer/A2"]["last"]
    assert "undecodable" in rej["zenoh skewwind/b1/anemometer/A3"]["last"]
    assert "non-finite" in rej["zenoh skewwind/b1/anemometer/A4"]["last"]
    assert "exceeds 200" in rej["zenoh skewwind/b1/flutter/polar"]["last"]
    assert remote.snapshot()["wind"] == {}
    src.close()


def test_split_snapshot_keys():
    st = DashboardState()
    st.add_wind("A1", 0.0, [1.0, 0.0, 0.0])
    st.add_response("gnss", "measured", "G1", 0.0, [0.0, 0.0, 0.1])
    keys = set(split_snapshot("b1", st.snapshot()))
    assert keys == {"skewwind/b1/summary/wind/A1", "skewwind/b1/summary/response/gnss/G1"}


@pytest.mark.timeout(60)
def test_example_access_control_makes_the_bridge_read_only():
    """config/zenoh/deployment.example.json5's ACL (its certificate subject swapped for the loopback
    interface, since no certificates exist here): dashboards receive, query and see liveliness; nothing
    they put reaches the bridge's session; keys of other bridges are not served."""
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "config" / "zenoh" / "deployment.example.json5"
    acl = json.loads(zenoh.Config.from_file(str(example)).get_json("access_control"))
    acl["subjects"] = [{"id": "office", "interfaces": ["lo"]}]
    port = free_port()
    cfg = zenoh.Config()
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
    cfg.insert_json5("access_control", json.dumps(acl))
    a = zenoh.open(cfg)
    b = open_session(ZenohSettings(listen=[], connect=[f"tcp/127.0.0.1:{port}"]))
    try:
        st = DashboardState()
        bridge = BridgePublisher(a, "bergsoysund", st)
        into_bridge: list[str] = []
        a.declare_subscriber("skewwind/bergsoysund/flutter/**", lambda s: into_bridge.append(str(s.key_expr)))
        remote = DashboardState()
        src = ZenohSource(b, "bergsoysund", remote, _decode)
        other: list[str] = []
        b.declare_subscriber("skewwind/other/**", lambda s: other.append(str(s.key_expr)))
        time.sleep(1.0)
        msg = serialization.serialize_message(sm.vector3_stamped([0.0, 4.0, 0.0], 1, "enu"))
        bridge.publish_raw(raw_key("bergsoysund", sensor_topic("anemometer", "A1")),
                           "geometry_msgs/msg/Vector3Stamped", msg)
        a.put("skewwind/other/anemometer/A1", msg)
        b.put("skewwind/bergsoysund/flutter/status", b"forged")  # a dashboard trying to write
        assert wait_for(lambda: "A1" in remote.snapshot()["wind"])
        assert wait_for(lambda: src.alive.get("zenoh_bridge") is True)
        st.add_wind("A2", 1.0, [1.0, 0.0, 0.0])
        replies = [r.ok for r in b.get("skewwind/bergsoysund/state", timeout=30.0) if r.ok is not None]
        assert replies and "A2" in json.loads(replies[0].payload.to_bytes())["wind"]
        time.sleep(0.5)
        assert into_bridge == [] and other == []
        src.close()
        bridge.close()
    finally:
        b.close()
        a.close()


@pytest.mark.timeout(60)
def test_a_burst_of_large_tables_is_not_dropped(pair):
    """A lockstep run hands the bridge blocks faster than real time: with congestion control 'block' every
    sample of a burst of 12 kB tables arrives (zenoh's default 'drop' loses some of such a burst)."""
    a, b = pair
    bridge = BridgePublisher(a, "b1", None, congestion_control="block")
    got = []
    sub = b.declare_subscriber("skewwind/b1/predicted/sensors",
                               lambda s: got.append(len(s.payload.to_bytes())))
    wait_routed(a, b)  # the subscribers above have reached the publishing peer
    fields = sm.TABLES[SENSORS_TOPIC].fields
    table = sm.table_to_cloud(np.zeros((20, 13, 6)), fields, 0, "bridge")
    data = serialization.serialize_message(table)
    assert len(data) > 12_000
    key = raw_key("b1", SENSORS_TOPIC)
    for _ in range(400):
        bridge.publish_raw(key, "sensor_msgs/msg/PointCloud2", data)
    assert wait_for(lambda: len(got) == 400, timeout=120.0), len(got)
    sub.undeclare()
    bridge.close()
    with pytest.raises(ValueError, match="congestion_control 'lossy'"):
        BridgePublisher(a, "b2", None, congestion_control="lossy")


@pytest.mark.timeout(60)
def test_remote_state_serves_the_bridge_snapshot_without_ros(pair):
    from skewwind_ros.dashboard.zenoh_io import RemoteState

    a, b = pair
    st = DashboardState()
    st.set_description(json.dumps({"bridge_id": "b1", "gs_azimuth_deg": 0.0,
                                   "girder_nodes_m": [[0, 0, 0], [100, 0, 0]],
                                   "sensors": [{"id": "W1", "kind": "anemometer",
                                                "position_m": [50, 0, 8]}]}))
    for k in range(10):
        st.add_wind("W1", k * 0.1, [0.0, 6.0 + (-1) ** k, 0.0])
    bridge = BridgePublisher(a, "b1", st)
    remote = RemoteState(b, "b1")
    assert wait_for(lambda: remote.snapshot()["liveliness"].get("zenoh_bridge") is True)
    # the queryable reaches the peer shortly after the session; the plan comes with a later poll if missed
    assert wait_for(lambda: remote.poll() and remote.plan()["sensors"], timeout=10.0)
    snap = remote.snapshot()
    assert snap["wind"]["W1"]["U_mean_mps"] == pytest.approx(6.0)
    assert snap["wind"]["W1"]["sigma_v_mps"] == pytest.approx(0.0, abs=1e-9)
    assert remote.plan()["sensors"][0]["en_m"] == pytest.approx([0.0, 50.0])  # Gs X north at azimuth 0
    # a foreign "bridge" answering garbage is refused by name, never served
    q = a.declare_queryable("skewwind/b9/state", lambda query: query.reply("skewwind/b9/state", b"[1, 2]",
                                                                          encoding=zenoh.Encoding.APPLICATION_JSON))
    bad = RemoteState(b, "b9")
    assert wait_for(lambda: not bad.poll() and "zenoh skewwind/b9/state" in bad.snapshot()["rejected"],
                    timeout=10.0)
    assert "not a JSON object" in bad.snapshot()["rejected"]["zenoh skewwind/b9/state"]["last"]
    assert bad.snapshot()["wind"] == {}
    q.undeclare()
    bad.close()
    remote.close()
    bridge.close()
