"""Names in a scenario: ``unit.variable`` references and values checked against an FMI
type. Patterns and did-you-mean hints are those of :mod:`master.engine.patterns`."""
from __future__ import annotations

import math
from typing import Any, Iterable, Optional, Tuple

from master.engine.fmi import Variable


def is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def as_number(x):
    """x, or float(x) for strings such as '1e5' (YAML 1.1 reads those as strings)."""
    if isinstance(x, str):
        try:
            return float(x)
        except ValueError:
            return x
    return x


def positive_number(ck, key: str, raw, expect: str):
    """``raw`` (a number or a numeric string) as a float when it is a finite number > 0;
    otherwise None, with the error ``{expect}, got {raw!r}`` on ``key`` of the checker
    ``ck``. None (not given) is None without an error."""
    if raw is None:
        return None
    value = as_number(raw)
    if not is_number(value) or value <= 0:
        ck.error(key, f"{expect}, got {raw!r}")
        return None
    return float(value)


def coerce_value(var: Variable, value) -> Tuple[Any, Optional[str]]:
    """A YAML value checked against the variable's FMI type: (value, None) or (None, reason)."""
    t = var.type
    if t == "Real":
        value = as_number(value)
        if is_number(value):
            return float(value), None
        return None, f"'{var.name}' is Real; got {value!r}"
    if t in ("Integer", "Enumeration"):
        if isinstance(value, int) and not isinstance(value, bool):
            return value, None
        return None, f"'{var.name}' is {t}; got {value!r}"
    if t == "Boolean":
        if isinstance(value, bool):
            return value, None
        return None, f"'{var.name}' is Boolean (true/false); got {value!r}"
    if t == "String":
        if isinstance(value, str):
            return value, None
        return None, f"'{var.name}' is String; got {value!r}"
    return None, f"'{var.name}' has unsupported type {t}"


def split_ref(ref: str, units: Iterable[str] = ()) -> Tuple[str, str]:
    """'unit.variable' -> (unit, variable); the variable may itself contain dots. A unit
    name may contain dots too (units of a flattened SSP system, ``SuT.mass``): the longest
    of ``units`` the reference starts with (then a dot) is the unit, else the text up to
    the first dot."""
    ref = ref.strip()
    known = [u for u in units if ref.startswith(u + ".") and len(ref) > len(u) + 1]
    if known:
        unit = max(known, key=len)
        return unit, ref[len(unit) + 1:]
    unit, dot, var = ref.partition(".")
    if not dot or not unit or not var:
        raise ValueError(f"'{ref}' is not of the form unit.variable")
    return unit, var
