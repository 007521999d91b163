# The quick scenario with every unit swapped for its C twin (fmus/<unit>_c.fmu, no Python
# needed by the FMUs): the same variables, the same results to 1e-12 (docs/native-twins.md).
# Run:  master run scenarios/native.yaml
extends: quick.yaml
name: native
description: "Quick start with the C twins of every unit"
units:
  path: {fmu: ../fmus/path_c.fmu}
  flow_controller: {fmu: ../fmus/flow_controller_c.fmu}
  extruder: {fmu: ../fmus/extruder_c.fmu}
  coupling: {fmu: ../fmus/coupling_c.fmu}
  arm: {fmu: ../fmus/arm_c.fmu}
output: ../results/native
