"""Import field recordings (CSV / NPZ / MAT + a JSON sidecar) into a bag of the twin's topics.

Output topics and types are those of docs/topics.md:

Sensor names: ``<sensor>`` in a topic is the sidecar's sensor name made a valid ROS name token by
:func:`skewwind_ros.contract.ros_name` (``2S`` -> ``s2S``; docs/bag.md "Sensor names"; two names that map to
one token are refused); the original name stays the messages' ``frame_id`` and the description's
``source_name``.

* ``/skewwind/accelerometer/<sensor>``: sensor_msgs/Imu, frame = the original sensor name, linear
  acceleration [m/s^2] in the sensor's axes; orientation and angular velocity "not available"
  (covariance[0] = -1). An axis the sensor does not measure (uniaxial / biaxial sensors) is 0.0 with its
  diagonal entry of
  ``linear_acceleration_covariance`` set to -1 (= "not measured").
* ``/skewwind/anemometer/<sensor>``: geometry_msgs/Vector3Stamped, frame ``enu``, the wind velocity vector
  (the direction the air moves TO) [m/s]; from speed + direction (meteorological "from" direction,
  clockwise from north, unless the channel says ``"convention": "to"``) or from u, v, w components (in
  ``enu``, in the bridge frame ``bridge`` with the sidecar's ``gs_azimuth_deg``, or in the sensor's axes
  with its ``transformation_matrix``).
* ``/skewwind/gnss/<sensor>``: geometry_msgs/PointStamped, frame ``bridge``, displacement [m].
* ``/skewwind/bridge/description``: std_msgs/String (latched) JSON: ``bridge_id``, ``gs_azimuth_deg``,
  ``sensors`` (``id`` = the ROS name of the topic, ``source_name`` = the sidecar's name, ``kind``,
  ``position_m``, ``axes_in_bridge``, ``topic``) as the sidecar gives them
  (the keys of the twin's own description).

Gaps: a sample of a sensor is published only when every channel of that sensor is finite at that time;
NaN samples are *not* published (the topic has a gap there) and each gap is reported (channel NaN counts,
merged gap intervals, samples of other axes withheld). Nothing is interpolated.

Units are converted to SI from the channel's ``unit`` (the unit of the numbers in the file): acceleration
``m/s^2, g, mg, cm/s^2, gal, mm/s^2``; speed/velocity ``m/s, cm/s, km/h, knots, mph``; direction ``deg, rad``;
displacement ``m, cm, mm``. An unknown unit, quantity, component or a missing column is a ValueError naming
the channel.

Sidecar (JSON; the layout of ``/work/shared/data/bergsoysund`` is one instance)::

    {"recording": "name", "bridge_id": "...", "gs_azimuth_deg": 0.0,
     "start_time_utc": "2014-11-16T10:02:45.005Z",      # or starttime_local_string + utc_offset_hours
     "samplerate_Hz": 10.0, "time_key": "t",            # time column/array [s]; else k / samplerate_Hz
     "channels": [{"key": "acc_2S_x", "sensor": "2S", "quantity": "acceleration", "component": "x",
                   "unit": "m/s^2", "position_m": [x, y, z], "transformation_matrix": [[...], ...]}, ...]}

Public names: :func:`load_sidecar`, :func:`load_table`, :func:`import_field`, :class:`ImportReport`,
:func:`wind_vector_enu`, :data:`UNITS`.
"""

from __future__ import annotations

from collections.abc import Mapping
import csv
from dataclasses import asdict, dataclass, field
import datetime as _dt
import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.serialization import serialize_message

from skewwind_ros import msgs
from skewwind_ros.bag.metadata import provenance
from skewwind_ros.bag.writer import BagWriter
from skewwind_ros.contract import DESCRIPTION_TOPIC, ros_names, sensor_topic
from skewwind_ros.dashboard.cdr import stamped_records
from skewwind_ros.msgs import qos

__all__ = ["load_sidecar", "load_table", "import_field", "ImportReport", "wind_vector_enu", "UNITS",
           "SensorChannels"]

G0 = 9.80665  #: standard gravity [m/s^2] (CGPM 1901), for data in g

