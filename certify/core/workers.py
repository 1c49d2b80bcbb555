"""Local worker processes that never outlive the run that started them.

:class:`LocalPool` keeps forked processes for many ``map`` calls (the function is pickled by reference,
the items and results by value); :func:`fork_map` forks for one map, and its task, inherited through fork,
may be a closure. Each worker

- asks the kernel to send it ``SIGTERM`` when its parent dies (Linux ``prctl(PR_SET_PDEATHSIG)``), and
  also watches its parent itself, exiting within half a second once the parent is gone (other systems,
  or a parent killed between fork and ``prctl``);
- ignores ``SIGINT``: Ctrl-C reaches the whole process group, and it is the parent's to handle;
- dies at once on ``SIGTERM`` and ``SIGHUP`` (the default action, not the parent's :func:`exit_on_signals`
  handlers it inherited through fork, which would unwind the task and report into a closed pipe).

The parent shuts the pool down on every way out of the ``with`` block, including exceptions and the
``SystemExit`` that :func:`exit_on_signals` raises for ``SIGTERM`` and ``SIGHUP``, and terminates workers
that are still busy, so nothing keeps computing after the run ends.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from multiprocessing import connection
from typing import Protocol

from controllers.validation import InvalidParameterError

__all__ = ["Engine", "LocalPool", "Stopped", "WorkerLost", "exit_on_signals", "fork_map", "serial_map"]

_PR_SET_PDEATHSIG = 1


def serial_map(fn: Callable, items: Iterable) -> Iterator:
    """``map`` in this process: the executor of a run with one worker."""
    return map(fn, items)


class Engine(Protocol):
    """Where a run's tasks are evaluated: this :class:`LocalPool`, or a Dask cluster
    (:class:`certify.core.dask_engine.DaskEngine`). The one who opens an engine closes it (``with``)."""

    @property
    def workers(self) -> int: ...

    def map(self, fn: Callable, items: Iterable) -> Iterator:
        """``fn`` on each item, the results in the order of ``items``."""
        ...

    def describe(self) -> dict:
        """The engine for the JSON: ``engine`` (``local`` or ``dask``), ``workers`` and what else locates it."""
        ...

    def close(self) -> None: ...

    def __enter__(self) -> Engine: ...

    def __exit__(self, *exc) -> None: ...


def _die_with(parent: int) -> None:
    """Worker initialiser: exit when ``parent`` is gone (see the module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for sig in (signal.SIGTERM, signal.SIGHUP):  # not the parent's SystemExit handlers: terminate means die now
        signal.signal(sig, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except OSError:
            pass

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, daemon=True).start()


class WorkerLost(RuntimeError):
    """A worker process ended without answering (killed from outside, or out of memory)."""


def _serve(conn, parent: int) -> None:
    """Worker loop of :class:`LocalPool`: ``(fn, i, item)`` in, ``(i, ok, fn(item) or the exception)`` out."""
    _die_with(parent)
    while True:
        try:
            message = conn.recv()
        except EOFError:
            return
        if message is None:
            return
        fn, i, item = message
        try:
            answer = (i, True, fn(item))
        except Exception as exc:  # re-raised in the parent
            answer = (i, False, exc)
        conn.send(answer)


class LocalPool:
    """``workers`` forked processes with an ordered ``map``; a context manager that always cleans up.

    Each worker takes the next item as soon as it is free. Anything that goes wrong during a ``map``
    (a task's exception, Ctrl-C, a lost worker) closes the pool: the workers would otherwise be left
    with answers nobody reads.
    """

    def __init__(self, workers: int):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InvalidParameterError(f"`workers` must be a positive integer, got {workers!r}.")
        if "fork" not in multiprocessing.get_all_start_methods():
            raise InvalidParameterError("`workers` > 1 needs the fork start method, unavailable on this platform.")
        self.workers = workers
        context = multiprocessing.get_context("fork")
        self._procs: list = []
        for _ in range(workers):
            here, there = context.Pipe()
            p = context.Process(target=_serve, args=(there, os.getpid()), daemon=True)
            p.start()
            there.close()
            self._procs.append((p, here))

    def map(self, fn: Callable, items: Iterable) -> Iterator:
        """``map(fn, items)`` over the workers; ``fn`` and the items are pickled (``fn`` by reference)."""
        if not self._procs:
            raise InvalidParameterError("this pool is closed.")
        queue = iter(enumerate(items))
        results, busy = {}, {}

        def feed(conn) -> None:
            task = next(queue, None)
            if task is not None:
                conn.send((fn, *task))
                busy[conn] = task[0]

        try:
            for _, conn in self._procs:
                feed(conn)
            while busy:
                for conn in connection.wait(list(busy)):
                    try:
                        i, ok, value = conn.recv()
                    except EOFError:
                        raise WorkerLost(f"a worker ended while computing item {busy[conn]}.") from None
                    del busy[conn]
                    if not ok:
                        raise value
                    results[i] = value
                    feed(conn)
        except BaseException:
            self.close()
            raise
        return iter([results[i] for i in range(len(results))])

    def describe(self) -> dict:
        return dict(engine="local", workers=self.workers)

    def close(self) -> None:
        """Stop the workers now, busy or not."""
        procs, self._procs = self._procs, []
        for p, _ in procs:
            if p.is_alive():
                p.terminate()
        for p, conn in procs:
            p.join(timeout=2)
            conn.close()

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _fork_worker(task: Callable, indices: range, send, parent: int) -> None:
    _die_with(parent)
    for i in indices:
        try:
            send.send((i, True, task(i)))
        except BaseException as exc:  # reported to the parent, which re-raises it
            send.send((i, False, exc))
            break
    send.close()


def fork_map(task: Callable[[int], object], count: int, workers: int, done: Callable | None = None) -> list:
    """``[task(i) for i in range(count)]`` over up to ``workers`` forked processes (indices dealt round-robin).

    ``task`` is inherited through fork, so it may be a closure; only its results travel (pickled).
    ``done(i, result)``, if given, is called in this process as each result arrives. The workers die with
    this process (module docstring), and are terminated if anything goes wrong here.
    """
    if workers == 1 or count <= 1:
        results = []
        for i in range(count):
            results.append(task(i))
            if done is not None:
                done(i, results[-1])
        return results
    context = multiprocessing.get_context("fork")
    procs, results, pending = [], [None] * count, {}
    try:
        for w in range(min(workers, count)):
            recv, send = context.Pipe(duplex=False)
            p = context.Process(
                target=_fork_worker, args=(task, range(w, count, workers), send, os.getpid()), daemon=True
            )
            p.start()
            send.close()
            procs.append((p, recv))
            pending[recv] = len(range(w, count, workers))
        while pending:
            for recv in connection.wait(list(pending)):
                i, ok, value = recv.recv()
                if not ok:
                    raise value
                results[i] = value
                if done is not None:
                    done(i, value)
                pending[recv] -= 1
                if not pending[recv]:
                    del pending[recv]
    finally:
        for p, recv in procs:
            if p.is_alive():
                p.terminate()
            p.join(timeout=2)
            recv.close()
    return results


class Stopped(SystemExit):
    """The run was stopped by a signal (``SIGTERM``, ``SIGHUP``): exit code ``128 + signum``."""

    def __init__(self, signum: int):
        super().__init__(128 + signum)
        self.signal = signal.Signals(signum).name


def exit_on_signals() -> None:
    """Turn ``SIGTERM`` and ``SIGHUP`` into :class:`Stopped` (a ``SystemExit``) in this (main) process, so that
    ``finally`` blocks and context managers run: worker pools stop, checkpoints are written, partial outputs are
    removed."""

    def handler(signum, frame):
        raise Stopped(signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, handler)
