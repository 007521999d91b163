"""Extensions of the master, found by name: every module ``master/ext_*.py``.

Such a module registers what it adds when it is imported:

* algorithms: ``@master.algorithms.register`` on an :class:`master.algorithms.Algorithm`;
* subcommands: ``master.cli.SUBCOMMANDS["sweep"] = (help, add_arguments, handler)``;
* scenario formats: ``master.scenario.LOADERS[".ssp"] = load_function`` (same keyword
  arguments as :func:`master.scenario.load`, returns a checked Scenario).

:func:`load_plugins` imports them once; :func:`master.scenario.load`,
:func:`master.scenario.parse` and the CLI call it, so an extension is active wherever
scenarios are read, with no edit to the core modules.
"""
from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path
from typing import List

_loaded: List[str] = []
_done = [False]


def load_plugins() -> List[str]:
    """Import every master.ext_* module (once); returns their names."""
    if _done[0]:
        return list(_loaded)
    _done[0] = True  # set first: an extension importing master.scenario must not recurse
    for info in sorted(pkgutil.iter_modules([str(Path(__file__).parent)]), key=lambda m: m.name):
        if info.name.startswith("ext_"):
            importlib.import_module(f"master.{info.name}")
            _loaded.append(info.name)
    return list(_loaded)
