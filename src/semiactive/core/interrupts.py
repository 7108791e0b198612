"""Worker processes that leave a terminal's Ctrl-C to the command that started them.

Ctrl-C sends SIGINT to every process of the terminal's foreground process group: the command
and its worker processes. A worker that takes it dies with a ``KeyboardInterrupt`` traceback
of its own while the command shuts down. So the workers do not take it: they are started
with SIGINT blocked (:func:`sigint_blocked`) and ignore it (:func:`ignore_sigint`, a process
pool's initializer); the command gets the Ctrl-C and ends them.
"""

from __future__ import annotations

import contextlib
import signal

__all__ = ["ignore_sigint", "sigint_blocked"]


@contextlib.contextmanager
def sigint_blocked(spawn: bool = True):
    """SIGINT blocked in this thread meanwhile, and so for good in the threads and processes
    started meanwhile, which inherit the mask (a forked process, and a spawned one across
    ``exec``), and in the threads and processes those start later. A SIGINT meanwhile is
    delivered when the block ends. No-op where there is no ``pthread_sigmask`` (Windows).

    ``spawn``: processes will be started by multiprocessing's ``spawn`` (or ``forkserver``):
    its resource tracker is started first, since starting it unblocks SIGINT in the thread
    that starts it, which would otherwise be the first spawn's (``fork`` does not use it)."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    if spawn:
        from multiprocessing import resource_tracker

        resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def ignore_sigint() -> None:
    """Ignore SIGINT in this process (a worker process's initializer: a SIGINT left pending by
    :func:`sigint_blocked` is then discarded too)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
