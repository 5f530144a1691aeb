# Every controller with gains: auto on the 7-joint Franka Panda of example-robot-data (a
# redundant arm on a 3-D position task), with a plant the controllers do not know: every motor
# parameter 20 % off its table value and a 1 kg payload at the tool (compare_scara.yaml's).
# The gains come from each controller's rule (docs/gains.md, sections 3 and 7); the task-space
# baselines get the null-space posture of the paper's controller.
#   voltarm compare configs/compare_panda.yaml
name: compare_panda
scenarios:
  circle: {config: panda_circle.yaml}      # the circle of eq. 33, placed where the tool starts
common:
  duration: 6.0                            # [s] one lap (the scenario's is 12 s)
  uncertainty:
    payload_mass: 1.0                      # [kg]
    motor_scale: {R: 1.2, L: 1.2, Kb: 1.2, Km: 1.2, J: 1.2, B: 1.2}
variants:
  paper_fuzzy: {}                          # the scenario's own controller section (gains: auto)
  task_pd: {controller: {type: task_pd, gains: auto, jacobian_scale: 0.8, damping: 0.01}}
  computed_voltage: {controller: {type: computed_voltage, gains: auto, damping: 0.01}}
  sliding_mode: {controller: {type: sliding_mode, gains: auto, jacobian_scale: 0.8, damping: 0.01}}
  joint_pid: {controller: {type: joint_pid, gains: auto}}
