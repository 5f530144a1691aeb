# The paper's controller on the UR5 of example-robot-data with a 6-D task: the tool follows the
# circle of eq. 33 in size and speed (placed where it starts) and keeps its initial orientation
# (orientation error from the SO(3) log). Square 6 x 6 Jacobian: exact inverse, task premise.
# Measured (voltarm run, 12 s): position RMS error 2nd half 2.27 mm (max 2.75 mm), orientation
# RMS 0.37 mrad (max 0.53 mrad), max voltage after 0.1 s 11.8 V, no saturation.
name: ur5_pose
description: "UR5, full pose task (6 of 6 DOF), relative circle, fixed orientation"
robot:
  name: ur5
  initial:
    q: [0.0, -1.3, 1.6, -1.9, -1.5708, 0.0]   # elbow up, wrist down, away from singularities
task: {type: pose}             # orientation: the initial tool orientation
motors:                        # the reference motor with a 100:1 gear on every joint: with the
  R: 1.6                       #   default gears (sized from the URDF's effort limits, r = 0.23
  L: 4.8e-3                    #   on the wrists) wrist 3 is so light (reflected inertia
  Kb: 0.26                     #   0.004 kg m^2) that the loop at T = 1 ms chatters
  Km: 0.26
  J: 2.0e-4
  B: 1.0e-3
  r: 0.01
  v_max: 40.0
controller:
  type: fuzzy_task_space
  gains: auto                   # kp, kd, alpha and the voltage scale from the nominal model and T
  jacobian_scale: 0.8
  premise: task                 # (e_i, ed_i, edd_i): x, y, z [m], then rx, ry, rz [rad]
  inverse: exact
  membership: {e: 0.1, ed: 0.5, edd: 5.0}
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
