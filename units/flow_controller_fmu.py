"""FMU adapter of the flow controller: copies values in and out of ``units.flow_controller``.

Alone with its defaults it sees what it sees at the start of the paper's cases: the path's
flow reference at t = 0 and the extruder at rest (Q_out = 0), so it commands the loop's
first input flow (f + k_p) Q_ref.
"""

from units.extruder import START_OUTPUTS
from units.flow_controller import FLOW_CONTROLLER, control_flow, parameters_from_ports
from units.fmu_base import Port, UnitSlave
from units.path import START_Q_REF


class FlowController(UnitSlave):
    """Proportional feedback of Q_out to Q_ref producing the extruder input Q_in."""

    description = ("Endo AM flow controller: Q_in = f Q_ref + gain (Q_ref - Q_out), "
                   "clipped at 0 unless allow_retraction (paper Sec. III)")
    PORTS = (
        Port("Q_ref", "input", "m3/s", "reference output flow (start: the path's at t = 0)", START_Q_REF),
        Port("Q_out", "input", "m3/s", "measured extruder output flow (start: the extruder's at rest)",
             START_OUTPUTS["Q_out"]),
        Port("gain", "parameter", "1", "proportional gain k_p on Q_ref - Q_out", FLOW_CONTROLLER.gain),
        Port("feedforward", "parameter", "1", "feedforward gain f on Q_ref (1: no steady-state error)",
             FLOW_CONTROLLER.feedforward),
        Port("allow_retraction", "parameter", "1", "allow negative Q_in (plunger retraction)",
             FLOW_CONTROLLER.allow_retraction),
        Port("Q_in", "output", "m3/s", "commanded extruder input flow", 0.0),
    )
    #: algebraic: Q_in follows Q_ref and Q_out as soon as they are set
    FEEDTHROUGH = {"Q_in": ("Q_ref", "Q_out")}

    def initialize(self):
        self.params = parameters_from_ports(self.parameter_values())
        self._update()

    def advance(self, t, h):
        self._update()

    def set_real(self, vrs, values):
        # direct feedthrough: Q_in follows the inputs as soon as they are set
        super().set_real(vrs, values)
        self._update()

    def _update(self):
        self.Q_in = control_flow(self.Q_ref, self.Q_out, self.gain, self.feedforward,
                                 bool(self.allow_retraction))
