"""One long computation (a Riccati solution) in a spawned process, polled without blocking.

Why a process and not a thread: ``scipy.linalg.solve_discrete_are`` holds the GIL for most of its run (the
QZ of the ``2n x 2n`` pencil; measured: a 20 Hz loop beside a 300-state solve in a thread of the same
process stalled up to 1.65 s of a 2.26 s solve), so a solver thread would stop the node's executor as well.
A child process started with ``spawn`` (never ``fork``: the parent has DDS threads) runs
``fn(*args, progress=send)``; ``send(stage)`` reports the stage it is in, the result comes back pickled.
The parent calls :meth:`BackgroundCall.poll` from its own loop (never blocks) and reads ``stage``,
``elapsed_s``, then ``result`` or ``error``.
"""

from __future__ import annotations

from collections.abc import Callable
import multiprocessing as mp
import time
from typing import Any

__all__ = ["BackgroundCall"]


def _child(conn, fn: Callable, args: tuple) -> None:  # pragma: no cover - runs in the child process
    try:  # one BLAS thread, as in the node processes (shared cores)
        # lazy: optional dependency (ImportError below), needed in the child only
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    try:
        out = fn(*args, progress=lambda stage: conn.send(("stage", str(stage))))
        conn.send(("done", out))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent, never raised there
        try:
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        except Exception:  # noqa: BLE001 - parent gone: nothing to tell
            pass
    finally:
        conn.close()


class BackgroundCall:
    """``fn(*args, progress=callable)`` in a spawned process (module docstring).

    ``fn`` and ``args`` must pickle (``fn`` a module-level function). Attributes: ``stage`` (last reported
    stage), ``done``, ``result`` (the return value once done), ``error`` (a one-line message once done, if
    it raised or the process died), ``seconds`` (wall time from start to done).
    """

    def __init__(self, fn: Callable, *args: Any, name: str = "background"):
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe(duplex=False)
        self.proc = ctx.Process(target=_child, args=(child, fn, args), name=name, daemon=True)
        self._t0 = time.monotonic()
        self.stage = "starting the solver process"
        self.done = False
        self.result: Any = None
        self.error: str | None = None
        self.seconds = float("nan")
        self.proc.start()
        child.close()

    @property
    def elapsed_s(self) -> float:
        """Wall time since the start [s] (up to done)."""
        return self.seconds if self.done else time.monotonic() - self._t0

    def poll(self) -> bool:
        """Read what the child has sent so far (never blocks for long: a result is read whole once its
        first bytes are there); True once done."""
        while not self.done and self._conn.poll():
            try:
                kind, payload = self._conn.recv()
            except (EOFError, OSError):
                self.proc.join(timeout=5.0)
                self._finish(None, f"the solver process ended without a result (exit code "
                                   f"{self.proc.exitcode})")
                break
            if kind == "stage":
                self.stage = payload
            else:
                self._finish(payload if kind == "done" else None, payload if kind == "error" else None)
        return self.done

    def _finish(self, result: Any, error: str | None) -> None:
        self.result, self.error, self.done = result, error, True
        self.seconds = time.monotonic() - self._t0
        self._conn.close()
        self.proc.join(timeout=5.0)

    def close(self) -> None:
        """Stop the child if it still runs (the owner is going away)."""
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=5.0)
            if self.proc.is_alive():
                self.proc.kill()
                self.proc.join(timeout=5.0)
        if not self.done:
            self._conn.close()
