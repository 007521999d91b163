# Python and C units in one run: the arm and the extruder as C twins, the others in Python.
# Run:  master run scenarios/mixed.yaml
extends: quick.yaml
name: mixed
description: "Quick start with the arm and the extruder as C twins"
units:
  arm: {fmu: ../fmus/arm_c.fmu}
  extruder: {fmu: ../fmus/extruder_c.fmu}
output: ../results/mixed
