"""The Endo AM profile of the sweep: algorithm presets with the input treatment our units
need, the compared outputs (the stand-off error first), display units, the 1 um accuracy
target, stability floors, and the monolithic reference as the ground truth.

Presets (``--algorithms``):

* ``jacobi``, ``gauss-seidel``: the plain algorithms (gauss-seidel keeps the scenario's
  order if it has one);
* ``jacobi-x1`` / ``jacobi-x2``: Jacobi with order 1 / 2 extrapolation, except on the
  wrist's algebraic loop (order 0 there, see :func:`endo_am_holds`);
* ``jacobi-x1-loop``: order 1 on every connection, the loop included (less stable);
* ``strong``: strong coupling, Newton, with input end values for direct feedthrough,
  interpolated for integrated inputs, start values for the arm's commands;
* ``strong-fp``: the same with Aitken-relaxed fixed-point iteration.
"""
from __future__ import annotations

import fnmatch
from pathlib import Path
from typing import Dict, Optional, Tuple

from master.endo_am.metrics import STANDOFF, standoff_error
from master.endo_am.reference import MonolithicReferenceError, find_roles, reference
from master.engine import scenario
from master.engine.scenario import LoadOptions
from master.engine.sweep import Profile, Variant
from master.engine.scenario.compose import with_fmus
from master.engine.sweep.jobs import one_line


def endo_am_holds(sc, loop_order: Optional[int] = 0) -> Tuple[dict, dict]:
    """(extrapolation holds, strong input modes) per connection pattern for the Endo AM units.

    * the arm's commands (given with their rates at the step start; the arm extrapolates
      them itself, the rigid joints with q + q' s + q'' s^2/2, the wrist to
      theta_cmd + theta_cmd' h at the step end): 'start';
    * tau_dis8/9 into the arm (the wrist angle at t_{k+1} is algebraic in them) and every
      input of the coupling and of the flow controller (algebraic units): 'end';
    * the extruder's Q_in (integrated): 'mean' / 'interpolated'.
    loop_order: extrapolation order forced on the wrist loop itself (arm.tau_dis*,
    coupling.theta*); 0 by default because extrapolating a delayed algebraic loop shrinks
    its stability region (docs/study.md); None leaves the global order.
    Empty when the scenario's units are not the Endo AM roles.
    """
    try:
        r = find_roles(sc)
    except MonolithicReferenceError:
        return {}, {}
    loop = {} if loop_order is None else {"extrapolation": loop_order}
    patterns = [(f"{r['arm']}.*_cmd", {"hold": "start"}), (f"{r['coupling']}.*", {"hold": "end"}),
                (f"{r['controller']}.*", {"hold": "end"}), (f"{r['extruder']}.*", {"hold": "mean"}),
                (f"{r['arm']}.tau_dis*", {"hold": "end", **loop}),
                (f"{r['coupling']}.theta*", {"hold": "end", **loop})]
    fed = sorted({f"{c.dst_unit}.{c.dst_var}" for c in sc.connections if c.type == "Real"})
    patterns = [(p, e) for p, e in patterns if fnmatch.filter(fed, p)]
    holds = {p: e for p, e in patterns}
    modes = {p: {"inputs": {"mean": "interpolated"}.get(e["hold"], e["hold"])} for p, e in patterns}
    return holds, modes


def run_reference_job(job: dict) -> dict:
    """Worker: the monolithic reference of the sweep's scenario on the comparison grid."""
    try:
        data, origins = scenario.compose.read(Path(job["scenario"]))
        data = with_fmus(data, job.get("fmus"))
        data["recording"] = dict(data.get("recording") or {})
        data["recording"]["interval"] = 1
        sc = scenario.parse(data, Path(job["scenario"]), None,
                            LoadOptions(step=job["compare_interval"], stop=job["stop"], sets=job["sets"],
                                        output=job["output"]), origins)
        info = reference(sc, Path(job["output"]), log=lambda *_: None)
        return {"ok": True, **info}
    except Exception as exc:
        return {"ok": False, "reason": one_line(exc)}


class EndoAmProfile(Profile):
    compare = ("standoff", "arm.theta8", "extruder.P_2", "extruder.Q_out")
    units = {"standoff": ("mm", 1e3), "arm.theta8": ("rad", 1.0), "extruder.P_2": ("kPa", 1e-3),
             "extruder.Q_out": ("mm3/s", 1e9)}
    #: the study's accuracy target: 1 um of stand-off
    targets = {"standoff": 1e-6}
    #: the stand-off itself (the nozzle would be in the surface), 0.1 rad of wrist angle
    unstable_floor = {"standoff": STANDOFF, "arm.theta8": 0.1}
    reference_job = staticmethod(run_reference_job)

    def presets(self, sc) -> Dict[str, Variant]:
        holds, modes = endo_am_holds(sc)
        loop_holds, _ = endo_am_holds(sc, loop_order=None)
        gs_order = ({"order": list(sc.algorithm.options["order"])} if sc.algorithm.name == "gauss-seidel" else {})
        return {
            "jacobi": Variant("jacobi", "jacobi"),
            "gauss-seidel": Variant("gauss-seidel", "gauss-seidel", gs_order),
            "jacobi-x1": Variant("jacobi-x1", "jacobi-extrapolated", {"extrapolation": 1, "connections": holds}),
            "jacobi-x2": Variant("jacobi-x2", "jacobi-extrapolated", {"extrapolation": 2, "connections": holds}),
            "jacobi-x1-loop": Variant("jacobi-x1-loop", "jacobi-extrapolated",
                                      {"extrapolation": 1, "connections": loop_holds}),
            "strong": Variant("strong", "strong", {"method": "newton", "connections": modes}),
            "strong-fp": Variant("strong-fp", "strong", {"method": "fixed_point", "relaxation": "aitken",
                                                          "connections": modes}),
        }

    def series(self, table, name):
        if name == "standoff":
            try:
                return standoff_error(table)
            except KeyError:
                return None
        return table.get(name)

    def reference_kind(self, info: dict) -> str:
        return (f"the monolithic reference (scipy {info['method']}, rtol {info['rtol']:g}; "
                f"max wrist loop gain |dtau/dtheta|/K = {info['max_wrist_loop_gain']:.3g})")


ENDO_AM = EndoAmProfile()
