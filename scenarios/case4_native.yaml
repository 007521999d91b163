# Paper case 4 (Table IV) with the C twins of every unit: case4.yaml on native.yaml.
# Run:  master run scenarios/case4_native.yaml
extends: native.yaml
name: case4_native
description: "Case IV: pulsed flow reference (no material in the centre square), compliant K = 0.003 N m/rad (paper Table IV), C twins"
units:
  path: {parameters: {flow_pattern: 1}}
  arm: {parameters: {K: 0.003}}
stop: 112.0
output: ../results/case4_native
