"""The Dask engine: a cluster to run on, and many independent tasks with their rows collected.

Without a scheduler address ``open_client`` starts a ``distributed.LocalCluster`` (processes,
one single-threaded worker per core) and stops it at the end; with one it connects to an
existing cluster (``dask scheduler`` / ``dask worker``, dask-jobqueue on SLURM). Tasks are
futures with retries; a task whose worker dies is rescheduled on another by the scheduler, and
its row arrives once (one future per index), so a lost worker loses no run and doubles none.

What the engine adds to the runs is kept small: the workers are warmed once each (a
``WorkerPlugin`` that imports the simulate/replay stacks before the first task, also on a
worker that joins or restarts later), every task is submitted in one ``client.map`` call, and
rows stream back as they finish (``as_completed`` with their results, in batches), the client
doing nothing per row but hand it on.
"""

from __future__ import annotations

import asyncio
import importlib
import logging
import os
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import dask
from distributed import Client, LocalCluster, as_completed
from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import UsageError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EngineConfig:
    """retries: how often a task that raised is tried again (a run's own failure never raises,
    ``run.RUN_FAILURES``: this covers the infrastructure, e.g. a lost worker, and coding errors,
    which still end as a failed row). connect_timeout_s: how long to wait for an existing
    scheduler before giving up (s)."""

    retries: int = 2
    connect_timeout_s: float = 20.0


QUIET_CLUSTER = {
    # the statistical profiler samples the running task every 10 ms: CPU taken from every run
    "distributed.worker.profile.enabled": False,
    # event-loop health checks every 20 ms in each process: only a diagnostic
    "distributed.admin.tick.interval": "1s",
    # the dashboard's CPU / memory / disk samples every 0.5 s: no dashboard here
    "distributed.admin.system-monitor.interval": "5s",
    # memory thresholds checked every 0.1 s: a run's memory changes over seconds
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask settings of the LocalCluster that cut what an idle cluster burns from about 0.05 to
0.012 of a core (2 workers, measured) and the CPU a worker spends beside a running task to a
quarter; an existing cluster takes them from its own environment
(``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False`` ...)."""


class WarmUp(WorkerPlugin):
    """Imports ``modules`` once in each worker before it takes tasks (in a thread, so the
    worker's event loop keeps answering the scheduler). A module that fails to import is logged
    and skipped: the first run then pays that import itself, with the same results."""

    name = "sdanc-warm-up"

    def __init__(self, modules: Sequence[str]) -> None:
        self.modules = tuple(modules)

    async def setup(self, worker) -> None:
        await asyncio.get_running_loop().run_in_executor(None, self._import)

    def _import(self) -> None:
        for name in self.modules:
            try:
                importlib.import_module(name)
            except ImportError:  # an optional stack absent: the first run reports it instead
                log.exception("worker warm-up: cannot import %s", name)


@contextmanager
def open_client(scheduler: str | None, workers: int | None,
                config: EngineConfig = EngineConfig()) -> Iterator[Client]:
    """A Dask client on ``scheduler`` (an address) or on a new LocalCluster of ``workers``."""
    if scheduler:
        try:
            client = Client(scheduler, timeout=f"{config.connect_timeout_s}s")
        except OSError as exc:
            raise UsageError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    with dask.config.set(QUIET_CLUSTER), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                         dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


def run_tasks(
    client: Client,
    fn: Callable[..., dict[str, Any]],
    calls: Sequence[tuple[int, tuple[Any, ...]]],
    on_row: Callable[[dict[str, Any]], None],
    on_error: Callable[[int, BaseException], dict[str, Any]],
    config: EngineConfig = EngineConfig(),
    warm: Sequence[str] = (),
) -> None:
    """Submit ``fn(*args)`` for each ``(index, args)``; call ``on_row`` with each row as it
    finishes (or with ``on_error(index, exc)`` for a task that failed every try). The modules
    ``warm`` are imported once per worker first (``WarmUp``). On an interruption
    (KeyboardInterrupt) the pending futures are cancelled and it re-raises."""
    if not calls:
        return
    if warm:
        client.register_plugin(WarmUp(warm))
    token = uuid.uuid4().hex[:8]
    indices = [index for index, _ in calls]
    columns = list(zip(*(args for _, args in calls), strict=True))
    futures = client.map(fn, *columns, key=[f"sdanc-run-{i}-{token}" for i in indices],
                         retries=config.retries, pure=False)
    index_of = {fut.key: i for fut, i in zip(futures, indices, strict=True)}
    done = as_completed(futures, with_results=True, raise_errors=False)
    try:
        for batch in done.batches():
            for fut, result in batch:
                if fut.status == "finished":
                    row = result
                else:  # every try failed: the task's exception (its type, value, traceback)
                    row = on_error(index_of[fut.key], fut.exception())
                fut.release()
                on_row(row)
    finally:
        client.cancel([f for f in futures if not f.done()])
