"""The Foxglove layout: shipped file = generator output for the default bridge, every topic is a contract
topic, the split tree and the panel configs agree, and no panel can write (read-only)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from skewwind_ros.contract import DIAGNOSTICS_TOPIC, FLUTTER_STATUS_TOPIC, TOPICS
from skewwind_ros.dashboard.foxglove import layout, layout_json, sensors_of_bridge_file
from skewwind_ros.dashboard.topics import match_topic

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "config" / "foxglove" / "skewwind.json"
DEFAULT_BRIDGE = ROOT / "config" / "bridges" / "bjornafjorden_curved_5km.yaml"


def _leaves(tree):
    if isinstance(tree, str):
        return [tree]
    return _leaves(tree["first"]) + _leaves(tree["second"])


def _topics(cfg):
    out = []
    for panel in cfg.values():
        for key in ("path", "topicPath", "topicToRender"):
            if key in panel:
                out.append(panel[key])
        out += [p["value"] for p in panel.get("paths", [])]
    return {p.split(".", 1)[0] for p in out}


def test_shipped_layout_is_the_generated_one():
    if not DEFAULT_BRIDGE.exists():
        pytest.skip(f"{DEFAULT_BRIDGE} not present")
    assert SHIPPED.read_text() == layout_json(str(DEFAULT_BRIDGE))


def test_layout_names_only_contract_topics_and_is_consistent():
    doc = json.loads(SHIPPED.read_text())
    assert set(doc) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    cfg = doc["configById"]
    assert sorted(_leaves(doc["layout"])) == sorted(cfg)
    topics = _topics(cfg)
    assert FLUTTER_STATUS_TOPIC in topics and DIAGNOSTICS_TOPIC in topics
    contract_names = {t.name for t in TOPICS}
    for t in topics:
        assert match_topic(t) is not None or t in contract_names, t
    kinds = {k.split("!", 1)[0] for k in cfg}
    assert not kinds & {"Publish", "CallService", "Teleop", "Parameters"}


def test_layout_without_gnss_and_bad_ids():
    doc = layout(["W1"], ["A1"], [])
    assert "Plot!gnss" not in doc["configById"]
    assert sorted(_leaves(doc["layout"])) == sorted(doc["configById"])
    with pytest.raises(ValueError, match="invalid sensor id"):
        layout(["W 1"], [], [])


def test_bridge_file_sensor_errors(tmp_path):
    p = tmp_path / "b.yaml"
    p.write_text("sensors:\n  - {id: W1, kind: lidar}\n")
    with pytest.raises(ValueError, match=r"sensors\[0\]"):
        sensors_of_bridge_file(str(p))
