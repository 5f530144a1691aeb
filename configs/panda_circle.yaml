# The paper's controller on the 7-joint Franka Panda of example-robot-data (fingers locked), a
# redundant arm on a 3-D position task:
# the circle of eq. 33 in size and speed (radius 0.1 m, 6 s a lap), placed where the tool starts.
# Measured (voltarm run, 12 s, gains: auto): RMS error 2nd half 0.011 mm, max 0.017 mm, max
# voltage after 0.1 s 11.1 V, no saturation (hand-tuned before gains: auto existed: 0.497 mm).
name: panda_circle
description: "Panda, position task (3 of 7 DOF, redundant), relative circle, default motors"
robot:
  name: panda
  initial:
    q: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]   # the Panda's 'ready' pose
task: {type: position}
controller:
  type: fuzzy_task_space
  gains: auto                   # kp, kd, alpha, the voltage scale and the null-space posture
                                #   from the nominal model and T (voltarm check shows them)
  jacobian_scale: 0.8
  premise: joint                # 3 task coordinates, 7 motors: projections Jh^+ e, ...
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
