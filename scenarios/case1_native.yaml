# Paper case 1 (Table IV) with the C twins of every unit: case1.yaml on native.yaml.
# Run:  master run scenarios/case1_native.yaml
extends: native.yaml
name: case1_native
description: "Case I: constant flow reference, stiff wrist springs K = 0.249 N m/rad (paper Table IV), C twins"
units:
  path: {parameters: {flow_pattern: 0}}
  arm: {parameters: {K: 0.249}}
stop: 112.0
output: ../results/case1_native
