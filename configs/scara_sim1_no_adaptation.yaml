# Simulation 1 with adaptation switched off (alpha = 0): the law (16) with f = ybar(0) = 0, i.e.
# task-space PD through Jh^-1 only. The paper expects far larger error than Simulation 1.
# Measured (voltarm run): RMS error 2nd half 5.95 mm (37 times Simulation 1), max 6.01 mm.
name: scara_sim1_no_adaptation
description: "Simulation 1 without adaptation (alpha = 0)"
seed: 0

robot:
  urdf: ../robots/scara/scara.urdf
  end_effector: tool0
  locked_joints: {joint4: 0.0}
  initial:
    ik_seed: [0.0, 1.0, 0.2]     # elbow q2 > 0 (docs/scara.md)

motors: ../robots/scara/motors.yaml

controller:
  type: fuzzy_task_space
  kp: 388.0                      # [1/s^2]
  kd: 108.0                      # [1/s]
  alpha: 0.0                     # adaptation gain, eq. 29
  jacobian_scale: 0.8            # Jh = 0.8 J
  premise: auto                  # task-space inputs (e_i, ed_i, edd_i) when square, else joint
  membership: {e: 0.1, ed: 0.5, edd: 5.0}   # c = sigma [m, m/s, m/s^2]
  initial_consequents: 0.0       # ybar(0) [V]

trajectory:                      # eq. 33: X_d = [0.75 - 0.1 cos(pi t/3), 0.65 - 0.1 sin(pi t/3), 0]
  type: circle
  center: [0.75, 0.65, 0.0]      # [m]
  radius: 0.1                    # [m]
  period: 6.0                    # [s]
  plane: xy
  phase_deg: 180.0

disturbance: []

duration: 12.0                   # [s]
sampling_period: 0.001           # T [s]
integration: {method: rk4, substeps: 4}

outputs:
  figures: true
  playback: true
