"""The FMU copies of a batch: the scenario's FMUs copied into ``<output>/fmus``, which
every run of the batch uses, even if fmus/ is rebuilt meanwhile (not to be confused with
:mod:`master.engine.snapshot`, the FMU states a rollback restores)."""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Dict


def copy_fmus(sc, out: Path, keep_existing: bool = False) -> Dict[str, str]:
    """unit -> absolute path of its copy in ``out/fmus/<unit>.fmu`` (keep_existing: a copy
    already there is kept, for a resumed batch)."""
    folder = (Path(out) / "fmus").resolve()
    folder.mkdir(parents=True, exist_ok=True)
    fmus = {}
    for spec in sc.units:
        target = folder / f"{spec.name}.fmu"
        if not (keep_existing and target.exists()):
            shutil.copy2(spec.fmu, target)
        fmus[spec.name] = str(target)
    return fmus
