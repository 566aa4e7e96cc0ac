"""ROS-free state aggregator: turns incoming samples into what the dashboard (and the zenoh summaries) show.

Nothing here imports ROS or zenoh: the nodes convert messages into plain numbers and call the ``add_*`` /
``set_*`` methods of :class:`DashboardState`; :meth:`DashboardState.snapshot` returns a JSON-ready dict.

Conventions
-----------
* Wind vectors arrive in ENU (East, North, Up) as the velocity the air moves TO [m/s] (docs/topics.md).
  The meteorological direction FROM (clockwise from north) is ``atan2(-v_E, -v_N)`` in degrees, in [0, 360).
* Turbulence intensities over a trailing window (default 600 s, the usual 10-minute statistics): with mean
  velocity ``m`` and covariance ``C`` of the samples, the mean horizontal speed is ``U = |(m_E, m_N)|``, the
  along-wind unit vector ``e_u = (m_E, m_N) / U``, the lateral ``e_v = e_z x e_u`` and
  ``I_u = sqrt(e_u^T C e_u) / U``, ``I_v = sqrt(e_v^T C e_v) / U``, ``I_w = sqrt(C_zz) / U``. Below
  :data:`CALM_SPEED_MPS` the direction and the intensities are undefined and reported as ``None``.
* The U_cr polar comes per global mean yaw angle ``beta_G`` [rad] (paper, eq. 10:
  ``T_GwGs = (R_Z(pi/2 + beta_G) R_Y(-theta_G))^T``, so for theta_G = 0 the mean wind blows along
  ``X_u = -sin(beta_G) X + cos(beta_G) Y`` of Gs). With Gs X at azimuth ``a`` (clockwise from north, Z up,
  so Y at azimuth ``a - 90 deg``) the wind blows TO azimuth ``a - 90 deg - beta_G`` and comes FROM
  ``direction_from_deg = a + 90 deg - beta_G_deg`` (:func:`direction_from_deg_of_beta_G`).
* Time ``t`` is the message stamp [s]; staleness uses the receive time (``time.monotonic``).

Bad input raises ``ValueError`` naming it (unknown/malformed id, wrong length, NaN/inf, non-increasing
time...). Nodes catch it, count it with :meth:`DashboardState.reject` (shown on the page) and log it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
import math
import threading
import time
from typing import Any

import numpy as np

from skewwind_ros.contract import (
    BATCH_TOPIC,
    ESTIMATED_SENSORS_TOPIC,
    FLUTTER_STATUS_NAME,
    SENSORS_TOPIC,
)
from skewwind_ros.dashboard.description import check_id, finite_vec3, parse_description
from skewwind_ros.dashboard.documents import (
    direction_from_deg_of_beta_G,
    estimated_items,
    parse_trend,
    polar_at,
)
from skewwind_ros.dashboard.history import Series, estimate_history, wind_history
from skewwind_ros.dashboard.stats import (
    CALM_SPEED_MPS,
    WindowStats,
    direction_from_deg,
    jsonable,
    response_summary,
    wind_summary,
)

#: diagnostic_msgs/DiagnosticStatus levels.
LEVEL_NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
#: Flutter status values that are numbers (docs/topics.md); ``applicable`` is a boolean.
FLUTTER_FLOATS = ("margin", "U_cr_mps", "U_mean_mps", "direction_from_deg", "critical_damping_ratio",
                  "f_cr_hz")
#: Flutter values that cannot be negative, so -1.0 is docs/topics.md's "unknown" marker (shown as "-").
UNKNOWN_IS_MINUS_ONE = frozenset({"U_cr_mps", "U_mean_mps", "direction_from_deg", "f_cr_hz"})
#: Flutter status values kept as time histories (:meth:`DashboardState.history`).
HISTORY_FLUTTER = ("margin", "U_cr_mps", "U_mean_mps")
#: Longest chart span a history query may ask for [s] (the coarsest tier keeps 24 h).
MAX_HISTORY_SPAN_S = 7 * 86400.0
#: Table blocks held while no bridge description has arrived (the latched description may come after the
#: first blocks); applied when it arrives, refused (named) beyond this many.
MAX_PENDING_TABLES = 256
#: Largest polar accepted [directions].
MAX_POLAR_POINTS = 3600


def _finite_time(t: float, what: str) -> float:
    t = float(t)
    if not math.isfinite(t):
        raise ValueError(f"{what}: time stamp is not finite ({t})")
    return t


class DashboardState:
    """Thread-safe aggregate of the twin's live topics, as plain numbers.

    Parameters
    ----------
    window_s : float
        Trailing window of wind statistics and response standard deviations [s] (600 = 10-minute stats).
    max_alarms : int
        Length of the recent-alarm strip.
    max_streams : int
        Cap on distinct anemometer / sensor streams (protects memory against a flood of topic names).
    stale_after_s : float
        A stream with no sample for this long (receive time) is flagged stale.
    clock : callable
        Monotonic clock [s] (injectable for tests).
    history : bool
        Keep the bounded time histories of the charts (:meth:`history`; :mod:`.history`).
    estimated_sensors : sequence of str, optional
        Ids of the items (columns) of ``/skewwind/estimated/sensors``, in order: the state_estimator's
        ``virtual_sensors``. Default: the description's accelerometers and GNSS sensors in its order (the
        estimator's default, its virtual sensors at the measured ones).
    """

    STREAM_KINDS = ("accelerometer", "gnss")
    SOURCES = ("predicted", "measured")

    def __init__(self, window_s: float = 600.0, max_alarms: int = 20, max_streams: int = 256,
                 stale_after_s: float = 5.0, clock=time.monotonic, history: bool = True,
                 estimated_sensors: Sequence[str] | None = None):
        if not (window_s > 0 and math.isfinite(window_s)):
            raise ValueError(f"window_s must be positive and finite, got {window_s}")
        if max_alarms < 1 or max_streams < 1 or not stale_after_s > 0:
            raise ValueError(f"max_alarms ({max_alarms}), max_streams ({max_streams}) and stale_after_s "
                             f"({stale_after_s}) must be positive")
        self.window_s = float(window_s)
        self.max_streams = int(max_streams)
        self.stale_after_s = float(stale_after_s)
        self._clock = clock
        self._lock = threading.Lock()
        self.version = 0
        self._wind: dict[str, WindowStats] = {}
        self._resp: dict[tuple[str, str, str], WindowStats] = {}
        self._rx: dict[str, float] = {}
        self._flutter: dict[str, Any] | None = None
        self._polar: dict[str, Any] | None = None
        self._description: dict[str, Any] | None = None
        self._health: dict[str, dict[str, Any]] = {}
        self._alarms: deque[dict[str, Any]] = deque(maxlen=int(max_alarms))
        self._rejected: dict[str, int] = {}
        self._last_reject: dict[str, str] = {}
        self._latest_stamp: float | None = None
        self._liveliness: dict[str, bool] = {}
        self._plan: dict[str, Any] | None = None
        self._plan_version = 0
        self._description_full: dict[str, Any] | None = None
        self._origin: dict[Any, str] = {}
        self._pending: list[tuple[str, float, np.ndarray]] = []
        self._keep_history = bool(history)
        self._hist: dict[str, Series] = {}
        self._estimated_ids = None if estimated_sensors is None else [check_id(str(x), "estimated sensor id")
                                                                      for x in estimated_sensors]
        self._trend: dict[str, Any] | None = None

    # ------------------------------------------------------------------ inputs
    def _touch(self, key: str, t: float) -> None:
        self._rx[key] = self._clock()
        self._latest_stamp = t if self._latest_stamp is None else max(self._latest_stamp, t)
        self.version += 1

    def _stream(self, table: dict, key, what: str) -> WindowStats:
        ws = table.get(key)
        if ws is None:
            if len(self._wind) + len(self._resp) >= self.max_streams:
                raise ValueError(f"too many streams ({self.max_streams}); refusing new {what}")
            ws = table[key] = WindowStats(self.window_s)
        return ws

    def _origin_ok(self, key, origin: str) -> bool:
        """A stream's batched table takes precedence over its per-sample topic (no double counting).

        The twin publishes the per-sample topics decimated (``per_sample_decimation``, a plotting rate) beside
        tables holding every sample: a stream fed by its per-sample topic switches to the table when that
        appears, and per-sample messages of a stream that has a table are ignored (they are a subset of its
        rows). A stream without a table (measured data: replay, field import) keeps its per-sample topic.
        """
        have = self._origin.get(key)
        if have is not None and have != origin and origin == "table":
            # the table's rows include the samples already taken from the topic: start the stream afresh
            if key[0] == "wind":
                self._wind.pop(key[1], None)
                self._hist.pop(f"wind/{key[1]}", None)
            else:
                self._resp.pop(key, None)
                self._hist.pop(f"{key[0]}/{key[2]}/{key[1]}", None)
        if have is None or have == origin or origin == "table":
            self._origin[key] = origin
            return True
        return False

    def add_wind(self, sensor_id: str, t: float, v_enu: Sequence[float], origin: str = "topic") -> None:
        """One anemometer sample: velocity the air moves to, ENU [m/s], at stamp ``t`` [s].

        ``origin`` is ``"topic"`` (per-sample topic) or ``"table"`` (a row of a batched table).
        """
        check_id(sensor_id, "anemometer id")
        t = _finite_time(t, f"anemometer {sensor_id}")
        x, y, z = finite_vec3(v_enu, f"anemometer {sensor_id} wind vector")
        with self._lock:
            if not self._origin_ok(("wind", sensor_id), origin):
                return
            ws = self._stream(self._wind, sensor_id, f"anemometer {sensor_id}")
            self._add(ws, t, x, y, z)
            self._hist_add(f"wind/{sensor_id}", t, (math.hypot(x, y), x, y))
            self._touch(f"anemometer/{sensor_id}", t)

    def _hold(self, topic: str, t0: float, table: np.ndarray) -> bool:
        """Keep a table block that came before the bridge description (True), to apply it when it comes."""
        with self._lock:
            if self._description_full is not None:
                return False
            if len(self._pending) >= MAX_PENDING_TABLES:
                raise ValueError(f"{topic}: no bridge description yet after {MAX_PENDING_TABLES} table "
                                 "blocks, cannot map table columns to sensor ids")
            self._pending.append((topic, float(t0), np.array(table, float)))
            return True

    def _table_layout(self, what: str) -> tuple[float, list[str], dict[str, dict]]:
        d = self._description_full
        if d is None:
            raise ValueError(f"{what}: no bridge description yet, cannot map table columns to sensor ids")
        if d["dt_s"] is None:
            raise ValueError(f"{what}: the bridge description has no dt_s (row spacing of the tables)")
        return d["dt_s"], d, d["sensors_by_id"]

    def add_wind_table(self, t0: float, table: np.ndarray) -> None:
        """``/skewwind/anemometer/batch`` rows: ``table`` (T, N, 3) ENU [m/s], first row at ``t0`` [s].

        Columns are the description's ``anemometer_table_order``; rows are ``dt_s`` apart.
        """
        if self._hold(BATCH_TOPIC, t0, table):
            return
        a = np.asarray(table, float)
        dt, d, _ = self._table_layout(BATCH_TOPIC)
        order = d["anemometer_table_order"]
        if a.ndim != 3 or a.shape[1] != len(order) or a.shape[2] != 3:
            raise ValueError(f"{BATCH_TOPIC} has shape {a.shape}; the description lists "
                             f"{len(order)} anemometers x 3 components")
        t0 = _finite_time(t0, BATCH_TOPIC)
        for k, sid in enumerate(order):  # a handful of anemometers x one block of rows
            for i in range(a.shape[0]):
                self.add_wind(sid, t0 + i * dt, a[i, k], origin="table")

    def add_sensor_table(self, t0: float, table: np.ndarray) -> None:
        """``/skewwind/predicted/sensors`` rows: (T, N, 6) ``ax, ay, az`` [m/s^2], ``dx, dy, dz`` [m] in Gs.

        Columns are the description's ``sensor_table_order``. An accelerometer's acceleration is turned into
        its own axes (``a_S = T_GsS^T a_Gs`` with ``axes_in_bridge`` = T_GsS, columns = sensor axes), as on
        ``/skewwind/predicted/accelerometer/<id>``; a GNSS sensor takes the displacement in ``bridge``.
        """
        if self._hold(SENSORS_TOPIC, t0, table):
            return
        a = np.asarray(table, float)
        dt, d, by_id = self._table_layout(SENSORS_TOPIC)
        order = d["sensor_table_order"]
        if a.ndim != 3 or a.shape[1] != len(order) or a.shape[2] != 6:
            raise ValueError(f"{SENSORS_TOPIC} has shape {a.shape}; the description lists "
                             f"{len(order)} sensors x 6 fields")
        t0 = _finite_time(t0, SENSORS_TOPIC)
        for k, sid in enumerate(order):
            info = by_id.get(sid, {})
            kind = info.get("kind")
            if kind == "accelerometer":
                T = info.get("T_GsS")
                acc = a[:, k, :3] if T is None else a[:, k, :3] @ T  # rows: a_S^T = a_Gs^T T_GsS
                for i in range(a.shape[0]):
                    self.add_response("accelerometer", "predicted", sid, t0 + i * dt, acc[i], origin="table")
            elif kind == "gnss":
                for i in range(a.shape[0]):
                    self.add_response("gnss", "predicted", sid, t0 + i * dt, a[i, k, 3:], origin="table")

    def add_estimated_table(self, t0: float, table: np.ndarray) -> None:
        """``/skewwind/estimated/sensors`` rows: (T, N, 12) estimate ``ax, ay, az`` [m/s^2], ``dx, dy, dz``
        [m] in Gs, then their standard deviations; first row at ``t0`` [s], rows ``dt_s`` apart.

        Items are ``estimated_sensors`` (default: the description's accelerometers and GNSS sensors). Each is
        kept as a 6-channel chart history (the estimate and its std) beside the measured topic of the same
        id: an accelerometer's acceleration in its own axes (``a_S = T_GsS^T a_Gs``; std ``sqrt((T_GsS^T)^2
        s_Gs^2)``, exact for axis-aligned sensors, else neglecting the correlation between the Gs axes), a
        GNSS sensor's dynamic displacement in ``bridge``. Items of no known kind are skipped.
        """
        if self._hold(ESTIMATED_SENSORS_TOPIC, t0, table):
            return
        a = np.asarray(table, float)
        dt, d, by_id = self._table_layout(ESTIMATED_SENSORS_TOPIC)
        order = self._estimated_ids if self._estimated_ids is not None else \
            [x["id"] for x in self._description["sensors"] if x["kind"] in self.STREAM_KINDS]
        items = estimated_items(a, order, by_id)
        t0 = _finite_time(t0, ESTIMATED_SENSORS_TOPIC)
        with self._lock:
            for kind, sid, rows in items:
                for i, row in enumerate(rows):
                    self._hist_add(f"{kind}/{sid}/estimated", t0 + i * dt, tuple(row))
                self._touch(f"estimated/{kind}/{sid}", t0 + (len(rows) - 1) * dt)

    def set_flutter_trend(self, text: str | bytes) -> None:
        """The measured-margin trend document (``/skewwind/flutter/measured_trend``, JSON; docs/topics.md).

        Keeps the windows' mean speed ``U_mps`` [m/s], indicator ``y`` and its std ``y_std``, the fit
        (``coef`` in increasing powers of ``variable``, ``U`` or ``U2``, sampled into a curve for the chart),
        the extrapolated ``U_cr_mps`` with ``U_lo_mps``/``U_hi_mps`` (null: unknown / unbounded) and the
        predicted ``U_cr_predicted_mps``. NaN anywhere, unequal or overlong lists, a malformed fit: refused.
        """
        out = parse_trend(text)
        with self._lock:
            self._trend = out
            self.version += 1
            self._rx["flutter/trend"] = self._clock()

    def add_response(self, kind: str, source: str, sensor_id: str, t: float, xyz: Sequence[float],
                     origin: str = "topic") -> None:
        """One response sample at a sensor.

        Parameters
        ----------
        kind : {"accelerometer", "gnss"}
            Acceleration [m/s^2] or displacement [m].
        source : {"predicted", "measured"}
        sensor_id : str
        t : float
            Stamp [s].
        xyz : 3 floats
            The vector in the sensor's axes (accelerometer) or in ``bridge`` (gnss).
        origin : {"topic", "table"}
            Per-sample topic or batched-table row (per-sample topics take precedence).
        """
        if kind not in self.STREAM_KINDS:
            raise ValueError(f"unknown response kind {kind!r}; expected one of {self.STREAM_KINDS}")
        if source not in self.SOURCES:
            raise ValueError(f"unknown response source {source!r}; expected one of {self.SOURCES}")
        check_id(sensor_id, f"{kind} id")
        t = _finite_time(t, f"{source} {kind} {sensor_id}")
        x, y, z = finite_vec3(xyz, f"{source} {kind} {sensor_id} sample")
        key = (kind, source, sensor_id)
        with self._lock:
            if not self._origin_ok(key, origin):
                return
            ws = self._stream(self._resp, key, f"{source} {kind} {sensor_id}")
            self._add(ws, t, x, y, z)
            self._hist_add(f"{kind}/{sensor_id}/{source}", t, (x, y, z))
            self._touch(f"{source}/{kind}/{sensor_id}", t)

    def _hist_add(self, key: str, t: float, values: tuple[float, ...]) -> None:
        """One sample into the chart history ``key`` (streams are capped by :meth:`_stream` already)."""
        if not self._keep_history:
            return
        h = self._hist.get(key)
        if h is None:
            h = self._hist[key] = Series(len(values))
        h.add(t, values)

    @staticmethod
    def _add(ws: WindowStats, t: float, x: float, y: float, z: float) -> None:
        if ws.t_latest is not None and t < ws.t_latest:
            ws.reset()  # a replay restarted: start the statistics afresh rather than mixing two runs
        ws.add(t, x, y, z)

    def set_flutter(self, t: float, level: int, message: str, values: Mapping[str, str]) -> None:
        """The ``skewwind/flutter`` DiagnosticStatus (level 0..3, message, KeyValue strings)."""
        t = _finite_time(t, "flutter status")
        level = int(level)
        if level not in LEVEL_NAMES:
            raise ValueError(f"flutter status level {level} is not one of {sorted(LEVEL_NAMES)}")
        parsed: dict[str, Any] = {}
        for key in FLUTTER_FLOATS:
            if key not in values:
                parsed[key] = None
                continue
            try:
                val = float(values[key])
            except (TypeError, ValueError) as exc:
                raise ValueError(f"flutter status value {key}={values[key]!r} is not a number") from exc
            if math.isnan(val):
                raise ValueError(f"flutter status value {key} is NaN")
            if val == -1.0 and key in UNKNOWN_IS_MINUS_ONE:
                val = None  # the contract's "unknown" marker for a quantity that cannot be negative
            parsed[key] = val
        app = values.get("applicable")
        if app is not None and str(app).lower() not in ("true", "false"):
            raise ValueError(f"flutter status value applicable={app!r} is not true/false")
        parsed["applicable"] = None if app is None else str(app).lower() == "true"
        with self._lock:
            prev = self._flutter["level"] if self._flutter else None
            self._flutter = {"t": t, "level": level, "level_name": LEVEL_NAMES[level],
                             "message": str(message)[:500], **parsed}
            self._hist_add("flutter", t, tuple(math.nan if parsed[k] is None else parsed[k]
                                               for k in HISTORY_FLUTTER))
            if prev != level and (prev is not None or level > 0):
                self._alarm(t, FLUTTER_STATUS_NAME, level, str(message)[:200])
            self._touch("flutter/status", t)

    def add_health(self, t: float, name: str, level: int, message: str) -> None:
        """One /diagnostics status (per-node health); level changes go to the alarm strip."""
        t = _finite_time(t, f"diagnostics {name}")
        level = int(level)
        if level not in LEVEL_NAMES:
            raise ValueError(f"diagnostics {name!r} level {level} is not one of {sorted(LEVEL_NAMES)}")
        name = str(name)[:200]
        with self._lock:
            prev = self._health.get(name, {}).get("level")
            if name not in self._health and len(self._health) >= self.max_streams:
                raise ValueError(f"too many diagnostic names ({self.max_streams}); refusing {name!r}")
            self._health[name] = {"t": t, "level": level, "level_name": LEVEL_NAMES[level],
                                  "message": str(message)[:500]}
            if prev != level and (prev is not None or level > 0):
                self._alarm(t, name, level, str(message)[:200])
            self._touch("diagnostics", t)

    def _alarm(self, t: float, source: str, level: int, text: str) -> None:
        self._alarms.appendleft({"t": t, "source": source, "level": level, "level_name": LEVEL_NAMES[level],
                                 "message": text})

    def set_polar(self, t: float, beta_G: np.ndarray, U_cr_3d: np.ndarray, U_cr_2d: np.ndarray) -> None:
        """The U_cr polar: (D,) arrays; ``beta_G`` [rad] finite, U_cr [m/s] positive or +inf, never NaN."""
        t = _finite_time(t, "flutter polar")
        b = np.asarray(beta_G, float)
        u3 = np.asarray(U_cr_3d, float)
        u2 = np.asarray(U_cr_2d, float)
        if b.ndim != 1 or u3.shape != b.shape or u2.shape != b.shape or not 1 <= b.size <= MAX_POLAR_POINTS:
            raise ValueError(f"polar arrays must be 1-D of equal length in 1..{MAX_POLAR_POINTS}, got "
                             f"beta_G {b.shape}, U_cr_3d {u3.shape}, U_cr_2d {u2.shape}")
        if not np.isfinite(b).all():
            raise ValueError("polar beta_G has a non-finite value")
        for name, u in (("U_cr_3d", u3), ("U_cr_2d", u2)):
            if np.isnan(u).any() or (u <= 0).any():
                k = int(np.argmax(np.isnan(u) | (u <= 0)))
                raise ValueError(f"polar {name}[{k}] = {u[k]} (must be > 0 or +inf, never NaN)")
        order = np.argsort(np.mod(b, 2 * np.pi))
        with self._lock:
            self._polar = {"t": t, "beta_G": b[order], "U_cr_3d": u3[order], "U_cr_2d": u2[order]}
            self._touch("flutter/polar", t)

    def set_description(self, text: str | bytes) -> None:
        """The latched bridge description JSON (docs/topics.md); keeps id, Gs azimuth and sensor list
        (:func:`~skewwind_ros.dashboard.description.parse_description` checks it)."""
        d = parse_description(text, self.max_streams)
        with self._lock:
            self._plan_version += 1
            self._description = {"bridge_id": d.bridge_id, "gs_azimuth_deg": d.gs_azimuth_deg,
                                 "sensors": d.sensors, "n_girder_nodes": d.n_girder_nodes,
                                 "plan_version": self._plan_version}
            self._description_full = {"dt_s": d.dt_s, "sensors_by_id": d.sensors_by_id, **d.orders}
            self._plan = {"version": self._plan_version, "gs_azimuth_deg": d.gs_azimuth_deg,
                          "girder_en_m": d.girder_en_m, "sensors": d.plan_sensors}
            self._touch("bridge/description", self._latest_stamp or 0.0)
            pending, self._pending = self._pending, []
        for topic, t0, table in pending:  # blocks that came before the description
            try:
                {BATCH_TOPIC: self.add_wind_table, SENSORS_TOPIC: self.add_sensor_table,
                 ESTIMATED_SENSORS_TOPIC: self.add_estimated_table}[topic](t0, table)
            except ValueError as exc:
                self.reject(topic, str(exc))

    def plan(self) -> dict[str, Any]:
        """Plan view of the bridge in ENU (east, north) [m]: decimated girder line and sensor positions."""
        with self._lock:
            return dict(self._plan) if self._plan else {"version": 0, "girder_en_m": [], "sensors": []}

    def set_liveliness(self, what: str, alive: bool) -> None:
        """A remote liveliness token (``zenoh_bridge``, ``twin``) appeared (True) or went away (False)."""
        with self._lock:
            if what not in self._liveliness and len(self._liveliness) >= self.max_streams:
                raise ValueError(f"too many liveliness tokens; refusing {what!r}")
            self._liveliness[str(what)[:64]] = bool(alive)
            self.version += 1

    def reject(self, source: str, reason: str) -> None:
        """Count a rejected input (shown on the page: never silently lost)."""
        with self._lock:
            self._rejected[source] = self._rejected.get(source, 0) + 1
            self._last_reject[source] = str(reason)[:300]
            self.version += 1

    # ------------------------------------------------------------------ outputs
    def current_direction_from_deg(self) -> float | None:
        """Direction the page marks on the polar: the flutter monitor's, else the mean over anemometers."""
        with self._lock:
            return self._current_direction()

    def _current_direction(self) -> float | None:
        if self._flutter and self._flutter.get("direction_from_deg") is not None:
            return float(self._flutter["direction_from_deg"]) % 360.0
        m = [ws.mean_cov()[0] for ws in self._wind.values() if ws.n]
        if not m:
            return None
        mm = np.mean(m, axis=0)
        return direction_from_deg(mm[0], mm[1]) if math.hypot(mm[0], mm[1]) >= CALM_SPEED_MPS else None

    def _polar_out(self, direction: float | None) -> dict[str, Any] | None:
        p = self._polar
        if p is None:
            return None
        az = self._description["gs_azimuth_deg"] if self._description else 0.0
        dirs = direction_from_deg_of_beta_G(p["beta_G"], az)
        out: dict[str, Any] = {
            "t": p["t"], "gs_azimuth_deg": az, "gs_azimuth_known": self._description is not None,
            "beta_G_deg": [float(x) for x in np.degrees(p["beta_G"])],
            "direction_from_deg": [float(x) for x in dirs],
            "U_cr_3d_mps": [jsonable(x) for x in p["U_cr_3d"]],
            "U_cr_2d_mps": [jsonable(x) for x in p["U_cr_2d"]],
            "current_direction_from_deg": direction,
            "U_cr_3d_at_current_mps": None,
        }
        if direction is not None:
            out["U_cr_3d_at_current_mps"] = jsonable(polar_at(dirs, p["U_cr_3d"], direction))
        return out

    def history(self, span_s: float = 600.0, t1: float | None = None, points: int = 600,
                sensor: str | None = None) -> dict[str, Any]:
        """Time histories for the charts over ``[t1 - span_s, t1]`` (default ``t1``: the newest stamp) [s].

        At most ``points`` bins per series (:meth:`.history.Series.query`: mean, min and max per bin). Returns
        ``wind`` per anemometer (``speed_mps`` mean/min/max of the horizontal speed, ``direction_from_deg``
        of each bin's mean vector, None when calm), ``response`` for ``sensor`` (``"<kind>/<id>"``) with
        ``predicted`` and ``measured`` (per axis: the sensor's axes for an accelerometer, ``bridge`` for a
        GNSS sensor), ``flutter`` (``margin``, ``U_cr_mps``, ``U_mean_mps``) and ``sensors``, the ids with a
        response history. Raises ValueError on a bad range, point count or sensor name.
        """
        span_s, points = float(span_s), int(points)
        if not 0 < span_s <= MAX_HISTORY_SPAN_S:
            raise ValueError(f"span_s must be in (0, {MAX_HISTORY_SPAN_S:g}] s, got {span_s}")
        if not 10 <= points <= 2000:
            raise ValueError(f"points must be in 10..2000, got {points}")
        if sensor is not None:
            kind, _, sid = str(sensor).partition("/")
            if kind not in self.STREAM_KINDS:
                raise ValueError(f"sensor must be <kind>/<id> with kind in {self.STREAM_KINDS}, "
                                 f"got {sensor!r}")
            check_id(sid, "sensor id")
        with self._lock:
            if t1 is None:
                t1 = self._latest_stamp if self._latest_stamp is not None else 0.0
            t1 = _finite_time(t1, "history t1")
            t0 = t1 - span_s
            wind = {}
            for key, h in sorted(self._hist.items()):
                if key.startswith("wind/"):
                    wind[key[5:]] = wind_history(h.query(t0, t1, points))
            sensors = sorted({k.rsplit("/", 1)[0] for k in self._hist
                              if k.split("/", 1)[0] in self.STREAM_KINDS})
            estimated = sorted(k.rsplit("/", 1)[0] for k in self._hist if k.endswith("/estimated"))
            resp = None
            if sensor is not None:
                resp = {"sensor": sensor, "unit": "m" if sensor.startswith("gnss/") else "m/s^2"}
                for source in self.SOURCES:
                    h = self._hist.get(f"{sensor}/{source}")
                    resp[source] = None if h is None else h.query(t0, t1, points)
                h = self._hist.get(f"{sensor}/estimated")
                resp["estimated"] = None if h is None else estimate_history(h.query(t0, t1, points))
            fl = self._hist.get("flutter")
            flutter = None
            if fl is not None:
                q = fl.query(t0, t1, points)
                flutter = {"t": q["t"], "resolution_s": q["resolution_s"],
                           **{name: {"mean": q["mean"][c], "min": q["min"][c], "max": q["max"][c]}
                              for c, name in enumerate(HISTORY_FLUTTER)}}
            return {"t0": t0, "t1": t1, "span_s": span_s, "latest_stamp": self._latest_stamp, "wind": wind,
                    "sensors": sensors, "estimated_sensors": estimated, "response": resp, "flutter": flutter}

    def snapshot(self) -> dict[str, Any]:
        """JSON-ready dict of everything the page shows (floats: see :func:`jsonable`)."""
        with self._lock:
            now = self._clock()

            def age(key: str) -> float | None:
                return None if key not in self._rx else now - self._rx[key]

            def clean(d: dict[str, Any]) -> dict[str, Any]:
                return {k: (jsonable(v) if isinstance(v, float) else v) for k, v in d.items()}

            wind = {}
            for sid, ws in sorted(self._wind.items()):
                w = clean(wind_summary(ws))
                a = age(f"anemometer/{sid}")
                w["age_s"] = a
                w["stale"] = a is None or a > self.stale_after_s
                wind[sid] = w
            resp: dict[str, dict[str, Any]] = {}
            for (kind, source, sid), ws in sorted(self._resp.items()):
                r = response_summary(ws)
                a = age(f"{source}/{kind}/{sid}")
                r["stale"] = a is None or a > self.stale_after_s
                resp.setdefault(f"{kind}/{sid}", {"kind": kind, "id": sid})[source] = r
            direction = self._current_direction()
            flutter = None
            if self._flutter is not None:
                flutter = clean(dict(self._flutter))
                a = age("flutter/status")
                flutter["age_s"] = a
                flutter["stale"] = a is None or a > self.stale_after_s
            return {
                "version": self.version,
                "latest_stamp": self._latest_stamp,
                "window_s": self.window_s,
                "bridge": self._description,
                "wind": wind,
                "response": resp,
                "flutter": flutter,
                "polar": self._polar_out(direction),
                "flutter_trend": self._trend,
                "health": dict(sorted(self._health.items())),
                "alarms": list(self._alarms),
                "liveliness": dict(sorted(self._liveliness.items())),
                "rejected": {k: {"count": v, "last": self._last_reject[k]}
                             for k, v in sorted(self._rejected.items())},
            }
