"""Bag metadata, one home: the rosbag2 ``metadata.yaml`` (written and read back, checked), the channels'
``offered_qos_profiles`` text, and the provenance record.

``metadata.yaml`` is what rosbag2 tools open a bag folder by; it declares the message count of every topic
and every file, so it is one of the sources of the loss account (:mod:`skewwind_ros.bag.loss`). A reader
must not trust it blindly: :func:`read_metadata_yaml` returns what it declares *and* every problem found
(not YAML, aliases, too large, a field of the wrong type or a negative count, totals that do not add up),
each naming the file, the key and the value, so that a malformed file is reported instead of being ignored.

Public names: :func:`qos_to_dict`, :func:`qos_yaml`, :func:`provenance`, :func:`dump_yaml`,
:func:`write_metadata_yaml`, :func:`read_metadata_yaml`, :class:`Declared`, :data:`DEFAULT_QOS`,
:data:`METADATA_VERSION`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import datetime as _dt
import hashlib
import json
import os
from pathlib import Path
from typing import Any

import yaml

from skewwind_ros import __version__
from skewwind_ros.configkit import ConfigError, YamlLimits, load_yaml, share_dirs

__all__ = ["qos_to_dict", "qos_yaml", "provenance", "dump_yaml", "write_metadata_yaml", "read_metadata_yaml",
           "Declared", "DEFAULT_QOS", "METADATA_VERSION", "MAX_METADATA_BYTES", "config_label"]

#: rosbag2 metadata.yaml version written (the newest the rosbags library reads and writes).
METADATA_VERSION = 9
#: a metadata.yaml larger than this [bytes] is refused unread (rosbag2's are kilobytes; 10^5 topics fit)
MAX_METADATA_BYTES = 16 << 20
#: the configuration kit's bounded loader, with budgets for metadata.yaml: no alias at all (rosbag2's yaml-cpp
#: writes none), lists as long as 10^5 topics or files, rosbag2's nesting depth (< 10) with room
_LIMITS = YamlLimits(max_bytes=MAX_METADATA_BYTES, max_nodes=5_000_000, max_list=200_000, max_depth=32,
                     max_aliases=0)

#: QoS dict for a topic whose publishers are unknown: reliable, volatile, keep_last(10) (rclcpp default).
DEFAULT_QOS: dict[str, Any] = {
    "history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
    "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 0, "nsec": 0}, "liveliness": "automatic",
    "liveliness_lease_duration": {"sec": 0, "nsec": 0}, "avoid_ros_namespace_conventions": False,
}


def _dur(d: Any) -> dict[str, int]:
    if isinstance(d, Mapping):
        return {"sec": int(d["sec"]), "nsec": int(d["nsec"])}
    ns = int(getattr(d, "nanoseconds", d))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _policy(v: Any) -> str:
    if isinstance(v, str):
        return v.lower()
    return str(getattr(v, "name", v)).lower()


def qos_to_dict(qos: Any) -> dict[str, Any]:
    """rosbag2 (metadata v9) QoS dict from an rclpy ``QoSProfile`` or an equivalent mapping."""
    if isinstance(qos, Mapping):
        return {**DEFAULT_QOS, **{k: qos[k] for k in qos if k in DEFAULT_QOS}}
    return {
        "history": _policy(qos.history), "depth": int(qos.depth), "reliability": _policy(qos.reliability),
        "durability": _policy(qos.durability), "deadline": _dur(qos.deadline), "lifespan": _dur(qos.lifespan),
        "liveliness": _policy(qos.liveliness),
        "liveliness_lease_duration": _dur(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def qos_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` channel-metadata text: a YAML list of QoS dicts ('' for none)."""
    if not profiles:
        return ""
    return dump_yaml([dict(p) for p in profiles]).strip()


def provenance(config: Any = None, seed: int | None = None, bridge_id: str | None = None,
               **extra: Any) -> dict[str, str]:
    """Provenance metadata: package version, configuration hash, seed, bridge id, creation time (UTC).

    Parameters
    ----------
    config : mapping, str, bytes or None
        The configuration. A mapping is hashed as canonical JSON; text/bytes (a YAML file's content) as is.
    seed : int, optional
        Random seed of the run.
    bridge_id : str, optional
        Bridge model id.
    **extra
        Further string-convertible entries (e.g. ``source``).
    """
    out = {"package": "skewwind_ros", "package_version": __version__,
           "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}
    if config is not None:
        if isinstance(config, Mapping):
            blob = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str).encode()
        elif isinstance(config, str):
            blob = config.encode()
        else:
            blob = bytes(config)
        out["config_sha256"] = hashlib.sha256(blob).hexdigest()
    if seed is not None:
        out["seed"] = str(int(seed))
    if bridge_id is not None:
        out["bridge_id"] = str(bridge_id)
    for k, v in extra.items():
        out[str(k)] = v if isinstance(v, str) else json.dumps(v, default=str)
    return out


def config_label(path: str | os.PathLike[str]) -> str:
    """How provenance names a configuration file, with nothing machine-specific in it: the path relative to
    the package's share folder (``config/twin.yaml``, the same in a clone, a pip and a colcon install) when
    the file is inside one, else its file name (the content is identified by its SHA-256 beside it)."""
    p = Path(path).resolve()
    for d in share_dirs():
        try:
            return p.relative_to(d.resolve()).as_posix()
        except ValueError:
            continue
    return p.name


