# Case I: constant flow reference, stiff wrist springs K = 0.249 N m/rad (paper Table IV)
# Run:  master run scenarios/case1.yaml        (format: docs/scenario.md)
# The wiring, algorithm, step and recording are those of quick.yaml; only what differs is here.
extends: quick.yaml
name: case1
description: "Case I: constant flow reference, stiff wrist springs K = 0.249 N m/rad (paper Table IV)"

units:
  path:
    parameters:
      flow_pattern: 0                    # 0 constant Q_ref, 1 pulsed (Fig. 3b)
  arm:
    parameters:
      K: 0.249                           # K7 = K8 = K9 = K [N m/rad]

stop: 112.0                              # the raster takes 111.08 s (dwell 3 s included)
output: ../results/case1
