"""``master export-fmu``: a scenario as one FMI 2.0 / 3.0 co-simulation FMU whose master is
the compiled core, simulated by fmpy against ``master run`` of the same scenario.

Expected values come from ``master run`` with its Python stepping loop (a separate
implementation of the same schemes), from closed forms (the integrator chain: sums of
the held inputs, module below), and from the FMI standard (fmpy's validation).
"""
from __future__ import annotations

import dataclasses
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
import yaml
from fmpy.validation import validate_fmu

from master.cli.main import main
from master.engine import execution, loading, observers
from master.engine.export import ExportError, ExportOptions, export_fmu, plan
from master.engine.request import RunRequest, parse_set
from master.engine.results import read_results
from tests.helpers import build_c_test_fmu
from tests.helpers.fmi3_fmus import build_fmi3_fmu

PROJECT = Path(__file__).resolve().parents[2]
CASE1 = PROJECT / "scenarios" / "case1_native.yaml"
COMPARED = ("arm.x_tip", "extruder.P_2", "arm.theta8")
SHORT_STOP = 2.0


def master_run(source: Path, out: Path, **overrides):
    """``master run`` of a scenario with its Python stepping loop (``loop: python``, an
    implementation of the schemes independent of the compiled core inside the FMU):
    results.csv's columns."""
    sc = dataclasses.replace(loading.load(RunRequest(source=Path(source), output=out, **overrides)), loop="python")
    rec = observers.CsvRecorder(sc.output)
    result = execution.run(sc, [rec])
    assert result.status == "ok", result.failure
    return read_results(rec.path)


def simulate(fmu: Path, stop: float, interval: float, outputs, **kw):
    return fmpy.simulate_fmu(str(fmu), stop_time=stop, output_interval=interval, output=list(outputs), **kw)


def assert_same(got, ref, names, rtol=1e-12):
    assert len(got["time"]) == len(ref["time"]) and np.allclose(got["time"], ref["time"], rtol=0, atol=1e-12)
    for name in names:
        scale = max(np.max(np.abs(ref[name])), 1e-300)
        assert np.max(np.abs(got[name] - ref[name])) <= rtol * scale, name


# --------------------------------------------------------------------------- paper case I, C twins
@pytest.fixture(scope="module")
def case1_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export_case1")
    sc = loading.load(RunRequest(source=CASE1))
    return {fmi: export_fmu(sc, folder / f"case1_native_fmi{fmi}.fmu", ExportOptions(fmi=fmi)).path for fmi in (2, 3)}


@pytest.fixture(scope="module")
def case1_short(tmp_path_factory):
    return master_run(CASE1, tmp_path_factory.mktemp("case1_run"), stop=SHORT_STOP)


@pytest.mark.parametrize("fmi", [2, 3])
def test_exported_fmu_passes_fmpy_validation(case1_fmus, fmi):
    assert validate_fmu(str(case1_fmus[fmi])) == []


@pytest.mark.parametrize("fmi", [2, 3])
def test_exported_case1_native_equals_master_run(case1_fmus, case1_short, fmi):
    got = simulate(case1_fmus[fmi], SHORT_STOP, 0.01, COMPARED)
    assert_same(got, case1_short, COMPARED)
    assert np.ptp(case1_short["extruder.P_2"]) > 1e4   # the extruder builds up pressure: a live system


@pytest.mark.parametrize("fmi", [2, 3])
def test_embedded_fmi3_units_exported_equal_master_run(tmp_path, fmi):
    """Case I with the FMI 3.0 twins (fmus/*_c3.fmu) embedded: the container calls the
    units' fmi3 functions (whatever its own version)."""
    twins = {u: str(PROJECT / "fmus" / f"{u}_c3.fmu") for u in ("path", "flow_controller", "extruder", "coupling", "arm")}
    request = RunRequest(source=CASE1, fmus=twins, stop=1.0)
    sc = loading.load(request)
    assert {sc.infos[u].fmi_major for u in twins} == {3}
    fmu = export_fmu(sc, tmp_path / "c3.fmu", ExportOptions(fmi=fmi)).path
    ref = master_run(CASE1, tmp_path / "run", fmus=twins, stop=1.0)
    assert_same(simulate(fmu, 1.0, 0.01, COMPARED), ref, COMPARED)


