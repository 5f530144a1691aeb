# The paper's controller on the UR5 of example-robot-data with a 6-D task: the tool follows the
# circle of eq. 33 in size and speed (placed where it starts) and keeps its initial orientation
# (orientation error from the SO(3) log). Square 6 x 6 Jacobian: exact inverse, task premise.
# Default motors (gears sized from the URDF's effort limits). Measured (voltarm run, 12 s, gains:
# auto): position RMS error 2nd half 0.040 mm (max 0.056 mm), orientation RMS 0.044 mrad (max
# 0.066 mrad), max voltage after 0.1 s 13.0 V, no saturation. Before gains: auto, the same task
# needed 100:1 gears and hand-lowered gains (kd = 60, alpha = 0.02) and tracked at 2.27 mm and
# 0.37 mrad.
name: ur5_pose
description: "UR5, full pose task (6 of 6 DOF), relative circle, fixed orientation"
robot:
  name: ur5
  initial:
    q: [0.0, -1.3, 1.6, -1.9, -1.5708, 0.0]   # elbow up, wrist down, away from singularities
task: {type: pose}             # orientation: the initial tool orientation
controller:
  type: fuzzy_task_space
  gains: auto                   # kp, kd, alpha and the voltage scale from the nominal model and T
  jacobian_scale: 0.8
  premise: task                 # (e_i, ed_i, edd_i): x, y, z [m], then rx, ry, rz [rad]
  inverse: exact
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