#: quantity -> unit -> factor to SI (offset-free units only).
UNITS: dict[str, dict[str, float]] = {
    "acceleration": {"m/s^2": 1.0, "m/s2": 1.0, "m s-2": 1.0, "g": G0, "mg": G0 * 1e-3, "cm/s^2": 0.01,
                     "gal": 0.01, "mm/s^2": 1e-3},
    "wind_speed": {"m/s": 1.0, "cm/s": 0.01, "km/h": 1 / 3.6, "knots": 1852 / 3600, "kn": 1852 / 3600,
                   "mph": 0.44704},
    "wind_velocity": {"m/s": 1.0, "cm/s": 0.01, "km/h": 1 / 3.6, "knots": 1852 / 3600, "kn": 1852 / 3600,
                      "mph": 0.44704},
    "wind_direction": {"deg": math.pi / 180, "degree": math.pi / 180, "degrees": math.pi / 180, "rad": 1.0},
    "displacement": {"m": 1.0, "cm": 0.01, "mm": 1e-3},
}
_AXES = {"x": 0, "y": 1, "z": 2, "u": 0, "v": 1, "w": 2}  # u, v, w = x, y, z of the channel's frame
_KIND = {"acceleration": "accelerometer", "wind_speed": "anemometer", "wind_direction": "anemometer",
         "wind_velocity": "anemometer", "displacement": "gnss"}


@dataclass
class SensorChannels:
    """The channels of one sensor, grouped: ``kind`` and, per role, the channel dicts; ``id`` is the
    sidecar's sensor name, ``ros_id`` its ROS name token (:func:`skewwind_ros.contract.ros_name`)."""

    id: str
    kind: str
    channels: list[dict[str, Any]] = field(default_factory=list)
    position: list[float] | None = None
    axes: list[list[float]] | None = None
    ros_id: str = ""


