"""The contract topics the dashboard and the zenoh bridge consume, and how a message of each feeds
:class:`~skewwind_ros.dashboard.state.DashboardState` (names, types and QoS: :mod:`skewwind_ros.contract`).

The topic table is plain data (no ROS import at module level); :func:`apply_message` needs the ROS message
classes (imported lazily through :mod:`skewwind_ros.msgs`).
"""

from __future__ import annotations

from dataclasses import dataclass
import fnmatch
import importlib
import re
from typing import Any

from skewwind_ros.contract import (
    ACCELEROMETER_TOPIC,
    ANEMOMETER_TOPIC,
    BATCH_TOPIC,
    DESCRIPTION_TOPIC,
    DIAGNOSTICS_TOPIC,
    ESTIMATED_SENSORS_TOPIC,
    FLUTTER_POLAR_TOPIC,
    FLUTTER_STATUS_NAME,
    FLUTTER_STATUS_TOPIC,
    FLUTTER_TREND_TOPIC,
    GNSS_TOPIC,
    PREDICTED_ACCELEROMETER_TOPIC,
    PREDICTED_GNSS_TOPIC,
    SENSORS_TOPIC,
    TABLES,
    topic_spec,
)
from skewwind_ros.dashboard.state import DashboardState

_ID = r"(?P<id>[A-Za-z][A-Za-z0-9_]{0,63})"


@dataclass(frozen=True)
class TopicSpec:
    """One contract topic (pattern) and what it feeds.

    Attributes
    ----------
    pattern : str
        Topic name; ``<id>`` stands for a sensor id.
    type_name : str
        ROS type, ``pkg/msg/Name``.
    role : str
        What it feeds: description, wind, accelerometer, gnss, flutter, polar, health, wind_table,
        sensor_table, estimated_table, flutter_trend.
    source : str
        ``predicted`` or ``measured`` for response topics, else ``""``.
    latched : bool
        Published with transient-local durability (subscribe the same way to get the last sample).
    """

    pattern: str
    type_name: str
    role: str
    source: str = ""
    latched: bool = False

    @property
    def regex(self) -> re.Pattern:
        return re.compile("^" + re.escape(self.pattern).replace(re.escape("<id>"), _ID) + "$")


def _feeds(name: str, role: str, source: str = "") -> TopicSpec:
    """A contract topic (type and QoS from :mod:`skewwind_ros.contract`) and what it feeds here."""
    t = topic_spec(name)
    return TopicSpec(t.name, t.type_name, role, source, t.latched)


#: The contract topics the dashboard consumes, and what each feeds.
CONTRACT: tuple[TopicSpec, ...] = (
    _feeds(DESCRIPTION_TOPIC, "description"),
    # batched tables (docs/topics.md "Pipeline topics"); listed before the per-sensor patterns so that
    # /skewwind/anemometer/batch is never taken for an anemometer called "batch"
    _feeds(BATCH_TOPIC, "wind_table"),
    _feeds(SENSORS_TOPIC, "sensor_table", "predicted"),
    _feeds(ESTIMATED_SENSORS_TOPIC, "estimated_table", "estimated"),
    _feeds(ANEMOMETER_TOPIC, "wind"),
    _feeds(ACCELEROMETER_TOPIC, "accelerometer", "measured"),
    _feeds(PREDICTED_ACCELEROMETER_TOPIC, "accelerometer", "predicted"),
    _feeds(GNSS_TOPIC, "gnss", "measured"),
    _feeds(PREDICTED_GNSS_TOPIC, "gnss", "predicted"),
    _feeds(FLUTTER_STATUS_TOPIC, "flutter"),
    _feeds(FLUTTER_POLAR_TOPIC, "polar"),
    _feeds(FLUTTER_TREND_TOPIC, "flutter_trend"),
    _feeds(DIAGNOSTICS_TOPIC, "health"),
)


