"""Case I integrated monolithically from the C twins' model-exchange interfaces
(scenarios/case1_monolithic.yaml: every unit through model exchange, one CVODE integration,
no coupling step) equals the hand-written reference (``master reference``,
master/endo_am/reference.py: the units' Python physics in scipy's LSODA), column by column:
the two references of the Endo AM system agree. The stand-off error and the tip position
within 1e-3 mm, every other column the reference writes within 1e-5 of its scale. By
default over the dwell and the first seconds of motion (and so the dynamic wrist and the
nonlinear extruder); the whole raster is slow."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from master.endo_am import reference
from master.endo_am.metrics import standoff_error
from master.engine import execution, loading, observers
from master.engine.request import RunRequest, parse_set
from master.engine.results import read_results

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
MM = 1e-3
TIP_TOLERANCE = 1e-3 * MM   # the stand-off and the tip position [m]
COLUMN_RTOL = 1e-5          # any other column, relative to its largest magnitude


def _monolithic(fmu_dir, out: Path, stop: float, sets=()):
    sc = loading.load(RunRequest(SCENARIOS / "case1_monolithic.yaml", stop=stop, output=out, fmu_dir=fmu_dir,
                                 sets=tuple(map(parse_set, sets))))
    recorder = observers.CsvRecorder(sc.output)
    result = execution.run(sc, [recorder])
    assert result.status == "ok", result.failure
    return read_results(recorder.path)


def _reference(fmu_dir, out: Path, stop: float, sets=()):
    sc = loading.load(RunRequest(SCENARIOS / "case1_native.yaml", stop=stop, output=out, fmu_dir=fmu_dir,
                                 sets=tuple(map(parse_set, sets))))
    return read_results(Path(reference.reference(sc, out, log=lambda *_: None)["results"]))


def _agree(mono, ref):
    assert np.array_equal(mono["time"], ref["time"])
    worst = np.max(np.abs(standoff_error(mono) - standoff_error(ref)))
    assert worst < TIP_TOLERANCE, f"stand-off differs by {worst / MM:.3g} mm"
    for axis in "xyz":
        name = f"arm.{axis}_tip"
        assert np.max(np.abs(mono[name] - ref[name])) < TIP_TOLERANCE, name
    columns = [c for c in ref if c != "time"]
    assert set(columns) <= set(mono)
    for c in columns:
        scale = np.max(np.abs(ref[c]))
        assert np.max(np.abs(mono[c] - ref[c])) <= COLUMN_RTOL * scale + 1e-15, c
    return worst


def test_case1_from_the_twins_model_exchange_equals_the_reference_early(fmu_dir, tmp_path):
    stop = 4.0  # the dwell, the flow's rise and the first second of motion
    worst = _agree(_monolithic(fmu_dir, tmp_path / "mono", stop), _reference(fmu_dir, tmp_path / "ref", stop))
    assert worst < TIP_TOLERANCE


@pytest.mark.parametrize("sets", [
    ("arm.wrist_inertia=2e-6", "arm.wrist_damping=1e-4"),   # the dynamic wrist: 6 more states
    ("extruder.resistance_model=nonlinear",),                # Herschel-Bulkley: the yields are state events
], ids=["dynamic-wrist", "nonlinear-extruder"])
def test_the_variants_of_case1_equal_the_reference(fmu_dir, tmp_path, sets):
    stop = 3.0
    _agree(_monolithic(fmu_dir, tmp_path / "mono", stop, sets), _reference(fmu_dir, tmp_path / "ref", stop, sets))


@pytest.mark.slow
def test_case1_from_the_twins_model_exchange_equals_the_reference_over_the_whole_raster(fmu_dir, tmp_path):
    stop = 112.0
    _agree(_monolithic(fmu_dir, tmp_path / "mono", stop), _reference(fmu_dir, tmp_path / "ref", stop))
