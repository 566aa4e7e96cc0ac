"""The bag writer's chunk thread: chunk compression, CRC and file writes off the caller's thread.

:class:`ChunkThread` runs jobs (callables) one at a time, in the order they were submitted, on a thread of its
own. zstd, lz4, zlib's CRC-32 and file writes release the GIL, so a recorder's drain loop (``take_message``
and the packing of message records) goes on while the previous chunk is compressed and written. The queue is
bounded: :meth:`ChunkThread.submit` blocks while ``max_pending`` jobs wait (back-pressure: the caller slows
down, as a keep-all reader slows its writers down, instead of memory growing without bound).

A job's exception is kept and raised (once) on the caller's thread by the next
:meth:`ChunkThread.submit`, :meth:`ChunkThread.sync` or :meth:`ChunkThread.close`; no job after it runs (a
bag whose chunk could not be written must not go on as if it had been). If the main thread ends without
closing the writer (an unhandled exception), the thread still writes what was queued, then ends, so it never
holds the interpreter's exit; ``kill -9`` loses the queued chunks like the open one, and the flush log counts
them as handed, not flushed.

Public names: :class:`ChunkThread`.
"""

from __future__ import annotations

from collections.abc import Callable
import queue
import threading

__all__ = ["ChunkThread"]

_STOP = object()


class ChunkThread:
    """Run submitted jobs in order on one thread, at most ``max_pending`` queued (see module docstring).

    Parameters
    ----------
    name : str
        The thread's name.
    max_pending : int
        Jobs that may wait before :meth:`submit` blocks.
    """

    def __init__(self, name: str, max_pending: int = 2) -> None:
        if max_pending < 1:
            raise ValueError(f"max_pending must be at least 1, got {max_pending}")
        self._q: queue.Queue = queue.Queue(maxsize=max_pending)
        self._error: BaseException | None = None
        self._failed = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=False)
        self._thread.start()

    def _run(self) -> None:
        main = threading.main_thread()
        while True:
            try:
                job = self._q.get(timeout=0.2)
            except queue.Empty:
                if not main.is_alive():  # the caller is gone without closing: nothing more will come
                    return
                continue
            try:
                if job is _STOP:
                    return
                if not self._failed:
                    job()
            except BaseException as exc:  # noqa: BLE001 - kept, raised on the caller's thread
                self._error, self._failed = exc, True
            finally:
                self._q.task_done()

    def _raise(self) -> None:
        if self._error is not None:
            exc, self._error = self._error, None
            raise exc

    def submit(self, job: Callable[[], object]) -> None:
        """Queue ``job`` (blocks while ``max_pending`` jobs wait); raises a failed earlier job's exception."""
        self._raise()
        if not self._thread.is_alive():
            raise RuntimeError("the bag's chunk thread has ended")
        self._q.put(job)

    def sync(self) -> None:
        """Wait until every submitted job has run; raises a failed job's exception."""
        if self._thread.is_alive():
            self._q.join()
        self._raise()

    def close(self) -> None:
        """Run what is queued, end the thread; raises a failed job's exception."""
        if self._thread.is_alive():
            self._q.put(_STOP)
            self._thread.join()
        self._raise()

    @property
    def pending(self) -> int:
        """Jobs queued or running."""
        return self._q.unfinished_tasks
