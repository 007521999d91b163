# Case II with sensors and compensation: the compliant wrist (K = 0.003 N m/rad) kept on its path
# Run:  master run scenarios/case2_compensated.yaml        (format: docs/scenario.md)
# Case II (case2.yaml) plus a pressure sensor in the channel and a wrist compensator between the
# path and the arm; the flow controller feeds back its observer's estimate of Q_out from the
# measured pressure instead of Q_out itself (which no instrument measures). The compensator's
# model (R_hat, L_hat, K_hat) is exact here; studies/case2_compensated_robustness.yaml puts it off.
extends: case2.yaml
name: case2_compensated
description: "Case II with a channel pressure sensor, the wrist compensator (exact model) and the observer flow controller"

units:
  flow_controller:
    parameters:
      mode: observer                     # feed back the estimate of Q_out from sensor.P_meas
      measured: P_2
    start:
      Q_out: 0.0                         # read only in mode 'flow': the observer's estimate replaces it
  sensor:
    fmu: ../fmus/sensor.fmu
    parameters:
      pressure_source: P_2               # the sensor sits in the channel, at the wrist
      pressure_lag: 0.001                # s
      pressure_noise: 0.0                # Pa (noise off: the exact case)
  compensator:
    fmu: ../fmus/compensator.fmu
    parameters:
      R_hat: 0.00115                     # m, = coupling R8 = R9
      L_hat: 0.008                       # m, = coupling L8 = L9
      K_hat: 0.003                       # N m/rad, = arm K
      pressure_filter: 0.0               # s (no low-pass: the sensor has no noise here)

connections:                             # quick.yaml's, with the wrist commands through the compensator
  - path.theta[1-7]_cmd -> arm.theta[1-7]_cmd
  - path.theta[1-7]_dot_cmd -> arm.theta[1-7]_dot_cmd
  - path.d6_cmd -> arm.d6_cmd
  - path.d6_*_cmd -> arm.d6_*_cmd        # d6_dot_cmd, d6_ddot_cmd
  - path.theta?_ddot_cmd -> arm.theta?_ddot_cmd
  - path.theta[89]_cmd -> compensator.theta[89]_des
  - path.theta[89]_dot_cmd -> compensator.theta[89]_dot_des
  - compensator.theta[89]_cmd -> arm.theta[89]_cmd           # the corrected commands ...
  - compensator.theta[89]_dot_cmd -> arm.theta[89]_dot_cmd   # ... and their rates
  - path.Q_ref -> flow_controller.Q_ref
  - flow_controller.Q_in -> extruder.Q_in
  - extruder.P_2 -> sensor.P_2
  - extruder.P_r -> sensor.P_r
  - arm.theta[89] -> sensor.theta[89]
  - sensor.P_meas -> flow_controller.P_meas
  - sensor.P_meas -> compensator.P_meas
  - sensor.theta[89]_meas -> compensator.theta[89]_meas   # used only with feedback_gain > 0
  - extruder.P_2 -> coupling.p8
  - extruder.P_2 -> coupling.p9
  - arm.theta[89] -> coupling.theta[89]
  - coupling.tau_dis[89] -> arm.tau_dis[89]

algorithm:
  name: gauss-seidel
  # as quick.yaml, then the sensor (it samples P_2 and the wrist angles of the step end) and the
  # compensator (the path's desired angles and the measured pressure of the step end), whose
  # commands the arm takes at the start of the next step (docs/results.md, compensation)
  order: [arm, path, flow_controller, extruder, coupling, sensor, compensator]

recording:
  interval: 10
  variables:
    - path.Q_ref
    - path.[xyz]_des
    - path.n_[xyz]
    - path.R??_des
    - path.theta[89]_cmd
    - flow_controller.Q_in
    - flow_controller.Q_out_hat
    - extruder.P_?
    - extruder.Q_prime
    - extruder.Q_out
    - extruder.V_in
    - coupling.tau_dis[89]
    - sensor.P_meas
    - compensator.theta[89]_cmd
    - compensator.tau_hat[89]
    - arm.theta*
    - arm.d6
    - arm.[xyz]_tip
    - arm.R[123][123]

output: ../results/case2_compensated
