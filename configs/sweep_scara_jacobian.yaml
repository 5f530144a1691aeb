# How robust is the paper's controller to kinematic error? jacobian_scale (the controller uses
# Jh = scale J) from 0.4 to 1.6 against the adaptation gain alpha, on Simulation 1.
#   voltarm sweep configs/sweep_scara_jacobian.yaml [--workers 2] [--scheduler ADDRESS]
name: sweep_scara_jacobian
config: scara_sim1.yaml
common:
  outputs.figures: false
  outputs.playback: false
grid:
  controller.jacobian_scale: [0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6]
  controller.alpha: [0.0, 0.1, 0.285]
