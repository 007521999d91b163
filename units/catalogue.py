"""Which Endo AM units exist as FMUs: the Python adapters and their C twins.

``master build`` hands :data:`CATALOGUE` to the FMU kit (:func:`fmukit.build.build`),
which builds each unit into ``<unit>.fmu``. A new unit is one line in :data:`ADAPTERS`
(and, with a C twin, one in :data:`TWINS` and its ``c_twins/<role>.c``; each twin is
built as FMI 2.0 ``<role>_c.fmu`` and FMI 3.0 ``<role>_c3.fmu`` from that one source).
"""
from pathlib import Path

from fmukit.catalogue import Catalogue, ModelExchange, State, Twin
from units import twin_constants as tc

#: unit name -> adapter module in units/ (one FMU each)
ADAPTERS = {
    "coupling": "coupling_fmu",
    "path": "path_fmu",
    "extruder": "extruder_fmu",
    "flow_controller": "flow_controller_fmu",
    "arm": "arm_fmu",
    "sensor": "sensor_fmu",
    "compensator": "compensator_fmu",
}

_WRIST_POSE = ("theta7_cmd", "theta8_cmd", "theta9_cmd", "tau_dis8", "tau_dis9")
#: the model-exchange interfaces of the twins (docs/master.md, "The C twins' model exchange")
ARM_ME = ModelExchange(
    states=(*(State(n) for n in ("theta1", "theta2", "theta3", "theta4", "theta5", "d6")),
            *(State(f"qd{k}", "rad/s", f"rate of theta{k} (model-exchange state)") for k in range(1, 6)),
            State("qd6", "m/s", "rate of d6 (model-exchange state)"),
            *(State(f"wrist{k}", "rad", f"theta{k} of the dynamic wrist (model-exchange state)") for k in (7, 8, 9)),
            *(State(f"wrist{k}_rate", "rad/s", f"rate of wrist{k} (model-exchange state)") for k in (7, 8, 9))),
    event_indicators=6,  # torque saturation of theta1..d6
    feedthrough={"theta7": ("theta7_cmd",), "theta8": ("theta8_cmd", "tau_dis8"), "theta9": ("theta9_cmd", "tau_dis9"),
                 **{n: _WRIST_POSE for n in ("x_tip", "y_tip", "z_tip", "R12", "R13", "R22", "R23", "R32", "R33")},
                 # the tool axis (R's first column) is theta9's axis: it does not turn with theta9
                 **{n: _WRIST_POSE[:2] + ("tau_dis8",) for n in ("R11", "R21", "R31")}})
EXTRUDER_ME = ModelExchange(states=(State("P_r"), State("P_1"), State("V_in")),
                            event_indicators=2)  # yield of nozzle 1's first half and of the outlet (nonlinear)
FLOW_CONTROLLER_ME = ModelExchange(
    states=(State("P_r_est", "Pa", "observer estimate of P_r (model-exchange state)"),
            State("P_1_est", "Pa", "observer estimate of P_1 (model-exchange state)"),
            State("V_in_est", "m3", "observer's displaced volume (model-exchange state)")),
    event_indicators=1)  # Q_in reaching 0 (clipped unless allow_retraction)
COUPLING_ME = ModelExchange(feedthrough={"tau_dis8": ("theta8", "p8"), "tau_dis9": ("theta9", "p9")})

#: C twin (unit name <role>_c) -> the constants its C code needs
TWINS = {t.identifier: t for t in (
    Twin("coupling", constants=tc.coupling_constants, headers=("bend_bracket.h",),
         model_exchange=COUPLING_ME),  # torque at doStep: no feedthrough in co-simulation
    Twin("flow_controller", constants=tc.flow_controller_constants,
         model_exchange=FLOW_CONTROLLER_ME),  # Q_in feeds through (FEEDTHROUGH)
    Twin("extruder", constants=tc.extruder_constants,
         model_exchange=EXTRUDER_ME),  # outputs follow the states: no feedthrough
    Twin("path", constants=tc.path_constants, model_exchange=ModelExchange()),  # no inputs
    Twin("arm", constants=tc.arm_constants,
         model_exchange=ARM_ME),  # outputs at the step's end: no feedthrough in co-simulation
    Twin("sensor", constants=tc.sensor_constants),       # samples at doStep: no feedthrough
    Twin("compensator", constants=tc.compensator_constants, headers=("bend_bracket.h",)),  # at doStep
)}

CATALOGUE = Catalogue(
    package="units", adapters=ADAPTERS, twins=TWINS, c_dir=Path(__file__).resolve().parent / "c_twins",
    guid_namespace="endo-am",
    distribution="endo-am-cosim",  # generationTool of every FMU: this name and pyproject.toml's version
    optional_imports={"matplotlib": "units.path.plot draws the path; no FMU call reaches it"},
)
