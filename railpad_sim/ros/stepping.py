"""A node's stepping thread: chunks of steps beside the executor's callbacks.

The chunk timer only marks a chunk as due (:meth:`Stepping.due`); a plain thread runs it under
the node's lock. Callbacks that must never run beside a chunk (services, parameters, status)
take the lock too (:func:`exclusive`) and go first: a chunk waits for those already waiting
(an always-due chunk would starve them otherwise). One executor thread is enough beside it:
rclpy's MultiThreadedExecutor (a thread per callback group) made the default sweep 15x slower.
An exception in the stepping thread ends the loop and is raised again on the executor's
thread by :meth:`Stepping.check`.
"""
from __future__ import annotations

import functools
import threading
from collections.abc import Callable


class Stepping:
    """``chunk``: one chunk of steps (called with the lock held); ``wake``: wakes the
    executor (a guard condition's trigger), called when the loop ends on an error."""

    def __init__(self, chunk: Callable[[], None], wake: Callable[[], None]):
        self.lock = threading.RLock()
        self._chunk, self._wake = chunk, wake
        self._turn, self._asking = threading.Condition(), 0
        self._due, self._closing = threading.Event(), threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._loop, name="stepping", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def due(self) -> None:
        """The chunk timer's callback: a chunk is due."""
        self._due.set()

    def check(self) -> None:
        """Raise the stepping thread's exception, if it ended on one."""
        if self.error is not None:
            raise self.error

    def run_exclusive(self, work: Callable[[], object]) -> object:
        """``work()`` with the lock, before the next chunk."""
        with self._turn:
            self._asking += 1
        with self.lock:
            with self._turn:
                self._asking -= 1
                self._turn.notify_all()
            return work()

    def try_locked(self, work: Callable[[], object]) -> bool:
        """``work()`` now if no chunk steps (True), else nothing (False)."""
        if not self.lock.acquire(blocking=False):
            return False
        try:
            work()
        finally:
            self.lock.release()
        return True

    def stop(self) -> None:
        """End the loop (after the chunk in progress)."""
        self._closing.set()
        self._due.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=10.0)

    def _loop(self) -> None:
        try:
            while not self._closing.is_set():
                if not self._due.wait(timeout=0.2):
                    continue
                self._due.clear()
                with self._turn:
                    self._turn.wait_for(lambda: self._asking == 0)
                with self.lock:
                    if self._closing.is_set():
                        return
                    self._chunk()
        except BaseException as exc:    # noqa: BLE001 - raised again on the executor's thread
            self.error = exc
            self._wake()


def exclusive(method):
    """A node callback that runs with its ``stepping``'s lock (never beside a chunk)."""
    @functools.wraps(method)
    def locked(self, *args):
        return self.stepping.run_exclusive(lambda: method(self, *args))
    return locked
