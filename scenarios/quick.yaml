# Quick start: the first 8 s of case I with all units (dwell, flow rise, first row)
# Run:  master run scenarios/quick.yaml        (format: docs/scenario.md)
name: quick
description: "Quick start: the first 8 s of case I with all units (dwell, flow rise, first row)"

units:                                   # FMU paths are relative to this file
  path:
    fmu: ../fmus/path.fmu
    parameters:
      flow_pattern: 0                    # 0 constant Q_ref, 1 pulsed (Fig. 3b)
  flow_controller:
    fmu: ../fmus/flow_controller.fmu
    start:
      P_meas: 0.0                        # read only in mode 'observer' (case*_compensated.yaml feed it)
  extruder:
    fmu: ../fmus/extruder.fmu
  coupling:
    fmu: ../fmus/coupling.fmu
  arm:
    fmu: ../fmus/arm.fmu
    parameters:
      K: 0.249                           # K7 = K8 = K9 = K [N m/rad]

connections:                             # docs/interfaces.md
  - path.*_cmd -> arm.*_cmd              # 9 positions, 9 rates, 6 accelerations
  - path.Q_ref -> flow_controller.Q_ref
  - flow_controller.Q_in -> extruder.Q_in
  - extruder.Q_out -> flow_controller.Q_out
  - extruder.P_2 -> coupling.p8          # the wrist sits at the distal end of nozzle 1
  - extruder.P_2 -> coupling.p9
  - arm.theta[89] -> coupling.theta[89]
  - coupling.tau_dis[89] -> arm.tau_dis[89]

algorithm:
  name: gauss-seidel
  # arm first: it takes the path's commands of the step START (it extrapolates them itself);
  # the coupling then sees the new wrist angles and the new P_2 (docs/step-size-sweep.md, section 4)
  order: [arm, path, flow_controller, extruder, coupling]

start: 0.0
stop: 8.0                                # well under a minute of wall time
step: 0.001                              # communication step [s]

recording:
  interval: 10                           # every 10 steps = 10 ms
  variables:
    - path.Q_ref
    - path.[xyz]_des
    - path.n_[xyz]
    - path.R??_des
    - flow_controller.Q_in
    - extruder.P_?                       # P_r, P_1, P_2
    - extruder.Q_prime
    - extruder.Q_out
    - extruder.V_in
    - coupling.tau_dis[89]
    - arm.theta*
    - arm.d6
    - arm.[xyz]_tip
    - arm.R[123][123]

output: ../results/quick
plots: [fig4, fig5]
