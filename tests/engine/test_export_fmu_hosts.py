"""The exported FMU of paper case I (C twins) outside Python: the C test hosts
(tests/helpers/c/host.c for FMI 2.0, host3.c for FMI 3.0) load the container library,
which loads the five embedded FMUs from its resources; and the win64 containers (FMI 2.0
and 3.0) under Wine in the same hosts built with mingw-w64 (as tests/engine/test_wine.py
runs the twins' win64 DLLs).

Expected values: ``master run`` of the same scenario to the same time. The linux64
container gives them bit for bit; under Wine, mingw-w64's libm may round exp, sin, cos,
atan2 an ulp away from glibc inside the twins, so each value is within 1e-12 relative
(test_wine.py measures 7e-15 over the same system).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest

from master.engine import loading
from master.engine.export import ExportOptions, export_fmu
from master.engine.request import RunRequest
from tests.engine.test_export_fmu import CASE1, COMPARED, master_run
from tests.helpers import C_DIR, HOST_SOURCE

FMI_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
MINGW = shutil.which("x86_64-w64-mingw32-gcc")
WINE = shutil.which("wine")
STEP, STEPS = 0.01, 200   # the FMU's DefaultExperiment step, to t = 2 s


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export_hosts")
    sc = loading.load(RunRequest(source=CASE1))
    out = {}
    for fmi in (2, 3):
        fmu = export_fmu(sc, folder / f"system{fmi}.fmu", ExportOptions(fmi=fmi)).path
        unzip = folder / f"system{fmi}"
        with zipfile.ZipFile(fmu) as z:
            z.extractall(unzip)
        out[fmi] = (fmu, unzip, fmpy.read_model_description(str(fmu)))
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """master run to t = 2 s: the last row of each compared column."""
    ref = master_run(CASE1, tmp_path_factory.mktemp("hosts_run"), stop=STEP * STEPS)
    return {name: ref[name][-1] for name in COMPARED}


def compile_host(compiler: str, source: Path, exe: Path) -> Path:
    linux = "mingw" not in compiler
    subprocess.run([compiler, "-O2", "-Wall", f"-I{FMI_HEADERS}", str(source), "-o", str(exe),
                    *(["-ldl"] if linux else [])], check=True, capture_output=True, text=True)
    return exe


def host_args(md, binary: str, resources: str):
    vr = {v.name: v.valueReference for v in md.modelVariables}
    token = md.instantiationToken if md.fmiVersion.startswith("3") else md.guid
    return [binary, token, resources, repr(STEP), str(STEPS), "--", *(str(vr[n]) for n in COMPARED)]


def parse(proc, md):
    assert proc.returncode == 0, f"host failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr[-3000:]}"
    lines = [line for line in proc.stdout.replace("\r", "").split("\n") if line]
    assert lines[-1] == "status ok"
    by_vr = {int(a): float(b) for a, b in (line.split() for line in lines[:-1])}
    names = {v.valueReference: v.name for v in md.modelVariables}
    return {names[vr]: value for vr, value in by_vr.items()}


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_c_host_runs_the_exported_fmu(exported, reference, tmp_path, fmi):
    fmu, unzip, md = exported[fmi]
    source = HOST_SOURCE if fmi == 2 else C_DIR / "host3.c"
    host = compile_host(shutil.which("gcc"), source, tmp_path / "host")
    folder = "linux64" if fmi == 2 else "x86_64-linux"
    binary = unzip / "binaries" / folder / f"{fmu.stem}.so"
    resources = f"file://{unzip / 'resources'}" if fmi == 2 else f"{unzip / 'resources'}/"
    proc = subprocess.run([str(host), *host_args(md, str(binary), resources)], capture_output=True, text=True,
                          timeout=300)
    got = parse(proc, md)
    for name in COMPARED:
        assert got[name] == reference[name], name


@pytest.mark.skipif(not (MINGW and WINE), reason="needs x86_64-w64-mingw32-gcc and wine")
@pytest.mark.parametrize("fmi", [2, 3])
def test_the_win64_container_runs_under_wine(exported, reference, tmp_path, fmi):
    fmu, unzip, md = exported[fmi]
    host = compile_host(MINGW, HOST_SOURCE if fmi == 2 else C_DIR / "host3.c", tmp_path / "host.exe")
    folder = "win64" if fmi == 2 else "x86_64-windows"
    dll = "Z:" + str(unzip / "binaries" / folder / f"{fmu.stem}.dll").replace("/", "\\")
    resources = ("file:///Z:" + str(unzip / "resources") if fmi == 2
                 else "Z:" + str(unzip / "resources").replace("/", "\\") + "\\")
    proc = subprocess.run(["wine", str(host), *host_args(md, dll, resources)], capture_output=True, text=True,
                          timeout=300, env={**os.environ, "WINEDEBUG": "-all"})
    got = parse(proc, md)
    for name in COMPARED:
        assert got[name] == pytest.approx(reference[name], rel=1e-12, abs=0), name
