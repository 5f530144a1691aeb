# Simulation 2 of the paper (docs/scara.md#simulations): Simulation 1 with a pulse-train disturbance on every
# motor (period 2 s, 2 V, delay 0.7 s, width 30 %), alpha, kd, kp as in the paper. 12 s, T = 1 ms.
# Measured (voltarm run): RMS error 2nd half 0.300 mm, max 0.719 mm, max voltage after 0.1 s 11.0 V.
name: scara_sim2
description: "Paper Simulation 2: circle tracking under a pulse-train disturbance voltage"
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
  kp: 380.0                      # [1/s^2]
  kd: 100.0                      # [1/s]
  alpha: 0.29                    # adaptation gain, eq. 29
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

disturbance:
  - type: pulse_train
    motors: all
    amplitude: 2.0               # [V]
    period: 2.0                  # [s]
    delay: 0.7                   # [s]
    width: 0.3                   # fraction of the period

duration: 12.0                   # [s]
sampling_period: 0.001           # T [s]
integration: {method: rk4, substeps: 4}

outputs:
  figures: true
  playback: true
