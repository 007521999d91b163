"""SSP 1.0 (System Structure and Parameterization) export and import of scenarios.

* :func:`export_ssp(scenario, path)` writes an ``.ssp`` archive (:mod:`.export`);
* :func:`load_ssp(path, options) -> Scenario` reads one, ours or another tool's
  (:mod:`.read`): nested systems flattened (:mod:`.flatten`), parameter bindings and
  mappings at every level (:mod:`.parameters`), connection transformations, the step
  from the DefaultExperiment or the annotations tools write, validation against the
  SSP 1.0 schemas (:mod:`.schema`). Every refusal is an :class:`SspError` naming the
  file inside the archive and the element. :func:`read_ssp` gives the scenario mapping
  before the check (the loader, :mod:`master.engine.loading`, applies a request's
  overrides to it) and :func:`checked` checks it.

See docs/exchange.md for what is supported and what is refused.
"""
from master.engine.ssp.common import NS, SSD_NAME, SspError
from master.engine.ssp.export import export_ssp
from master.engine.ssp.read import SspMapping, checked, extract_ssp, load_ssp, read_ssp

__all__ = ["NS", "SSD_NAME", "SspError", "export_ssp", "SspMapping", "checked", "extract_ssp", "load_ssp", "read_ssp"]
