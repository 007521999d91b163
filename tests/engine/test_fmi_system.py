"""The FMI layer and the system on the C integrator test FMU (x(t + h) = x(t) + k h u, u held
over the step): model description by name, a checked life cycle, typed errors, and the
exchange banks with a unit conversion (m/s -> mm/s) applied on gather."""
from __future__ import annotations


import pytest

from master.engine import execution
from master.engine.fmi import CTYPES, FmiCallError, FmiLoadError, FmuInfo, Instance, vr_array
from master.engine.scenario import parse
from master.engine.system import System


def test_model_description_by_name(test_fmus):
    info = FmuInfo(test_fmus / "integrator.fmu")
    assert {v.name: v.causality for v in info.variables.values()} == {
        "u": "input", "x": "output", "x0": "parameter", "k": "parameter"}
    assert info.variables["u"].unit == "m/s" and info.variables["x"].unit == "m"
    assert [v.name for v in info.by_causality("parameter")] == ["x0", "k"]


def test_not_an_fmu_names_the_file(tmp_path):
    bad = tmp_path / "bad.fmu"
    bad.write_text("not a zip")
    with pytest.raises(FmiLoadError, match="bad.fmu"):
        FmuInfo(bad)


def test_life_cycle_and_one_exact_step(test_fmus):
    info = FmuInfo(test_fmus / "integrator.fmu")
    inst = Instance("integ", info)
    v = info.variables
    inst.instantiate()
    try:
        inst.setup_experiment(0.0, 1.0)
        inst.set("Real", [v["x0"].vr, v["k"].vr, v["u"].vr], [0.5, 3.0, 2.0])
        inst.enter_initialization_mode()
        inst.exit_initialization_mode()
        status = inst.do_step_c(inst.component, 0.0, 0.25, 1)
        inst.check("fmi2DoStep", status, 0.0)
        ctype, getter, _ = CTYPES["Real"]
        out = (ctype * 1)()
        inst.check(getter, inst.c_function(getter)(inst.component, vr_array([v["x"].vr]), 1, out), 0.25)
        assert out[0] == 0.5 + 3.0 * 0.25 * 2.0
        inst.terminate()
    finally:
        inst.free()


def test_bad_status_raises_with_unit_function_and_time(test_fmus):
    inst = Instance("integ", FmuInfo(test_fmus / "integrator.fmu"))
    with pytest.raises(FmiCallError) as info:
        inst.check("fmi2DoStep", 3, 1.5)
    e = info.value
    assert (e.unit, e.function, e.time) == ("integ", "fmi2DoStep", 1.5) and "Error" in str(e)
    assert inst.failed and not inst.fatal
    with pytest.raises(FmiCallError):
        inst.check("fmi2DoStep", 4, 1.5)
    assert inst.fatal


def test_banks_gather_with_unit_conversion(test_fmus, tmp_path):
    """ramp (y in m/s, y(0) = c) feeds the mm integrator (u in mm/s): the gathered input is
    1000 x the output."""
    data = {"units": {"a": {"fmu": str(test_fmus / "ramp.fmu"), "parameters": {"c": 0.25}},
                      "b": {"fmu": str(test_fmus / "integrator_mm.fmu")}},
            "connections": ["a.y -> b.u"], "stop": 0.1, "step": 0.01, "output": str(tmp_path)}
    sc = parse(data, tmp_path / "s.yaml")
    system = System(sc)
    try:
        execution.initialize(system, sc)
        kind, src = system.unit("a").outputs["y"]
        _, dst = system.unit("b").inputs["u"]
        assert system.out_bank[kind][src] == 0.25
        system.out_real[src] = 1.5
        system.gather()
        assert system.in_real[dst] == 1500.0
        system.out_real[src] = -2.0
        system.gather_unit(system.unit("b"))
        assert system.in_real[dst] == -2000.0
        assert [(s.kind, s.scale, s.offset) for s in system.connections] == [("real", 1000.0, 0.0)]
    finally:
        execution.shutdown(system, terminate=True)


def _unpack_folders(pid: int):
    import tempfile
    from pathlib import Path
    return sorted(Path(tempfile.gettempdir()).glob(f"master_fmus_{pid}_*"))


def test_unpack_folders_of_workers_and_killed_runs_are_removed(test_fmus):
    """A multiprocessing worker (which leaves through os._exit) removes its unpack folder;
    a killed process's folder is removed by the next process that unpacks an FMU."""
    import multiprocessing
    import subprocess
    import sys

    from master.engine import fmi

    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    worker = ctx.Process(target=lambda: queue.put((__import__("os").getpid(), fmi.extracted(test_fmus / "integrator.fmu"))))
    worker.start()
    pid, folder = queue.get(timeout=60)
    worker.join(60)
    assert folder and not _unpack_folders(pid)
    code = ("import os, sys, time; from master.engine import fmi; fmi.extracted(sys.argv[1]); "
            "print(os.getpid(), flush=True); time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", code, str(test_fmus / "integrator.fmu")], stdout=subprocess.PIPE, text=True)
    killed = int(proc.stdout.readline())
    assert _unpack_folders(killed)
    proc.kill()
    proc.wait()
    assert _unpack_folders(killed)                       # SIGKILL: nothing ran at exit
    assert any(f.name.startswith(f"master_fmus_{killed}_") for f in fmi.remove_stale_folders())
    assert not _unpack_folders(killed)
