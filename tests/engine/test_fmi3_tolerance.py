"""Solver tolerance: the FMU's DefaultExperiment tolerance by default, a scenario's
``tolerance:`` for all units, ``units.<name>.tolerance`` per unit; reported per unit.

euler_tol (FMI 2.0, tests/helpers/c/euler_tol.c) and fmi3_dahlquist (FMI 3.0) both
integrate x' = lambda x by explicit Euler with n = ceil(h / tolerance) substeps per
communication step h, so x(t_k) = x0 (1 + lambda h / n)^(n k) for each tolerance.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from master.engine import scenario
from master.engine.scenario import ScenarioError
from tests.helpers import build_c_test_fmu, run_recorded
from tests.helpers.fmi3_fmus import build_fmi3_fmu

H, LAM, X0 = 0.1, -2.0, 1.0


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tolerance_fmus")
    build_c_test_fmu("euler_tol", folder)
    build_fmi3_fmu("fmi3_dahlquist", folder)
    return folder


def scenario_file(folder, fmus, **top):
    units = {"e2": {"fmu": str(fmus / "euler_tol.fmu"), "parameters": {"lambda": LAM, "x0": X0}},
             "e3": {"fmu": str(fmus / "fmi3_dahlquist.fmu"), "parameters": {"lambda": LAM, "x0": X0}}}
    for name, tol in top.pop("per_unit", {}).items():
        units[name]["tolerance"] = tol
    data = {"units": units, "stop": 1.0, "step": H, "output": "out",
            "recording": {"variables": ["e2.x", "e2.tol_used", "e2.n_sub", "e3.x", "e3.tol_used", "e3.n_sub"]}, **top}
    path = folder / "tol.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run(path):
    result, report, columns = run_recorded(path)
    assert result.status == "ok", result.failure
    return report, columns


def expected(tol):
    n = max(1, math.ceil(H / tol - 1e-9))
    return n, X0 * (1 + LAM * H / n) ** (n * np.arange(11))


@pytest.mark.parametrize("top, per_unit, tol2, tol3, source2, source3", [
    ({}, {}, 0.05, 0.05, "fmu", "fmu"),                                  # DefaultExperiment (both 0.05)
    ({"tolerance": 0.025}, {}, 0.025, 0.025, "scenario", "scenario"),   # one for all units
    ({"tolerance": 0.025}, {"e3": 0.0125}, 0.025, 0.0125, "scenario", "unit"),  # a unit's own wins
    ({}, {"e2": 0.1}, 0.1, 0.05, "unit", "fmu"),
])
def test_tolerance_given_changes_the_result_as_the_fmu_integrates(tmp_path, fmus, top, per_unit, tol2, tol3,
                                                                   source2, source3):
    report, col = run(scenario_file(tmp_path, fmus, per_unit=per_unit, **top))
    for name, tol, source in (("e2", tol2, source2), ("e3", tol3, source3)):
        n, x = expected(tol)
        assert np.allclose(col[f"{name}.x"], x, rtol=1e-14, atol=0), name
        assert np.all(col[f"{name}.tol_used"] == tol) and col[f"{name}.n_sub"][-1] == n
        assert report["units"][name]["tolerance"] == tol and report["units"][name]["tolerance_from"] == source
    # the tolerances differ in their answers: the test can tell them apart
    assert abs(expected(0.05)[1][-1] - expected(0.025)[1][-1]) > 1e-3


def test_bad_tolerances_are_refused_naming_the_key(tmp_path, fmus):
    path = scenario_file(tmp_path, fmus, tolerance=-1e-6, per_unit={"e2": "tight", "e3": 0})
    with pytest.raises(ScenarioError) as err:
        scenario.load(path)
    text = str(err.value)
    assert ": tolerance: must be a positive number" in text
    assert "units.e2.tolerance: must be a positive number" in text and "'tight'" in text
    assert "units.e3.tolerance: must be a positive number" in text
    assert len(err.value.problems) == 3
