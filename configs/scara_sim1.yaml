# Simulation 1 of the paper (docs/scara.md#simulations): the circle of eq. 33 on the electrically driven SCARA,
# kinematic uncertainty Jh = 0.8 J, no disturbance. 12 s = two laps at T = 1 ms.
# Measured (voltarm run): RMS error 2nd half 0.162 mm, max 0.197 mm, max voltage after 0.1 s 8.6 V.
name: scara_sim1
description: "Paper Simulation 1: circle tracking, Jh = 0.8 J, no disturbance"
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
  alpha: 0.285                   # adaptation gain, eq. 29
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
