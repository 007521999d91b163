"""Fixtures of the batch tests (studies, sweeps): the two-mass scenario file, and a real
dask.distributed LocalCluster (2 worker processes, 1 thread each) shared by the tests of
a module (they hand its address to the study as ``scheduler``)."""
from __future__ import annotations

import pytest
import yaml

from tests.helpers.fmus.two_mass import TwoMassParameters
from tests.helpers.two_mass_harness import CONNECTIONS


@pytest.fixture(scope="module")
def two_mass(tmp_path_factory, study_fmus):
    """The two-mass scenario (Jacobi, 1 ms, 3.2 s), written as a file."""
    p = TwoMassParameters()
    folder = tmp_path_factory.mktemp("two_mass")
    unit = lambda m, k, x0: {"fmu": str(study_fmus["mass"]), "parameters": {  # noqa: E731
        "m": m, "k": k, "c": p.c1, "kc": p.kc, "dc": p.dc, "x0": x0}}
    data = {"name": "two_mass", "units": {"m1": unit(p.m1, p.k1, p.x1_0), "m2": unit(p.m2, p.k2, p.x2_0)},
            "connections": CONNECTIONS, "algorithm": "jacobi", "start": 0.0, "stop": 3.2, "step": 0.001,
            "recording": {"variables": ["m1.x", "m2.x"]}, "output": str(folder / "out")}
    path = folder / "two_mass.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture(scope="module")
def dask_cluster():
    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                           memory_limit=0, silence_logs=40)
    yield cluster
    cluster.close()
