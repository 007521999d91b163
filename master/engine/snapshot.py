"""Rollback: a set of units at one communication point, to go back to: their FMU states
(fmi2GetFMUstate) and the exchange banks. The one mechanism for repeating a step: with a
smaller one (after fmi2Discard, or when an error estimate rejects it) over every unit, or
the iterations of strong coupling over the units it iterates."""
from __future__ import annotations

from typing import Iterable, List, Optional

import numpy as np


class Snapshot:
    """Over ``units`` (default: every unit of the system). save() takes the units and the
    banks as they are (freeing the previous states), restore() puts them back, as often as
    needed; save_states()/restore_states() do the FMU states alone. free() releases the
    states on every exit path, and makes no call to an FMU one of whose instances
    returned fmi2Fatal (FMI 2.0 sec. 2.1.3: no further call to any of its instances)."""

    def __init__(self, system, units: Optional[Iterable] = None):
        self.system = system
        self.units = list(system.units if units is None else units)
        self.names = [u.name for u in self.units]
        self.states: List[Optional[object]] = [None] * len(self.units)
        self.out = {kind: np.empty_like(bank) for kind, bank in system.out_bank.items()}
        self.inp = {kind: np.empty_like(bank) for kind, bank in system.in_bank.items()}

    def save_states(self) -> None:
        for i, u in enumerate(self.units):
            if self.states[i] is not None:
                u.inst.free_state(self.states[i])
            self.states[i] = u.inst.get_state()

    def save(self) -> None:
        self.save_states()
        for kind, bank in self.system.out_bank.items():
            np.copyto(self.out[kind], bank)
        for kind, bank in self.system.in_bank.items():
            np.copyto(self.inp[kind], bank)

    def restore_states(self) -> None:
        """The units back to the saved states; a terminate request of theirs is taken back
        (the step that made it is undone)."""
        self.system.control.withdraw_terminate_requests(self.names)
        for u, state in zip(self.units, self.states):
            u.inst.set_state(state)

    def restore(self) -> None:
        self.restore_states()
        for kind, bank in self.system.out_bank.items():
            np.copyto(bank, self.out[kind])
        for kind, bank in self.system.in_bank.items():
            np.copyto(bank, self.inp[kind])

    def free(self) -> None:
        dead = {u.info.path for u in self.system.units if u.inst.fatal}
        for u, state in zip(self.units, self.states):
            if state is not None and u.inst.component is not None and u.info.path not in dead:
                try:
                    u.inst.free_state(state)
                except Exception:  # noqa: BLE001 - freeing must not hide the run's own outcome
                    pass
        self.states = [None] * len(self.units)
