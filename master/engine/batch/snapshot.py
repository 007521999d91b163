"""The FMU snapshot of a batch: copies of the scenario's FMUs in ``<output>/fmus``, which
every run of the batch uses, even if fmus/ is rebuilt meanwhile."""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Dict


def snapshot(sc, out: Path, keep_existing: bool = False) -> Dict[str, str]:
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
