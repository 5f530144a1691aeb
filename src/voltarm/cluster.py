"""The local Dask cluster of ``voltarm sweep`` and ``voltarm tune``: on this machine only.

Its scheduler, workers and nannies listen on 127.0.0.1 (:data:`voltarm.listen.LOOPBACK`), it
has no dashboard (the scheduler's plain HTTP routes are on a free loopback port): nothing of a
study answers on the machine's network addresses. A cluster of
one's own (with its dashboard) is given with ``--scheduler ADDRESS``.
"""

from __future__ import annotations

import os
from typing import Any

from voltarm.listen import LOOPBACK


def local_cluster(workers: int | None) -> Any:
    """A local Dask cluster of ``workers`` single-threaded worker processes (default: one per
    core), listening on loopback only, without a dashboard."""
    from dask.distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    # dashboard_address=None leaves the dashboard out, but the scheduler still serves its few
    # plain HTTP routes (health, metrics) on a default port, 8787, and two clusters at once
    # warn about it: a free port on loopback instead
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host=LOOPBACK,
                        dashboard_address=None,
                        scheduler_kwargs={"dashboard_address": f"{LOOPBACK}:0"})  # fmt: skip