class _NoAliasDumper(yaml.SafeDumper):
    """YAML without anchors/aliases (rosbag2's yaml-cpp writes none)."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def dump_yaml(obj: Any) -> str:
    """YAML text of ``obj`` (block style, key order kept, no aliases)."""
    return yaml.dump(obj, Dumper=_NoAliasDumper, sort_keys=False, default_flow_style=False)


def write_metadata_yaml(folder: Path, info: Mapping[str, Any]) -> Path:
    """Write ``folder/metadata.yaml`` (``rosbag2_bagfile_information: info``) atomically."""
    tmp = Path(folder) / "metadata.yaml.tmp"
    tmp.write_text(dump_yaml({"rosbag2_bagfile_information": dict(info)}))
    return tmp.replace(Path(folder) / "metadata.yaml")


@dataclass
class Declared:
    """What a bag's metadata.yaml declares (only the entries that passed the checks).

    ``total``: ``message_count`` [messages]; ``by_topic``: topic -> ``message_count`` of
    ``topics_with_message_count``; ``files``: relative path -> ``message_count`` of ``files``;
    ``relative_file_paths``; ``custom_data``; ``problems``: every problem found, each a sentence naming the
    file, the key and the value. ``counts_ok`` is False when any count could not be trusted (then the
    counts are not a source of the loss account).
    """

    path: str
    info: dict[str, Any] = field(default_factory=dict)
    total: int | None = None
    by_topic: dict[str, int] = field(default_factory=dict)
    files: dict[str, int] = field(default_factory=dict)
    relative_file_paths: list[str] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    counts_ok: bool = True


def _count(v: Any) -> int | None:
    return v if isinstance(v, int) and not isinstance(v, bool) and v >= 0 else None


def _check_topics(d: Declared, items: Any) -> None:
    if not isinstance(items, list):
        d.problems.append(f"{d.path}: 'topics_with_message_count' is {type(items).__name__}, not a list")
        d.counts_ok = False
        return
    for k, e in enumerate(items):
        meta = e.get("topic_metadata") if isinstance(e, dict) else None
        name = meta.get("name") if isinstance(meta, dict) else None
        n = _count(e.get("message_count")) if isinstance(e, dict) else None
        if not isinstance(name, str) or n is None:
            shown = e.get("message_count") if isinstance(e, dict) else e
            d.problems.append(f"{d.path}: topics_with_message_count[{k}] needs topic_metadata.name (text) "
                              f"and a message_count >= 0 (got name {name!r}, message_count {shown!r})")
            d.counts_ok = False
            continue
        d.by_topic[name] = d.by_topic.get(name, 0) + n


def _check_files(d: Declared, info: Mapping[str, Any]) -> None:
    rel = info.get("relative_file_paths", [])
    if not isinstance(rel, list) or not all(isinstance(x, str) for x in rel):
        d.problems.append(f"{d.path}: 'relative_file_paths' must be a list of file names, got {rel!r:.80}")
    else:
        d.relative_file_paths = list(rel)
    files = info.get("files", [])
    if not isinstance(files, list):
        d.problems.append(f"{d.path}: 'files' is {type(files).__name__}, not a list")
        d.counts_ok = False
        return
    for k, e in enumerate(files):
        p = e.get("path") if isinstance(e, dict) else None
        n = _count(e.get("message_count")) if isinstance(e, dict) else None
        if not isinstance(p, str) or n is None:
            shown = e.get("message_count") if isinstance(e, dict) else e
            d.problems.append(f"{d.path}: files[{k}] needs a path (text) and a message_count >= 0 (got "
                              f"path {p!r}, message_count {shown!r})")
            d.counts_ok = False
            continue
        d.files[p] = n
    if not d.relative_file_paths and d.files:
        d.relative_file_paths = list(d.files)


def _check_totals(d: Declared, info: Mapping[str, Any]) -> None:
    raw = info.get("message_count")
    d.total = _count(raw)
    if d.total is None:
        d.problems.append(f"{d.path}: 'message_count' must be an integer >= 0, got {raw!r}")
        d.counts_ok = False
        return
    for what, parts in (("topics_with_message_count", d.by_topic), ("files", d.files)):
        if d.counts_ok and parts and sum(parts.values()) != d.total:
            d.problems.append(f"{d.path}: the message_count of {what} add up to {sum(parts.values())}, but "
                              f"message_count is {d.total}")
            d.counts_ok = False


def read_metadata_yaml(folder: str | Path) -> Declared | None:
    """Read and check ``folder/metadata.yaml``; None when there is none.

    Never raises for a bad file: a file that cannot be read, is not YAML, holds an alias, exceeds
    :data:`MAX_METADATA_BYTES` or the other budgets of the configuration kit's bounded loader
    (:func:`skewwind_ros.configkit.load_yaml`), or lacks ``rosbag2_bagfile_information``, gives a
    :class:`Declared` with no counts and the problem named; a field of the wrong type is named and left out.
    """
    p = Path(folder) / "metadata.yaml"
    if not p.is_file():
        return None
    d = Declared(path=str(p))
    try:
        doc = load_yaml(p, _LIMITS, what="metadata.yaml")
    except ConfigError as exc:  # unreadable, too large, not YAML, an alias, too deep: one line, the file
        d.problems.append(str(exc))
        d.counts_ok = False
        return d
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        d.problems.append(f"{p}: no 'rosbag2_bagfile_information' mapping at the top (got "
                          f"{type(doc).__name__})")
        d.counts_ok = False
        return d
    d.info = info
    _check_topics(d, info.get("topics_with_message_count", []))
    _check_files(d, info)
    _check_totals(d, info)
    cd = info.get("custom_data")
    if isinstance(cd, dict):
        d.custom_data = {str(k): str(v) for k, v in cd.items()}
    elif cd is not None:
        d.problems.append(f"{p}: 'custom_data' is {type(cd).__name__}, not a mapping")
    return d
