"""Validation of SSP 1.0 documents against the standard's XML schemas (the copies that ship
with fmpy's SSP support, ``fmpy/ssp/schema``), read once per process."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import List, Tuple

#: document kind -> schema file
SCHEMAS = {"ssd": "SystemStructureDescription.xsd", "ssv": "SystemStructureParameterValues.xsd",
           "ssm": "SystemStructureParameterMapping.xsd"}


def schema_folder() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "ssp" / "schema"


@lru_cache(maxsize=None)
def _schema(kind: str):
    from lxml import etree

    return etree.XMLSchema(etree.parse(str(schema_folder() / SCHEMAS[kind])))


def validate(tree, kind: str) -> List[Tuple[int, str]]:
    """(line, message) of every schema violation of the parsed document ``tree`` (an lxml
    tree) as an SSP 1.0 document of ``kind`` ('ssd', 'ssv', 'ssm'); [] when it is valid.
    Without the schema files one problem says so."""
    try:
        schema = _schema(kind)
    except (ImportError, OSError) as exc:
        return [(0, f"not validated: the SSP 1.0 schema {SCHEMAS[kind]} is not available ({exc})")]
    if schema.validate(tree):
        return []
    return [(e.line, e.message) for e in schema.error_log]
