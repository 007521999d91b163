"""FMU adapter of the flow controller: copies values in and out of ``units.flow_controller``.

Alone with its defaults it sees what it sees at the start of the paper's cases: the path's
flow reference at t = 0 and the extruder at rest (Q_out = 0, pressure 0), so it commands the
loop's first input flow (f + k_p) Q_ref.

Mode "flow" (default) feeds back the input Q_out and recomputes Q_in whenever an input is
set (direct feedthrough from Q_ref and Q_out). Mode "observer" feeds back the observer's
estimate from the input P_meas: at each fmi2DoStep it computes Q_in from Q_ref and the
estimate at the step start, advances the observer over the step with that Q_in and P_meas
held, and outputs that Q_in, the flow a unit stepped after it (Gauss-Seidel, the bundled
scenarios' order) holds over the same step; no output then changes on fmi2SetReal.
"""
from typing import Dict, Tuple

from fmukit.slave import Port
from units.extruder import START_OUTPUTS
from units.flow_controller import FLOW_CONTROLLER, FlowObserver, control_flow, parameters_from_ports
from units.adapter_base import EndoAmUnit
from units.path import START_Q_REF


class FlowControllerUnit(EndoAmUnit):
    """Proportional feedback of Q_out (or of its estimate from a pressure) to Q_ref producing Q_in."""

    description = ("Endo AM flow controller: Q_in = f Q_ref + gain (Q_ref - Q_out), Q_out measured or "
                   "estimated by an observer from a measured pressure; clipped at 0 unless allow_retraction")
    PORTS = (
        Port("Q_ref", "input", "m3/s", "reference output flow (start: the path's at t = 0)", START_Q_REF),
        Port("Q_out", "input", "m3/s", "measured extruder output flow, mode 'flow' (start: the extruder's at rest)",
             START_OUTPUTS["Q_out"]),
        Port("P_meas", "input", "Pa", "measured pressure (P_2 or P_r, parameter measured), mode 'observer'",
             START_OUTPUTS["P_2"]),
        Port("gain", "parameter", "1", "proportional gain k_p on Q_ref - Q_out", FLOW_CONTROLLER.gain),
        Port("feedforward", "parameter", "1", "feedforward gain f on Q_ref (1: no steady-state error)",
             FLOW_CONTROLLER.feedforward),
        Port("allow_retraction", "parameter", "1", "allow negative Q_in (plunger retraction)",
             FLOW_CONTROLLER.allow_retraction),
        Port("mode", "parameter", "1", "'flow' (feed back the input Q_out) or 'observer' (feed back the "
             "estimate from P_meas)", FLOW_CONTROLLER.mode),
        Port("measured", "parameter", "1", "which pressure P_meas is: 'P_2' or 'P_r'", FLOW_CONTROLLER.measured),
        Port("observer_omega", "parameter", "1/s", "observer poles at -omega and -2 omega",
             FLOW_CONTROLLER.observer_omega),
        Port("Q_in", "output", "m3/s", "commanded extruder input flow", 0.0),
        Port("Q_out_hat", "output", "m3/s", "Q_out fed back: the input (mode 'flow') or the estimate", 0.0),
        Port("P_2_hat", "output", "Pa", "observer's estimate of P_2 (mode 'observer'; 0 in mode 'flow')", 0.0),
    )
    #: mode 'flow': Q_in follows Q_ref and Q_out when they are set, and Q_out_hat is Q_out;
    #: mode 'observer' has no direct feedthrough (a subset of this)
    FEEDTHROUGH: Dict[str, Tuple[str, ...]] = {"Q_in": ("Q_ref", "Q_out"), "Q_out_hat": ("Q_out",)}

    def initialize(self):
        self.params = parameters_from_ports(self.parameter_values())
        self._observer = None
        if self.params.mode == "observer":
            self._observer = FlowObserver(self.params.measured, self.params.observer_omega, self.P_meas)
        self._update()

    def advance(self, t, h):
        if self._observer is not None:
            self._update()           # Q_in from the estimate at the step start ...
            self._observer.step(self.Q_in, self.P_meas, h)
            self.Q_out_hat, self.P_2_hat = self._observer.q_out, self._observer.p_2  # ... held over the step
        else:
            self._update()

    def set_real(self, vrs, values):
        # mode 'flow': direct feedthrough, Q_in follows the inputs as soon as they are set
        super().set_real(vrs, values)
        if not self._initializing and getattr(self, "_observer", None) is None and hasattr(self, "params"):
            self._update()

    def _update(self):
        if self._observer is None:
            self.Q_out_hat, self.P_2_hat = self.Q_out, 0.0
        else:
            self.Q_out_hat, self.P_2_hat = self._observer.q_out, self._observer.p_2
        self.Q_in = control_flow(self.Q_ref, self.Q_out_hat, self.gain, self.feedforward,
                                 bool(self.allow_retraction))