@pytest.mark.slow
def test_exported_case1_native_equals_master_run_over_the_whole_raster(case1_fmus, tmp_path):
    ref = master_run(CASE1, tmp_path / "run")
    got = simulate(case1_fmus[2], 112.0, 0.01, COMPARED)
    assert_same(got, ref, COMPARED)


def test_model_description_of_the_exported_fmu(case1_fmus):
    sc = loading.load(RunRequest(source=CASE1))
    md = fmpy.read_model_description(str(case1_fmus[2]))
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert md.coSimulation.canGetAndSetFMUstate is False
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 112.0, 0.01)  # 1 ms x 10
    by_name = {v.name: v for v in md.modelVariables}
    # the parameters the scenario sets, with its values
    params = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    assert params == {"path.flow_pattern": 0.0, "arm.K": 0.249}
    # the unconnected inputs: the flow controller's pressure measurement, at the scenario's start value
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["flow_controller.P_meas"]
    # the recorded outputs and locals, not the recorded connected inputs (arm.theta1_cmd ...)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    recorded = [f"{u}.{v}" for u, v in sc.recording.variables]
    assert outputs == [r for r in recorded if not r.endswith("_cmd")]
    arm = sc.infos["arm"].variables["x_tip"]
    assert by_name["arm.x_tip"].unit == arm.unit and by_name["arm.x_tip"].description == arm.description
    with zipfile.ZipFile(case1_fmus[2]) as z:
        names = z.namelist()
    for unit in ("path", "flow_controller", "extruder", "coupling", "arm"):
        assert f"resources/{unit}/modelDescription.xml" in names
    assert "binaries/linux64/case1_native_fmi2.so" in names and "binaries/win64/case1_native_fmi2.dll" in names


def test_a_host_step_that_is_no_whole_number_of_inner_steps_is_refused(case1_fmus, tmp_path):
    messages = []
    with pytest.raises(Exception, match="fmi2DoStep"):
        simulate(case1_fmus[2], 0.01, 0.0015, COMPARED,
                 logger=lambda *args: messages.append(args[-1].decode() if isinstance(args[-1], bytes) else args[-1]))
    assert any("not a whole number of the system's inner steps" in str(m) for m in messages), messages


def stepped_by_hand(fmu: Path, k_value: float, before_setup: bool, stop: float, h: float):
    """fmpy's FMU2Slave on the exported FMU, arm.K set before or after fmi2SetupExperiment
    (FMI 2.0 allows both); theta8 after every step."""
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="system")
    slave.instantiate()
    if before_setup:
        slave.setReal([vr["arm.K"]], [k_value])
    slave.setupExperiment(startTime=0.0)
    if not before_setup:
        slave.setReal([vr["arm.K"]], [k_value])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    rows = [slave.getReal([vr["arm.theta8"]])[0]]
    for k in range(round(stop / h)):
        slave.doStep(k * h, h)
        rows.append(slave.getReal([vr["arm.theta8"]])[0])
    slave.terminate()
    slave.freeInstance()
    return np.array(rows)


@pytest.mark.parametrize("before_setup", [True, False])
def test_a_parameter_set_by_the_host_replaces_the_scenarios(case1_fmus, tmp_path, before_setup):
    """arm.K exposed (the scenario sets it): the host's value reaches the arm, as master
    run --set arm.K=... gives it, whether the host sets it before the set-up (kept until
    the units are set up, then applied after the scenario's values) or after."""
    ref = master_run(CASE1, tmp_path / "run", stop=0.5, sets=(parse_set("arm.K=0.05"),))
    got = stepped_by_hand(case1_fmus[2], 0.05, before_setup, 0.5, 0.01)
    assert np.max(np.abs(got - ref["arm.theta8"])) <= 1e-12 * np.max(np.abs(ref["arm.theta8"]))
    default = simulate(case1_fmus[2], 0.5, 0.01, COMPARED)
    assert np.max(np.abs(default["arm.theta8"] - got)) > 1e-6


# --------------------------------------------------------------------------- two small systems
MASS = {"m1": 1.0, "k1": 10.0, "d1": 0.2, "x1_0": 0.1}
SPRING = {"m2": 2.0, "k2": 5.0, "d2": 0.1, "kc": 40.0, "dc": 0.5, "x2_0": 0.0}


@pytest.fixture(scope="module")
def small_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export_small")
    for name in ("feed_mass", "feed_spring", "integrator", "ssp_gain", "ssp_add", "ssp_sine"):
        build_c_test_fmu(name, folder)
    build_fmi3_fmu("fmi3_dahlquist", folder)
    return folder


