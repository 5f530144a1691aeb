# The SCARA of Simulation 1 whose windings heat: five minutes of the paper's circle (50 laps of
# 6 s), each motor with a lumped thermal node (docs/model.md, Heating): 40 K/W winding to
# ambient, a 60 s time constant, copper's 0.39 %/K. The prismatic joint holds the tool against
# gravity all the time, so its winding heats by about 40 K and its resistance rises about 16 %;
# the controller is not told. Compare the paper's controller with baselines that do not adapt:
#   voltarm compare configs/compare_scara_heating.yaml
name: scara_heating
description: "Simulation 1 for 5 minutes with windings that heat (R rises with T)"
seed: 0

robot:
  urdf: ../robots/scara/scara.urdf
  end_effector: tool0
  locked_joints: {joint4: 0.0}
  initial:
    ik_seed: [0.0, 1.0, 0.2]     # elbow q2 > 0 (docs/scara.md)

motors:
  file: ../robots/scara/motors.yaml
  thermal:
    resistance: 40.0             # [K/W] winding to ambient
    timeconst: 60.0              # [s] (capacitance 1.5 J/K)
    tempcoef: 0.0039             # [1/K] copper
    reftemp: 25.0                # [°C] where the table's R = 1.6 ohm holds
    ambient: 25.0                # [°C]

controller:
  type: fuzzy_task_space
  kp: 388.0                      # [1/s^2]
  kd: 108.0                      # [1/s]
  alpha: 0.285                   # adaptation gain, eq. 29
  jacobian_scale: 0.8            # Jh = 0.8 J
  membership: {e: 0.1, ed: 0.5, edd: 5.0}

trajectory:                      # Simulation 1's circle, repeated
  type: circle
  center: [0.75, 0.65, 0.0]      # [m]
  radius: 0.1                    # [m]
  period: 6.0                    # [s]
  plane: xy
  phase_deg: 180.0

duration: 300.0                  # [s]: 50 laps
sampling_period: 0.001           # T [s]
integration: {method: rk4, substeps: 4}
monitor:
  max_winding_temperature: 155.0 # [°C], class F insulation

outputs:
  figures: true
  playback: false
