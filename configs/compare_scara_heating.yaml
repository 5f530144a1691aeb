# The paper's controller against baselines that do not adapt, on windings that heat for five
# minutes (configs/scara_heating.yaml): computed voltage (the nominal model, cold R) and the
# paper's law without its estimator's adaptation (alpha = 0).
#   voltarm compare configs/compare_scara_heating.yaml
# The figure figures/heating_heating.png shows the hottest winding's temperature, its
# resistance and the tracking error over time.
name: compare_scara_heating
scenarios:
  heating: {config: scara_heating.yaml}
variants:
  paper_fuzzy: {}
  no_adaptation: {controller.alpha: 0.0}
  computed_voltage: {controller: {type: computed_voltage}}
