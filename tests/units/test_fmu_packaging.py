"""Every FMU in units.build.ADAPTERS: valid, documented, up to date, and self-contained."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from units import build

UNITS = sorted(build.ADAPTERS)

# Runs in `python -I` (no cwd, no PYTHONPATH, no user site) from a temp dir; the
# editable install of this project (a setuptools finder installed by a .pth file) is
# removed and the project folder dropped from sys.path, while other .pth files (e.g.
# cmeel's, which makes pinocchio importable) still apply. The FMU must bring `units`.
CHILD = r"""
import importlib, importlib.util, json, math, sys
project = sys.argv[2]
def editable(hook):
    return getattr(hook, "__module__", "").startswith("__editable__")
sys.meta_path[:] = [f for f in sys.meta_path if not editable(f)]
sys.path_hooks[:] = [h for h in sys.path_hooks if not editable(h)]
sys.path[:] = [p for p in sys.path if not p.startswith(project)]
sys.path_importer_cache.clear()
importlib.invalidate_caches()
for name in ("units", "master", "tests"):
    assert importlib.util.find_spec(name) is None, f"{name} importable in the child"
import fmpy
res = fmpy.simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=0.01)
last = {n: float(res[n][-1]) for n in res.dtype.names if res[n].dtype.kind == "f"}
assert all(math.isfinite(v) for v in last.values()), last
# the FMU's own copy of the physics was used, never the project's
assert "units" not in sys.modules or not sys.modules["units"].__file__.startswith(project), \
    sys.modules["units"].__file__
print(json.dumps({"rows": len(res), "last": last}))
"""


@pytest.mark.parametrize("unit", UNITS)
def test_fmu_validates(fmu_dir, unit):
    assert validate_fmu(str(build.fmu_path(unit, fmu_dir))) == []


@pytest.mark.parametrize("unit", UNITS)
def test_every_variable_documented_with_unit(fmu_dir, unit):
    md = read_model_description(str(build.fmu_path(unit, fmu_dir)))
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    assert md.description
    for var in md.modelVariables:
        assert var.description and len(var.description) > 5, var.name
        if var.type == "Real":
            assert var.unit, f"{unit}.{var.name} has no unit"
    declared = {u.name for u in md.unitDefinitions}
    assert {v.unit for v in md.modelVariables if v.type == "Real"} <= declared


def test_fmus_not_stale(fmu_dir):
    assert build.stale_units(fmu_dir) == []


@pytest.mark.parametrize("unit", UNITS)
def test_runs_self_contained_in_fresh_process(fmu_dir, unit, tmp_path):
    fmu = build.fmu_path(unit, fmu_dir)
    proc = subprocess.run([sys.executable, "-I", "-c", CHILD, str(fmu), str(build.PROJECT_DIR)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["rows"] == 6
