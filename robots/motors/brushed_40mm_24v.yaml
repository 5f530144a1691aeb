# brushed_40mm_24v: 40 mm graphite-brushed DC motor, 24 V, about 150 W.
# Representative of the datasheets of motors of this size (values like maxon's and Faulhaber's
# graphite-brushed series), not copied from any one: the entries are made to agree with each
# other as a datasheet's do. Units as datasheets print them (voltarm.actuators.datasheet).
description: "40 mm graphite-brushed DC motor, 24 V, about 150 W"
nominal_voltage: 24.0                     # [V]
no_load_speed: 7575                      # [rpm]
no_load_current: 137                     # [mA]
stall_torque: 2340                        # [mN m]
terminal_resistance: 0.31                  # [ohm], at 25 °C
terminal_inductance: 0.082                 # [mH]
torque_constant: 30.2                      # [mN m/A]
speed_constant: 316                       # [rpm/V]
rotor_inertia: 142                         # [g cm^2]
nominal_current: 6.65                      # [A], largest continuous current
thermal_resistance_housing_ambient: 4.6  # [K/W]
thermal_resistance_winding_housing: 1.7  # [K/W]
thermal_time_constant_winding: 41        # [s]
thermal_time_constant_motor: 1120         # [s]
max_winding_temperature: 155            # [°C]
