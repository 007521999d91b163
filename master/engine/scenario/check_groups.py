"""Checking ``model_exchange_groups``: named groups of model-exchange units integrated
together by one integrator inside a co-simulation system (:mod:`master.engine.me_group`):
``{group: [unit, ...]}``, or ``{group: {units: [...], atol: ..., solver: ...}}`` with the
group's own integrator options."""
from __future__ import annotations

from typing import Tuple

from master.engine.patterns import hint as _hint
from master.engine.scenario.check_integrator import check_atol, check_solver

#: the algorithms whose stepping lets a group integrate when its last member steps: every
#: unit gets its inputs of t before any unit's outputs of t + h are read (the Jacobi pattern)
GROUP_ALGORITHMS = ("jacobi", "jacobi-extrapolated")


GROUP_KEYS = ("units", "atol", "solver")


def _members(ck, key: str, members):
    """(unit names, (atol, solver)) of one group: a list of names, or a mapping with
    ``units`` and the group's own integrator options."""
    if not isinstance(members, dict):
        return members, (None, None)
    for k in members:
        if k not in GROUP_KEYS:
            ck.error(f"{key}.{k}", f"unknown key{_hint(str(k), GROUP_KEYS)} (known: {', '.join(GROUP_KEYS)})")
    return members.get("units"), (check_atol(ck, f"{key}.atol", members.get("atol")),
                                  check_solver(ck, f"{key}.solver", members.get("solver")))


def check_groups(ck, raw, units, algorithm) -> Tuple[Tuple[Tuple[str, ...], ...], Tuple[tuple, ...]]:
    """The groups as tuples of unit names (scenario order) and each group's own (atol,
    solver) (None: its members'); problems keyed ``model_exchange_groups.<group>``."""
    if raw is None:
        return (), ()
    if not isinstance(raw, dict):
        ck.error("model_exchange_groups", "must be a mapping group name -> list of unit names")
        return (), ()
    names = [u["name"] for u in units]
    seen, groups, options = {}, [], []
    for group, members in raw.items():
        key = f"model_exchange_groups.{group}"
        members, own = _members(ck, key, members)
        if isinstance(members, str) or not isinstance(members, (list, tuple)) or len(members) < 2:
            ck.error(key, f"must list at least two unit names, got {members!r}")
            continue
        ok = True
        for name in map(str, members):
            info = ck.infos.get(name)
            if name not in names:
                ck.error(key, f"unknown unit '{name}'{_hint(name, names)}")
                ok = False
            elif info is None or not getattr(info, "model_exchange", False):
                ck.error(key, f"unit '{name}' is not a model-exchange unit (interface: model-exchange)")
                ok = False
            elif name in seen:
                ck.error(key, f"unit '{name}' is in group '{seen[name]}' already")
                ok = False
            seen.setdefault(name, str(group))
        if ok:
            groups.append(tuple(n for n in names if n in set(map(str, members))))
            options.append(own)
    if groups and algorithm is not None and algorithm.name not in GROUP_ALGORITHMS:
        ck.error("model_exchange_groups", f"algorithm {algorithm.name} does not step a group; groups run under "
                                          f"{', '.join(GROUP_ALGORITHMS)} (or use algorithm monolithic for all units)")
    return tuple(groups), tuple(options)
