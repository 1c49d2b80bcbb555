"""A Dask cluster as the engine of a run (``--dask ADDRESS``; docs/cluster.md).

``ADDRESS`` is ``local`` (a ``LocalCluster`` of one worker process per core), ``local:N`` (``N`` worker
processes), both started and closed by the tool on 127.0.0.1, or ``tcp://HOST:PORT``, the scheduler of a
running cluster (``dask scheduler``, ``dask worker``).

:class:`DaskEngine` has the interface of :class:`certify.core.workers.LocalPool`: a context manager,
``map(fn, items)`` with the results in the order of ``items``, ``workers`` and ``describe()``. ``map``
submits one Dask task per item and gathers the results as they complete (``as_completed``); its callers change
their state only once every result is back (:func:`certify.rigorous.optimise.minimise`), so a worker lost
mid-task loses nothing: the scheduler runs the task again on another worker. A scheduler that stops
answering (connection lost, or no reply to a check within ``timeout`` seconds) ends ``map`` with
:class:`EngineLost`, never a hang; the caller's interruption path (a checkpoint) then runs.

``distributed`` is an optional dependency (the ``dask`` extra), imported only when an engine is opened.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
from collections.abc import Callable, Iterable, Iterator

__all__ = ["DaskEngine", "EngineError", "EngineLost", "check_address", "dask_engine"]

_LOCAL = re.compile(r"local(?::(\d+))?")
_TCP = re.compile(r"tcp://([A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):(\d{1,5})")
ADDRESSES = "local, local:N (N >= 1 worker processes) or tcp://HOST:PORT"


class EngineError(RuntimeError):
    """The engine could not be used (not installed, no scheduler at the address, no worker): one line."""


class EngineLost(EngineError):
    """The scheduler stopped answering during a run."""


def check_address(address: str) -> str:
    """``address`` if it is ``local``, ``local:N`` or ``tcp://HOST:PORT`` (module docstring), else ``ValueError``."""
    local, tcp = _LOCAL.fullmatch(address), _TCP.fullmatch(address)
    if local and (local.group(1) is None or int(local.group(1)) >= 1):
        return address
    if tcp and 1 <= int(tcp.group(2)) <= 65535:
        return address
    raise ValueError(f"must be {ADDRESSES}, got {address!r}")


@contextlib.contextmanager
def _quiet(prefixes: tuple = ("distributed", "tornado", "asyncio")):
    """Silence the log lines of ``distributed`` (and of the event loop under it) in this process while the
    engine is open: a lost scheduler is reported in one line, by the caller."""
    names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] in prefixes] + list(prefixes)
    loggers = [logging.getLogger(n) for n in dict.fromkeys(names)]
    levels = [log.level for log in loggers]
    for log in loggers:
        log.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for log, level in zip(loggers, levels):
            log.setLevel(level)


