"""The Dask engine: a cluster to run on, and many independent tasks with their rows collected.

Without a scheduler address ``open_client`` starts a ``distributed.LocalCluster`` (processes,
one single-threaded worker per core) and stops it at the end; with one it connects to an
existing cluster (``dask scheduler`` / ``dask worker``, dask-jobqueue on SLURM). Tasks are
futures with retries; a task whose worker dies is rescheduled on another by the scheduler, and
its row arrives once (one future per index), so a lost worker loses no run and doubles none.
"""

from __future__ import annotations

import logging
import os
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from distributed import Client, LocalCluster, as_completed

from ..errors import UsageError


@dataclass(frozen=True)
class EngineConfig:
    """retries: how often a task that raised is tried again (a run's own failure never raises:
    this covers the infrastructure, e.g. a full scratch disk). connect_timeout_s: how long to
    wait for an existing scheduler before giving up (s)."""

    retries: int = 2
    connect_timeout_s: float = 20.0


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
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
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
) -> None:
    """Submit ``fn(*args)`` for each ``(index, args)``; call ``on_row`` with each row as it
    finishes (or with ``on_error(index, exc)`` for a task that failed every try). On an
    interruption (KeyboardInterrupt) the pending futures are cancelled and it re-raises."""
    token = uuid.uuid4().hex[:8]
    index_of = {}
    futures = []
    for index, args in calls:
        fut = client.submit(fn, *args, key=f"sdanc-run-{index}-{token}", retries=config.retries,
                            pure=False)
        index_of[fut.key] = index
        futures.append(fut)
    done = as_completed(futures)
    try:
        for fut in done:
            if fut.status == "finished":
                row = fut.result()
            else:
                row = on_error(index_of[fut.key], fut.exception())
            fut.release()
            on_row(row)
    finally:
        client.cancel([f for f in futures if not f.done()])
