# brushed_60mm_48v: 60 mm graphite-brushed DC motor, 48 V, about 250 W.
# Representative of the datasheets of motors of this size (values like maxon's and Faulhaber's
# graphite-brushed series), not copied from any one: the entries are made to agree with each
# other as a datasheet's do. Units as datasheets print them (voltarm.actuators.datasheet).
description: "60 mm graphite-brushed DC motor, 48 V, about 250 W"
nominal_voltage: 48.0                     # [V]
no_load_speed: 3719                      # [rpm]
no_load_current: 275                     # [mA]
stall_torque: 16000                        # [mN m]
terminal_resistance: 0.37                  # [ohm], at 25 °C
terminal_inductance: 0.24                 # [mH]
torque_constant: 123                      # [mN m/A]
speed_constant: 77.6                       # [rpm/V]
rotor_inertia: 1290                         # [g cm^2]
nominal_current: 9.29                      # [A], largest continuous current
thermal_resistance_housing_ambient: 1.8  # [K/W]
thermal_resistance_winding_housing: 0.9  # [K/W]
thermal_time_constant_winding: 60        # [s]
thermal_time_constant_motor: 1980         # [s]
max_winding_temperature: 155            # [°C]