class DaskEngine:
    """Tasks on the workers of a Dask cluster; see the module docstring.

    ``timeout``: seconds to reach the scheduler (and for it to answer a check while tasks run);
    ``poll``: seconds without a finished task after which the scheduler is checked.
    """

    def __init__(self, address: str, *, timeout: float = 5.0, poll: float = 2.0):
        check_address(address)
        try:
            import distributed
        except ImportError:
            raise EngineError("`--dask` needs the optional package distributed: pip install 'hostcert[dask]'") from None
        self.address, self.timeout, self.poll = address, timeout, poll
        self._distributed = distributed
        self._cluster = self._client = None
        self._logs = contextlib.ExitStack()
        self._logs.enter_context(_quiet())
        try:
            self._connect(address)
        except BaseException:
            self.close()
            raise
        self._workers = len(self._identity()["workers"])

    def _identity(self) -> dict:
        """The scheduler's identity (its workers among it), or :class:`EngineLost` without an answer within
        ``timeout`` seconds."""
        client = self._client
        try:
            return client.sync(client.scheduler.identity, n_workers=-1, callback_timeout=self.timeout)
        except Exception:
            raise EngineLost(f"`--dask` {self.address}: the scheduler stopped answering") from None

    @property
    def workers(self) -> int:
        """The workers the scheduler has now (the last count known, if it does not answer)."""
        with contextlib.suppress(EngineLost):
            self._workers = len(self._identity()["workers"])
        return self._workers

    def _connect(self, address: str) -> None:
        distributed = self._distributed
        local = _LOCAL.fullmatch(address)
        if local:
            n = int(local.group(1) or os.cpu_count() or 1)
            self._cluster = distributed.LocalCluster(
                n_workers=n,
                threads_per_worker=1,  # the batch step is numpy-bound and holds the GIL
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                scheduler_kwargs=dict(dashboard_address="127.0.0.1:0"),  # its HTTP routes: any free port (no warning)
                silence_logs=logging.CRITICAL,
            )
            self._client = distributed.Client(self._cluster, timeout=self.timeout, set_as_default=False)
            return
        try:
            self._client = distributed.Client(address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError):
            raise EngineError(f"`--dask` {address}: no scheduler answered within {self.timeout:g} s") from None
        try:
            self._client.wait_for_workers(1, timeout=self.timeout)
        except (OSError, TimeoutError):
            raise EngineError(f"`--dask` {address}: the scheduler has no worker after {self.timeout:g} s") from None

    def describe(self) -> dict:
        """The engine for the JSON: ``engine``, ``cluster`` (``local``: started by the tool; ``remote``), the
        scheduler's address and the number of workers."""
        cluster = "local" if self._cluster is not None else "remote"
        return dict(engine="dask", cluster=cluster, scheduler=self._client.scheduler.address, workers=self.workers)

    def map(self, fn: Callable, items: Iterable) -> Iterator:
        """``fn`` on each item, on the cluster (``fn`` and the items are pickled with cloudpickle, so ``fn`` may
        be a closure); the results in the order of ``items``. Raises the first task error, or
        :class:`EngineLost`."""
        futures = self._client.map(fn, list(items), pure=False)
        try:
            yield from self._gather(futures)
        finally:
            for f in futures:
                f.release()

    def _gather(self, futures: list) -> Iterator:
        distributed = self._distributed
        slot = {f.key: i for i, f in enumerate(futures)}
        results, ready, remaining = [None] * len(futures), [False] * len(futures), list(futures)
        yielded = 0
        while remaining:
            done = distributed.as_completed(remaining, loop=self._client.loop, timeout=self.poll)
            try:
                while not done.is_empty():
                    batch = done.next_batch(block=True)
                    for f, value in zip(batch, self._results(batch)):
                        results[slot[f.key]], ready[slot[f.key]] = value, True
                    while yielded < len(results) and ready[yielded]:
                        yield results[yielded]
                        results[yielded] = None
                        yielded += 1
            except TimeoutError:
                self._check_alive()
            remaining = [f for f in remaining if not ready[slot[f.key]]]

    def _check_alive(self) -> None:
        """:class:`EngineLost` if the scheduler does not answer, or has had no worker for ``timeout`` seconds
        (its tasks would wait for ever)."""
        if self._identity()["workers"]:
            return
        try:
            self._client.wait_for_workers(1, timeout=self.timeout)
        except (OSError, TimeoutError):
            raise EngineLost(f"`--dask` {self.address}: no worker left for {self.timeout:g} s") from None

    def _results(self, batch: list) -> list:
        if any(f.status == "cancelled" for f in batch):
            raise EngineLost(f"`--dask` {self.address}: the connection to the scheduler was lost")
        try:
            return self._client.gather(batch)
        except self._distributed.client.FutureCancelledError:
            raise EngineLost(f"`--dask` {self.address}: the connection to the scheduler was lost") from None
        except self._distributed.KilledWorker:
            raise EngineLost(
                f"`--dask` {self.address}: a task's workers died too often (distributed.scheduler.allowed-failures)"
            ) from None

    def close(self) -> None:
        """Close the client, and the cluster if the engine started it; quick even when the scheduler is gone."""
        with contextlib.suppress(Exception):
            if self._client is not None:
                self._client.close(timeout=self.timeout)
        with contextlib.suppress(Exception):
            if self._cluster is not None:
                self._cluster.close(timeout=self.timeout)
        self._logs.close()

    def __enter__(self) -> DaskEngine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def dask_engine(address: str, *, timeout: float = 5.0) -> DaskEngine:
    """The engine of a ``--dask`` ``address`` (module docstring); :class:`EngineError` if it cannot be opened."""
    return DaskEngine(address, timeout=timeout)
