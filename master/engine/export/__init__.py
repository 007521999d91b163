"""A checked scenario as one FMI 2.0 or 3.0 co-simulation FMU (``master export-fmu``).

The FMU holds:

* ``resources/<unit>/``: every embedded FMU unpacked (its binaries loaded from there);
* ``resources/container.txt``: the configuration the container reads at instantiation
  (:mod:`.config`, the one writer; its reader is ``c/container_config.c``);
* ``binaries/<platform>/<id>``: the container library (:mod:`.build`): the container's C
  sources and the compiled core (``master/engine/core/core.c``) as its master, for linux64
  and, where every embedded FMU has a win64 binary and mingw-w64 is installed, win64;
* ``modelDescription.xml`` (:mod:`.description`).

:mod:`.plan` decides what goes in and refuses, naming the unit, what cannot: Python FMUs,
FMUs without a linux64 binary, table and model-exchange units, algorithms other than
jacobi and gauss-seidel.
"""
from __future__ import annotations

import hashlib
import re
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Tuple

from master.engine.export import build, config, description
from master.engine.export.plan import ContainerPlan, ExportError, ExportOptions, plan
from master.engine.scenario import Scenario

__all__ = ["ExportError", "ExportOptions", "Exported", "export_fmu", "model_identifier", "plan"]


@dataclass(frozen=True)
class Exported:
    path: Path
    plan: ContainerPlan
    platforms: Tuple[str, ...]   # the container platforms the FMU has a binary for


def model_identifier(path: Path) -> str:
    """The FMU's model identifier (its binaries' name) from its file name: a C identifier."""
    ident = re.sub(r"\W", "_", Path(path).stem) or "system"
    return "_" + ident if ident[0].isdigit() else ident


def _unpacked(info, stem: str):
    """(member, bytes) of an embedded FMU under resources/<stem>/."""
    with zipfile.ZipFile(info.path) as z:
        for item in z.infolist():
            if not item.is_dir():
                yield f"resources/{stem}/{item.filename}", z.read(item)


def export_fmu(sc: Scenario, path: Path, options: ExportOptions = ExportOptions()) -> Exported:
    """Write the scenario ``sc`` as one FMU at ``path``; raises :class:`ExportError` when it
    cannot be (every reason), :class:`master.engine.export.build.BuildError` when the
    container library does not compile."""
    path = Path(path)
    p = plan(sc, options)
    text = config.text(p)
    token = "{" + str(uuid.UUID(hashlib.sha256(text.encode()).hexdigest()[:32])) + "}"
    identifier = model_identifier(path)
    libraries = build.libraries(options.fmi, identifier, p.platforms)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", description.model_description(p, token, identifier))
        for member, data in libraries.items():
            z.writestr(member, data)
        z.writestr(f"resources/{config.FILE}", text)
        for u in p.units:
            for member, data in _unpacked(u.info, u.stem):
                z.writestr(member, data)
    tmp.replace(path)
    platforms = tuple(pl for pl in build.FOLDERS if any(m.startswith(f"binaries/{d}/") for m in libraries
                                                        for d in build.FOLDERS[pl][:2]))
    return Exported(path, p, platforms)
