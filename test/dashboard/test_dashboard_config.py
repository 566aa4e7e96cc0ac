"""Configuration files of the dashboard and the zenoh bridge: shipped files load, defaults are safe, bad
values are named (file, key, value)."""

from __future__ import annotations

from pathlib import Path

import pytest

from skewwind_ros.contract import BATCH_TOPIC, DIAGNOSTICS_TOPIC, FLUTTER_STATUS_TOPIC, sensor_topic
from skewwind_ros.dashboard.config import (
    BridgeConfig,
    ConfigError,
    DashboardConfig,
    load_bridge,
    load_dashboard,
)
from skewwind_ros.dashboard.topics import CONTRACT, match_topic, overlaps, select

ROOT = Path(__file__).resolve().parents[2]


def test_shipped_configs_load_with_safe_defaults():
    d = load_dashboard(str(ROOT / "config" / "dashboard.yaml"))
    assert d.host == "127.0.0.1" and d.source == "ros" and not d.zenoh.multicast_scouting
    b = load_bridge(str(ROOT / "config" / "zenoh_bridge.yaml"))
    assert b.zenoh.listen == ["tcp/127.0.0.1:7447"] and not b.zenoh.multicast_scouting
    assert all(ep.startswith("tcp/127.0.0.1:") for ep in b.zenoh.listen)
    # every contract topic is bridged by the shipped config
    for spec in CONTRACT:
        assert select(b.raw_topics, spec.pattern.replace("<id>", "S1")), spec.pattern


def test_no_secrets_in_shipped_configs():
    for name in ("dashboard.yaml", "zenoh_bridge.yaml"):
        text = (ROOT / "config" / name).read_text().lower()
        for word in ("password:", "private_key:", "secret:", "token:", "-----begin"):
            assert word not in text, (name, word)


@pytest.mark.parametrize("section, match", [
    ({"host": "0.0.0.0x"}, r"dashboard.host = '0.0.0.0x': must be an IP address"),
    ({"port": 70000}, r"dashboard.port = 70000"),
    ({"port": "80"}, r"dashboard.port = '80': must be an integer"),
    ({"max_clients": 0}, r"dashboard.max_clients = 0"),
    ({"source": "mqtt"}, r"dashboard.source = 'mqtt'"),
    ({"bridge_id": "a/b"}, r"dashboard.bridge_id = 'a/b'"),
    ({"colour": "red"}, r"dashboard.colour = 'red': unknown key"),
    ({"max_client": 4}, r"dashboard.max_client = 4: unknown key \(did you mean 'max_clients'\?\)"),
    ({"source": "zenoh"}, r"no endpoint is configured"),
    ({"zenoh": {"connect": ["http://x"]}}, r"dashboard.zenoh.connect = 'http://x'"),
    ({"zenoh": {"mode": "mesh"}}, r"dashboard.zenoh.mode = 'mesh'"),
    ({"zenoh": {"multicast_scouting": "yes"}}, r"multicast_scouting = 'yes'"),
    ({"window_s": -1}, r"dashboard.window_s = -1"),
    ({"estimated_sensors": ["A1", "a b"]}, r"dashboard.estimated_sensors = 'a b'"),
])
def test_dashboard_config_errors_name_file_key_value(section, match):
    with pytest.raises(ConfigError, match=r"^my\.yaml: .*" + match):
        DashboardConfig.from_dict(section, "my.yaml")


@pytest.mark.parametrize("section, match", [
    ({"raw_topics": ["/tf"]}, r"zenoh_bridge.raw_topics = '/tf': matches no contract topic"),
    ({"raw_topics": DIAGNOSTICS_TOPIC}, r"must be a list of strings"),
    ({"summary_period_s": 0}, r"zenoh_bridge.summary_period_s = 0"),
    ({"max_payload_bytes": 1.5}, r"must be an integer"),
    ({"summaries": 1}, r"zenoh_bridge.summaries = 1: must be true/false"),
    ({"zenoh": {"listen": ["tcp/127.0.0.1:7447 "]}}, r"zenoh_bridge.zenoh.listen"),
    ({"zenoh": {"tls": {}}}, r"zenoh_bridge.zenoh.tls = \{\}: unknown key"),
])
def test_bridge_config_errors_name_file_key_value(section, match):
    with pytest.raises(ConfigError, match=r"^b\.yaml: .*" + match):
        BridgeConfig.from_dict(section, "b.yaml")


