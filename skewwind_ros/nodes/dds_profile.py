"""Loopback-only DDS traffic when ROS discovery is LOCALHOST (Fast DDS, the default rmw).

``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` only narrows *discovery* in rmw_fastrtps: it announces to
127.0.0.1 and listens to no multicast, but it also adds its own UDPv4 transport, and that one binds every
socket on 0.0.0.0 (plus one sender socket per network interface). rmw_fastrtps has no setting that changes
this, and an XML profile alone cannot either (the rmw appends its transport after reading the profile).
So, for a process that is about to initialise rclpy with LOCALHOST, :func:`apply_loopback_profile`

* writes :data:`PROFILE_XML` (a Fast DDS default participant profile: shared memory plus UDPv4 restricted
  to 127.0.0.1, discovery by unicast to 127.0.0.1 only, no multicast: the rmw's LOCALHOST setup with the
  interface restricted) to a private per-user folder, and
* gives every data writer a reliable ``max_blocking_time`` of 5 s instead of Fast DDS's 100 ms: a reliable
  keep-all writer (every lockstep stream, :data:`skewwind_ros.msgs.qos.LOCKSTEP`) whose history is full
  because a reader has not acknowledged yet *waits* in ``publish`` for that long before Fast DDS refuses
  the sample (``RCLError: cannot publish data``). 100 ms is shorter than the CPU stalls of a busy shared
  machine (BENCHMARKS.md, ``## twin``), so a recorder that was merely descheduled made the twin's nodes fail
  at 50x-100x; now it slows them down, which is what keep-all promises. Keep-last writers never block (they
  drop their oldest sample), so live mode is unchanged;
* gives every reliable writer a heartbeat period of 100 ms instead of Fast DDS's 3 s: a sample a reader
  missed on first delivery (a busy reader, a full shared-memory segment) is repaired only after the writer's
  next heartbeat (the reader's NACK answers it), and acknowledgements come the same way. With 3 s, the
  samples a recorder beside the lockstep twin missed came up to 3.6 s late, the last ones only when the
  writers shut down (BENCHMARKS.md, ``## bag``: the recording's "99x" in every run was the bench's wait
  for the recorder, not the recorder); with 100 ms the recording keeps the twin's pace. And it gives the
  shared-memory segment 4 MiB instead of 512 KiB: the lockstep twin's wind and force tables (block 100:
  960 kB each) are larger than the default segment (with a larger one their samples reached the recorder
  without repair: largest delay 2.2 s -> 0.05 s);
* sets ``FASTDDS_DEFAULT_PROFILES_FILE`` to it and ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` (the range
  in which the rmw leaves the profile as it is).

Nodes started this way discover and talk to every LOCALHOST process of the same domain (the announcements
go to the same 127.0.0.1 ports) and to each other over shared memory, and no socket of theirs binds a
non-loopback address (``test/twin/test_dds_loopback.py`` checks with ``ss``).

Nothing is changed (the process keeps the rmw's own LOCALHOST behaviour) when another rmw is selected
(``RMW_IMPLEMENTATION`` not ``rmw_fastrtps_*``), when the user gives a Fast DDS profile of their own
(``FASTDDS_DEFAULT_PROFILES_FILE`` / ``FASTRTPS_DEFAULT_PROFILES_FILE``), static peers
(``ROS_STATIC_PEERS``, which may be remote) or a discovery server (``ROS_DISCOVERY_SERVER``), or when
``SKEWWIND_DDS_LOOPBACK=0``; nor when the profile cannot be written (then discovery stays LOCALHOST, only
the sockets stay on 0.0.0.0). The change must happen before the process's first rclpy context: Fast DDS
reads the default profile file once per process.
"""

from __future__ import annotations

from collections.abc import Mapping, MutableMapping
import hashlib
import os
from pathlib import Path
import stat
import tempfile

