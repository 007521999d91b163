"""Direct feedthrough, as the built FMUs declare it and as they behave.

For every unit of the registry (``units.catalogue.ADAPTERS``, so a new unit is covered
without editing this file) and its C twin where there is one: at a communication point,
in step mode, each input is perturbed alone (fmi2SetXxx, then fmi2GetXxx of every
output, no fmi2DoStep in between); exactly the outputs whose ``dependencies`` in
ModelStructure/Outputs list that input change. The FMU's behaviour is the oracle for
what it declares (the adapter's ``FEEDTHROUGH`` is where both come from, so comparing
the two would compare the code with itself). A twin with a model-exchange interface
declares what feeds through in either interface; its co-simulation behaviour here shows
the declared dependencies but those only model exchange has (the catalogue's
``ModelExchange.feedthrough``; the continuous-time behaviour is checked in
test_c_twins_model_exchange.py). An output that does not feed through must
come back bit for bit; one that does must differ. Each input is tried with a perturbation up and one down (of 10 %
of its value plus one unit of 1e-6), so a clipped law (the flow controller keeps
Q_in >= 0) still shows its dependence in one of the two directions.
"""
from __future__ import annotations

from typing import Dict, List

import pytest

from tests.helpers import unit_fmus
from units.catalogue import ADAPTERS

FMUS = [(unit, unit) for unit in ADAPTERS] + [(f"{unit}_c", unit) for unit in ADAPTERS
                                              if f"{unit}_c" in unit_fmus.TWINS]


def _declared(md) -> Dict[str, List[str]]:
    """output name -> names of the inputs its dependencies list (sorted)."""
    return {out.variable.name: sorted(d.name for d in (out.dependencies or [])) for out in md.outputs}


def test_every_output_declares_its_dependencies(fmu_dir):
    """No output leaves its dependencies out (which FMI 2.0 reads as 'every input')."""
    import zipfile
    from xml.etree import ElementTree as ET

    for fmu, _ in FMUS:
        with zipfile.ZipFile(unit_fmus.fmu_path(fmu, fmu_dir)) as archive:
            root = ET.fromstring(archive.read("modelDescription.xml"))
        unknowns = root.findall("ModelStructure/Outputs/Unknown")
        assert unknowns, fmu
        assert all(u.get("dependencies") is not None for u in unknowns), fmu


def _getter(slave, variable):
    return {"Real": slave.getReal, "Integer": slave.getInteger, "Boolean": slave.getBoolean}[variable.type]


def _outputs(slave, outputs) -> Dict[str, object]:
    return {v.name: _getter(slave, v)([v.valueReference])[0] for v in outputs}


@pytest.mark.parametrize("fmu,unit", FMUS, ids=[f for f, _ in FMUS])
def test_perturbing_one_input_changes_exactly_its_dependent_outputs(fmu, unit, fmu_dir, open_fmu):
    opened = open_fmu(unit_fmus.fmu_path(fmu, fmu_dir), f"{fmu}_feedthrough")
    md, slave = opened.md, opened.slave
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    outputs = [o.variable for o in md.outputs]
    declared = _declared(md)
    assert all(v.type == "Real" for v in inputs), "only Real inputs are perturbed here"
    slave.exitInitializationMode()
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)  # a communication point in step mode
    for variable in inputs:
        vr = [variable.valueReference]
        value = slave.getReal(vr)[0]
        before = _outputs(slave, outputs)
        changed = set()
        for sign in (1.0, -1.0):
            slave.setReal(vr, [value + sign * (0.1 * abs(value) + 1e-6)])
            after = _outputs(slave, outputs)
            changed |= {name for name in before if after[name] != before[name]}
            slave.setReal(vr, [value])
            assert _outputs(slave, outputs) == before, f"{fmu}: outputs do not return with {variable.name}"
        expected = {name for name, deps in declared.items() if variable.name in deps
                    and variable.name not in _model_exchange_only(fmu, name)}
        assert changed == expected, f"{fmu}: perturbing {variable.name} changed {sorted(changed)}"


def _model_exchange_only(fmu: str, output: str) -> set:
    """Inputs ``output`` of the twin ``fmu`` depends on through model exchange only."""
    twin = unit_fmus.CATALOGUE.twins.get(fmu)
    if twin is None or twin.model_exchange is None:
        return set()
    return set(twin.model_exchange.feedthrough.get(output, ())) - set(unit_fmus.CATALOGUE.feedthrough(twin.role)
                                                                     .get(output, ()))
