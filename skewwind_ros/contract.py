"""The twin's topic contract: name, message type and QoS of every topic, and the batched tables' layouts.

One place, documented in docs/topics.md (a test keeps the two equal).

Nodes, bags, the dashboard, the CLI, the benchmarks and the tests take topic names from here; nothing else
spells one. This module is plain data (standard library only, no ROS import), so the ROS-free parts (the
dashboard on a machine without ROS, bag analysis) can read it too. The ROS side of the contract sits beside
the messages: :mod:`skewwind_ros.msgs` (numpy <-> message conversion, message classes of the type names
below) and :mod:`skewwind_ros.msgs.qos` (the QoS profiles named by :attr:`Topic.qos`).

Names
-----
Fixed names are module constants (``WIND_TOPIC`` ...). Per-sensor topics are patterns with ``<id>`` standing
for a sensor id; :func:`sensor_topic` builds one (``sensor_topic("accelerometer", "A1", predicted=True)`` is
``/skewwind/predicted/accelerometer/A1``).

QoS roles (:attr:`Topic.qos`, profiles in :mod:`skewwind_ros.msgs.qos`, docs/topics.md "QoS")
-----------------------------------------------------------------------------------------------
``sensor``    raw sensor input: the sensor-data profile in live mode, reliable keep-all in lockstep;
``stream``    predictions, forces, motion, wind tables, flutter status: reliable (keep last 50 live,
              keep all in lockstep);
``reliable``  ``/diagnostics``: reliable, keep last 50 in every mode;
``latched``   static descriptions: reliable, transient local, depth 1.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
import re

__all__ = [
    "NAMESPACE", "Topic", "TOPICS", "TableLayout", "TABLES", "QOS_ROLES", "SENSOR_KINDS", "sensor_topic",
    "topic_spec", "DESCRIPTION_TOPIC", "FRAMES_BRIDGE_TOPIC", "FRAMES_NODES_TOPIC", "FRAMES_SENSORS_TOPIC",
    "FRAMES_ANEMOMETERS_TOPIC", "ANEMOMETER_TOPIC", "ACCELEROMETER_TOPIC", "PREDICTED_ACCELEROMETER_TOPIC",
    "GNSS_TOPIC", "PREDICTED_GNSS_TOPIC", "FLUTTER_STATUS_TOPIC", "FLUTTER_STATUS_NAME",
    "FLUTTER_POLAR_TOPIC", "DIAGNOSTICS_TOPIC", "CLOCK_TOPIC", "WIND_TOPIC", "BATCH_TOPIC", "FORCE_TOPIC",
    "MOTION_TOPIC", "SENSORS_TOPIC", "NODES_TOPIC", "READY_TOPIC", "ros_name", "ros_names",
    "MODAL_MODES_TOPIC", "MODAL_TRACKS_TOPIC", "MODAL_DRIFT_TOPIC",
    "TF_STATIC_TOPIC",
    "ESTIMATED_SENSORS_TOPIC", "ESTIMATED_NODES_TOPIC",
    "FLUTTER_MEASURED_TOPIC",
    "FLUTTER_TREND_TOPIC",
    "FLUTTER_MARGIN_TOPIC", "FLUTTER_U_CR_TOPIC", "FLUTTER_U_MEAN_TOPIC", "FLUTTER_NUMBER_TOPICS",
]

#: Prefix of every topic of the twin except ``/diagnostics`` and ``/clock``.
NAMESPACE = "/skewwind/"

# ------------------------------------------------------------------------------------------- static frames
#: Pose of Gs in ENU (latched).
FRAMES_BRIDGE_TOPIC = NAMESPACE + "frames/bridge"
#: Girder node poses in Gs (latched).
FRAMES_NODES_TOPIC = NAMESPACE + "frames/girder_nodes"
#: Response sensor poses in Gs (latched).
FRAMES_SENSORS_TOPIC = NAMESPACE + "frames/sensors"
#: Anemometer poses in Gs (latched).
FRAMES_ANEMOMETERS_TOPIC = NAMESPACE + "frames/anemometers"
#: All static frames in one tf2_msgs/TFMessage (latched; the tf2 convention's name; bag/tf_static.py).
TF_STATIC_TOPIC = "/tf_static"

# ------------------------------------------------------------------------------------------------ core
#: JSON static description of the bridge (latched).
DESCRIPTION_TOPIC = NAMESPACE + "bridge/description"
#: One wind sample per message at anemometer ``<id>``, ENU [m/s].
ANEMOMETER_TOPIC = NAMESPACE + "anemometer/<id>"
#: Measured acceleration at sensor ``<id>``.
ACCELEROMETER_TOPIC = NAMESPACE + "accelerometer/<id>"
#: Predicted acceleration at sensor ``<id>``.
PREDICTED_ACCELEROMETER_TOPIC = NAMESPACE + "predicted/accelerometer/<id>"
#: Measured displacement at GNSS sensor ``<id>``.
GNSS_TOPIC = NAMESPACE + "gnss/<id>"
#: Predicted displacement at GNSS sensor ``<id>``.
PREDICTED_GNSS_TOPIC = NAMESPACE + "predicted/gnss/<id>"
#: The flutter monitor's status (one status named ``skewwind/flutter``).
FLUTTER_STATUS_TOPIC = NAMESPACE + "flutter/status"
#: The U_cr(beta_G) polar (latched).
FLUTTER_POLAR_TOPIC = NAMESPACE + "flutter/polar"
#: The flutter margin U_cr / U_mean as a plain number (std_msgs/Float64: plottable in Foxglove / PlotJuggler).
FLUTTER_MARGIN_TOPIC = NAMESPACE + "flutter/margin"
#: The critical wind speed at the current direction [m/s] (std_msgs/Float64).
FLUTTER_U_CR_TOPIC = NAMESPACE + "flutter/u_cr_mps"
#: The mean wind speed of the flutter monitor's window [m/s] (std_msgs/Float64).
FLUTTER_U_MEAN_TOPIC = NAMESPACE + "flutter/u_mean_mps"
#: Flutter status value key -> its numeric topic.
FLUTTER_NUMBER_TOPICS = {"margin": FLUTTER_MARGIN_TOPIC, "U_cr_mps": FLUTTER_U_CR_TOPIC,
                         "U_mean_mps": FLUTTER_U_MEAN_TOPIC}
#: Name of the flutter monitor's one status inside :data:`FLUTTER_STATUS_TOPIC`.
FLUTTER_STATUS_NAME = "skewwind/flutter"
#: The modal tracker's identified modes of each window, paired with the model's (JSON).
MODAL_MODES_TOPIC = NAMESPACE + "modal/modes"
#: The modal tracker's tracks: frequency and damping versus window, drift events (JSON).
MODAL_TRACKS_TOPIC = NAMESPACE + "modal/tracks"
#: The modal tracker's drift status, one status per track seen in the window.
MODAL_DRIFT_TOPIC = NAMESPACE + "modal/drift"
#: The state estimator's estimated response at its virtual sensors, with standard deviations (table).
ESTIMATED_SENSORS_TOPIC = NAMESPACE + "estimated/sensors"
#: The state estimator's estimated dynamic displacement at every girder node, with standard deviations.
ESTIMATED_NODES_TOPIC = NAMESPACE + "estimated/nodes"
#: The measured flutter margin (OMA damping trend extrapolated), beside the predicted one (Float64MultiArray).
FLUTTER_MEASURED_TOPIC = NAMESPACE + "flutter/measured"
#: The measured margin's damping trend: windows, fit and extrapolated U_cr with its interval (JSON, latched).
FLUTTER_TREND_TOPIC = NAMESPACE + "flutter/measured_trend"
#: Per-node health (the ROS convention's name).
DIAGNOSTICS_TOPIC = "/diagnostics"
#: Simulation clock (lockstep and replay; the ROS convention's name).
CLOCK_TOPIC = "/clock"

# ----------------------------------------------------------------------------- pipeline (batched tables)
#: Element wind table (anemometer -> aero_forces, flutter_monitor).
WIND_TOPIC = NAMESPACE + "wind/elements"
#: Anemometer table (all anemometers, one row per sample).
BATCH_TOPIC = NAMESPACE + "anemometer/batch"
#: Element load table (aero_forces -> structure).
FORCE_TOPIC = NAMESPACE + "forces/elements"
#: Element motion table (structure -> aero_forces; the lockstep step-completion signal).
MOTION_TOPIC = NAMESPACE + "structure/motion"
#: Predicted response table at the sensors.
SENSORS_TOPIC = NAMESPACE + "predicted/sensors"
#: Predicted dynamic displacement table at the girder nodes.
NODES_TOPIC = NAMESPACE + "predicted/nodes"
#: Lockstep readiness of every pipeline node (latched).
READY_TOPIC = NAMESPACE + "lockstep/ready"

#: QoS roles a topic may have (see the module docstring).
QOS_ROLES = ("sensor", "stream", "reliable", "latched")


@dataclass(frozen=True)
class Topic:
    """One topic (or per-sensor topic pattern) of the contract.

    Attributes
    ----------
    name : str
        Topic name; ``<id>`` stands for a sensor id.
    type_name : str
        ROS message type, ``pkg/msg/Name``.
    qos : str
        QoS role, one of :data:`QOS_ROLES` (profiles: :mod:`skewwind_ros.msgs.qos`).
    """

    name: str
    type_name: str
    qos: str

    @property
    def latched(self) -> bool:
        """Published with transient-local durability (subscribe the same way to get the last sample)."""
        return self.qos == "latched"


_STRING = "std_msgs/msg/String"
_CLOUD = "sensor_msgs/msg/PointCloud2"
_DIAG = "diagnostic_msgs/msg/DiagnosticArray"
_POSES = "geometry_msgs/msg/PoseArray"

#: Every topic of the twin, in the order of docs/topics.md.
TOPICS: tuple[Topic, ...] = (
    Topic(FRAMES_BRIDGE_TOPIC, "geometry_msgs/msg/TransformStamped", "latched"),
    Topic(FRAMES_NODES_TOPIC, _POSES, "latched"),
    Topic(FRAMES_SENSORS_TOPIC, _POSES, "latched"),
    Topic(FRAMES_ANEMOMETERS_TOPIC, _POSES, "latched"),
    Topic(TF_STATIC_TOPIC, "tf2_msgs/msg/TFMessage", "latched"),
    Topic(DESCRIPTION_TOPIC, _STRING, "latched"),
    Topic(ANEMOMETER_TOPIC, "geometry_msgs/msg/Vector3Stamped", "sensor"),
    Topic(ACCELEROMETER_TOPIC, "sensor_msgs/msg/Imu", "sensor"),
    Topic(PREDICTED_ACCELEROMETER_TOPIC, "sensor_msgs/msg/Imu", "stream"),
    Topic(GNSS_TOPIC, "geometry_msgs/msg/PointStamped", "sensor"),
    Topic(PREDICTED_GNSS_TOPIC, "geometry_msgs/msg/PointStamped", "stream"),
    Topic(FLUTTER_STATUS_TOPIC, _DIAG, "stream"),
    Topic(FLUTTER_POLAR_TOPIC, _CLOUD, "latched"),
    Topic(FLUTTER_MARGIN_TOPIC, "std_msgs/msg/Float64", "stream"),
    Topic(FLUTTER_U_CR_TOPIC, "std_msgs/msg/Float64", "stream"),
    Topic(FLUTTER_U_MEAN_TOPIC, "std_msgs/msg/Float64", "stream"),
    Topic(MODAL_MODES_TOPIC, _STRING, "stream"),
    Topic(MODAL_TRACKS_TOPIC, _STRING, "stream"),
    Topic(MODAL_DRIFT_TOPIC, _DIAG, "stream"),
    Topic(ESTIMATED_SENSORS_TOPIC, _CLOUD, "stream"),
    Topic(ESTIMATED_NODES_TOPIC, _CLOUD, "stream"),
    Topic(FLUTTER_MEASURED_TOPIC, "std_msgs/msg/Float64MultiArray", "stream"),
    Topic(FLUTTER_TREND_TOPIC, _STRING, "latched"),
    Topic(DIAGNOSTICS_TOPIC, _DIAG, "reliable"),
    Topic(CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", "stream"),
    Topic(WIND_TOPIC, _CLOUD, "stream"),
    Topic(BATCH_TOPIC, _CLOUD, "stream"),
    Topic(FORCE_TOPIC, _CLOUD, "stream"),
    Topic(MOTION_TOPIC, _CLOUD, "stream"),
    Topic(SENSORS_TOPIC, _CLOUD, "stream"),
    Topic(NODES_TOPIC, _CLOUD, "stream"),
    Topic(READY_TOPIC, _STRING, "latched"),
)

_BY_NAME = {t.name: t for t in TOPICS}

#: Kinds of sensor with per-sensor topics.
SENSOR_KINDS = ("anemometer", "accelerometer", "gnss")

_SENSOR_PATTERNS = {
    ("anemometer", False): ANEMOMETER_TOPIC,
    ("accelerometer", False): ACCELEROMETER_TOPIC,
    ("accelerometer", True): PREDICTED_ACCELEROMETER_TOPIC,
    ("gnss", False): GNSS_TOPIC,
    ("gnss", True): PREDICTED_GNSS_TOPIC,
}


def sensor_topic(kind: str, sensor_id: str, predicted: bool = False) -> str:
    """The per-sensor topic of sensor ``sensor_id`` of ``kind`` (one of :data:`SENSOR_KINDS`).

    Parameters
    ----------
    kind : str
        ``anemometer``, ``accelerometer`` or ``gnss``.
    sensor_id : str
        The sensor id (``"<id>"`` gives the pattern; shell patterns such as ``"*"`` are passed through).
    predicted : bool
        The twin's prediction at that sensor instead of the measurement (not for anemometers).
    """
    try:
        pattern = _SENSOR_PATTERNS[(kind, bool(predicted))]
    except KeyError:
        what = "predicted " if predicted else ""
        raise ValueError(f"no {what}per-sensor topic for sensor kind {kind!r} (kinds: {SENSOR_KINDS})") \
            from None
    return pattern.replace("<id>", sensor_id)


_INVALID = re.compile(r"[^A-Za-z0-9_]")
#: Prefix of a sensor name that does not start with a letter (a ROS name token must not start with a digit;
#: one starting with ``_`` is a hidden topic).
ROS_NAME_PREFIX = "s"


def ros_name(name: str) -> str:
    """The ROS name token of a channel or sensor name from outside (a field recording's ``2S``).

    The rule (docs/bag.md "Sensor names"): every character other than ``A-Z a-z 0-9 _`` becomes ``_``; a
    result that does not start with a letter gets the prefix ``s`` (``2S`` -> ``s2S``, ``B-3.1`` ->
    ``B_3_1``, ``_x`` -> ``s_x``). A name of letters, digits and ``_`` that starts with a letter is
    unchanged. The original name is kept by the importer (the messages' ``frame_id`` and the description's
    ``source_name``). Over a set of names use :func:`ros_names`, which refuses two names that map to one
    token.
    """
    text = str(name).strip()
    if not text:
        raise ValueError("an empty sensor name has no ROS name")
    token = _INVALID.sub("_", text)
    return token if token[0].isascii() and token[0].isalpha() else ROS_NAME_PREFIX + token


def ros_names(names: Iterable[str]) -> dict[str, str]:
    """``{original: ros_name(original)}`` for every name; ValueError naming both if two names collide
    (``2S`` and ``s2S``, or ``A.1`` and ``A-1``): the rule is then not injective on this set."""
    out: dict[str, str] = {}
    back: dict[str, str] = {}
    for n in names:
        r = ros_name(n)
        if r in back and back[r] != n:
            raise ValueError(f"sensor names {back[r]!r} and {n!r} both map to the ROS name {r!r} "
                             "(docs/bag.md 'Sensor names'): rename one in the sidecar")
        back[r], out[n] = n, r
    return out


def topic_spec(name: str) -> Topic:
    """The contract entry of topic (or pattern) ``name``; ValueError if it is not in the contract."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"{name!r} is not a topic of the contract (docs/topics.md)") from None


@dataclass(frozen=True)
class TableLayout:
    """Layout of one batched table topic (``sensor_msgs/PointCloud2``; see :mod:`skewwind_ros.msgs`).

    Attributes
    ----------
    fields : tuple of str
        Component names, one float64 field each, in order.
    frame : str
        ``header.frame_id`` of the vectors.
    items : str
        What the ``width`` axis indexes.
    units : str
        Units of the fields, in order.
    """

    fields: tuple[str, ...]
    frame: str
    items: str
    units: str


#: The batched topics of the lockstep pipeline (see docs/topics.md for rates and meaning).
TABLES: dict[str, TableLayout] = {
    WIND_TOPIC: TableLayout(
        ("u", "v", "w", "U", "beta", "theta"), "bridge", "girder elements (midpoints)",
        "u, v, w turbulence in each element's Gw axes [m/s]; U mean speed [m/s]; beta, theta mean yaw and "
        "inclination in Gs [rad] (paper eq. 10)"),
    BATCH_TOPIC: TableLayout(
        ("ve", "vn", "vu"), "enu", "anemometers (description order)",
        "wind velocity vector the air moves to, East/North/Up [m/s]"),
    FORCE_TOPIC: TableLayout(
        ("fx", "fy", "fz", "mx", "my", "mz"), "bridge", "girder elements",
        "wind load per unit length in Gs: [N/m] x3, [N m/m] x3 (buffeting only in linear mode)"),
    MOTION_TOPIC: TableLayout(
        ("dx", "dy", "dz", "rx", "ry", "rz", "vx", "vy", "vz", "wx", "wy", "wz"), "bridge", "girder elements",
        "dynamic displacement [m] x3, rotation [rad] x3, velocity [m/s] x3, angular velocity [rad/s] x3 "
        "in Gs"),
    NODES_TOPIC: TableLayout(
        ("dx", "dy", "dz", "rx", "ry", "rz"), "bridge", "girder nodes",
        "dynamic displacement [m] x3 and rotation [rad] x3 in Gs"),
    SENSORS_TOPIC: TableLayout(
        ("ax", "ay", "az", "dx", "dy", "dz"), "bridge", "sensors (description order)",
        "dynamic acceleration [m/s^2] x3 and total displacement (mean + dynamic) [m] x3 in Gs"),
    ESTIMATED_SENSORS_TOPIC: TableLayout(
        ("ax", "ay", "az", "dx", "dy", "dz", "sax", "say", "saz", "sdx", "sdy", "sdz"), "bridge",
        "virtual sensors (state_estimator parameter virtual_sensors)",
        "estimated dynamic acceleration [m/s^2] x3 and dynamic displacement [m] x3 in Gs, then their "
        "standard deviations (same units)"),
    ESTIMATED_NODES_TOPIC: TableLayout(
        ("dx", "dy", "dz", "rx", "ry", "rz", "sdx", "sdy", "sdz", "srx", "sry", "srz"), "bridge",
        "girder nodes", "estimated dynamic displacement [m] x3 and rotation [rad] x3 in Gs, then their "
        "standard deviations (same units)"),
}
