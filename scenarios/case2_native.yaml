# Paper case 2 (Table IV) with the C twins of every unit: case2.yaml on native.yaml.
# Run:  master run scenarios/case2_native.yaml
extends: native.yaml
name: case2_native
description: "Case II: constant flow reference, compliant wrist springs K = 0.003 N m/rad (paper Table IV), C twins"
units:
  path: {parameters: {flow_pattern: 0}}
  arm: {parameters: {K: 0.003}}
stop: 112.0
output: ../results/case2_native
