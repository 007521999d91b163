"""SSP 1.0 export (master/engine/ssp/export.py) as other tools read it: no absolute path
in the archive, a unit conversion written once, the step and the parameters where tools
look for them, and an exported archive nested one level by hand still running the same.

C test FMUs (tests/helpers/c/ssp_*.c): a gain y = k u feeding a first-order lag
T x' = u - x; with the gain's input held at u and Jacobi, the lag's input is k u from
t0 and x(t_n) = k u (1 - exp(-t_n / T)) exactly.
"""
from __future__ import annotations

import math
import zipfile

import pytest
import yaml
from lxml import etree

from master.engine import ssp
from master.engine.scenario import LoadOptions, load
from tests import helpers
from tests.engine.test_ssp_import import run_columns

NS = ssp.NS
H, STOP, T_LAG = 0.1, 1.0, 0.5


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return helpers.build_ssp_fmus(tmp_path_factory.mktemp("ssp_fmus"))


def gain_lag(tmp_path, fmus, output="results/gain_lag", **connection):
    data = {"name": "gain_lag",
            "units": {"G1": {"fmu": str(fmus["ssp_gain"]), "parameters": {"k": 3.0}, "start": {"u": 2.0}},
                      "L": {"fmu": str(fmus["ssp_lag"]), "parameters": {"T": T_LAG}}},
            "connections": [{"from": "G1.y", "to": "L.u", **connection}],
            "stop": STOP, "step": H, "output": output}
    path = tmp_path / "gain_lag.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return load(path)


def members(path):
    with zipfile.ZipFile(path) as archive:
        return {n: archive.read(n) for n in archive.namelist()}


def test_no_absolute_path_and_run_from_another_folder(fmus, tmp_path, monkeypatch):
    from master.cli.main import main

    sc = gain_lag(tmp_path, fmus, output=str(tmp_path / "far" / "away"))
    path = ssp.export_ssp(sc, tmp_path / "exported" / "gain_lag.ssp")
    for name, data in members(path).items():
        if not name.endswith(".fmu"):
            assert b"/tmp" not in data and str(tmp_path).encode() not in data, name
    other = tmp_path / "other"
    other.mkdir()
    monkeypatch.chdir(other)
    assert main(["run", str(path), "--quiet", "--no-plots"]) == 0
    assert (other / "results" / "gain_lag" / "results.csv").is_file()  # the current folder's default
    assert not (tmp_path / "far").exists() and not (tmp_path / "exported" / "results").exists()
    # an output folder inside the archive's folder is written relative and resolves against the archive
    sc = gain_lag(tmp_path, fmus, output=str(tmp_path / "exported" / "runs"))
    settings = etree.fromstring(members(ssp.export_ssp(sc, path))["SystemStructure.ssd"]).find(
        "ssd:System/ssd:Annotations/ssc:Annotation/em:Settings", NS)
    assert '"output": "runs"' in settings.text
    moved = tmp_path / "moved" / "gain_lag.ssp"
    moved.parent.mkdir()
    moved.write_bytes(path.read_bytes())
    assert ssp.load_ssp(moved).output == tmp_path / "moved" / "runs"


def test_step_stop_and_parameters_where_tools_read_them(fmus, tmp_path):
    from fmpy.ssp.ssd import read_ssd, read_ssv

    path = ssp.export_ssp(gain_lag(tmp_path, fmus), tmp_path / "g.ssp")
    root = etree.fromstring(members(path)["SystemStructure.ssd"])
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert (float(experiment.get("startTime")), float(experiment.get("stopTime"))) == (0.0, STOP)
    osp = experiment.find(".//{http://opensimulationplatform.com/SSP/OSPAnnotations}FixedStepAlgorithm")
    oms = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']//oms:FixedStepMaster", NS)
    assert float(osp.get("baseStepSize")) == float(oms.get("stepSize")) == H
    read_ssd(str(path))  # fmpy validates the SSD against the SSP 1.0 schema
    values = {p.name: float(p.value) for p in read_ssv(str(path), resource="resources/system.ssv").parameters}
    assert values == {"G1.k": 3.0, "G1.u": 2.0, "L.T": T_LAG}  # hierarchical names, as fmpy's simulator takes them


