# How likely is Simulation 1's controller to track within 1 mm when the plant is not the model?
# A Monte Carlo study (a sweep with samples:): 256 scrambled-Sobol samples of the payload, the
# link masses, the kinematic error of the controller's Jacobian (Jh = s J, the paper's s = 0.8
# at the middle) and every motor parameter, run for the paper's controller and for task-space
# PD (the same law without the estimator, as in compare_scara.yaml) on the same samples.
#   voltarm sweep configs/sweep_montecarlo_scara.yaml [--workers 2] [--scheduler ADDRESS]
# Writes <out>/montecarlo_scara/study.json (success_probability, success_ci95 per variant,
# percentiles, worst samples), success_cdf.png and success_scatter.png beside table.md.
name: montecarlo_scara
config: scara_sim1.yaml
common:
  outputs.figures: false
  outputs.playback: false
variants:
  paper_fuzzy: {}                                   # the scenario's own controller section
  task_pd: {controller: {type: task_pd, jacobian_scale: 0.8}}
samples:
  n: 256                                            # per variant; a power of two for Sobol'
  seed: 0
  method: sobol
  keys:
    uncertainty.payload_mass: {uniform: [0.0, 2.0]}           # [kg] at the tool
    uncertainty.link_mass_scale: {uniform: [0.8, 1.2]}
    controller.jacobian_scale: {uniform: [0.6, 1.0]}          # Jh = s J
    uncertainty.motor_scale.R: {loguniform: [0.8, 1.25]}      # each motor parameter within
    uncertainty.motor_scale.L: {loguniform: [0.8, 1.25]}      # a factor 1.25 of its table
    uncertainty.motor_scale.Kb: {loguniform: [0.8, 1.25]}     # value, as likely above as
    uncertainty.motor_scale.Km: {loguniform: [0.8, 1.25]}     # below
    uncertainty.motor_scale.J: {loguniform: [0.8, 1.25]}
    uncertainty.motor_scale.B: {loguniform: [0.8, 1.25]}
success: {metric: tracking_max_last_half_m, below: 1.0e-3}  # [m], and status completed
