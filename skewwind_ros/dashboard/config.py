"""Configuration of the dashboard and of the zenoh bridge: YAML validated into small dataclasses.

Files: ``config/dashboard.yaml`` (top-level key ``dashboard``) and ``config/zenoh_bridge.yaml`` (top-level key
``zenoh_bridge``), read by the configkit's bounded loader. Errors
(:class:`~skewwind_ros.configkit.ConfigError`) name the file, the key and the value. Unknown keys are
errors with a did-you-mean (a typo must not silently fall back to a default). No secrets belong in these
files: TLS keys and access-control rules live in a separate zenoh JSON5 file named by ``zenoh.config_file``
(docs/dashboard.md, "Deployments").
"""

from __future__ import annotations

from dataclasses import dataclass, field
import ipaddress
import re
from typing import Any

from skewwind_ros.configkit import ConfigError, build, check_keys, option
from skewwind_ros.configkit import load_yaml as _load_yaml
from skewwind_ros.dashboard.description import ID_RE
from skewwind_ros.dashboard.topics import CONTRACT, overlaps

__all__ = ["ConfigError", "ZenohSettings", "DashboardConfig", "BridgeConfig", "DEFAULT_RAW_TOPICS",
           "load_dashboard", "load_bridge", "load_yaml", "split_ros_args"]

_ENDPOINT_RE = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/[^\s]{1,250}$")
_ZENOH_MODES = ("peer", "client", "router")


def _pattern(rx: re.Pattern, what: str = ""):
    """A :func:`~skewwind_ros.configkit.option` check: the string matches ``rx``."""
    return lambda v: None if rx.match(v) else f"does not match {rx.pattern}{what}"


def _ip_address(v: str) -> str | None:
    try:
        ipaddress.ip_address(v)
    except ValueError:
        return "must be an IP address (default 127.0.0.1)"
    return None


_TOPIC_RE = re.compile(r"^/[A-Za-z0-9_/*]+$")


def _contract_topic(pattern: str) -> str | None:
    if not _TOPIC_RE.match(pattern):
        return f"does not match {_TOPIC_RE.pattern}"
    if any(overlaps(pattern, s.pattern) for s in CONTRACT):
        return None
    return "matches no contract topic (docs/topics.md)"


_endpoint = _pattern(_ENDPOINT_RE)
_bridge_id = _pattern(ID_RE, " (it becomes a zenoh key chunk)")


@dataclass
class ZenohSettings:
    """How a zenoh session is opened (explicit endpoints; multicast scouting off by default).

    Attributes
    ----------
    mode : {"peer", "client", "router"}
    listen : list of str
        Endpoints to listen on, e.g. ``tcp/127.0.0.1:7447`` (loopback by default).
    connect : list of str
        Endpoints to connect to (another bridge, a router).
    multicast_scouting : bool
        Off by default (does not work on many networks).
    config_file : str
        Optional zenoh JSON5 file loaded first (TLS certificates, access control); the keys above are then
        applied over it.
    """

    mode: str = option("peer", choices=_ZENOH_MODES)
    listen: list[str] = option(default_factory=lambda: ["tcp/127.0.0.1:7447"], check=_endpoint)
    connect: list[str] = option(default_factory=list, check=_endpoint)
    multicast_scouting: bool = False
    config_file: str = ""

    @classmethod
    def from_dict(cls, d: Any, src: str, prefix: str, defaults: ZenohSettings | None = None) -> ZenohSettings:
        """Settings from a mapping; keys not given keep ``defaults`` (default: the class defaults)."""
        return build(cls, d, src, prefix, base=defaults)


