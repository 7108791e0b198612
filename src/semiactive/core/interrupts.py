"""Worker processes that leave a terminal's Ctrl-C to the command that started them.

Ctrl-C sends SIGINT to every process of the terminal's foreground process group: the command
and its worker processes. A worker that takes it dies with a ``KeyboardInterrupt`` traceback
of its own while the command shuts down. So the workers do not take it: they are started
with SIGINT blocked (:func:`sigint_blocked`) and ignore it (:func:`ignore_sigint`, a process
pool's initializer); the command gets the Ctrl-C and ends them.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import signal

__all__ = ["WorkerPool", "end_workers", "ignore_sigint", "sigint_blocked", "usable_cores",
           "worker_pool"]  # fmt: skip


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one, else the
    machine's count; at least 1): the default number of worker processes."""
    import os

    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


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


def _start_worker(initializer, initargs) -> None:
    ignore_sigint()
    if initializer is not None:
        initializer(*initargs)


class WorkerPool:
    """A process pool whose workers leave Ctrl-C to this process (see :func:`worker_pool`)."""

    def __init__(self, pool: cf.ProcessPoolExecutor, spawn: bool) -> None:
        self.pool, self.spawn = pool, spawn

    def submit(self, fn, /, *args) -> cf.Future:
        """``pool.submit(fn, *args)``; a worker it starts ignores SIGINT from its start."""
        with sigint_blocked(spawn=self.spawn):
            return self.pool.submit(fn, *args)


@contextlib.contextmanager
def worker_pool(workers: int, initializer=None, initargs: tuple = ()):
    """A :class:`WorkerPool` of ``workers`` processes (``fork`` where there is one, so that a
    script without a ``__main__`` guard works; else ``spawn``), each running
    ``initializer(*initargs)`` first. Leave it when every task's result is in; left by an
    exception or an interrupt, its workers are ended in the middle of their tasks
    (:func:`end_workers`) and reaped."""
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                  initializer=_start_worker,
                                  initargs=(initializer, initargs))  # fmt: skip
    finished = False
    try:
        yield WorkerPool(pool, ctx.get_start_method() != "fork")
        finished = True
    finally:
        if not finished:  # interrupted or failed: tasks may still be running
            end_workers(pool)
        pool.shutdown(wait=not finished, cancel_futures=True)


def end_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Terminate the pool's worker processes (SIGTERM) in the middle of their tasks: they
    ignore SIGINT, and a task may last a minute. (``terminate_workers`` from Python 3.14 on;
    before, the pool's own table of its processes.)"""
    stop = getattr(pool, "terminate_workers", None)
    if stop is not None:
        stop()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
