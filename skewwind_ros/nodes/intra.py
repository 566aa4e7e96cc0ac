"""In-process hand-off of the twin's internal streams in the composed mode (several nodes, one process).

rclpy has no intra-process transport: between two nodes of one process a message is still serialised, sent
through the middleware, woken up for and deserialised. In the composed mode the streams that both start and
end inside the process (``/skewwind/wind/elements``, ``/skewwind/forces/elements``,
``/skewwind/structure/motion``) are handed over as Python objects instead:

* a stream publisher still publishes through the middleware whenever something outside the process
  subscribes (a recorder, the dashboard, a test), so observers see the same topics as with separate
  processes; with no outside subscriber it skips the serialisation;
* the in-process subscribers get the very message object, queued in publish order (FIFO per topic, as
  with reliable QoS) and run by the process's spin loop after the callback that published it has returned
  (never re-entrantly, so a callback never sees its own node's state half-updated);
* the queue is drained between executor callbacks for up to 5 ms at a time (``runtime.spin``): timers,
  /clock and outside topics keep being served during a long lockstep run.

Tables are handed over without bytes: the producers publish through :func:`publish_table`, which gives the
in-process subscribers a :class:`skewwind_ros.msgs.LocalTable` (the table copied once, read-only, with the
stamp, frame and fields; ``msgs.cloud_to_table`` reads it as it reads a PointCloud2) and packs the
PointCloud2 (``msgs.table_to_cloud``, the same bytes as with separate processes) only when something outside
the process subscribes. Received tables are read-only, so one object can serve several subscribers. A table
carries what its producer's plausibility gate verified (``LocalTable.passed``): the structure node does not
gate the forces a second time when aero_forces in the same process passed them under the same limits.
A publisher outside the process on one of these topics is not received in the composed mode (the
in-process producer owns the stream); the subscribing node names it on /diagnostics (item ``composed``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable

from skewwind_ros import msgs
from skewwind_ros.contract import FORCE_TOPIC, MOTION_TOPIC, WIND_TOPIC

#: the streams handed over in-process by the composed mode (producer and consumers both in the process)
COMPOSED_TOPICS = (WIND_TOPIC, FORCE_TOPIC, MOTION_TOPIC)

_active: IntraProcess | None = None


def active() -> IntraProcess | None:
    """The registry of the process being composed (set by ``runtime.run_nodes`` while nodes are built)."""
    return _active


def set_active(reg: IntraProcess | None) -> None:
    global _active
    _active = reg


class IntraProcess:
    """Registry and delivery queue of the in-process streams (module doc)."""

    def __init__(self, topics: Iterable[str] = COMPOSED_TOPICS):
        self.topics = frozenset(topics)
        self._subs: dict[str, list[Callable]] = {t: [] for t in self.topics}
        self._n_pubs: dict[str, int] = dict.fromkeys(self.topics, 0)
        self._queue: deque = deque()

    def handles(self, topic: str) -> bool:
        return topic in self.topics

    def publisher(self, pub, topic: str) -> LocalPublisher:
        self._n_pubs[topic] += 1
        return LocalPublisher(self, pub, topic)

    def subscription(self, node, topic: str, callback: Callable) -> LocalSubscription:
        self._subs[topic].append(callback)
        return LocalSubscription(self, node, topic)

    def local_publishers(self, topic: str) -> int:
        return self._n_pubs.get(topic, 0)

    def local_subscribers(self, topic: str) -> int:
        return len(self._subs.get(topic, ()))

    def deliver(self, topic: str, msg) -> None:
        for cb in self._subs[topic]:
            self._queue.append((cb, msg))

    def pending(self) -> bool:
        return bool(self._queue)

    def drain(self) -> int:
        """Run the queued deliveries present now (those they queue wait for the next call); returns how many
        ran."""
        n = len(self._queue)
        for _ in range(n):
            cb, msg = self._queue.popleft()
            cb(msg)
        return n


class LocalPublisher:
    """A stream publisher of the composed mode: in-process subscribers get the message object; the
    middleware copy is sent only when someone outside the process subscribes."""

    def __init__(self, reg: IntraProcess, pub, topic: str):
        self.reg, self.pub, self.topic = reg, pub, topic

    def publish(self, msg) -> None:
        if self.pub.get_subscription_count() > 0:
            self.pub.publish(msg)
        self.reg.deliver(self.topic, msg)

    def publish_table(self, table, t_ns: int, frame_id: str, owned: bool = False,
                      passed: tuple | None = None) -> None:
        """A (T, N, C) table of this stream: a :class:`~skewwind_ros.msgs.LocalTable` to the in-process
        subscribers (``owned``, ``passed``: :func:`msgs.local_table`), its PointCloud2 (packed here, byte for
        byte ``msgs.table_to_cloud``) to the middleware only when something outside subscribes. ValueError
        as ``msgs.table_to_cloud`` (nothing is sent)."""
        lt = msgs.local_table(table, msgs.TABLES[self.topic].fields, t_ns, frame_id, owned=owned,
                              passed=passed)
        if self.pub.get_subscription_count() > 0:
            self.pub.publish(lt.to_cloud())
        self.reg.deliver(self.topic, lt)

    def get_subscription_count(self) -> int:
        """Matched subscribers: the outside ones (middleware) plus the in-process ones."""
        return self.pub.get_subscription_count() + self.reg.local_subscribers(self.topic)


class LocalSubscription:
    """A stream subscription of the composed mode, fed by :class:`IntraProcess` (no middleware reader)."""

    def __init__(self, reg: IntraProcess, node, topic: str):
        self.reg, self.node, self.topic = reg, node, topic

    def get_publisher_count(self) -> int:
        """Publishers of the topic (in-process ones included: they also own a middleware publisher)."""
        return max(self.reg.local_publishers(self.topic), self.node.count_publishers(self.topic))

    def outside_publishers(self) -> int:
        """Publishers of the topic outside this process (not received in the composed mode)."""
        return max(0, self.node.count_publishers(self.topic) - self.reg.local_publishers(self.topic))


def publish_table(pub, topic: str, table, t_ns: int, frame_id: str, *, owned: bool = False,
                  passed: tuple | None = None) -> None:
    """Publish a (T, N, C) table of ``topic`` (layout ``msgs.TABLES[topic]``, first row stamped ``t_ns``
    [ns]) on a stream publisher: in the composed mode handed over without packing
    (:meth:`LocalPublisher.publish_table`; ``owned``: the caller never writes to ``table`` again, so it is
    handed over without a copy; ``passed``: what the caller's gate verified, :attr:`msgs.LocalTable.passed`),
    otherwise as the PointCloud2 of ``msgs.table_to_cloud``."""
    if isinstance(pub, LocalPublisher):
        pub.publish_table(table, t_ns, frame_id, owned, passed)
    else:
        pub.publish(msgs.table_to_cloud(table, msgs.TABLES[topic].fields, t_ns, frame_id))
