# brushed_26mm_12v: 26 mm graphite-brushed DC motor, 12 V, about 11 W.
# Representative of the datasheets of motors of this size (values like maxon's and Faulhaber's
# graphite-brushed series), not copied from any one: the entries are made to agree with each
# other as a datasheet's do. Units as datasheets print them (voltarm.actuators.datasheet).
description: "26 mm graphite-brushed DC motor, 12 V, about 11 W"
nominal_voltage: 12.0                     # [V]
no_load_speed: 8343                      # [rpm]
no_load_current: 55                     # [mA]
stall_torque: 75.9                        # [mN m]
terminal_resistance: 2.15                  # [ohm], at 25 °C
terminal_inductance: 0.205                 # [mH]
torque_constant: 13.6                      # [mN m/A]
speed_constant: 702                       # [rpm/V]
rotor_inertia: 10.9                         # [g cm^2]
nominal_current: 1.28                      # [A], largest continuous current
thermal_resistance_housing_ambient: 16  # [K/W]
thermal_resistance_winding_housing: 4.5  # [K/W]
thermal_time_constant_winding: 8.9        # [s]
thermal_time_constant_motor: 790         # [s]
max_winding_temperature: 125            # [°C]
