"""A real dask.distributed LocalCluster (2 worker processes, 1 thread each) shared by the
study tests of a module; tests hand its address to the study as ``scheduler``."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def dask_cluster():
    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                           memory_limit=0, silence_logs=40)
    yield cluster
    cluster.close()
