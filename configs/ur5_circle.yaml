# The paper's controller on the UR5 of example-robot-data (6 joints) tracking a 3-D position task:
# the circle of eq. 33 in size and speed (radius 0.1 m, 6 s a lap), placed where the tool starts.
# Measured (voltarm run, 12 s, gains: auto): RMS error 2nd half 0.032 mm, max 0.047 mm, max
# voltage after 0.1 s 12.4 V, no saturation (with the paper's kp, kd and alpha = 0.05, hand-tuned
# before gains: auto existed: 0.465 mm).
name: ur5_circle
description: "UR5, position task (3 of 6 DOF), relative circle, default motors"
robot:
  name: ur5
  initial:
    q: [0.0, -1.3, 1.6, -1.9, -1.5708, 0.0]   # elbow up, wrist down, away from singularities
task: {type: position}
controller:
  type: fuzzy_task_space
  gains: auto                   # kp, kd, alpha, the voltage scale and the null-space posture
                                #   from the nominal model and T (voltarm check shows them)
  jacobian_scale: 0.8
  premise: joint                # 3 task coordinates, 6 motors: projections Jh^+ e, ...
  inverse: dls
  damping: 0.01                 # [m/rad]
  # membership: the paper's sets widened by gains: auto (rules 7 and 8 of docs/gains.md)
trajectory:
  type: circle
  relative: true
  center: [0.0, 0.0, 0.0]
  radius: 0.1
  period: 6.0
  plane: xy
  phase_deg: 180.0
duration: 12.0
sampling_period: 0.001
integration: {method: rk4, substeps: 4}
