"""The C slave of the FMU kit (fmukit/c_slave.py + fmukit/c/): a C integrator FMU through fmpy."""
from __future__ import annotations


import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from tests.helpers import C_DIR as HERE, build_c_test_fmu
from fmukit.c_slave import CFmuBuildError, build_c_fmu


@pytest.fixture(scope="module")
def integrator_fmu(tmp_path_factory):
    return build_c_test_fmu("integrator", tmp_path_factory.mktemp("c_fmus"))


@pytest.fixture()
def slave(integrator_fmu, tmp_path):
    md = read_model_description(integrator_fmu)
    unzip = extract(integrator_fmu, unzipdir=tmp_path / "unzip")
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="integrator", instanceName="i")
    fmu.instantiate()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    yield fmu, vr
    fmu.freeInstance()


def test_validates_clean(integrator_fmu):
    assert validate_fmu(str(integrator_fmu)) == []


def test_units_in_model_description(integrator_fmu):
    md = read_model_description(integrator_fmu)
    units = {v.name: v.unit for v in md.modelVariables}
    assert units == {"u": "m/s", "x": "m", "x0": "m", "k": "1"}
    assert {u.name for u in md.unitDefinitions} == {"m", "m/s", "1"}


def test_exact_integration_of_held_input(slave):
    fmu, vr = slave
    x0, k = 2.0, 3.0
    fmu.setReal([vr["x0"], vr["k"]], [x0, k])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    assert fmu.getReal([vr["x"]]) == [x0]
    t, x_expected = 0.0, x0
    for h, u in [(0.1, 1.0), (0.25, -2.0), (0.05, 7.5), (1.0, 0.0)]:
        fmu.setReal([vr["u"]], [u])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        x_expected += k * h * u  # x' = k u, u constant over the step
        assert fmu.getReal([vr["x"]])[0] == pytest.approx(x_expected, rel=1e-15, abs=1e-15)
    # x = x0 + k * sum(h u) = 2 + 3 (0.1 - 0.5 + 0.375) = 1.925
    assert fmu.getReal([vr["x"]])[0] == pytest.approx(1.925, rel=1e-14)


def test_state_get_set_and_serialise(slave):
    fmu, vr = slave
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.setReal([vr["u"]], [1.0])
    fmu.doStep(0.0, 0.5)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    fmu.doStep(0.5, 0.5)
    assert fmu.getReal([vr["x"]]) == [1.0]
    fmu.setFMUstate(state)
    assert fmu.getReal([vr["x"]]) == [0.5]
    fmu.doStep(0.5, 2.0)
    assert fmu.getReal([vr["x"]]) == [2.5]
    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    assert fmu.getReal([vr["x"]]) == [0.5]
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)


def test_fixed_parameter_refused_in_step_mode(slave):
    fmu, vr = slave
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.setReal([vr["k"]], [5.0])  # tunable: allowed
    with pytest.raises(Exception, match="fmi2SetReal failed with status 3"):
        fmu.setReal([vr["x0"]], [1.0])  # fixed: FMI 2.0 forbids it after initialisation


def test_unknown_value_reference_is_an_error(slave):
    fmu, _ = slave
    with pytest.raises(Exception, match="fmi2GetReal failed with status 3"):
        fmu.getReal([99])


def test_guid_mismatch_refused(integrator_fmu, tmp_path):
    md = read_model_description(integrator_fmu)
    unzip = extract(integrator_fmu, unzipdir=tmp_path / "unzip")
    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzip,
                    modelIdentifier="integrator", instanceName="i")
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate()
    assert md.guid != "{00000000-0000-0000-0000-000000000000}"


def test_simulate_fmu_with_input(integrator_fmu):
    # u = 1 m/s held, k = 0.5: x(t) = x0 + 0.5 t
    signal = np.array([(0.0, 1.0), (2.0, 1.0)], dtype=[("time", float), ("u", float)])
    result = simulate_fmu(str(integrator_fmu), stop_time=2.0, output_interval=0.1, input=signal,
                          start_values={"x0": 1.0, "k": 0.5}, output=["x"])
    np.testing.assert_allclose(result["x"], 1.0 + 0.5 * result["time"], rtol=1e-13)


def test_gcc_error_is_reported(tmp_path):
    bad = tmp_path / "bad.c"
    bad.write_text('#include "cfmu.h"\nfmi2Status cfmu_initialize(ModelInstance *m) { return R(nope); }\n')
    with pytest.raises(CFmuBuildError, match=r"gcc failed[\s\S]*V_nope"):
        build_c_fmu("integrator", [bad], HERE / "integrator.xml", tmp_path / "bad.fmu")


def test_model_identifier_must_match(tmp_path):
    with pytest.raises(CFmuBuildError, match="modelIdentifier"):
        build_c_fmu("other", [HERE / "integrator.c"], HERE / "integrator.xml", tmp_path / "x.fmu")