def write(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump({"output": str(path.parent / "out"), **data}, sort_keys=False))
    return path


TWO_MASS_RECORDED = ["mass.x1", "mass.v1", "mass.a1", "spring.F", "spring.x2", "spring.v2"]


@pytest.mark.parametrize("algorithm", [{"name": "jacobi"}, {"name": "jacobi", "propagate": False},
                                       {"name": "gauss-seidel"}, {"name": "gauss-seidel", "order": ["spring", "mass"]}])
def test_two_mass_system_exported_equals_master_run(small_fmus, tmp_path, algorithm):
    """feed_mass and feed_spring feed each other (a1 follows F at once: the propagation plan
    has work to do); every scheme of the container against master run's."""
    path = write(tmp_path / "two_mass.yaml", {
        "units": {"mass": {"fmu": str(small_fmus / "feed_mass.fmu"), "parameters": MASS},
                  "spring": {"fmu": str(small_fmus / "feed_spring.fmu"), "parameters": SPRING}},
        "connections": ["mass.x1 -> spring.x1", "mass.v1 -> spring.v1", "mass.a1 -> spring.a1",
                        "spring.F -> mass.F"],
        "algorithm": algorithm, "start": 0.0, "stop": 2.0, "step": 1e-3,
        "recording": {"variables": TWO_MASS_RECORDED}})
    ref = master_run(path, tmp_path / "run")
    fmu = export_fmu(loading.load(RunRequest(source=path)), tmp_path / "two_mass.fmu").path
    got = simulate(fmu, 2.0, 1e-3, TWO_MASS_RECORDED)
    assert_same(got, ref, TWO_MASS_RECORDED)
    assert np.ptp(ref["spring.x2"]) > 0.01   # the coupling is live


def integrator_chain(small_fmus, tmp_path, algorithm):
    """ramp: x' = u (u an exposed input); acc: x' = k u with u = 3 ramp.x + 1 (a connection's
    own factor and offset), k a parameter the scenario sets to 0.5."""
    return write(tmp_path / "chain.yaml", {
        "units": {"ramp": {"fmu": str(small_fmus / "integrator.fmu")},
                  "acc": {"fmu": str(small_fmus / "integrator.fmu"), "parameters": {"k": 0.5}}},
        "connections": [{"from": "ramp.x", "to": "acc.u", "factor": 3.0, "offset": 1.0, "unit_conversion": False}],
        "algorithm": algorithm, "start": 0.0, "stop": 1.0, "step": 0.01,
        "recording": {"variables": ["ramp.x", "acc.x"]}})


@pytest.mark.parametrize("name", ["jacobi", "gauss-seidel"])
def test_integrator_chain_gives_its_closed_form(small_fmus, tmp_path, name):
    """With ramp.u = 2 from the host, and acc.k = 0.25 from the host (replacing the
    scenario's 0.5) or the scenario's 0.5: ramp.x_n = 2 n h; acc holds u_k = 3 ramp.x + 1 over step k, where
    ramp.x is that of t_k (Jacobi) or t_{k+1} (Gauss-Seidel, ramp first), so
    acc.x_n = k h sum_{j<n} (6 h (j + s) + 1) = k (3 h^2 n (n - 1 + 2 s) + n h), s = 0 or 1."""
    path = integrator_chain(small_fmus, tmp_path, name if name == "jacobi" else {"name": name,
                                                                                 "order": ["ramp", "acc"]})
    fmu = export_fmu(loading.load(RunRequest(source=path)), tmp_path / "chain.fmu").path
    md = fmpy.read_model_description(str(fmu))
    assert {v.name: v.causality for v in md.modelVariables} == {
        "acc.k": "parameter", "ramp.u": "input", "ramp.x": "output", "acc.x": "output"}
    h, s = 0.01, (0 if name == "jacobi" else 1)
    for k, start_values in ((0.25, {"ramp.u": 2.0, "acc.k": 0.25}), (0.5, {"ramp.u": 2.0})):  # 0.5: the scenario's
        got = simulate(fmu, 1.0, 0.01, ["ramp.x", "acc.x"], start_values=start_values)
        n = np.round(got["time"] / h)
        assert np.allclose(got["ramp.x"], 2 * n * h, rtol=1e-13, atol=1e-15)
        assert np.allclose(got["acc.x"], k * (3 * h * h * n * (n - 1 + 2 * s) + n * h), rtol=1e-12, atol=1e-15)


