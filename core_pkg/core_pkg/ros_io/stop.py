"""SIGINT / SIGTERM as a flag the main loop reads: rclpy's own handlers shut the context down
while callbacks may still run (a timer then publishes on an invalid context: the "[FATAL]
Exception in 'timers' callback" of a Ctrl-C); with this flag the loop stops spinning first,
then the node is destroyed and the context shut down, in that order."""
from __future__ import annotations

import os
import select
import signal
from typing import Optional


class StopFlag:
    """Set by a signal handler, waited on by the main loop, without locks.

    threading.Event cannot be set from a signal handler: the handler runs in the main thread,
    and if the signal lands while that thread holds the Event's internal lock (inside
    ``wait()``), ``set()`` blocks on that lock forever. Here ``set()`` only assigns a bool and
    writes a byte to a pipe, and ``wait()`` is a ``select`` on that pipe.
    """

    def __init__(self) -> None:
        self._set = False
        self._read_fd, self._write_fd = os.pipe()
        os.set_blocking(self._write_fd, False)

    def set(self) -> None:
        self._set = True
        try:
            os.write(self._write_fd, b'x')
        except BlockingIOError:   # pipe full: already woken many times
            pass

    def is_set(self) -> bool:
        return self._set

    def wait(self, timeout: Optional[float] = None) -> bool:
        """True once set; False if `timeout` seconds pass first (None: no limit)."""
        while not self._set:
            try:
                select.select([self._read_fd], [], [], timeout)
            except InterruptedError:
                pass
            if timeout is not None:
                break
        return self._set


def install_stop_handlers() -> StopFlag:
    """SIGINT and SIGTERM set the returned flag (with rclpy initialised without its own
    handlers: ``SignalHandlerOptions.NO``), so the process ends its loop, then its node, then
    the context."""
    stop = StopFlag()

    def handler(signum, frame):
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop
