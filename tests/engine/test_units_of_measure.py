"""Unit conversion across a connection: y_dst = scale * y_src + offset, from the SI exponents,
factors and offsets of both units (independent values: the SI definitions of the units)."""
from __future__ import annotations

import math

import pytest

from master.engine.units_of_measure import BASE, KNOWN, conversion, resolve


@pytest.mark.parametrize("src, dst, scale, offset", [
    ("mm", "m", 1e-3, 0.0),
    ("m", "mm", 1e3, 0.0),
    ("kPa", "Pa", 1e3, 0.0),
    ("deg", "rad", math.pi / 180, 0.0),
    ("mm3/s", "m3/s", 1e-9, 0.0),
    ("L/min", "m3/s", 1e-3 / 60, 0.0),
    ("N.mm", "N.m", 1e-3, 0.0),
    ("degC", "K", 1.0, 273.15),
    ("K", "degC", 1.0, -273.15),
])
def test_conversion_factors_and_offsets(src, dst, scale, offset):
    (s, o), reason = conversion(src, dst)
    assert reason is None
    assert s == pytest.approx(scale, rel=1e-15) and o == pytest.approx(offset, abs=1e-12)


def test_converting_there_and_back_is_the_identity():
    for src, dst in (("degC", "K"), ("mm/s", "m/s"), ("bar", "kPa")):
        (s1, o1), _ = conversion(src, dst)
        (s2, o2), _ = conversion(dst, src)
        x = 37.5
        assert s2 * (s1 * x + o1) + o2 == pytest.approx(x, rel=1e-14)


def test_same_or_missing_unit_is_no_conversion():
    assert conversion("Pa", "Pa") == ((1.0, 0.0), None)
    assert conversion(None, "Pa") == ((1.0, 0.0), None)
    assert conversion("m", "") == ((1.0, 0.0), None)


def test_incompatible_and_unknown_units_say_which():
    assert conversion("rad", "Pa")[1] == "unit 'rad' -> 'Pa': incompatible dimensions"
    _, reason = conversion("furlong", "m")
    assert "'furlong'" in reason and "no known conversion" in reason


def test_fmu_definitions_come_before_the_table():
    class Unit:  # an FMU's <Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>
        m, factor, offset = 1, 0.001, 0.0
    assert resolve("mm", {"mm": Unit()}) == KNOWN["mm"]
    assert resolve("myunit", {"myunit": Unit()}) == ((0, 1, 0, 0, 0, 0, 0, 0), 0.001, 0.0)


def test_pascal_is_kg_per_metre_second_squared():
    exps, factor, offset = KNOWN["Pa"]
    assert dict(zip(BASE, exps)) == {"kg": 1, "m": -1, "s": -2, "A": 0, "K": 0, "mol": 0, "cd": 0, "rad": 0}
    assert (factor, offset) == (1.0, 0.0)
