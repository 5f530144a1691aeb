# Every controller on the paper's two simulations, with a plant the controllers do not know:
# every motor parameter 20 % off its table value and a 1 kg payload at the tool.
#   voltarm compare configs/compare_scara.yaml
name: compare_scara
scenarios:
  sim1: {config: scara_sim1.yaml}
  sim2: {config: scara_sim2.yaml}
common:
  uncertainty:
    payload_mass: 1.0                       # [kg]
    motor_scale: {R: 1.2, L: 1.2, Kb: 1.2, Km: 1.2, J: 1.2, B: 1.2}
variants:
  paper_fuzzy: {}                           # the scenario's own controller section
  task_pd: {controller: {type: task_pd, jacobian_scale: 0.8}}
  computed_voltage: {controller: {type: computed_voltage}}
  sliding_mode: {controller: {type: sliding_mode, jacobian_scale: 0.8, bound: 10.0, boundary: 0.02}}
  sliding_mode_sign: {controller: {type: sliding_mode, jacobian_scale: 0.8, bound: 10.0, boundary: 0.0}}
  joint_pid: {controller: {type: joint_pid}}
