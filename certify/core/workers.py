"""Local worker processes that never outlive the run that started them.

:class:`LocalPool` forks ``workers`` processes (fork: the work and what it closes over need not be
picklable, only each task's arguments and results). Each worker

- asks the kernel to send it ``SIGTERM`` when its parent dies (Linux ``prctl(PR_SET_PDEATHSIG)``), and
  also watches its parent itself, exiting within half a second once the parent is gone (other systems,
  or a parent killed between fork and ``prctl``);
- ignores ``SIGINT``: Ctrl-C reaches the whole process group, and it is the parent's to handle.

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
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import connection
from typing import Protocol

__all__ = ["Engine", "LocalPool", "exit_on_signals", "fork_map", "serial_map"]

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


class LocalPool:
    """``workers`` forked processes with an ordered ``map``; a context manager that always cleans up."""

    def __init__(self, workers: int):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"`workers` must be a positive integer, got {workers!r}.")
        if "fork" not in multiprocessing.get_all_start_methods():
            raise ValueError("`workers` > 1 needs the fork start method, unavailable on this platform.")
        self.workers = workers
        self._pool = ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("fork"), initializer=_die_with, initargs=(os.getpid(),)
        )

    def map(self, fn: Callable, items: Iterable) -> Iterator:
        return self._pool.map(fn, items)

    def describe(self) -> dict:
        return dict(engine="local", workers=self.workers)

    def close(self) -> None:
        """Stop the workers now: pending tasks are cancelled and the workers terminated first (a worker that
        saw its queue closed under it would report the broken pipe)."""
        processes = list(getattr(self._pool, "_processes", {}).values())
        for p in processes:
            if p.is_alive():
                p.terminate()
        for p in processes:
            p.join(timeout=2)
        self._pool.shutdown(wait=False, cancel_futures=True)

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


def exit_on_signals() -> None:
    """Turn ``SIGTERM`` and ``SIGHUP`` into ``SystemExit`` in this (main) process, so that ``finally`` blocks and
    context managers run: worker pools stop, checkpoints are written, partial outputs are removed."""

    def handler(signum, frame):
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, handler)