@dataclass
class ImportReport:
    """What an import wrote and what it could not (gaps)."""

    source: str
    sidecar: str
    bag: str = ""
    start_ns: int = 0
    samples: int = 0
    dt_s: float = 0.0
    messages: int = 0
    topics: dict[str, int] = field(default_factory=dict)
    gaps: dict[str, dict[str, Any]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def text(self) -> str:
        lines = [f"imported {self.source} -> {self.bag}: {self.messages} messages, {self.samples} samples at "
                 f"dt = {self.dt_s:g} s, {len(self.topics)} topics"]
        for t, n in sorted(self.topics.items()):
            lines.append(f"  {t}: {n}")
        for sid, g in sorted(self.gaps.items()):
            first = f", first {g['intervals_s'][0]}" if g["intervals_s"] else ""
            lines.append(f"  GAP sensor {sid}: {g['samples_missing']} of {self.samples} samples not "
                         f"published (NaN per channel {g['nan_per_channel']}; "
                         f"{len(g['intervals_s'])} interval(s){first})")
        for n in self.notes:
            lines.append(f"  note: {n}")
        return "\n".join(lines)


# ------------------------------------------------------------------------------------------------------
def load_sidecar(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check a sidecar JSON; ValueError naming the file and the bad entry."""
    p = Path(path)
    try:
        sc = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"sidecar {p}: cannot read JSON ({exc})") from exc
    chans = sc.get("channels")
    if not isinstance(chans, list) or not chans:
        raise ValueError(f"sidecar {p}: key 'channels' must be a non-empty list")
    for i, ch in enumerate(chans):
        for k in ("key", "sensor", "quantity", "unit"):
            if k not in ch:
                raise ValueError(f"sidecar {p}: channels[{i}] lacks {k!r}")
        q = ch["quantity"]
        if q not in UNITS:
            raise ValueError(f"sidecar {p}: channel {ch['key']!r}: unknown quantity {q!r} "
                             f"(known: {sorted(UNITS)})")
        if ch["unit"] not in UNITS[q]:
            raise ValueError(f"sidecar {p}: channel {ch['key']!r}: unit {ch['unit']!r} is not a unit of {q} "
                             f"(known: {sorted(UNITS[q])})")
        if q in ("acceleration", "displacement", "wind_velocity"):
            c = str(ch.get("component", "")).lower()
            if c not in _AXES:
                raise ValueError(f"sidecar {p}: channel {ch['key']!r}: component "
                                 f"{ch.get('component')!r} must be one of x, y, z (or u, v, w)")
        if "transformation_matrix" in ch:
            T = np.asarray(ch["transformation_matrix"], float)
            if T.shape != (3, 3) or not np.all(np.isfinite(T)):
                raise ValueError(f"sidecar {p}: channel {ch['key']!r}: transformation_matrix must be a "
                                 f"finite 3x3 matrix, got shape {T.shape}")
    return sc


def load_table(path: str | os.PathLike[str], keys: list[str]) -> dict[str, np.ndarray]:
    """Columns ``keys`` (those present) of a CSV (header row), NPZ or MAT (v5/v7) file as float arrays."""
    p = Path(path)
    suf = p.suffix.lower()
    if suf == ".npz":
        with np.load(p, allow_pickle=False) as z:
            return {k: np.asarray(z[k], float).ravel() for k in keys if k in z.files}
    if suf == ".mat":
        from scipy.io import loadmat  # lazy: measured import cost (0.17 s), only .mat files need it

        try:
            m = loadmat(p, squeeze_me=True)
        except NotImplementedError as exc:  # v7.3 = HDF5
            raise ValueError(f"{p}: MATLAB v7.3 (HDF5) files are not supported; save with -v7") from exc
        return {k: np.asarray(m[k], float).ravel() for k in keys if k in m}
    if suf in (".csv", ".txt"):
        with open(p, newline="") as fh:
            header = next(csv.reader(fh))
        names = [h.strip() for h in header]
        data = np.genfromtxt(p, delimiter=",", skip_header=1, dtype=float, filling_values=np.nan,
                             missing_values=("", "NaN", "nan", "NA"))
        data = np.atleast_2d(data)
        if data.shape[1] != len(names):
            raise ValueError(f"{p}: {data.shape[1]} columns of data but {len(names)} header names")
        return {k: data[:, names.index(k)].astype(float) for k in keys if k in names}
    raise ValueError(f"{p}: unsupported data file type {suf!r} (use .csv, .npz or .mat)")


def wind_vector_enu(speed: np.ndarray, direction: np.ndarray, convention: str = "from") -> np.ndarray:
    """ENU wind velocity (the direction the air moves to) from speed [m/s] and direction [rad].

    ``direction`` is clockwise from north; with ``convention="from"`` (meteorological) it is where the wind
    comes from, so the vector points the opposite way: ``(-U sin d, -U cos d, 0)``.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    if convention not in ("from", "to"):
        raise ValueError(f"direction convention must be 'from' or 'to', got {convention!r}")
    s = -1.0 if convention == "from" else 1.0
    return np.stack([s * speed * np.sin(direction), s * speed * np.cos(direction), np.zeros_like(speed)], -1)


def _T_enu_bridge(gs_azimuth_rad: float) -> np.ndarray:
    """Rotation Gs -> ENU: Gs X at azimuth a (clockwise from north), Z up, Y = Z x X."""
    a = gs_azimuth_rad
    return np.array([[math.sin(a), -math.cos(a), 0.0], [math.cos(a), math.sin(a), 0.0], [0.0, 0.0, 1.0]])


def _start_ns(sc: Mapping[str, Any], start_time: str | None, utc_offset_h: float | None,
              notes: list[str]) -> int:
    def iso(s: str) -> int:
        d = _dt.datetime.fromisoformat(s.replace("Z", "+00:00"))
        if d.tzinfo is None:
            d = d.replace(tzinfo=_dt.timezone.utc)
            notes.append(f"start time {s!r} has no zone: taken as UTC")
        return int(round(d.timestamp() * 1e6)) * 1000

    if start_time:
        return iso(start_time)
    if sc.get("start_time_utc"):
        return iso(str(sc["start_time_utc"]))
    loc = sc.get("starttime_local_string")
    if loc:
        d = None
        for fmt in ("%d/%m/%Y %H:%M:%S.%f", "%d/%m/%Y %H:%M:%S", "%Y-%m-%d %H:%M:%S.%f", "%Y-%m-%d %H:%M:%S"):
            try:
                d = _dt.datetime.strptime(str(loc), fmt)
                break
            except ValueError:
                continue
        if d is None:
            raise ValueError(f"sidecar key 'starttime_local_string': cannot parse {loc!r}")
        off = utc_offset_h if utc_offset_h is not None else sc.get("utc_offset_hours")
        if off is None:
            off = 0.0
            notes.append(f"local start time {loc!r} without a UTC offset: taken as UTC "
                         "(pass utc_offset_hours)")
        d = d.replace(tzinfo=_dt.timezone(_dt.timedelta(hours=float(off))))
        return int(round(d.timestamp() * 1e6)) * 1000
    notes.append("no start time in the sidecar: stamps start at 0")
    return 0


def _gap_intervals(bad: np.ndarray, t: np.ndarray) -> list[list[float]]:
    """Merged [t_first, t_last] runs of True in ``bad`` [s]."""
    if not bad.any():
        return []
    d = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return [[float(t[a]), float(t[b])] for a, b in zip(starts, ends)]


def _read_channels(data_file: str | os.PathLike[str], sidecar_file: str | os.PathLike[str],
                   sensors: list[str] | None) -> tuple[dict[str, Any], list[dict[str, Any]],
                                                       dict[str, np.ndarray], int]:
    """Step 1: the sidecar, its selected channels and their columns (all of one length n)."""
    sc = load_sidecar(sidecar_file)
    chans = [c for c in sc["channels"] if sensors is None or str(c["sensor"]) in sensors]
    if not chans:
        raise ValueError(f"no channel of sensors {sensors} in sidecar {sidecar_file}")
    cols = load_table(data_file, [sc.get("time_key", "t")] + [c["key"] for c in chans])
    missing = [c["key"] for c in chans if c["key"] not in cols]
    if missing:
        raise ValueError(f"{data_file}: channels {missing} of sidecar {sidecar_file} are not in the "
                         "data file")
    n = len(cols[chans[0]["key"]])
    for c in chans:
        if len(cols[c["key"]]) != n:
            raise ValueError(f"{data_file}: channel {c['key']!r} has {len(cols[c['key']])} samples, "
                             f"{chans[0]['key']!r} has {n}")
    return sc, chans, cols, n


def _time_axis(data_file: str | os.PathLike[str], sc: Mapping[str, Any], cols: Mapping[str, np.ndarray],
               n: int) -> np.ndarray:
    """Step 2: sample times [s] from the time column, else from ``samplerate_Hz``."""
    time_key = sc.get("time_key", "t")
    if time_key in cols:
        t = cols[time_key]
        if len(t) != n or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ValueError(f"{data_file}: time column {time_key!r} must be finite, strictly increasing and "
                             f"as long as the channels ({n})")
        return t
    fs = sc.get("samplerate_Hz")
    if not fs or float(fs) <= 0:
        raise ValueError(f"{data_file}: no time column {time_key!r} and sidecar key 'samplerate_Hz' is "
                         f"{fs!r}")
    return np.arange(n) / float(fs)


def _group_sensors(chans: list[dict[str, Any]]) -> dict[str, SensorChannels]:
    """Step 3: channels grouped per sensor (one kind per sensor; position and axes from any channel)."""
    groups: dict[str, SensorChannels] = {}
    for c in chans:
        sid = str(c["sensor"])
        kind = _KIND[c["quantity"]]
        g = groups.setdefault(sid, SensorChannels(sid, kind))
        if g.kind != kind:
            raise ValueError(f"sidecar: sensor {sid!r} mixes {g.kind} and {kind} channels ({c['key']!r})")
        g.channels.append(c)
        if g.position is None and c.get("position_m") is not None:
            g.position = [float(x) for x in c["position_m"]]
        if g.axes is None and c.get("transformation_matrix") is not None:
            g.axes = np.asarray(c["transformation_matrix"], float).tolist()
    for sid, rid in ros_names(groups).items():  # ValueError if two sensor names map to one ROS name
        groups[sid].ros_id = rid
    return groups


def _wind_enu(g: SensorChannels, vals: Mapping[str, np.ndarray], n: int, gs_az: float) -> np.ndarray:
    """An anemometer's wind velocity (n, 3) in ENU [m/s]: from speed + direction (+ an optional vertical
    component), or from u/v/w components in the ``enu``, ``bridge`` or ``sensor`` frame."""
    sid = g.id
    q = {c["quantity"]: c for c in g.channels}
    if "wind_speed" in q or "wind_direction" in q:
        if not ("wind_speed" in q and "wind_direction" in q):
            raise ValueError(f"sidecar: anemometer {sid!r} needs both wind_speed and wind_direction")
        conv = q["wind_direction"].get("convention", "from")
        v = wind_vector_enu(vals[q["wind_speed"]["key"]], vals[q["wind_direction"]["key"]], conv)
        for c in g.channels:  # an optional vertical component next to speed + direction
            if c["quantity"] == "wind_velocity":
                if str(c["component"]).lower() not in ("w", "z"):
                    raise ValueError(f"sidecar: anemometer {sid!r}: with speed+direction only a "
                                     f"vertical (w) component may be given, got {c['key']!r}")
                v[:, 2] = vals[c["key"]]
        return v
    frames = {str(c.get("frame", "enu")) for c in g.channels}
    if len(frames) != 1:
        raise ValueError(f"sidecar: anemometer {sid!r} channels in several frames {frames}")
    frame = frames.pop()
    v = np.zeros((n, 3))
    for c in g.channels:
        v[:, _AXES[str(c["component"]).lower()]] = vals[c["key"]]
    if frame == "bridge":
        return v @ _T_enu_bridge(gs_az).T
    if frame == "sensor":
        if g.axes is None:
            raise ValueError(f"sidecar: anemometer {sid!r} in frame 'sensor' needs a transformation_matrix "
                             "(sensor -> enu)")
        return v @ np.asarray(g.axes).T
    if frame != "enu":
        raise ValueError(f"sidecar: anemometer {sid!r}: frame {frame!r} not in enu, bridge, sensor")
    return v


def _sensor_series(g: SensorChannels, cols: Mapping[str, np.ndarray], t: np.ndarray, gs_az: float,
                   rep: ImportReport) -> tuple[str, np.ndarray, np.ndarray, np.ndarray]:
    """Step 4: one sensor in SI: (topic, values (n, 3), measured axes (3,), gap mask (n,)); its gaps (a
    sample with a NaN on any channel) go into ``rep``."""
    n = len(t)
    vals = {c["key"]: cols[c["key"]] * UNITS[c["quantity"]][c["unit"]] for c in g.channels}
    bad = np.zeros(n, bool)
    for x in vals.values():
        bad |= ~np.isfinite(x)
    measured = np.zeros(3, bool)
    if g.kind in ("accelerometer", "gnss"):
        v = np.zeros((n, 3))
        for c in g.channels:
            k = _AXES[str(c["component"]).lower()]
            if measured[k]:
                raise ValueError(f"sidecar: sensor {g.id!r} has two channels for axis {c['component']!r}")
            v[:, k], measured[k] = vals[c["key"]], True
    else:
        v = _wind_enu(g, vals, n, gs_az)
        v[bad] = 0.0
        measured[:] = True
    topic = sensor_topic(g.kind, g.ros_id)
    if bad.any():
        rep.gaps[g.id] = {"samples_missing": int(bad.sum()),
                          "nan_per_channel": {k: int(np.count_nonzero(~np.isfinite(x)))
                                              for k, x in vals.items()},
                          "intervals_s": _gap_intervals(bad, t),
                          "finite_values_withheld": int(sum(int(np.count_nonzero(np.isfinite(x) & bad))
                                                            for x in vals.values()))}
        if bad.all():
            rep.notes.append(f"sensor {g.id}: every sample has a NaN: no messages on {topic}")
    return topic, v, measured, bad


def _description(sc: Mapping[str, Any], data_file: str | os.PathLike[str],
                 groups: Mapping[str, SensorChannels], topics: Mapping[str, str]) -> dict[str, Any]:
    """Step 5: the latched static description of the imported sensors."""
    return {
        "bridge_id": sc.get("bridge_id") or sc.get("structure_name") or "",
        "gs_azimuth_deg": float(sc.get("gs_azimuth_deg", 0.0)),
        "source": sc.get("recording", Path(data_file).stem),
        "frame": "bridge",
        "sensors": [{"id": g.ros_id, "source_name": g.id, "kind": g.kind, "position_m": g.position,
                     "axes_in_bridge": g.axes, "topic": topics[g.id]} for g in groups.values()],
        "note": "imported field data; axes_in_bridge is the sidecar's transformation_matrix as given; id is "
                "the ROS name of source_name (docs/bag.md 'Sensor names')",
    }


_TYPES = {"accelerometer": "sensor_msgs/msg/Imu", "anemometer": "geometry_msgs/msg/Vector3Stamped",
          "gnss": "geometry_msgs/msg/PointStamped"}


def _message(kind: str, sid: str, v: np.ndarray, measured: np.ndarray, t_ns: int) -> Any:
    """One sample as its message (an axis an accelerometer does not measure: covariance -1)."""
    if kind == "accelerometer":
        m = msgs.imu_from_accel(v, t_ns, sid)
        for ax in np.flatnonzero(~measured):
            m.linear_acceleration_covariance[4 * ax] = -1.0
        return m
    if kind == "gnss":
        return msgs.point_stamped(v, t_ns, "bridge")
    return msgs.vector3_stamped(v, t_ns, "enu")


def _records(kind: str, sid: str, v: np.ndarray, measured: np.ndarray, stamps: np.ndarray
             ) -> np.ndarray | None:
    """Every sample of one sensor serialized at once (n, bytes): :func:`_message`'s bytes, written in place
    into one serialized message (:func:`skewwind_ros.dashboard.cdr.stamped_records`; ~6x less CPU than a
    message object each); None where a stamp is outside what that writes (then each message is built, and
    refused, as before)."""
    typ = _TYPES[kind]
    try:
        return stamped_records(serialize_message(_message(kind, sid, np.zeros(3), measured, 0)), typ,
                               stamps, v)
    except ValueError:
        return None


def _write_samples(w: BagWriter, series: Mapping[str, tuple[str, np.ndarray, np.ndarray, np.ndarray]],
                   groups: Mapping[str, SensorChannels], stamps: np.ndarray, rep: ImportReport,
                   progress: Any) -> None:
    """Step 6: every sample of every sensor, in time order (a sample in a gap is not written)."""
    ids = []
    for sid, (topic, _v, _m, bad) in series.items():
        if bad.all():
            continue
        ids.append((sid, w.add_topic(topic, _TYPES[groups[sid].kind], qos=[qos.RELIABLE])))
        rep.topics[topic] = 0
    n = len(stamps)
    total, done = n * len(ids), 0
    records = {sid: _records(groups[sid].kind, sid, series[sid][1], series[sid][2], stamps) for sid, _ in ids}
    for k in range(n):
        tk = int(stamps[k])
        for sid, cid in ids:
            topic, v, measured, bad = series[sid]
            if bad[k]:
                continue
            rec = records[sid]
            w.write(cid, rec[k].tobytes() if rec is not None else
                    serialize_message(_message(groups[sid].kind, sid, v[k], measured, tk)), tk)
            rep.topics[topic] += 1
        done += len(ids)
        if progress is not None and (k % 2000 == 0 or k == n - 1):
            progress(done, total)


def import_field(data_file: str | os.PathLike[str], sidecar_file: str | os.PathLike[str],
                 out: str | os.PathLike[str], *, start_time: str | None = None,
                 utc_offset_h: float | None = None, sensors: list[str] | None = None,
                 compression: str = "zstd", overwrite: bool = False, progress: Any = None) -> ImportReport:
    """Convert a field recording into a bag (see module docstring).

    Parameters
    ----------
    data_file : path
        ``.csv`` (header row), ``.npz`` or ``.mat``.
    sidecar_file : path
        Channel description (JSON).
    out : path
        Bag folder to create.
    start_time : str, optional
        ISO 8601 start time, overriding the sidecar's.
    utc_offset_h : float, optional
        UTC offset [h] of a local start time string.
    sensors : list of str, optional
        Import only these sensor ids.
    progress : callable, optional
        ``progress(done, total)`` during writing.

    Returns
    -------
    ImportReport
    """
    rep = ImportReport(source=str(data_file), sidecar=str(sidecar_file))
    sc, chans, cols, n = _read_channels(data_file, sidecar_file, sensors)
    t = _time_axis(data_file, sc, cols, n)
    rep.samples, rep.dt_s = n, float(np.median(np.diff(t))) if n > 1 else 0.0
    rep.start_ns = _start_ns(sc, start_time, utc_offset_h, rep.notes)
    stamps = rep.start_ns + np.round(t * 1e9).astype(np.int64)
    gs_az = math.radians(float(sc.get("gs_azimuth_deg", 0.0)))
    groups = _group_sensors(chans)
    series = {sid: _sensor_series(g, cols, t, gs_az, rep) for sid, g in groups.items()}
    description = _description(sc, data_file, groups, {sid: s[0] for sid, s in series.items()})

    def sha(p: Any) -> str:
        return hashlib.sha256(Path(p).read_bytes()).hexdigest()

    prov = provenance(bridge_id=description["bridge_id"] or None, source_file=Path(data_file).name,
                      source_sha256=sha(data_file), sidecar_sha256=sha(sidecar_file),
                      importer="skewwind import")
    w = BagWriter(out, compression=compression, metadata=prov, overwrite=overwrite, chunk_interval_s=None)
    rep.bag = str(w.path)
    w.add_topic(DESCRIPTION_TOPIC, "std_msgs/msg/String", qos=[qos.LATCHED])
    w.write(DESCRIPTION_TOPIC, msgs.json_string(description), int(stamps[0]))
    rep.topics[DESCRIPTION_TOPIC] = 1
    _write_samples(w, series, groups, stamps, rep, progress)
    rep.messages = sum(rep.topics.values())
    w.add_metadata("skewwind_import", {"report": json.dumps(rep.to_dict())})
    w.close()
    (Path(out) / "import_report.json").write_text(json.dumps(rep.to_dict(), indent=1))
    return rep