def test_unit_conversion_written_once_and_both_forms_read(test_fmus, tmp_path):
    """ramp (y in m/s) feeds the mm integrator (u in mm/s): the SSD carries the two units and
    no transformation; suppressUnitConversion with the factor 1000 is read as the same
    connection; a transformation added to the conversion is applied on top of it (1e6),
    as SSP 1.0 says, and pointed out."""
    data = {"units": {"a": {"fmu": str(test_fmus / "ramp.fmu"), "parameters": {"c": 0.25}},
                      "b": {"fmu": str(test_fmus / "integrator_mm.fmu")}},
            "connections": ["a.y -> b.u"], "stop": 0.1, "step": 0.01, "output": str(tmp_path / "out")}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    path = ssp.export_ssp(load(tmp_path / "s.yaml"), tmp_path / "u.ssp")
    ssd_text = members(path)["SystemStructure.ssd"].decode()
    root = etree.fromstring(ssd_text.encode())
    (conn,) = root.findall("ssd:System/ssd:Connections/ssd:Connection", NS)
    assert conn.find("ssc:LinearTransformation", NS) is None and conn.get("suppressUnitConversion") is None
    unit = {c.get("name"): c.find("ssd:Connectors/ssd:Connector[@name='{}']/ssc:Real".format(
        "y" if c.get("name") == "a" else "u"), NS).get("unit") for c in root.findall("ssd:System/ssd:Elements/*", NS)}
    assert unit == {"a": "m/s", "b": "mm/s"}
    assert [(c.scale, c.offset) for c in ssp.load_ssp(path).connections] == [(1000.0, 0.0)]

    def variant(name, replacement):
        text = ssd_text.replace('endConnector="u" />', replacement).replace('endConnector="u"/>', replacement)
        with zipfile.ZipFile(path) as src, zipfile.ZipFile(tmp_path / name, "w") as dst:
            for item in src.namelist():
                dst.writestr(item, text if item == "SystemStructure.ssd" else src.read(item))
        return ssp.load_ssp(tmp_path / name)

    suppressed = variant("s.ssp", 'endConnector="u" suppressUnitConversion="true"><ssc:LinearTransformation '
                                  'factor="1000.0"/></ssd:Connection>')
    assert [(c.scale, c.offset, c.unit_conversion) for c in suppressed.connections] == [(1000.0, 0.0, False)]
    both = variant("d.ssp", 'endConnector="u"><ssc:LinearTransformation factor="1000.0"/></ssd:Connection>')
    assert [(c.scale, c.offset) for c in both.connections] == [(1e6, 0.0)]
    assert any("applied in addition" in w for w in both.warnings)


def test_transformation_exported_and_read_back(fmus, tmp_path):
    sc = gain_lag(tmp_path, fmus, factor=2.0, offset=1.0)
    back = ssp.load_ssp(ssp.export_ssp(sc, tmp_path / "t.ssp"), LoadOptions(output=str(tmp_path / "o")))
    assert [(c.scale, c.offset, c.transform) for c in back.connections] == [(2.0, 1.0, (2.0, 1.0))]


def test_export_nested_one_level_by_hand_survives(fmus, tmp_path):
    """The exported system is moved into a system 'inner' of a new top system, as a user
    of another tool would wrap it: same trajectories under the flattened names."""
    sc = gain_lag(tmp_path, fmus, output=str(tmp_path / "flat"))
    path = ssp.export_ssp(sc, tmp_path / "flat.ssp")
    files = members(path)
    root = etree.fromstring(files["SystemStructure.ssd"])
    inner = root.find("ssd:System", NS)
    inner.set("name", "inner")  # keeps its annotations: the master's settings are read from the top only
    top = etree.Element(ssp.common.q("ssd", "System"), name="outer")
    etree.SubElement(top, ssp.common.q("ssd", "Elements")).append(inner)
    root.insert(0, top)
    files["SystemStructure.ssd"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    nested = tmp_path / "nested.ssp"
    with zipfile.ZipFile(nested, "w") as archive:
        for name, data in files.items():
            archive.writestr(name, data)
    back = ssp.load_ssp(nested, LoadOptions(output=str(tmp_path / "nested")))
    assert [u.name for u in back.units] == ["inner.G1", "inner.L"]
    assert back.unit("inner.G1").parameters == {"k": 3.0} and back.step == H
    a, b = run_columns(sc, tmp_path / "flat"), run_columns(back, tmp_path / "nested")
    assert a["L.x"] == b["inner.L.x"] and a["G1.y"] == b["inner.G1.y"]
    for t, x in zip(a["time"], a["L.x"]):
        assert x == pytest.approx(6.0 * (1 - math.exp(-t / T_LAG)), rel=1e-13, abs=1e-15)