def test_yaml_file_errors(tmp_path):
    p = tmp_path / "d.yaml"
    p.write_text("dashbord:\n  port: 1\n")
    with pytest.raises(ConfigError, match=r"d.yaml: dashbord = \{'port': 1\}: unknown key \(did you mean"):
        load_dashboard(str(p))
    p.write_text("dashboard: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_dashboard(str(p))
    with pytest.raises(ConfigError, match="cannot read"):
        load_bridge(str(tmp_path / "missing.yaml"))


def test_topic_matching_uses_the_type():
    spec, sid = match_topic(sensor_topic("anemometer", "A7"), "geometry_msgs/msg/Vector3Stamped")
    assert spec.role == "wind" and sid == "A7"
    assert match_topic(BATCH_TOPIC, "sensor_msgs/msg/PointCloud2")[0].role == "wind_table"
    assert match_topic(BATCH_TOPIC)[0].role == "wind_table"  # never an anemometer "batch"
    assert match_topic(sensor_topic("anemometer", "A1"), "sensor_msgs/msg/PointCloud2") is None
    assert match_topic(sensor_topic("anemometer", "A/B")) is None
    spec, sid = match_topic(sensor_topic("accelerometer", "S2", predicted=True))
    assert (spec.role, spec.source, sid) == ("accelerometer", "predicted", "S2")
    assert overlaps(sensor_topic("anemometer", "*"), sensor_topic("anemometer", "<id>"))
    assert overlaps(sensor_topic("anemometer", "A1"), sensor_topic("anemometer", "<id>"))
    assert not overlaps(sensor_topic("anemometer", "*"), FLUTTER_STATUS_TOPIC)
    assert not select([sensor_topic("anemometer", "*")], sensor_topic("anemometer", "a/b"))


def test_dashboard_zenoh_connect_does_not_listen():
    c = DashboardConfig.from_dict({"source": "zenoh", "zenoh": {"connect": ["tcp/127.0.0.1:7447"]}}, "d.yaml")
    assert c.zenoh.listen == [] and c.zenoh.connect == ["tcp/127.0.0.1:7447"]
    b = BridgeConfig.from_dict({"zenoh": {"connect": ["tcp/10.0.0.1:7447"]}}, "b.yaml")
    assert b.zenoh.listen == ["tcp/127.0.0.1:7447"]  # the bridge keeps its loopback listener


def test_nested_zenoh_keeps_the_dashboards_own_defaults_and_suggests_keys():
    c = DashboardConfig.from_dict({"source": "zenoh", "zenoh": {"connect": ["tcp/10.0.0.2:7447"]}}, "d.yaml")
    assert c.zenoh.listen == [] and c.zenoh.connect == ["tcp/10.0.0.2:7447"]  # a dashboard only connects
    b = BridgeConfig.from_dict({"zenoh": {"mode": "client"}}, "b.yaml")
    assert b.zenoh.listen == ["tcp/127.0.0.1:7447"]  # a bridge listens on loopback by default
    with pytest.raises(ConfigError, match=r"dashboard\.zenoh\.conect = \[\]: unknown key \(did you mean"):
        DashboardConfig.from_dict({"zenoh": {"conect": []}}, "d.yaml")
    a, b = DashboardConfig(), DashboardConfig.from_dict({}, "x")
    assert a == b and a.zenoh.listen is not b.zenoh.listen


def test_estimated_sensors_reach_the_state_layout():
    from skewwind_ros.dashboard.state import DashboardState

    c = DashboardConfig.from_dict({"estimated_sensors": ["G1"]}, "d.yaml")
    assert c.estimated_sensors == ["G1"] and DashboardConfig.from_dict({}, "d.yaml").estimated_sensors == []
    s = DashboardState(estimated_sensors=c.estimated_sensors)
    s.set_description('{"dt_s": 0.1, "sensors": [{"id": "A1", "kind": "accelerometer"}, '
                      '{"id": "G1", "kind": "gnss"}]}')
    with pytest.raises(ValueError, match=r"1 estimated sensors \['G1'\]"):
        s.add_estimated_table(0.0, [[[0.0] * 12] * 2])