#: Fast DDS XML: default participant profile on shared memory (4 MiB segments) and loopback UDPv4
#: (maxInitialPeersRange 32 and the unicast-only discovery locators as rmw_fastrtps sets them for LOCALHOST);
#: default data writer profile with a 5 s reliable ``max_blocking_time`` and a 100 ms heartbeat period
#: (rmw_fastrtps starts every writer's QoS from it and sets only the ROS QoS policies on top)
PROFILE_XML = """\
<?xml version="1.0" encoding="UTF-8"?>
<!-- skewwind_ros nodes/dds_profile.py: DDS on loopback only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>skewwind_shm</transport_id>
        <type>SHM</type>
        <segment_size>4194304</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>skewwind_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="skewwind_loopback" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList><locator><udpv4/></locator></metatrafficUnicastLocatorList>
          <initialPeersList><locator><udpv4><address>127.0.0.1</address></udpv4></locator></initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>skewwind_shm</transport_id>
          <transport_id>skewwind_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="skewwind_writer" is_default_profile="true">
      <qos>
        <reliability>
          <max_blocking_time><sec>5</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
      </qos>
      <times>
        <heartbeat_period><sec>0</sec><nanosec>100000000</nanosec></heartbeat_period>
      </times>
    </data_writer>
  </profiles>
</dds>
"""

#: variables that mean "the user configured DDS discovery or transports themselves": then hands off
_USER_SETTINGS = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE", "ROS_STATIC_PEERS",
                  "ROS_DISCOVERY_SERVER")


def profile_path(env: Mapping[str, str] | None = None) -> Path:
    """Where the profile lives: ``$XDG_RUNTIME_DIR/skewwind`` or ``<tmp>/skewwind-<uid>`` (mode 0700)."""
    env = os.environ if env is None else env
    base = env.get("XDG_RUNTIME_DIR")
    folder = Path(base) / "skewwind" if base else Path(tempfile.gettempdir()) / f"skewwind-{os.getuid()}"
    digest = hashlib.sha256(PROFILE_XML.encode()).hexdigest()[:12]
    return folder / f"fastdds_loopback_{digest}.xml"


def write_profile(path: Path) -> Path:
    """Write :data:`PROFILE_XML` to ``path`` unless it already holds it (atomic replace).

    Raises ``OSError`` if the folder is not a private folder of this user (another user's folder or a
    symbolic link in a shared temporary directory is never written into).
    """
    folder = path.parent
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    st = os.lstat(folder)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
        raise OSError(f"{folder} is not a private folder of this user")
    try:
        if path.read_text() == PROFILE_XML:
            return path
    except OSError:
        pass
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".fastdds_", suffix=".xml")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(PROFILE_XML)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def loopback_overrides(env: Mapping[str, str]) -> dict[str, str]:
    """The variables to set in ``env`` so that its DDS traffic stays on loopback ({} when not applicable,
    see the module doc). Writes the profile file if needed."""
    if env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() != "LOCALHOST":
        return {}
    if env.get("SKEWWIND_DDS_LOOPBACK", "1").strip() == "0":
        return {}
    rmw = env.get("RMW_IMPLEMENTATION", "").strip()
    if rmw and not rmw.startswith("rmw_fastrtps"):
        return {}
    if any(env.get(k, "").strip() for k in _USER_SETTINGS):
        return {}
    try:
        path = write_profile(profile_path(env))
    except OSError:
        return {}
    return {"FASTDDS_DEFAULT_PROFILES_FILE": str(path), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}


def apply_loopback_profile(env: MutableMapping[str, str] | None = None) -> dict[str, str]:
    """Apply :func:`loopback_overrides` to ``env`` (default ``os.environ``, call it before ``rclpy.init``);
    returns what was changed. A process that inherited the overrides (from the supervisor) gets its profile
    file rewritten if it has gone meanwhile."""
    env = os.environ if env is None else env
    if env.get("FASTDDS_DEFAULT_PROFILES_FILE") == str(profile_path(env)):
        try:
            write_profile(profile_path(env))
        except OSError:  # no profile: back to the rmw's LOCALHOST (never the wider default range)
            env.pop("FASTDDS_DEFAULT_PROFILES_FILE")
            env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
            return {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        return {}
    changes = loopback_overrides(env)
    env.update(changes)
    return changes
