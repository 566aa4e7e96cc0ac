"""Foxglove layout for the twin's topics (live through foxglove_bridge, or an MCAP bag opened directly).

:func:`layout` builds the layout JSON (the format Foxglove's "Import layout" reads: ``configById`` panel
configs keyed ``<PanelType>!<id>``, the split tree ``layout``, ``globalVariables``, ``userNodes``,
``playbackConfig``) for a bridge's sensor ids; ``config/foxglove/skewwind.json`` is the one for the default
bridge (``skewwind dashboard foxglove-layout`` writes one for any bridge file). Every topic it names is a
contract topic (docs/topics.md). Read-only: no Publish / CallService / Teleop / Parameters panels.

The flutter plots read the numeric ``std_msgs/Float64`` topics (``contract.FLUTTER_NUMBER_TOPICS``,
plotted against receive / log time: Float64 has no header); the DiagnosticStatus values are strings, which a
Plot panel cannot draw. :func:`message_paths` lists every message path of a layout and :func:`path_field_type`
resolves one against message definitions (a ``fielddefs`` mapping as rosbags' typestores hold, e.g. from a
recorded bag), so a test can check every panel against a real bag without Foxglove.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import json
import re
from typing import Any

from skewwind_ros.configkit import load_yaml
from skewwind_ros.contract import (
    DESCRIPTION_TOPIC,
    DIAGNOSTICS_TOPIC,
    FLUTTER_MARGIN_TOPIC,
    FLUTTER_POLAR_TOPIC,
    FLUTTER_STATUS_NAME,
    FLUTTER_STATUS_TOPIC,
    FLUTTER_U_CR_TOPIC,
    FLUTTER_U_MEAN_TOPIC,
    sensor_topic,
)
from skewwind_ros.dashboard.description import check_id

LEVEL_COLOURS = (("2", "#c62828", "ERROR"), ("1", "#f9a825", "WARN"), ("0", "#2e7d32", "OK"))
_FLUTTER = f'{FLUTTER_STATUS_TOPIC}.status[:]{{name=="{FLUTTER_STATUS_NAME}"}}'


def _path(value: str, label: str | None = None, stamp: str = "headerStamp") -> dict[str, Any]:
    p = {"value": value, "enabled": True, "timestampMethod": stamp}
    if label:
        p["label"] = label
    return p


def _plot(title: str, paths: list[dict[str, Any]]) -> dict[str, Any]:
    return {"title": title, "paths": paths, "showXAxisLabels": True, "showYAxisLabels": True,
            "showLegend": True, "legendDisplay": "floating", "showPlotValuesInLegend": True,
            "isSynced": True, "xAxisVal": "timestamp", "followingViewWidth": 120}


def layout(anemometers: Sequence[str], accelerometers: Sequence[str], gnss: Sequence[str] = (),
           max_plotted: int = 4) -> dict[str, Any]:
    """The Foxglove layout dict for the given sensor ids (at most ``max_plotted`` per plot)."""
    for sid in (*anemometers, *accelerometers, *gnss):
        check_id(sid)
    cfg: dict[str, Any] = {}
    cfg["Indicator!flutter-level"] = {
        "path": f"{_FLUTTER}.level", "style": "background", "fallbackColor": "#757575",
        "fallbackLabel": "no flutter status",
        "rules": [{"operator": "=", "rawValue": v, "color": c, "label": f"flutter {name}"}
                  for v, c, name in LEVEL_COLOURS],
    }
    cfg["StateTransitions!flutter-level"] = {
        "paths": [_path(f"{_FLUTTER}.level", "flutter level"),
                  _path(f"{_FLUTTER}.message", "message")],
        "isSynced": True,
    }
    cfg["Plot!flutter-speeds"] = _plot("U_mean vs U_cr [m/s] (flutter monitor)", [
        _path(f"{FLUTTER_U_MEAN_TOPIC}.data", "U_mean", "receiveTime"),
        _path(f"{FLUTTER_U_CR_TOPIC}.data", "U_cr", "receiveTime"),
    ])
    cfg["Plot!flutter-margin"] = _plot("flutter margin U_cr / U_mean [-]", [
        _path(f"{FLUTTER_MARGIN_TOPIC}.data", "margin", "receiveTime")])
    cfg["DiagnosticSummary!health"] = {"topicToRender": DIAGNOSTICS_TOPIC, "pinnedIds": [],
                                       "hardwareIdFilter": "", "sortByLevel": True}
    cfg["Plot!wind"] = _plot("wind velocity, ENU, air moving to [m/s]", [
        _path(f"{sensor_topic('anemometer', a)}.vector.{c}", f"{a} {d}")
        for a in anemometers[:max_plotted] for c, d in (("x", "east"), ("y", "north"))])
    both = ((True, "predicted"), (False, "measured"))
    cfg["Plot!acceleration"] = _plot("acceleration z: predicted vs measured [m/s^2]", [
        _path(f"{sensor_topic('accelerometer', s, src)}.linear_acceleration.z", f"{s} {lab}")
        for s in accelerometers[:max_plotted] for src, lab in both])
    cfg["Plot!gnss"] = _plot("displacement z in bridge frame: predicted vs measured [m]", [
        _path(f"{sensor_topic('gnss', g, src)}.point.z", f"{g} {lab}")
        for g in gnss[:max_plotted] for src, lab in both])
    raw = {"diffEnabled": False, "diffMethod": "custom", "diffTopicPath": "", "showFullMessageForDiff": False}
    cfg["RawMessages!description"] = {"topicPath": f"{DESCRIPTION_TOPIC}.data", **raw}
    cfg["RawMessages!polar"] = {"topicPath": FLUTTER_POLAR_TOPIC, **raw}
    tree = {
        "direction": "row", "splitPercentage": 38,
        "first": {"direction": "column", "splitPercentage": 18,
                  "first": "Indicator!flutter-level",
                  "second": {"direction": "column", "splitPercentage": 30,
                             "first": "StateTransitions!flutter-level",
                             "second": {"direction": "column", "splitPercentage": 66,
                                        "first": {"direction": "column", "splitPercentage": 50,
                                                  "first": "Plot!flutter-speeds",
                                                  "second": "Plot!flutter-margin"},
                                        "second": "DiagnosticSummary!health"}}},
        "second": {"direction": "column", "splitPercentage": 33,
                   "first": "Plot!wind",
                   "second": {"direction": "column", "splitPercentage": 50,
                              "first": "Plot!acceleration",
                              "second": {"direction": "row", "splitPercentage": 60,
                                         "first": "Plot!gnss",
                                         "second": {"direction": "column", "splitPercentage": 50,
                                                    "first": "RawMessages!description",
                                                    "second": "RawMessages!polar"}}}},
    }
    if not gnss:
        del cfg["Plot!gnss"]
        tree["second"]["second"]["second"]["first"] = "RawMessages!description"
        tree["second"]["second"]["second"]["second"] = "RawMessages!polar"
        tree["second"]["second"]["second"]["direction"] = "column"
    return {"configById": cfg, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": tree}


#: ROS primitive types a Plot panel can draw.
NUMERIC_TYPES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
                           "int32", "uint32", "int64", "uint64"})
_STEP = re.compile(r'\.([A-Za-z_][A-Za-z0-9_]*)(\[[^\]]*\])?(\{[^}]*\})?')
_PRIMITIVE = 1  # rosbags Nodetype.BASE; 2 NAME (a message), 3 ARRAY, 4 SEQUENCE


def message_paths(doc: Mapping[str, Any]) -> list[tuple[str, str, bool]]:
    """Every message path of a layout: ``(panel id, path, must be numeric)`` (Plot paths must be)."""
    out = []
    for pid, panel in doc["configById"].items():
        kind = pid.split("!", 1)[0]
        for key in ("path", "topicPath", "topicToRender"):
            if key in panel:
                out.append((pid, panel[key], False))
        out += [(pid, p["value"], kind == "Plot") for p in panel.get("paths", [])]
    return out


def path_field_type(path: str, topic_types: Mapping[str, str], fielddefs: Mapping[str, Any]) -> str:
    """The type a Foxglove message path ends at (a primitive name, or a message type for a bare topic).

    ``topic_types``: topic -> message type (e.g. a bag's connections); ``fielddefs``: message type ->
    ``(constants, [(field, (nodetype, payload)), ...])`` (rosbags' typestore layout). Slices ``[:]`` /
    ``[k]`` and filters ``{field=="v"}`` are allowed on array and sequence fields only. ValueError names the
    first step that does not resolve.
    """
    topic, _, rest = path.partition(".")
    if topic not in topic_types:
        raise ValueError(f"{path}: topic {topic} is not in the bag")
    typ = topic_types[topic]
    rest = "." + rest if rest else ""
    pos = 0
    while pos < len(rest):
        m = _STEP.match(rest, pos)
        if m is None:
            raise ValueError(f"{path}: cannot parse {rest[pos:]!r}")
        name, index, filt = m.groups()
        fields = dict(fielddefs[typ][1]) if typ in fielddefs else None
        if fields is None or name not in fields:
            raise ValueError(f"{path}: {typ} has no field {name!r}")
        node, payload = fields[name]
        if node in (3, 4):  # array / sequence: needs a slice or index to go on
            if index is None:
                raise ValueError(f"{path}: {name} is an array; index or slice it")
            node, payload = payload[0]
        elif index or filt:
            raise ValueError(f"{path}: {name} is not an array")
        typ = payload[0] if node == _PRIMITIVE else payload
        if filt:
            key = filt[1:-1].split("==", 1)[0].strip()
            if key not in dict(fielddefs.get(typ, ((), ()))[1]):
                raise ValueError(f"{path}: filter on {key!r}, which {typ} does not have")
        pos = m.end()
    return typ


def sensors_of_bridge_file(path: str) -> dict[str, list[str]]:
    """Sensor ids per kind (anemometer, accelerometer, gnss) of a bridge YAML's ``sensors:`` list."""
    doc = load_yaml(path, what="bridge file") or {}  # the configkit's bounded loader
    out: dict[str, list[str]] = {"anemometer": [], "accelerometer": [], "gnss": []}
    sensors = doc.get("sensors", []) if isinstance(doc, dict) else None
    if not isinstance(sensors, list):
        raise ValueError(f"{path}: sensors must be a list")
    for k, s in enumerate(sensors):
        if not isinstance(s, dict) or "id" not in s or s.get("kind") not in out:
            raise ValueError(f"{path}: sensors[{k}]={s!r} needs an id and kind in {sorted(out)}")
        out[s["kind"]].append(check_id(str(s["id"])))
    return out


def layout_json(bridge_file: str) -> str:
    """The layout JSON text for a bridge YAML file."""
    s = sensors_of_bridge_file(bridge_file)
    return json.dumps(layout(s["anemometer"], s["accelerometer"], s["gnss"]), indent=2) + "\n"