@dataclass
class DashboardConfig:
    """``dashboard:`` section.

    Attributes
    ----------
    host : str
        Bind address (IP), ``127.0.0.1`` unless deliberately opened.
    port : int
        TCP port (0 = any free port; the node prints the URL).
    allowed_hosts : list of str
        Extra Host-header names accepted (e.g. the machine's DNS name when ``host`` is not loopback).
    max_clients : int
        Concurrent browser event streams.
    min_push_interval_s : float
        Minimum time between two pushes to the browsers [s].
    window_s : float
        Window of wind statistics / response standard deviations [s] (600 = 10 min).
    stale_after_s : float
        A stream silent for this long is shown stale [s].
    max_alarms : int
        Length of the recent-alarm strip.
    source : {"ros", "zenoh"}
        Where the data comes from: local ROS subscriptions, or a remote zenoh bridge.
    bridge_id : str
        With ``source: zenoh``: the bridge whose keys to subscribe (``skewwind/<bridge_id>/**``).
    topic_poll_s : float
        With ``source: ros``: how often new contract topics are looked for [s].
    zenoh_mode : {"raw", "state"}
        With ``source: zenoh``: ``raw`` decodes the bridge's raw CDR samples (needs the ROS message
        packages) and recomputes everything; ``state`` polls the bridge's ``state`` queryable every
        ``state_poll_s`` (no ROS needed on this machine).
    state_poll_s : float
        Poll period of ``zenoh_mode: state`` [s].
    zenoh : ZenohSettings
        With ``source: zenoh``: the session (defaults: connect nowhere, listen nowhere; set one).
    estimated_sensors : list of str
        Ids of the items of ``/skewwind/estimated/sensors`` in order (the state_estimator's
        ``virtual_sensors``); ``[]`` = its default, the description's accelerometers and GNSS sensors.
    """

    host: str = option("127.0.0.1", check=_ip_address)
    port: int = option(8090, ge=0, le=65535)
    allowed_hosts: list[str] = option(default_factory=list,
                                      check=_pattern(re.compile(r"^[A-Za-z0-9.\-\[\]:]{1,253}$")))
    max_clients: int = option(16, ge=1, le=1000)
    min_push_interval_s: float = option(0.02, unit="s", ge=0, le=10)
    window_s: float = option(600.0, unit="s", ge=1e-3, le=86400)
    stale_after_s: float = option(5.0, unit="s", ge=1e-3, le=86400)
    max_alarms: int = option(20, ge=1, le=1000)
    source: str = option("ros", choices=("ros", "zenoh"))
    bridge_id: str = option("default", check=_bridge_id)
    topic_poll_s: float = option(1.0, unit="s", ge=0.05, le=3600)
    zenoh_mode: str = option("raw", choices=("raw", "state"))
    state_poll_s: float = option(0.5, unit="s", ge=0.05, le=3600)
    zenoh: ZenohSettings = field(default_factory=lambda: ZenohSettings(listen=[], connect=[]))
    estimated_sensors: list[str] = option(default_factory=list, check=_pattern(ID_RE))

    @classmethod
    def from_dict(cls, d: Any, src: str = "<dict>") -> DashboardConfig:
        """The ``dashboard:`` mapping (None = defaults); a dashboard only connects unless told to listen."""
        c = build(cls, d, src, "dashboard")
        if c.source == "zenoh" and not (c.zenoh.listen or c.zenoh.connect or c.zenoh.multicast_scouting):
            raise ConfigError(src, "dashboard.zenoh.connect", c.zenoh.connect,
                              "source is zenoh but no endpoint is configured (set connect or listen)")
        return c


#: Raw topics bridged by default: every contract topic the dashboard consumes (``<id>`` -> ``*``).
DEFAULT_RAW_TOPICS = [s.pattern.replace("<id>", "*") for s in CONTRACT]


@dataclass
class BridgeConfig:
    """``zenoh_bridge:`` section.

    Attributes
    ----------
    bridge_id : str
        First key chunk after ``skewwind/``; one id per bridge (structure) monitored.
    raw_topics : list of str
        Contract topics republished raw (CDR), shell patterns (``*`` = one name segment). ``[]`` = none.
    summaries : bool
        Publish the decimated JSON summaries.
    summary_period_s : float
        Period of the summaries [s] (a summary is only re-sent when it changed).
    window_s : float
        Window of the wind statistics and response standard deviations [s] (600 = 10 min).
    twin_timeout_s : float
        The ``alive/twin`` liveliness token is withdrawn when no contract topic arrived for this long [s].
    topic_poll_s : float
        How often new contract topics are looked for [s].
    max_payload_bytes : int
        Larger ROS messages are not forwarded (counted in the bridge's diagnostics).
    congestion_control : {"block", "drop"}
        What a full zenoh transmit queue does: ``block`` waits (nothing is lost in bursts), ``drop`` drops.
    zenoh : ZenohSettings
    """

    bridge_id: str = option("default", check=_bridge_id)
    raw_topics: list[str] = option(default_factory=lambda: list(DEFAULT_RAW_TOPICS), check=_contract_topic)
    summaries: bool = True
    summary_period_s: float = option(1.0, unit="s", ge=0.01, le=3600)
    window_s: float = option(600.0, unit="s", ge=1e-3, le=86400)
    twin_timeout_s: float = option(3.0, unit="s", ge=0.1, le=3600)
    topic_poll_s: float = option(1.0, unit="s", ge=0.05, le=3600)
    max_payload_bytes: int = option(1_000_000, unit="bytes", ge=64, le=256_000_000)
    congestion_control: str = option("block", choices=("block", "drop"))
    zenoh: ZenohSettings = field(default_factory=ZenohSettings)

    @classmethod
    def from_dict(cls, d: Any, src: str = "<dict>") -> BridgeConfig:
        """The ``zenoh_bridge:`` mapping (None = defaults)."""
        return build(cls, d, src, "zenoh_bridge")


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """Split a node's command line at ``--ros-args``: (own options, ``--ros-args ...`` for rclpy.init)."""
    if "--ros-args" not in argv:
        return list(argv), []
    k = argv.index("--ros-args")
    return argv[:k], argv[k:]


def load_yaml(path: str, section: str) -> dict:
    """The ``section`` mapping of YAML file ``path`` (missing section -> ``{}``; other top-level keys are
    refused with a did-you-mean)."""
    doc = _load_yaml(path, what=f"{section} config")
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ConfigError(path, "", why=f"top level must be a mapping with key {section!r}")
    check_keys(doc, [section], path)
    return doc.get(section) or {}


def load_dashboard(path: str | None) -> DashboardConfig:
    """DashboardConfig from ``path`` (None: defaults)."""
    if path is None:
        return DashboardConfig()
    return DashboardConfig.from_dict(load_yaml(path, "dashboard"), path)


def load_bridge(path: str | None) -> BridgeConfig:
    """BridgeConfig from ``path`` (None: defaults)."""
    return BridgeConfig() if path is None else BridgeConfig.from_dict(load_yaml(path, "zenoh_bridge"), path)
