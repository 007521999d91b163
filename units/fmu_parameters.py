"""From an FMU's parameter values (by port name) to a unit's parameter dataclass.

Each physics module names, once, which port sets which field of its parameter dataclass
(``PARAMETER_PORTS``: field -> port); its FMU adapter and the monolithic reference of the
study both build the parameters through that mapping, so renaming a port cannot leave
one of them behind.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping


def replace_from_ports(base, values: Mapping[str, Any], ports: Mapping[str, str]):
    """``base`` with every field whose port (``ports[field]``) is in ``values`` replaced; a
    value takes the type of the field it replaces (an FMU Real may carry an integer field)."""
    changes = {}
    for field, port in ports.items():
        if port not in values:
            continue
        current, value = getattr(base, field), values[port]
        if isinstance(current, bool):
            changes[field] = bool(value)
        elif isinstance(current, (int, float, str)):
            changes[field] = type(current)(value)
        else:
            changes[field] = value
    return dataclasses.replace(base, **changes) if changes else base