def test_chosen_inputs_outputs_and_parameters(small_fmus, tmp_path):
    path = integrator_chain(small_fmus, tmp_path, "jacobi")
    sc = loading.load(RunRequest(source=path))
    p = plan(sc, ExportOptions(inputs=(), outputs=("acc.*",), parameters=("*.x0", "ramp.k")))
    assert [(e.name, e.causality) for e in p.exposed] == [
        ("ramp.x0", "parameter"), ("ramp.k", "parameter"), ("acc.x0", "parameter"), ("acc.x", "output")]
    with pytest.raises(ExportError, match=r"--output acc\.xx: matches no output.*did you mean .acc\.x."):
        plan(sc, ExportOptions(outputs=("acc.xx",)))


def test_an_algebraic_loop_is_swept_to_its_fixed_point(small_fmus, tmp_path):
    """sine -> add.u1; add.y -> gain.u; gain.y -> add.u2, gain 0.5: add and gain feed each
    other with direct feedthrough, so Jacobi's propagation sweeps the loop at every point
    until it settles at add.y = s + 0.5 add.y, i.e. add.y = 2 s(t), gain.y = s(t)."""
    path = write(tmp_path / "loop.yaml", {
        "units": {"sine": {"fmu": str(small_fmus / "ssp_sine.fmu")},
                  "add": {"fmu": str(small_fmus / "ssp_add.fmu")},
                  "gain": {"fmu": str(small_fmus / "ssp_gain.fmu"), "parameters": {"k": 0.5}}},
        "connections": ["sine.y -> add.u1", "add.y -> gain.u", "gain.y -> add.u2"],
        "algorithm": "jacobi", "start": 0.0, "stop": 0.5, "step": 0.01,
        "recording": {"variables": ["sine.y", "add.y", "gain.y"]}})
    sc = loading.load(RunRequest(source=path))
    assert [v.loop for v in plan(sc).propagation.visits] == [True]
    fmu = export_fmu(sc, tmp_path / "loop.fmu").path
    got = simulate(fmu, 0.5, 0.01, ["add.y", "gain.y"])
    s = np.sin(2 * np.pi * got["time"])
    assert np.allclose(got["add.y"], 2 * s, rtol=1e-10, atol=1e-12) and np.allclose(got["gain.y"], s, rtol=1e-10,
                                                                                     atol=1e-12)
    assert_same(got, master_run(path, tmp_path / "run"), ["add.y", "gain.y"])


def test_an_algebraic_loop_holds_its_fixed_point_from_the_start(small_fmus, tmp_path):
    """The loop fed by the FMI 3.0 Dahlquist unit x' = lambda x, whose output x = x0
    exp(lambda t) is computed when it leaves initialisation: the loop is swept again after
    exit, so add.y = 2 x holds at t0 too (the fixed point of add.y = x + 0.5 add.y), in the
    container as in ``master run``."""
    path = write(tmp_path / "loop3.yaml", {
        "units": {"d": {"fmu": str(small_fmus / "fmi3_dahlquist.fmu"), "parameters": {"lambda": -1.0, "x0": 2.0}},
                  "add": {"fmu": str(small_fmus / "ssp_add.fmu")},
                  "gain": {"fmu": str(small_fmus / "ssp_gain.fmu"), "parameters": {"k": 0.5}}},
        "connections": [{"from": "d.x", "to": "add.u1", "unit_conversion": False}, "add.y -> gain.u",
                        "gain.y -> add.u2"],
        "algorithm": "jacobi", "stop": 0.25, "step": 0.0125,
        "recording": {"variables": ["d.x", "add.y", "gain.y"]}})
    fmu = export_fmu(loading.load(RunRequest(source=path)), tmp_path / "loop3.fmu").path
    got = simulate(fmu, 0.25, 0.0125, ["d.x", "add.y", "gain.y"])
    assert got["d.x"][0] == 2.0 and np.allclose(got["add.y"], 2 * got["d.x"], rtol=1e-10, atol=0)
    ref = master_run(path, tmp_path / "run3")
    assert ref["add.y"][0] == pytest.approx(4.0, rel=1e-10) and np.allclose(ref["add.y"], 2 * ref["d.x"], rtol=1e-10, atol=0)
    assert_same(got, ref, ["d.x", "add.y", "gain.y"])


