"""FMI 2.0 model-exchange test FMUs compiled from small C sources (``helpers/c/me2_*.c`` on
the generic slave ``helpers/c/me2_slave.c``) against the FMI 2.0 headers fmpy ships; the
modelDescription.xml is written here from :data:`MODELS`.

* ``me2_ball``: a bouncing ball (state event h = 0, restitution e), the count and time of
  its bounces as outputs, a terminate request at bounce ``max_bounces``.
* ``me2_dahlquist``: x' = k x.
* ``me2_step``: a discrete output y stepping from 0 to ``amplitude`` at the time event
  ``t_step``; x' = y + u.
* ``me2_mass``: one mass of a two-mass oscillator, the other mass's position an input.
* ``me2_vdp``: the Van der Pol oscillator of the Reference FMU VanDerPol.
* ``me2_stair``: the counter of the Reference FMU Stair (1, then one more at every whole
  second: time events), and x' = counter.

``build_me3_fmu`` builds the same models as FMI 3.0 model-exchange FMUs (``me3_<model>``,
the slave ``helpers/c/me3_slave.c``, the functions it lacks in ``me3_stubs.c``); their event indicators are declared on the first
states (the ball's: h).
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, Optional, Tuple
from xml.sax.saxutils import quoteattr

import fmpy

from tests.helpers.c_build import C_DIR, build_shared_fmu

#: (name, causality, variability, start, index of the state it is the derivative of (1-based) or None)
Var = Tuple[str, str, str, Optional[float], Optional[int]]

MODELS: Dict[str, Tuple[int, Tuple[Var, ...]]] = {  # name -> (event indicators, variables by value reference)
    "me2_ball": (1, (("h", "output", "continuous", 1.0, None), ("v", "output", "continuous", 0.0, None),
                     ("der(h)", "local", "continuous", None, 1), ("der(v)", "local", "continuous", None, 2),
                     ("g", "parameter", "fixed", 9.81, None), ("e", "parameter", "tunable", 0.7, None),
                     ("bounces", "output", "discrete", None, None), ("t_bounce", "output", "discrete", None, None),
                     ("max_bounces", "parameter", "fixed", 0.0, None))),
    "me2_dahlquist": (0, (("x", "output", "continuous", 1.0, None), ("der(x)", "local", "continuous", None, 1),
                          ("k", "parameter", "fixed", -1.0, None))),
    "me2_step": (0, (("x", "output", "continuous", 0.0, None), ("der(x)", "local", "continuous", None, 1),
                     ("y", "output", "discrete", None, None), ("t_step", "parameter", "fixed", 0.35, None),
                     ("amplitude", "parameter", "fixed", 1.0, None), ("u", "input", "continuous", 0.0, None),
                     ("stuck", "parameter", "fixed", 0.0, None))),
    "me2_mass": (0, (("x", "output", "continuous", 0.0, None), ("v", "output", "continuous", 0.0, None),
                     ("der(x)", "local", "continuous", None, 1), ("der(v)", "local", "continuous", None, 2),
                     ("m", "parameter", "fixed", 1.0, None), ("k", "parameter", "fixed", 1.0, None),
                     ("kc", "parameter", "fixed", 0.5, None), ("x_other", "input", "continuous", 0.0, None))),
    "me2_vdp": (0, (("x0", "output", "continuous", 2.0, None), ("x1", "output", "continuous", 0.0, None),
                    ("der(x0)", "local", "continuous", None, 1), ("der(x1)", "local", "continuous", None, 2),
                    ("mu", "parameter", "fixed", 1.0, None))),
    "me2_stair": (0, (("x", "output", "continuous", 0.0, None), ("der(x)", "local", "continuous", None, 1),
                      ("counter", "output", "discrete", None, None))),
}


def model_description(name: str) -> str:
    n_z, variables = MODELS[name]
    rows, outputs, derivatives = [], [], []
    for vr, (var, causality, variability, start, der_of) in enumerate(variables):
        index = vr + 1
        initial = ""
        if start is not None and causality in ("output", "local"):
            initial = ' initial="exact"'
        attrs = f'name={quoteattr(var)} valueReference="{vr}" causality="{causality}" variability="{variability}"'
        real = f'<Real{f" start={quoteattr(repr(start))}" if start is not None else ""}'
        real += f' derivative="{der_of}"/>' if der_of else "/>"
        rows.append(f"    <ScalarVariable {attrs}{initial}>{real}</ScalarVariable>")
        if causality == "output":
            outputs.append(f'      <Unknown index="{index}" dependencies=""/>')
        if der_of:
            derivatives.append(f'      <Unknown index="{index}"/>')
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{{{name}}}" '
        f'numberOfEventIndicators="{n_z}">',
        f'  <ModelExchange modelIdentifier="{name}" canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>',
        "  <ModelVariables>", *rows, "  </ModelVariables>",
        "  <ModelStructure>", "    <Outputs>", *outputs, "    </Outputs>",
        "    <Derivatives>", *derivatives, "    </Derivatives>", "  </ModelStructure>",
        "</fmiModelDescription>", ""])


def model_description3(name: str) -> str:
    n_z, variables = MODELS[name]
    rows, outputs, derivatives = [], [], []
    for vr, (var, causality, variability, start, der_of) in enumerate(variables):
        attrs = f'name={quoteattr(var)} valueReference="{vr}" causality="{causality}" variability="{variability}"'
        if start is not None:
            attrs += (' initial="exact"' if causality in ("output", "local") else "") + f' start="{start!r}"'
        if der_of:
            attrs += f' derivative="{der_of - 1}"'
            derivatives.append(f'    <ContinuousStateDerivative valueReference="{vr}"/>')
        rows.append(f"    <Float64 {attrs}/>")
        if causality == "output":
            outputs.append(f'    <Output valueReference="{vr}" dependencies=""/>')
    indicators = [f'    <EventIndicator valueReference="{vr}"/>' for vr in range(n_z)]
    model = name.replace("me2_", "me3_")
    return "\n".join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="3.0" modelName="{model}" instantiationToken="{{{model}}}">',
        f'  <ModelExchange modelIdentifier="{model}" canGetAndSetFMUState="true" canSerializeFMUState="true"/>',
        "  <ModelVariables>", '    <Float64 name="time" valueReference="999" causality="independent" '
        'variability="continuous"/>', *rows, "  </ModelVariables>",
        "  <ModelStructure>", *outputs, *derivatives, *indicators, "  </ModelStructure>",
        "</fmiModelDescription>", ""])


def build_me3_fmu(name: str, dest_dir: Path) -> Path:
    """The model ``name`` (a key of MODELS) as an FMI 3.0 model-exchange FMU
    dest_dir/me3_<model>.fmu."""
    model = name.replace("me2_", "me3_")
    return _build(name, model, Path(dest_dir), model_description3(name),
                  ['-DME_SLAVE="me3_slave.c"', str(C_DIR / "me3_stubs.c")], fmpy.platform_tuple)


def build_me2_fmu(name: str, dest_dir: Path) -> Path:
    """Compile the FMI 2.0 model-exchange test FMU ``name`` (a key of MODELS) into
    dest_dir/<name>.fmu."""
    return _build(name, name, Path(dest_dir), model_description(name), [], fmpy.platform)


def _build(name: str, model: str, dest_dir: Path, xml: str, flags, platform: str) -> Path:
    return build_shared_fmu(model, [*flags, str(C_DIR / f"{name}.c")], xml, dest_dir / f"{model}.fmu", platform)


def build_me2_fmus(dest_dir: Path) -> Dict[str, Path]:
    """Every FMI 2.0 model-exchange test FMU into dest_dir: name -> path."""
    return {name: build_me2_fmu(name, dest_dir) for name in MODELS}
