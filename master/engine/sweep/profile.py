"""What a study adds to the generic sweep: algorithm presets, compared outputs, display
units, accuracy targets, stability floors and an optional reference solution.

The base :class:`Profile` knows nothing of any system: algorithms are registered names or
``name:key=value;key=value``, compared outputs are results columns, errors are compared
with the finest step of each algorithm. A study subclasses it (the Endo AM study:
:mod:`master.endo_am.sweep_profile`).
"""
from __future__ import annotations

from typing import Callable, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np
import yaml

from master.engine.algorithms import REGISTRY, canonical_names
from master.engine.sweep.jobs import Variant


class Profile:
    #: compared outputs when the caller names none
    compare: Sequence[str] = ()
    #: output -> (display unit, factor from SI)
    units: Mapping[str, Tuple[str, float]] = {}
    #: output -> accuracy target [SI] drawn in the plots and summarised in sweep.md
    targets: Mapping[str, float] = {}
    #: output -> error [SI] beyond which a run counts as unstable
    unstable_floor: Mapping[str, float] = {}
    #: worker computing a reference table for a job (None: compare with the finest step)
    reference_job: Optional[Callable[[dict], dict]] = None

    def presets(self, sc) -> Dict[str, Variant]:
        """Named algorithm variants for this scenario (none in the generic profile)."""
        return {}

    def variant(self, label: str, sc) -> Variant:
        """The Variant of a preset label, a registered name, or 'name:key=value;...'."""
        presets = self.presets(sc)
        if label in presets:
            return presets[label]
        name, _, rest = label.partition(":")
        if name not in REGISTRY:
            known = f"presets: {', '.join(presets)}; " if presets else ""
            raise ValueError(f"--algorithms: unknown algorithm or preset '{name}' ({known}"
                             f"registered: {', '.join(canonical_names())})")
        options = {}
        for item in filter(None, rest.split(";")):
            key, eq, value = item.partition("=")
            if not eq:
                raise ValueError(f"--algorithms '{label}': expected key=value, got '{item}'")
            options[key.strip()] = yaml.safe_load(value)
        return Variant(label, name, options)

    def series(self, table: Dict[str, np.ndarray], name: str) -> Optional[np.ndarray]:
        """The compared output ``name`` from a results table (None if it is not there)."""
        return table.get(name)

    def display(self, name: str) -> Tuple[str, float]:
        return self.units.get(name, ("SI", 1.0))

    def reference_kind(self, info: dict) -> str:
        """How the reference of ``info`` (the reference job's answer) is described in sweep.md."""
        return "the reference solution"
