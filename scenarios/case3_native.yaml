# Paper case 3 (Table IV) with the C twins of every unit: case3.yaml on native.yaml.
# Run:  master run scenarios/case3_native.yaml
extends: native.yaml
name: case3_native
description: "Case III: pulsed flow reference (no material in the centre square), stiff K = 0.249 N m/rad (paper Table IV), C twins"
units:
  path: {parameters: {flow_pattern: 1}}
  arm: {parameters: {K: 0.249}}
stop: 112.0
output: ../results/case3_native
