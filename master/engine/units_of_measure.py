"""Units of measure across a connection: compatibility check and the linear conversion.

A unit string resolves to (SI base-unit exponents, factor, offset) such that
``value_SI = factor * value + offset``. The FMU's own ``<UnitDefinitions>`` win; the
small :data:`KNOWN` table covers FMUs that declare a ``unit`` attribute without
definitions. A connection from unit ``a`` to unit ``b`` with equal exponents becomes
``y = scale * x + offset`` with ``scale = f_a / f_b`` and ``offset = (o_a - o_b) / f_b``.
"""
from __future__ import annotations

import math
from typing import Dict, Mapping, Optional, Tuple

#: order of the FMI 2.0 BaseUnit exponents
BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

Resolved = Tuple[Tuple[int, ...], float, float]


def _u(factor=1.0, offset=0.0, **exps) -> Resolved:
    return tuple(exps.get(b, 0) for b in BASE), float(factor), float(offset)


#: unit string -> (exponents, factor, offset). Spelling follows FMI/Modelica ("N.m", "m3/s").
KNOWN: Dict[str, Resolved] = {
    "1": _u(),
    "m": _u(m=1), "mm": _u(1e-3, m=1), "um": _u(1e-6, m=1), "cm": _u(1e-2, m=1), "km": _u(1e3, m=1),
    "m2": _u(m=2), "mm2": _u(1e-6, m=2),
    "m3": _u(m=3), "mm3": _u(1e-9, m=3), "mL": _u(1e-6, m=3), "ml": _u(1e-6, m=3),
    "uL": _u(1e-9, m=3), "L": _u(1e-3, m=3), "l": _u(1e-3, m=3),
    "s": _u(s=1), "ms": _u(1e-3, s=1), "min": _u(60.0, s=1), "h": _u(3600.0, s=1),
    "1/s": _u(s=-1), "Hz": _u(s=-1),
    "m/s": _u(m=1, s=-1), "mm/s": _u(1e-3, m=1, s=-1), "m/s2": _u(m=1, s=-2),
    "m3/s": _u(m=3, s=-1), "mm3/s": _u(1e-9, m=3, s=-1), "mL/s": _u(1e-6, m=3, s=-1),
    "mL/min": _u(1e-6 / 60, m=3, s=-1), "uL/s": _u(1e-9, m=3, s=-1), "L/min": _u(1e-3 / 60, m=3, s=-1),
    "rad": _u(rad=1), "deg": _u(math.pi / 180, rad=1),
    "rad/s": _u(rad=1, s=-1), "deg/s": _u(math.pi / 180, rad=1, s=-1), "rad/s2": _u(rad=1, s=-2),
    "Pa": _u(kg=1, m=-1, s=-2), "kPa": _u(1e3, kg=1, m=-1, s=-2), "MPa": _u(1e6, kg=1, m=-1, s=-2),
    "bar": _u(1e5, kg=1, m=-1, s=-2), "mbar": _u(1e2, kg=1, m=-1, s=-2),
    "N": _u(kg=1, m=1, s=-2), "N.m": _u(kg=1, m=2, s=-2), "N.mm": _u(1e-3, kg=1, m=2, s=-2),
    "mN.m": _u(1e-3, kg=1, m=2, s=-2),
    "N.m/rad": _u(kg=1, m=2, s=-2, rad=-1), "N.m.s/rad": _u(kg=1, m=2, s=-1, rad=-1),
    "kg": _u(kg=1), "g": _u(1e-3, kg=1), "kg.m2": _u(kg=1, m=2),
    "K": _u(K=1), "degC": _u(1.0, 273.15, K=1),
    "W": _u(kg=1, m=2, s=-3), "J": _u(kg=1, m=2, s=-2),
    "Pa.s/m3": _u(kg=1, m=-4, s=-1),
    # Herschel-Bulkley consistency: Pa.s^n depends on the behaviour index n; read with Pa as
    # its base unit (our FMUs declare Pa at the reference shear rate 1 1/s, see
    # docs/parameters-extruder.md)
    "Pa.s^n": _u(kg=1, m=-1, s=-2),
}


def resolve(unit: str, definitions: Mapping[str, object] = {}) -> Optional[Resolved]:
    """(exponents, factor, offset) of a unit string, or None if unknown.

    definitions: unit name -> fmpy BaseUnit (attributes kg, m, ..., factor, offset) read
    from the FMU's <UnitDefinitions>; consulted first.
    """
    base = definitions.get(unit)
    if base is not None:
        return (tuple(int(getattr(base, b, 0) or 0) for b in BASE),
                float(getattr(base, "factor", 1.0) or 1.0), float(getattr(base, "offset", 0.0) or 0.0))
    return KNOWN.get(unit)


def conversion(src: Optional[str], dst: Optional[str], src_defs: Mapping = {}, dst_defs: Mapping = {}
               ) -> Tuple[Optional[Tuple[float, float]], Optional[str]]:
    """((scale, offset), None) for a known conversion, (None, reason) when incompatible.

    No unit declared on either side, or the same string on both, is (1, 0): nothing to check.
    """
    if not src or not dst or src == dst:
        return (1.0, 0.0), None
    a, b = resolve(src, src_defs), resolve(dst, dst_defs)
    if a is None or b is None:
        unknown = src if a is None else dst
        return None, (f"unit '{src}' -> '{dst}': no known conversion (unit '{unknown}' has no "
                      f"definition in the FMU and is not in master.engine.units_of_measure.KNOWN)")
    if a[0] != b[0]:
        return None, f"unit '{src}' -> '{dst}': incompatible dimensions"
    scale = a[1] / b[1]
    offset = (a[2] - b[2]) / b[1]
    return (scale, offset), None