# --------------------------------------------------------------------------- refusals
def refusal(source, tmp_path, **kw) -> str:
    with pytest.raises(ExportError) as info:
        plan(loading.load(RunRequest(source=Path(source), output=tmp_path / "out", **kw)))
    return str(info.value)


def test_python_fmus_are_refused_naming_the_unit_and_the_twins(tmp_path):
    text = refusal(PROJECT / "scenarios" / "case1.yaml", tmp_path)
    for unit in ("path", "flow_controller", "extruder", "coupling", "arm"):
        assert f"unit '{unit}'" in text
    assert "Python FMU (pythonfmu)" in text and "_native" in text


def test_an_fmu_without_a_linux64_binary_is_refused(tmp_path):
    win = tmp_path / "flow_controller_c.fmu"
    with zipfile.ZipFile(PROJECT / "fmus" / "flow_controller_c.fmu") as src, zipfile.ZipFile(win, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/linux64/"):
                dst.writestr(item, src.read(item))
    text = refusal(CASE1, tmp_path, fmu_dir=tmp_path)
    assert "unit 'flow_controller'" in text and "no linux64 binary" in text and "win64" in text


def test_table_units_are_refused(tmp_path):
    text = refusal(PROJECT / "scenarios" / "case1_flow_table.yaml", tmp_path)
    assert "is a table unit" in text and "not embedded" in text


def test_other_algorithms_are_refused(small_fmus, tmp_path):
    path = integrator_chain(small_fmus, tmp_path, {"name": "jacobi-extrapolated"})
    text = refusal(path, tmp_path)
    assert "algorithm 'jacobi-extrapolated'" in text and "jacobi or gauss-seidel" in text


def test_model_exchange_units_are_refused(tmp_path):
    from tests.helpers.me_fmus import build_me2_fmu

    fmu = build_me2_fmu("me2_dahlquist", tmp_path)
    path = write(tmp_path / "me.yaml", {"units": {"decay": {"fmu": str(fmu), "interface": "model-exchange"}},
                                        "algorithm": "jacobi", "start": 0.0, "stop": 1.0, "step": 0.1})
    text = refusal(path, tmp_path)
    assert "unit 'decay'" in text and "model-exchange units are not embedded" in text


def test_the_command_exits_2_naming_the_unit(tmp_path, capsys):
    code = main(["export-fmu", str(PROJECT / "scenarios" / "case1.yaml"), "-o", str(tmp_path / "x.fmu")])
    assert code == 2 and "unit 'arm'" in capsys.readouterr().err
    assert not (tmp_path / "x.fmu").exists()


# --------------------------------------------------------------------------- messages
def test_an_embedded_units_message_reaches_the_host_naming_the_unit(small_fmus, tmp_path):
    """acc.x0 (a fixed parameter, exposed) set in step mode: the integrator's own slave
    refuses it with a message of its own, which the host gets prefixed with the unit."""
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
        fmi2CallbackFreeMemoryTYPE, calloc, free

    path = integrator_chain(small_fmus, tmp_path, "jacobi")
    fmu = export_fmu(loading.load(RunRequest(source=path)), tmp_path / "chain.fmu",
                     ExportOptions(parameters=("acc.x0",))).path
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    messages = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message:
                                              messages.append(message.decode()))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="system")
    slave.instantiate(callbacks=callbacks)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    with pytest.raises(Exception, match="fmi2SetReal"):
        slave.setReal([vr["acc.x0"]], [1.0])
    slave.terminate()
    slave.freeInstance()
    assert any(m.startswith("unit 'acc': fmi2SetReal: variable x0 cannot be set") for m in messages), messages


def test_a_non_finite_exchanged_output_stops_the_step_naming_unit_and_variable(small_fmus, tmp_path):
    """ramp.x = n h u overflows to inf after step 106 with u = 1.7e308, h = 0.01."""
    path = integrator_chain(small_fmus, tmp_path, "jacobi")
    fmu = export_fmu(loading.load(RunRequest(source=path)), tmp_path / "chain.fmu").path
    messages = []
    with pytest.raises(Exception, match="fmi2DoStep"):
        simulate(fmu, 2.0, 0.01, ["ramp.x"], start_values={"ramp.u": 1.7e308},
                 logger=lambda *args: messages.append(args[-1].decode() if isinstance(args[-1], bytes) else args[-1]))
    assert any("unit 'ramp': output 'x' is inf at t = 1.06 s" in str(m) for m in messages), messages
