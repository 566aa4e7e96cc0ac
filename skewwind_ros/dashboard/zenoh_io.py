"""The zenoh key-expression and payload layer (no ROS import: payloads are CDR bytes or JSON).

Key expressions (``<b>`` = bridge id, docs/dashboard.md has the full table):

* raw topics: ``skewwind/<b>/<topic>`` where ``<topic>`` is the ROS topic without its leading ``/skewwind/``
  (``/skewwind/anemometer/A1`` -> ``skewwind/<b>/anemometer/A1``; ``/diagnostics`` ->
  ``skewwind/<b>/diagnostics``); payload = the ROS message's CDR bytes (as on the wire and in MCAP), encoding
  ``application/cdr;<pkg>/msg/<Type>`` (the schema part is the ROS type name);
* summaries (JSON, encoding ``application/json``): ``skewwind/<b>/summary/wind/<id>``,
  ``skewwind/<b>/summary/response/<kind>/<id>``, ``skewwind/<b>/summary/flutter``,
  ``skewwind/<b>/summary/polar``, ``skewwind/<b>/summary/flutter_trend`` (the measured damping trend);
* ``skewwind/<b>/state``: queryable only, the full dashboard state (JSON); ``skewwind/<b>/state/plan``: the
  plan view (JSON);
* a queryable on ``skewwind/<b>/**`` answers any key with its latest sample (so a late subscriber gets the
  latched description and polar);
* liveliness tokens ``skewwind/<b>/alive/zenoh_bridge`` (bridge up) and ``skewwind/<b>/alive/twin`` (contract
  topics arriving, withdrawn after ``twin_timeout_s`` of silence).

The chunks ``summary``, ``state`` and ``alive`` are reserved: no raw topic maps onto them.
"""

from __future__ import annotations

from collections.abc import Callable
import json
import threading
from typing import Any

import zenoh

from skewwind_ros.contract import DIAGNOSTICS_TOPIC, NAMESPACE
from skewwind_ros.dashboard.config import ZenohSettings
from skewwind_ros.dashboard.description import check_id
from skewwind_ros.dashboard.state import DashboardState
from skewwind_ros.dashboard.topics import apply_message, match_topic

RESERVED_CHUNKS = frozenset({"summary", "state", "alive"})
#: Publisher congestion control. ``block`` (default): a full transmit queue makes ``put`` wait, so a burst
#: (a lockstep run delivers blocks faster than real time) is never dropped inside zenoh; ``drop``: zenoh
#: drops samples when its queue is full (lowest latency on a congested link, samples can be lost).
CONGESTION = {"block": zenoh.CongestionControl.BLOCK, "drop": zenoh.CongestionControl.DROP}
JSON = zenoh.Encoding.APPLICATION_JSON


def raw_key(bridge_id: str, topic: str) -> str:
    """Key expression of a raw ROS topic (see module docstring)."""
    check_id(bridge_id, "bridge id")
    if topic == DIAGNOSTICS_TOPIC:
        rest = "diagnostics"
    elif topic.startswith(NAMESPACE) and len(topic) > len(NAMESPACE):
        rest = topic[len(NAMESPACE):]
    else:
        raise ValueError(f"topic {topic!r} is not bridged (only /skewwind/... and /diagnostics)")
    if rest.split("/", 1)[0] in RESERVED_CHUNKS:
        raise ValueError(f"topic {topic!r} would map onto the reserved key chunk {rest.split('/', 1)[0]!r}")
    if any(c in rest for c in "*$#?") or "//" in rest or rest.endswith("/"):
        raise ValueError(f"topic {topic!r} is not a valid key-expression suffix")
    return f"skewwind/{bridge_id}/{rest}"


def topic_of_key(bridge_id: str, key: str) -> str | None:
    """ROS topic of a raw key of bridge ``bridge_id`` (None for summary/state/alive keys or other bridges)."""
    prefix = f"skewwind/{bridge_id}/"
    if not key.startswith(prefix):
        return None
    rest = key[len(prefix):]
    if not rest or rest.split("/", 1)[0] in RESERVED_CHUNKS:
        return None
    return DIAGNOSTICS_TOPIC if rest == "diagnostics" else NAMESPACE + rest


def summary_key(bridge_id: str, *chunks: str) -> str:
    return "/".join(("skewwind", bridge_id, "summary", *chunks))


def state_key(bridge_id: str) -> str:
    return f"skewwind/{bridge_id}/state"


def plan_key(bridge_id: str) -> str:
    """Queryable: the plan view of the bridge (girder line and sensors, east/north [m]), JSON."""
    return f"skewwind/{bridge_id}/state/plan"


