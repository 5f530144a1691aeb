"""The Dask cluster of ``voltarm sweep`` and ``voltarm tune``: a local one on this machine only,
or one of the user's, connected to and closed without noise.

The local cluster's scheduler, workers and nannies listen on 127.0.0.1
(:data:`voltarm.listen.LOOPBACK`) and it has no dashboard: nothing of a study answers on the
machine's network addresses. The scheduler's small HTTP server (health and metrics routes, no
dashboard) takes a free loopback port rather than 8787, so a second study on the machine does
not print distributed's "Port 8787 is already in use" warning. Distributed's own log lines
(a worker's heartbeat failing while the cluster closes, a task cancelled at Ctrl-C) are
silenced in the command's process and in the workers: a point that fails is recorded as failed
with its reason by the study, and a study stopped by Ctrl-C or SIGTERM says so in one line.

:func:`connected` holds Ctrl-C and SIGTERM while the cluster starts and while it closes (they
act right after): a signal in the middle of either used to leave a half-built cluster for
distributed's ``close_clusters`` at exit, which printed a traceback.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from typing import Any

from voltarm.errors import ConfigError
from voltarm.listen import LOOPBACK


def local_cluster(workers: int | None) -> Any:
    """A local Dask cluster of ``workers`` single-threaded worker processes (default: one per
    core), listening on loopback only, without a dashboard and without distributed's log
    lines."""
    from dask.distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host=LOOPBACK,
                        dashboard_address=None, silence_logs=logging.CRITICAL,
                        scheduler_kwargs={"dashboard_address": f"{LOOPBACK}:0"})  # fmt: skip


def connect(scheduler: str | None, workers: int | None) -> tuple[Any, Any]:
    """A client of the scheduler at ``scheduler`` (5 s to connect), or of a new local cluster
    of ``workers`` processes; returns ``(client, cluster or None)``.

    Raises:
        ConfigError: The scheduler cannot be reached (in one line, with what to give).
    """
    from dask.distributed import Client

    if scheduler is None:
        cluster = local_cluster(workers)
        try:
            return Client(cluster), cluster
        except BaseException:
            cluster.close()
            raise
    try:
        return Client(scheduler, timeout=5), None
    except Exception as exc:  # OSError, TimeoutError, ValueError of a garbage address, ...
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(
            f"--scheduler {scheduler!r}: cannot reach a Dask scheduler there ({reason}); give "
            "its address as tcp://HOST:PORT, or leave --scheduler out for a local cluster"
        ) from None


def close(client: Any, cluster: Any) -> None:
    """Close a client and its local cluster (if any), quietly."""
    with contextlib.suppress(Exception):
        client.close()
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close()


@contextlib.contextmanager
def connected(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """:func:`connect` for the block, then :func:`close`; Ctrl-C and SIGTERM are held while
    the cluster starts and while it closes, and act right after (the cluster closed)."""
    from voltarm.interrupts import held

    parts: list[Any] = []
    try:
        with held():
            parts.extend(connect(scheduler, workers))
        yield parts[0]
    finally:
        if parts:
            with held():
                close(*parts)
