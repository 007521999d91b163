"""Checking the integrator options of model-exchange units (``atol`` and ``solver``, per
unit or for the whole scenario; ``tolerance`` is :mod:`.check_instances`'): the master
integrates such a unit itself (:mod:`master.engine.fmi.me`), a group or a monolithic
system in one integrator, which takes the smallest ``atol`` of its members and their
solver, one for all."""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

from master.engine.fmi.me import SOLVERS
from master.engine.patterns import hint as _hint
from master.engine.scenario.names import positive_number


def check_atol(ck, key: str, raw) -> Optional[float]:
    """An absolute tolerance: a positive number (relative to each state's nominal), or None."""
    return positive_number(ck, key, raw, "must be a positive number (the absolute tolerance of the master's "
                                         "integrator, times each state's nominal)")


def check_solver(ck, key: str, raw) -> Optional[str]:
    if raw is None:
        return None
    if raw not in SOLVERS:
        ck.error(key, f"unknown solver {raw!r}{_hint(str(raw), SOLVERS)} (known: {', '.join(SOLVERS)})")
        return None
    return raw


def resolve_integrator(ck, data: dict, units: List[dict], algorithm, groups) -> Dict[str, Tuple]:
    """unit name -> (atol, solver) of every model-exchange unit (its own, else the scenario's;
    None: the defaults); a co-simulation unit given either is a problem, so are solvers
    that differ inside one integration (a group, or every unit under ``monolithic``)."""
    atol = check_atol(ck, "atol", data.get("atol"))
    solver = check_solver(ck, "solver", data.get("solver"))
    out = {}
    for u in units:
        info = ck.infos.get(u["name"])
        me = info is not None and getattr(info, "model_exchange", False)
        for option in ("atol", "solver"):
            if u.get(option) is not None and not me:
                ck.error(f"units.{u['name']}.{option}", "only a model-exchange unit (interface: model-exchange) is "
                                                        "integrated by the master; this one runs as co-simulation")
        if me:
            out[u["name"]] = (u.get("atol") if u.get("atol") is not None else atol,
                              u.get("solver") if u.get("solver") is not None else solver)
    together = list(groups)
    if algorithm is not None and algorithm.name == "monolithic":
        together = [tuple(out)]
    for members in together:
        chosen = {out[n][1] or SOLVERS[0] for n in members if n in out}
        if len(chosen) > 1:
            key = "solver" if algorithm is not None and algorithm.name == "monolithic" else "model_exchange_groups"
            ck.error(key, f"units {', '.join(members)} are integrated together but given the solvers "
                          f"{', '.join(sorted(chosen))}; give them one")
    return out