def match_topic(name: str, type_name: str | None = None) -> tuple[TopicSpec, str] | None:
    """The contract spec and sensor id (``""`` if none) of topic ``name``, or None if not a contract topic.

    With ``type_name`` given, a topic whose type differs from the contract's does not match (so e.g. a
    batched PointCloud2 ``/skewwind/anemometer/batch`` is not taken for the anemometer ``batch``).
    """
    for spec in CONTRACT:
        m = spec.regex.match(name)
        if m and (type_name is None or type_name == spec.type_name):
            return spec, m.groupdict().get("id") or ""
    return None


def select(patterns: list[str], name: str) -> bool:
    """True if topic ``name`` matches one of the shell-style ``patterns`` (``*`` within a name segment)."""
    return any(fnmatch.fnmatchcase(name, p) and name.count("/") == p.count("/") for p in patterns)


def overlaps(pattern: str, spec_pattern: str) -> bool:
    """True if some topic name matches both the shell ``pattern`` and the contract ``spec_pattern``."""
    a, b = pattern.split("/"), spec_pattern.split("/")
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if y == "<id>":
            if "*" not in x and not re.match(_ID, x):
                return False
        elif not fnmatch.fnmatchcase(y, x):
            return False
    return True


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/Name`` (only the contract's types are allowed)."""
    if type_name not in {s.type_name for s in CONTRACT}:
        raise ValueError(f"type {type_name!r} is not one of the contract's message types")
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _level(level: Any) -> int:
    if isinstance(level, (bytes, bytearray)):
        if len(level) != 1:
            raise ValueError(f"diagnostic level {level!r} is not one byte")
        return level[0]
    return int(level)


def apply_message(state: DashboardState, spec: TopicSpec, sensor_id: str, msg: Any) -> None:
    """Feed one ROS message of topic ``spec`` (sensor ``sensor_id``) into ``state``.

    Raises ValueError (naming the input) for messages the state refuses (NaN, bad ids, bad layout...).
    """
    # lazy: msgs loads the ROS message packages; the dashboard runs without ROS (a ROS message means ROS)
    from skewwind_ros import msgs as sm

    role = spec.role
    if role == "description":
        state.set_description(msg.data)
        return
    if role == "flutter_trend":  # a String: no header
        state.set_flutter_trend(msg.data)
        return
    t = sm.ns_from_stamp(msg.header.stamp) * 1e-9
    if role == "wind":
        state.add_wind(sensor_id, t, sm.vector3_from_msg(msg))
    elif role == "accelerometer":
        state.add_response("accelerometer", spec.source, sensor_id, t, sm.accel_from_imu(msg))
    elif role == "gnss":
        state.add_response("gnss", spec.source, sensor_id, t, sm.point_from_msg(msg))
    elif role == "flutter":
        found = False
        for st in msg.status:
            if st.name == FLUTTER_STATUS_NAME:
                state.set_flutter(t, _level(st.level), st.message, sm.diagnostic_values(st))
                found = True
        if not found:
            raise ValueError(f"{spec.pattern} has no status named {FLUTTER_STATUS_NAME!r}")
    elif role == "wind_table":
        state.add_wind_table(t, sm.cloud_to_table(msg, fields=sm.TABLES[spec.pattern].fields, frame_id="enu"))
    elif role == "sensor_table":
        state.add_sensor_table(t, sm.cloud_to_table(msg, fields=sm.TABLES[spec.pattern].fields,
                                                    frame_id="bridge"))
    elif role == "estimated_table":
        state.add_estimated_table(t, sm.cloud_to_table(msg, fields=TABLES[spec.pattern].fields,
                                                       frame_id="bridge"))
    elif role == "polar":
        p = sm.polar_from_cloud(msg)
        state.set_polar(t, p["beta_G"], p["U_cr_3d"], p["U_cr_2d"])
    elif role == "health":
        for st in msg.status:
            state.add_health(t, st.name, _level(st.level), st.message)
    else:  # pragma: no cover - CONTRACT and this function are edited together
        raise ValueError(f"unknown role {role!r}")
