"""The whole system at one communication point, to go back to: every unit's FMU state
(fmi2GetFMUstate) and the exchange banks. Used to repeat a step with a smaller one (after
fmi2Discard, or when an error estimate rejects it)."""
from __future__ import annotations

from typing import List, Optional

import numpy as np


class Snapshot:
    """save() takes the system as it is (freeing the previous states); restore() puts it
    back, as often as needed; free() releases the FMU states (on every exit path)."""

    def __init__(self, system):
        self.system = system
        self.states: List[Optional[object]] = [None] * len(system.units)
        self.out = {kind: np.empty_like(bank) for kind, bank in system.out_bank.items()}
        self.inp = {kind: np.empty_like(bank) for kind, bank in system.in_bank.items()}

    def save(self) -> None:
        for i, u in enumerate(self.system.units):
            if self.states[i] is not None:
                u.inst.free_state(self.states[i])
            self.states[i] = u.inst.get_state()
        for kind, bank in self.system.out_bank.items():
            np.copyto(self.out[kind], bank)
        for kind, bank in self.system.in_bank.items():
            np.copyto(self.inp[kind], bank)

    def restore(self) -> None:
        self.system.ending.clear()  # back before the step: no unit has asked to end yet
        for u, state in zip(self.system.units, self.states):
            u.inst.set_state(state)
        for kind, bank in self.system.out_bank.items():
            np.copyto(bank, self.out[kind])
        for kind, bank in self.system.in_bank.items():
            np.copyto(bank, self.inp[kind])

    def free(self) -> None:
        for u, state in zip(self.system.units, self.states):
            if state is not None and u.inst.component is not None and not u.inst.fatal:
                try:
                    u.inst.free_state(state)
                except Exception:  # noqa: BLE001 - freeing must not hide the run's own outcome
                    pass
        self.states = [None] * len(self.system.units)
