# Any arm, first time: name a robot of `voltarm robots` (or give `urdf:` and `end_effector:`),
# let the controller take its gains from the model, and follow a circle placed where the tool
# starts. The initial configuration defaults to `ready` (a dexterous one from which the whole
# path is reachable); the motors default to the reference motor with gears sized from the URDF's
# effort limits. Change the robot line and run again.
# Measured (voltarm run, 12 s): Kinova Gen2 (6 joints, continuous ones among them), RMS error
# 2nd half 0.029 mm, max 0.037 mm, max voltage after 0.1 s 7.6 V, no saturation.
name: any_arm
description: "Any arm of voltarm robots, gains from the model, relative circle"
robot:
  name: kinova
task: {type: position}
controller:
  type: fuzzy_task_space
  gains: auto
  jacobian_scale: 0.8
trajectory:
  type: circle
  relative: true
  center: [0.0, 0.0, 0.0]
  radius: 0.1
  period: 6.0
  plane: xy
duration: 12.0
sampling_period: 0.001
