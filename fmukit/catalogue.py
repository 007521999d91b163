"""What a project tells the kit about its FMUs: which Python adapters and which C twins
it has, and where their sources are.

A project states its :class:`Catalogue` once (the Endo AM units: ``units/catalogue.py``)
and hands it to :func:`fmukit.build.build`; the kit itself knows no project.
"""
from __future__ import annotations

import importlib
import importlib.metadata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Mapping, Optional, Tuple

from fmukit.slave import UnitSlave


@dataclass(frozen=True)
class State:
    """One continuous state of a twin's model-exchange interface: an existing Real variable
    of the twin (an output such as a pressure) or, when the Python unit has no variable
    of that name, a local one added after the Python unit's variables. unit and
    description are those of an added variable (an existing one keeps its own)."""

    name: str
    unit: str = "1"
    description: str = ""


@dataclass(frozen=True)
class ModelExchange:
    """What a twin's model-exchange interface declares beyond its co-simulation one.

    states: the continuous states in the order of ModelStructure/Derivatives (each gets a
    derivative variable ``der(<name>)``; none: an algebraic model, outputs from inputs and
    time). event_indicators: their number (the C model's ``cfmu_me_event_indicators``).
    feedthrough: output -> inputs it depends on directly in continuous time beyond the
    adapter's ``FEEDTHROUGH`` (a co-simulation step computes such an output at the
    step's end only, model exchange whenever it is read); the model description declares
    the union, which holds for both interfaces.
    """

    states: Tuple[State, ...] = ()
    event_indicators: int = 0
    feedthrough: Mapping[str, Tuple[str, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class Twin:
    """One C twin: the Python adapter it mirrors and the constants its C code needs.

    role: the unit (key of :attr:`Catalogue.adapters`) whose variables the twin has.
    constants: function returning name -> value for ``<role>_params.h`` (numbers,
    strings, float sequences as static arrays). Which outputs feed through from which
    inputs is the adapter's ``FEEDTHROUGH``. fmi3: the twin is also built as an FMI 3.0
    co-simulation FMU (unit :attr:`fmi3_identifier`), from the same C source. headers:
    further headers of the catalogue's ``c_dir`` the twin includes (one C function shared
    by several twins has one file). model_exchange: the FMI 2.0 twin offers model exchange
    too, from the same binary (:class:`ModelExchange`; None: co-simulation only).
    """

    role: str
    constants: Callable[[], Mapping[str, object]] = dict
    fmi3: bool = True
    headers: Tuple[str, ...] = ()
    model_exchange: Optional[ModelExchange] = None

    @property
    def identifier(self) -> str:
        """The twin's unit name, FMU file stem and modelIdentifier (FMI 2.0)."""
        return f"{self.role}_c"

    @property
    def fmi3_identifier(self) -> str:
        """The same of the twin's FMI 3.0 FMU."""
        return f"{self.role}_c3"

    def identifier_of(self, fmi_version: int) -> str:
        return self.fmi3_identifier if fmi_version == 3 else self.identifier


@dataclass(frozen=True)
class Catalogue:
    """The FMUs of one project.

    package: import name of the package holding the adapters (packed into every Python
    FMU, under a name of its own). package_dir: folder of its sources (default: where the
    package is imported from; a copy elsewhere builds from that copy). adapters: unit ->
    adapter module in the package (one pythonfmu slave each). twins: the C twins.
    c_dir: folder of the twins' C sources (``<role>.c`` and ``<role>_*.h``).
    guid_namespace: prefix of the twins' GUIDs (uuid5 of ``<namespace>/<unit>/<interface>``).
    optional_imports: imports of the packed code that no FMU call executes (not
    requirements of the FMU), import name -> why. distribution: the installed
    distribution whose name and version every FMU names as its ``generationTool``
    (:attr:`generation_tool`; None: the kit's own name, ``fmukit``).
    """

    package: str
    adapters: Mapping[str, str]
    twins: Mapping[str, Twin] = field(default_factory=dict)
    c_dir: Optional[Path] = None
    package_dir: Optional[Path] = None
    guid_namespace: str = "fmukit"
    optional_imports: Mapping[str, str] = field(default_factory=dict)
    distribution: Optional[str] = None

    @property
    def source_dir(self) -> Path:
        """Folder of the package's sources (:attr:`package_dir`, or the imported package's)."""
        if self.package_dir is not None:
            return Path(self.package_dir)
        return Path(importlib.import_module(self.package).__file__).resolve().parent

    @property
    def units(self) -> List[str]:
        """Every unit: the Python adapters, the C twins (FMI 2.0), their FMI 3.0 FMUs."""
        return [*self.adapters, *self.twins, *self.fmi3_twins]

    @property
    def fmi3_twins(self) -> Dict[str, Twin]:
        """FMI 3.0 unit name -> its twin, for the twins built as FMI 3.0 too."""
        return {t.fmi3_identifier: t for t in self.twins.values() if t.fmi3}

    def twin_unit(self, unit: str) -> Optional[Tuple[Twin, int]]:
        """(twin, FMI major version) of a C twin's unit name, None for a Python adapter."""
        if unit in self.twins:
            return self.twins[unit], 2
        fmi3 = self.fmi3_twins
        return (fmi3[unit], 3) if unit in fmi3 else None

    @property
    def generation_tool(self) -> str:
        """``generationTool`` of every FMU built: ``<distribution> <its installed version>``.
        Raises RuntimeError if the distribution is not installed (its version is read
        from the installed metadata, which pyproject.toml's version becomes)."""
        if self.distribution is None:
            return "fmukit"
        try:
            return f"{self.distribution} {importlib.metadata.version(self.distribution)}"
        except importlib.metadata.PackageNotFoundError:
            raise RuntimeError(f"Catalogue.distribution {self.distribution!r} is not installed, so its version "
                               "(the FMUs' generationTool) is unknown: install the project (pip install -e .)") from None

    def adapter_script(self, unit: str) -> Path:
        return self.source_dir / f"{self.adapters[unit]}.py"

    def adapter_class(self, unit: str) -> type:
        """The one :class:`UnitSlave` subclass the adapter module of ``unit`` defines."""
        name = f"{self.package}.{self.adapters[unit]}"
        module = importlib.import_module(name)
        classes = [c for c in vars(module).values()
                   if isinstance(c, type) and issubclass(c, UnitSlave) and c.__module__ == name]
        if len(classes) != 1:
            raise RuntimeError(f"{self.package}/{self.adapters[unit]}.py must define exactly one UnitSlave, "
                               f"found {classes}")
        return classes[0]

    def feedthrough(self, unit: str) -> Dict[str, tuple]:
        return dict(self.adapter_class(unit).FEEDTHROUGH)
