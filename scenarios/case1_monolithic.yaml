# Paper case 1 (Table IV) integrated monolithically from the C twins' model-exchange
# interfaces: case1_native.yaml with every unit through model exchange, all five in one
# integrator (CVODE), the connections resolved inside every derivative evaluation, no
# coupling step. Its columns equal `master reference scenarios/case1_native.yaml` (the
# hand-written scipy model) to 1e-3 mm (tests/endo_am/test_case1_monolithic.py, docs/study.md).
# Run:  master run scenarios/case1_monolithic.yaml
extends: case1_native.yaml
name: case1_monolithic
description: "Case I from the C twins' model-exchange interfaces in one integrator (no coupling error)"
units:
  path: {interface: model-exchange}
  flow_controller: {interface: model-exchange}
  extruder: {interface: model-exchange}
  coupling: {interface: model-exchange}
  arm: {interface: model-exchange}
algorithm: monolithic                    # replaces quick.yaml's gauss-seidel and its order
tolerance: 1.0e-10                       # relative; absolute: this times each state's nominal
step: 0.01                               # where results are taken (no coupling error at any step) ...
recording: {interval: 1}                 # ... on the 10 ms grid of case1_native
output: ../results/case1_monolithic