def alive_key(bridge_id: str, what: str) -> str:
    return f"skewwind/{bridge_id}/alive/{what}"


def cdr_encoding(type_name: str) -> zenoh.Encoding:
    """``application/cdr`` with the ROS type name as schema."""
    return zenoh.Encoding.APPLICATION_CDR.with_schema(type_name)


def parse_encoding(encoding: Any) -> tuple[str, str]:
    """(mime, schema) of a zenoh encoding (``"application/cdr;geometry_msgs/msg/Vector3Stamped"``)."""
    s = str(encoding)
    mime, _, schema = s.partition(";")
    return mime, schema


def open_session(settings: ZenohSettings) -> zenoh.Session:
    """Open a zenoh session with explicit endpoints (multicast scouting off unless configured)."""
    cfg = zenoh.Config.from_file(settings.config_file) if settings.config_file else zenoh.Config()
    cfg.insert_json5("mode", json.dumps(settings.mode))
    cfg.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
    cfg.insert_json5("listen/endpoints", json.dumps(settings.listen))
    cfg.insert_json5("connect/endpoints", json.dumps(settings.connect))
    return zenoh.open(cfg)


def split_snapshot(bridge_id: str, snap: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The decimated summaries of a dashboard snapshot, key -> JSON object."""
    out: dict[str, dict[str, Any]] = {}
    for sid, w in snap["wind"].items():
        out[summary_key(bridge_id, "wind", sid)] = {"id": sid, **{k: v for k, v in w.items() if k != "age_s"}}
    for r in snap["response"].values():
        std = {src: {k: r[src].get(k) for k in ("n", "span_s", "t", "mean", "std")}
               for src in ("predicted", "measured") if src in r}
        key = summary_key(bridge_id, "response", r["kind"], r["id"])
        out[key] = {"kind": r["kind"], "id": r["id"], **std}
    if snap["flutter"] is not None or snap["alarms"]:
        f = dict(snap["flutter"] or {})
        f.pop("age_s", None)
        out[summary_key(bridge_id, "flutter")] = {"status": f or None, "alarms": snap["alarms"]}
    if snap["polar"] is not None:
        out[summary_key(bridge_id, "polar")] = snap["polar"]
    if snap.get("flutter_trend") is not None:
        out[summary_key(bridge_id, "flutter_trend")] = snap["flutter_trend"]
    return out


class BridgePublisher:
    """Zenoh side of the bridge: raw and summary publications, latest-sample queryable, liveliness.

    Parameters
    ----------
    session : zenoh.Session
    bridge_id : str
    state : DashboardState, optional
        Source of the summaries and of ``skewwind/<b>/state`` (None: raw only).
    """

    def __init__(self, session: zenoh.Session, bridge_id: str, state: DashboardState | None = None,
                 congestion_control: str = "block"):
        if congestion_control not in CONGESTION:
            raise ValueError(f"congestion_control {congestion_control!r} is not one of {sorted(CONGESTION)}")
        self._cc = CONGESTION[congestion_control]
        self.session = session
        self.bridge_id = check_id(bridge_id, "bridge id")
        self.state = state
        self._lock = threading.Lock()
        self._pubs: dict[str, Any] = {}
        self._latest: dict[str, tuple[Any, zenoh.Encoding, zenoh.KeyExpr]] = {}
        self._last_summary: dict[str, bytes] = {}
        self.n_raw = 0
        self.n_by_key: dict[str, int] = {}
        self.n_summaries = 0
        self.n_queries = 0
        self._queryable = session.declare_queryable(f"skewwind/{bridge_id}/**", self._on_query)
        self._alive_bridge = session.liveliness().declare_token(alive_key(bridge_id, "zenoh_bridge"))
        self._alive_twin = None

    def _publisher(self, key: str, enc: zenoh.Encoding):
        pub = self._pubs.get(key)
        if pub is None:
            pub = self.session.declare_publisher(key, encoding=enc, congestion_control=self._cc)
            self._pubs[key] = pub
        return pub

    def publish_raw(self, key: str, type_name: str, payload: bytes) -> None:
        """Put the CDR ``payload`` of a message of ``type_name`` on ``key`` (from :func:`raw_key`)."""
        enc = cdr_encoding(type_name)
        with self._lock:
            pub = self._publisher(key, enc)
            self._latest[key] = (payload, enc, None)
        pub.put(payload)
        self.n_raw += 1
        self.n_by_key[key] = self.n_by_key.get(key, 0) + 1

    def publish_summaries(self) -> int:
        """Publish the summaries that changed since the last call; returns how many were sent."""
        if self.state is None:
            return 0
        sent = 0
        for key, obj in split_snapshot(self.bridge_id, self.state.snapshot()).items():
            data = json.dumps(obj, separators=(",", ":"), allow_nan=False).encode()
            if self._last_summary.get(key) == data:
                continue
            self._last_summary[key] = data
            with self._lock:
                pub = self._publisher(key, JSON)
                self._latest[key] = (data, JSON, None)
            pub.put(data)
            sent += 1
        self.n_summaries += sent
        return sent

    def set_twin_alive(self, alive: bool) -> None:
        """Declare / withdraw the ``alive/twin`` liveliness token."""
        if alive and self._alive_twin is None:
            self._alive_twin = self.session.liveliness().declare_token(alive_key(self.bridge_id, "twin"))
        elif not alive and self._alive_twin is not None:
            self._alive_twin.undeclare()
            self._alive_twin = None

    @property
    def twin_alive(self) -> bool:
        return self._alive_twin is not None

    def _on_query(self, query: zenoh.Query) -> None:
        self.n_queries += 1
        if query.payload is not None:
            query.reply_err(b"read-only: queries with a payload are refused")
            return
        qke = query.key_expr
        skey = state_key(self.bridge_id)
        if self.state is not None and qke.intersects(zenoh.KeyExpr(skey)):
            snap = json.dumps(self.state.snapshot(), separators=(",", ":"), allow_nan=False).encode()
            query.reply(skey, snap, encoding=JSON)
        pkey = plan_key(self.bridge_id)
        if self.state is not None and qke.intersects(zenoh.KeyExpr(pkey)):
            query.reply(pkey, json.dumps(self.state.plan(), allow_nan=False).encode(), encoding=JSON)
        with self._lock:
            items = list(self._latest.items())
        for key, (payload, enc, _) in items:
            if qke.intersects(zenoh.KeyExpr(key)):
                query.reply(key, payload, encoding=enc)

    def close(self) -> None:
        for obj in [self._queryable, self._alive_bridge, self._alive_twin, *self._pubs.values()]:
            if obj is not None:
                try:
                    obj.undeclare()
                except Exception:  # noqa: BLE001 - closing: the session may already be gone
                    pass
        self._pubs.clear()


class ZenohSource:
    """Feeds a :class:`DashboardState` from a remote bridge's raw keys (the dashboard's ``source: zenoh``).

    Raw CDR samples are decoded with ``decode(type_name, payload) -> message`` (the dashboard node passes
    ``rclpy.serialization.deserialize_message`` on the contract classes) and applied like ROS messages.
    JSON summaries and ``state`` are ignored (everything is recomputed from the raw stream). Bad input (too
    large, unknown type, a type that differs from the contract's for that topic, undecodable bytes, values the
    state refuses) is counted with :meth:`DashboardState.reject`.
    """

    def __init__(self, session: zenoh.Session, bridge_id: str, state: DashboardState,
                 decode: Callable[[str, bytes], Any], on_update: Callable[[], None] | None = None,
                 max_payload_bytes: int = 1_000_000):
        self._apply, self._match = apply_message, match_topic
        self.session = session
        self.bridge_id = check_id(bridge_id, "bridge id")
        self.state = state
        self.decode = decode
        self.on_update = on_update or (lambda: None)
        self.max_payload_bytes = int(max_payload_bytes)
        self.alive: dict[str, bool] = {}
        self.n_samples = 0
        self._sub = session.declare_subscriber(f"skewwind/{bridge_id}/**", self._on_sample)
        self._live = session.liveliness().declare_subscriber(f"skewwind/{bridge_id}/alive/**", self._on_alive,
                                                               history=True)

    def prime(self, timeout_s: float = 2.0) -> int:
        """Fetch the latest sample of every key from the bridge's queryable (latched topics included)."""
        n = 0
        for reply in self.session.get(f"skewwind/{self.bridge_id}/**", timeout=timeout_s):
            if reply.ok is not None:
                self._on_sample(reply.ok)
                n += 1
        return n

    def _on_alive(self, sample: zenoh.Sample) -> None:
        what = str(sample.key_expr).rsplit("/", 1)[-1]
        self.alive[what] = sample.kind == zenoh.SampleKind.PUT
        self.state.set_liveliness(what, self.alive[what])
        self.on_update()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        topic = topic_of_key(self.bridge_id, key)
        if topic is None:
            return
        mime, type_name = parse_encoding(sample.encoding)
        try:
            if mime != "application/cdr":
                raise ValueError(f"encoding {mime!r} is not application/cdr")
            m = self._match(topic, type_name)
            if m is None:
                raise ValueError(f"topic {topic} with type {type_name!r} is not a contract topic")
            payload = sample.payload.to_bytes()
            if len(payload) > self.max_payload_bytes:
                raise ValueError(f"payload of {len(payload)} bytes exceeds {self.max_payload_bytes}")
            try:
                msg = self.decode(type_name, payload)
            except Exception as exc:  # noqa: BLE001 - any decoder failure is bad input
                raise ValueError(f"undecodable {type_name} payload: {exc}") from exc
            self._apply(self.state, m[0], m[1], msg)
        except ValueError as exc:
            self.state.reject(f"zenoh {key}", str(exc))
        self.n_samples += 1
        self.on_update()

    def close(self) -> None:
        for obj in (self._sub, self._live):
            try:
                obj.undeclare()
            except Exception:  # noqa: BLE001
                pass


