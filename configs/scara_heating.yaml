# The heating study (README, "Heating"): Simulation 1's circle for 30 laps (3 min) with a 1.5 kg
# payload the controller does not know; the quill's motor (joint3) holds the weight and heats.
# bench/heating_study.py runs it with the paper's controller and without adaptation
# (--set controller.alpha=0) and draws docs/heating.png.
name: scara_heating
description: "Simulation 1 for three minutes with a 1.5 kg payload: the windings heat, R rises"
seed: 0

robot:
  urdf: ../robots/scara/scara.urdf
  end_effector: tool0
  locked_joints: {joint4: 0.0}
  initial:
    ik_seed: [0.0, 1.0, 0.2]     # elbow q2 > 0 (docs/scara.md)

motors:
  file: ../robots/scara/motors.yaml
  thermal:                       # one node per motor (docs/model.md, Heating)
    resistance: 20.0             # [K/W] winding to ambient, a small motor's
    timeconst: 120.0             # [s]
    tempcoef: 0.0039             # [1/K] copper
    reftemp: 25.0                # [°C] where the table's R = 1.6 ohm holds
    ambient: 25.0                # [°C]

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

uncertainty:
  payload_mass: 1.5              # [kg] at the tool, unknown to the controller

duration: 180.0                  # [s]: 30 laps
sampling_period: 0.001           # T [s]
integration: {method: rk4, substeps: 4}

monitor:
  max_winding_temperature: 155.0 # [°C] the insulation's class F limit
  overheating: stop

outputs:
  figures: true
  playback: false
