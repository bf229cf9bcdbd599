"""What the master reports: :class:`CoSimulationError`, the FMI status names, and the
signals that turn a failing status into the interrupt it is."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

__all__ = ["STATUS_NAMES", "CoSimulationError"]

STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")


class CoSimulationError(RuntimeError):
    """An FMU returned a status worse than warning, or could not be loaded.

    ``infrastructure`` is true when the FMU could not be loaded or instantiated (a missing,
    corrupt or altered file, the loader, the disk): the run's inputs are not the cause.
    """

    def __init__(self, message, infrastructure=False):
        super().__init__(message)
        self.infrastructure = infrastructure

#: Signals received during :func:`co_simulate` (see :func:`_watch_signals`).
_SIGNALS_SEEN = []


def _status_name(status):
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"illegal ({status})"



@contextmanager
def _watch_signals():
    """Note SIGINT and SIGTERM before their handler runs (main thread only).

    The handler's KeyboardInterrupt is raised in whatever Python code runs when the signal
    arrives, often inside an FMU's callback, where pythonfmu turns it into an fmi2Fatal or
    fmi2Discard status (sometimes with no message at all). A failing status seen after such
    a signal is then reported as the interrupt it is.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}

    def noting(signum, frame):
        _SIGNALS_SEEN.append(signum)
        handler = previous.get(signum)
        if callable(handler):
            return handler(signum, frame)
        raise KeyboardInterrupt

    for signum in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(signum)
        if signum == signal.SIGTERM and not callable(handler):
            continue  # SIGTERM keeps its default (it ends the process) unless handled
        previous[signum] = handler
        signal.signal(signum, noting)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _SIGNALS_SEEN.clear()
