"""Process plumbing shared by the twin's nodes: init, single-threaded spin, clean shutdown on SIGINT/SIGTERM,
and the composed mode (several nodes, one process, one executor).

rclpy is shut down from the thread that spins (brief: "ROS facts"); signals only set a flag.

Exit codes of a node process: 0 done or stopped; ``CONFIG_ERROR`` (2) the configuration was refused at
start-up (a bad parameter or twin config, raised while the nodes are built; named on stderr); 1 anything that
went wrong after start-up (a bug: traceback on stderr; the supervisor restarts the node with back-off). Once
the nodes are built the process prints ``READY_LINE`` on stdout: the supervisor's sign that the
configuration was accepted, after which an exit 2 is a crash like any other (both constants: the
supervisor's protocol, :mod:`skewwind_ros.nodes.supervisor`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import os
import signal
import sys
import threading
import time
import traceback

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy

from skewwind_ros.nodes import intra, parameters
from skewwind_ros.nodes.dds_profile import apply_loopback_profile
from skewwind_ros.nodes.params_files import check_params_files, one_line
from skewwind_ros.nodes.stdout_pipe import print_out
from skewwind_ros.nodes.supervisor import CONFIG_ERROR, READY_LINE


class StopFlag:
    """Set by SIGINT/SIGTERM (or by a node that has finished); polled by :func:`spin`."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.code = 0

    def set(self, code: int = 0) -> None:
        self.code = code
        self.event.set()

    def __bool__(self) -> bool:
        return self.event.is_set()


def install_signal_handlers(stop: StopFlag) -> None:
    """SIGINT and SIGTERM set ``stop`` (the spin loop then shuts down cleanly)."""

    def _h(signum, _frame):
        stop.set(0)

    signal.signal(signal.SIGINT, _h)
    signal.signal(signal.SIGTERM, _h)


def spin(nodes: Sequence[Node], stop: StopFlag, until: Callable[[], bool] | None = None,
         timeout_sec: float = 0.05, local=None) -> None:
    """Spin ``nodes`` in one single-threaded executor until ``stop`` is set or ``until()`` returns True.

    Default: rclpy's EventsExecutor (single-threaded like the SingleThreadedExecutor, but without rebuilding
    a wait set per callback: the non-linear per-step loop runs ~2x faster, see BENCHMARKS.md).
    ``SKEWWIND_EXECUTOR=single`` selects the classic SingleThreadedExecutor. ``local``: the composed mode's
    in-process stream queue (:class:`skewwind_ros.nodes.intra.IntraProcess`), drained between callbacks.
    """
    ex = SingleThreadedExecutor()
    if os.environ.get("SKEWWIND_EXECUTOR", "events") == "events":
        try:
            # lazy: optional: an rclpy without EventsExecutor keeps the SingleThreadedExecutor
            from rclpy.experimental import EventsExecutor

            ex = EventsExecutor()
        except ImportError:
            pass
    for n in nodes:
        ex.add_node(n)
    try:
        while not stop and rclpy.ok():
            ex.spin_once(timeout_sec=0.0 if local is not None and local.pending() else timeout_sec)
            if local is not None:  # in-process deliveries, up to 5 ms, then the executor's turn again
                t_end = time.monotonic() + 0.005
                while local.pending() and time.monotonic() < t_end:
                    local.drain()
            if until is not None and until():
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in nodes:
            ex.remove_node(n)
        ex.shutdown()


def _spin_profiled(nodes: Sequence[Node], stop: StopFlag, local) -> None:
    prof_dir = os.environ.get("SKEWWIND_PROFILE_DIR")
    if not prof_dir:
        spin(nodes, stop, local=local)
        return
    # lazy: developer aid, only with a profile directory
    import cProfile  # developer aid: cProfile of the spin loop, one file per node process

    prof = cProfile.Profile()
    prof.enable()
    spin(nodes, stop, local=local)
    prof.disable()
    prof.dump_stats(os.path.join(prof_dir, f"{nodes[0].get_name()}.prof"))


def node_help(prog: str, factories: Sequence[Callable[[StopFlag], Node]]) -> str:
    """``--help`` of a node process: its module's summary and the parameters of the nodes it builds."""
    classes = parameters.node_classes(factories)
    mod = sys.modules.get(getattr(factories[0], "__module__", ""), None) if factories else None
    summary = ((mod.__doc__ or "").strip().splitlines() or [""])[0] if mod is not None else ""
    return parameters.help_text(os.path.basename(prog).removesuffix(".py"), classes, summary)


def run_nodes(factories: Sequence[Callable[[StopFlag], Node]], argv: list[str] | None = None,
              intra_topics: Sequence[str] = ()) -> int:
    """Init rclpy with ``argv`` (``--ros-args --params-file F`` ...), build the nodes, spin, shut down.

    Used by every node's ``main`` (one factory) and by the composed mode (several, with ``intra_topics``
    handed over in-process, :mod:`skewwind_ros.nodes.intra`). ``-h``/``--help`` prints the nodes'
    parameters and returns 0 without starting ROS; a bad ``--params-file`` returns ``CONFIG_ERROR`` (2)
    with one line.
    """
    args = list(sys.argv if argv is None else ["skewwind_node", *argv])
    if parameters.help_requested(args):  # the parameters, read from the declarations; no ROS started
        return print_out(node_help(args[0], factories))  # `--help | head`: quiet exit 141
    try:  # a missing, unreadable or malformed --params-file: one line, not rcl's traceback
        check_params_files(args)
    except (OSError, ValueError) as exc:
        print(f"[skewwind] configuration error: {one_line(exc)}", file=sys.stderr, flush=True)
        return CONFIG_ERROR
    try:  # one BLAS thread per node process (small products; threads only contend on shared cores)
        # lazy: optional dependency (ImportError below)
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    apply_loopback_profile()  # LOCALHOST discovery: DDS sockets on loopback too (nodes/dds_profile.py)
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = StopFlag()
    install_signal_handlers(stop)
    nodes: list[Node] = []
    local = intra.IntraProcess(intra_topics) if intra_topics else None
    try:
        try:
            intra.set_active(local)
            for f in factories:
                nodes.append(f(stop))
            parameters.refuse_unknown_overrides(nodes)  # -p modee:=live: refused, with a did-you-mean
            parameters.refuse_unmatched_params_files(args, nodes)  # a section no node here reads
        except (ValueError, ParameterException) as exc:  # configuration refused at start-up: exit 2
            msg = " ".join(str(exc).split())
            print(f"[skewwind] configuration error: {msg}", file=sys.stderr, flush=True)
            stop.code = CONFIG_ERROR
            return stop.code
        finally:
            intra.set_active(None)
        print(f"{READY_LINE}: {', '.join(n.get_name() for n in nodes)}", flush=True)
        try:
            _spin_profiled(nodes, stop, local)
        except Exception:  # noqa: BLE001 - after start-up: a crash (exit 1, restarted), never "refused"
            print(f"[skewwind] crashed after start-up:\n{traceback.format_exc()}", file=sys.stderr,
                  flush=True)
            stop.code = 1
    finally:
        await_acks(nodes, ACK_WAIT_S)
        for n in nodes:
            close = getattr(n, "close", None)
            if close is not None:
                close()
            n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return stop.code


#: how long a stopping node process waits, in all, for its readers' acknowledgements [s]: below the
#: supervisor's default ``stop_timeout_s`` (5 s), so a reader that never acknowledges (a crashed process stays
#: matched until its DDS lease ends) costs a bounded wait, never a SIGKILL
ACK_WAIT_S = 4.0


def await_acks(nodes: Sequence[Node], timeout_s: float) -> None:
    """Wait (at most ``timeout_s`` in all) until every reader has acknowledged every sample of the nodes'
    keep-all publishers (the lockstep streams): a reliable writer's unacknowledged samples die with it, so a
    recorder that is behind when the twin is stopped would lose the run's tail. Instant when every reader is
    up to date."""
    if not rclpy.ok():
        return
    deadline = time.monotonic() + timeout_s
    for n in nodes:
        for pub in list(n.publishers):
            if pub.qos_profile.history != HistoryPolicy.KEEP_ALL:  # keep-last: no promise of every sample
                continue
            left = deadline - time.monotonic()
            if left <= 0:
                return
            try:
                pub.wait_for_all_acked(Duration(seconds=left))
            except Exception:  # noqa: BLE001 - best effort: never fail the shutdown
                pass
