# brushed_40mm_48v: 40 mm graphite-brushed DC motor, 48 V, about 150 W.
# Representative of the datasheets of motors of this size (values like maxon's and Faulhaber's
# graphite-brushed series), not copied from any one: the entries are made to agree with each
# other as a datasheet's do. Units as datasheets print them (voltarm.actuators.datasheet).
description: "40 mm graphite-brushed DC motor, 48 V, about 150 W"
nominal_voltage: 48.0                     # [V]
no_load_speed: 7589                      # [rpm]
no_load_current: 68                     # [mA]
stall_torque: 2500                        # [mN m]
terminal_resistance: 1.16                  # [ohm], at 25 °C
terminal_inductance: 0.33                 # [mH]
torque_constant: 60.3                      # [mN m/A]
speed_constant: 158                       # [rpm/V]
rotor_inertia: 134                         # [g cm^2]
nominal_current: 3.44                      # [A], largest continuous current
thermal_resistance_housing_ambient: 4.6  # [K/W]
thermal_resistance_winding_housing: 1.7  # [K/W]
thermal_time_constant_winding: 41        # [s]
thermal_time_constant_motor: 1120         # [s]
max_winding_temperature: 155            # [°C]
