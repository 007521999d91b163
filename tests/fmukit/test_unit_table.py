"""The SI base exponents our build writes into UnitDefinitions (fmukit.slave.UNIT_BASE)
agree with the master's conversion table for FMUs without definitions (KNOWN).

The units never import the master and the master's engine never imports the units, so
the two tables are kept apart on purpose; this test (which may import both) keeps them
from drifting apart.
"""
from __future__ import annotations

import pytest

from master.engine import units_of_measure as UOM
from fmukit.slave import BASE_UNITS, UNIT_BASE


def test_same_base_units_in_the_same_order():
    assert tuple(BASE_UNITS) == tuple(UOM.BASE)


@pytest.mark.parametrize("unit", sorted(UNIT_BASE))
def test_unit_resolves_to_the_same_si_base_exponents(unit):
    assert unit in UOM.KNOWN, f"{unit!r} (fmukit.slave.UNIT_BASE) is not in the master's KNOWN table"
    exponents, factor, offset = UOM.KNOWN[unit]
    ours = tuple(UNIT_BASE[unit].get(base, 0) for base in BASE_UNITS)
    assert exponents == ours, f"{unit!r}: master {dict(zip(BASE_UNITS, exponents))}, units {UNIT_BASE[unit]}"
    assert (factor, offset) == (1.0, 0.0), f"{unit!r} is an SI coherent unit: factor 1, offset 0"


def test_port_declares_a_unit_outside_the_table():
    from fmukit.slave import Port

    port = Port("k", "parameter", "N/m", "spring rate", 1.0, {"kg": 1, "s": -2})
    assert port.base_exponents == {"kg": 1, "s": -2}
    assert Port("x", "output", "m", "position", 0.0).base_exponents == {"m": 1}
    with pytest.raises(ValueError, match="not in UNIT_BASE"):
        Port("k", "parameter", "N/m", "spring rate", 1.0)
    with pytest.raises(ValueError, match="contradicts"):
        Port("x", "output", "m", "position", 0.0, {"m": 2})
    with pytest.raises(ValueError, match="not FMI base units"):
        Port("k", "parameter", "N/m", "spring rate", 1.0, {"newton": 1})


def test_test_fmus_declare_their_units_without_touching_the_table(study_fmus):
    from fmpy import read_model_description

    assert "N/m" not in UNIT_BASE and "N.s/m" not in UNIT_BASE
    md = read_model_description(str(study_fmus["mass"]))
    defined = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert (defined["N/m"].kg, defined["N/m"].s, defined["N/m"].m) == (1, -2, 0)
    assert (defined["N.s/m"].kg, defined["N.s/m"].s, defined["N.s/m"].m) == (1, -1, 0)