class RemoteState:
    """The page's snapshot source on a machine WITHOUT ROS: polls a bridge's ``skewwind/<b>/state`` queryable.

    Duck-types :class:`~skewwind_ros.dashboard.state.DashboardState` for the server (``snapshot()``,
    ``plan()``). The bridge computed the statistics; this side only validates (size, JSON object with the
    snapshot's sections) and forwards them, adding the bridge's liveliness tokens and any refused reply.

    Parameters
    ----------
    session : zenoh.Session
    bridge_id : str
    max_payload_bytes : int
        Larger replies are refused (counted in the snapshot's ``rejected``).
    timeout_s : float
        Query timeout [s].
    """

    SECTIONS = ("wind", "response", "flutter", "polar", "alarms", "bridge")

    def __init__(self, session: zenoh.Session, bridge_id: str, max_payload_bytes: int = 4_000_000,
                 timeout_s: float = 2.0):
        self.session = session
        self.bridge_id = check_id(bridge_id, "bridge id")
        self.max_payload_bytes = int(max_payload_bytes)
        self.timeout_s = float(timeout_s)
        self._lock = threading.Lock()
        self._snap: dict[str, Any] = DashboardState().snapshot()
        self._plan: dict[str, Any] = {"version": 0, "girder_en_m": [], "sensors": []}
        self._alive: dict[str, bool] = {}
        self._rejected: dict[str, dict[str, Any]] = {}
        self.version = 0
        self._live = session.liveliness().declare_subscriber(f"skewwind/{bridge_id}/alive/**", self._on_alive,
                                                               history=True)

    def _on_alive(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self._alive[str(sample.key_expr).rsplit("/", 1)[-1][:64]] = sample.kind == zenoh.SampleKind.PUT
            self.version += 1

    def _reject(self, what: str, why: str) -> None:
        with self._lock:
            r = self._rejected.setdefault(what, {"count": 0, "last": ""})
            r["count"] += 1
            r["last"] = why[:300]

    def _get(self, key: str) -> dict[str, Any] | None:
        for reply in self.session.get(key, timeout=self.timeout_s):
            if reply.ok is None:
                continue
            data = reply.ok.payload.to_bytes()
            try:
                if len(data) > self.max_payload_bytes:
                    raise ValueError(f"reply of {len(data)} bytes exceeds {self.max_payload_bytes}")
                if parse_encoding(reply.ok.encoding)[0] != "application/json":
                    raise ValueError(f"encoding {reply.ok.encoding} is not application/json")
                obj = json.loads(data)
                if not isinstance(obj, dict):
                    raise ValueError("reply is not a JSON object")
                return obj
            except ValueError as exc:
                self._reject(f"zenoh {key}", str(exc))
        return None

    def poll(self) -> bool:
        """Fetch the bridge's state once (and the plan when it changed); True if a valid state arrived."""
        snap = self._get(state_key(self.bridge_id))
        if snap is None:
            return False
        missing = [k for k in self.SECTIONS if k not in snap]
        if missing:
            self._reject(f"zenoh {state_key(self.bridge_id)}", f"state lacks sections {missing}")
            return False
        pv = (snap.get("bridge") or {}).get("plan_version")
        if pv is not None and pv != self._plan.get("version"):
            plan = self._get(plan_key(self.bridge_id))
            if plan is not None and isinstance(plan.get("girder_en_m"), list):
                with self._lock:
                    self._plan = plan
        with self._lock:
            self._snap = snap
            self.version += 1
        return True

    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            out = dict(self._snap)
            out["liveliness"] = dict(self._alive)
            out["rejected"] = {**(self._snap.get("rejected") or {}), **{k: dict(v) for k, v in
                                                                         self._rejected.items()}}
            return out

    def plan(self) -> dict[str, Any]:
        with self._lock:
            return dict(self._plan)

    def close(self) -> None:
        try:
            self._live.undeclare()
        except Exception:  # noqa: BLE001
            pass
