# brushed_32mm_24v: 32 mm graphite-brushed DC motor, 24 V, about 40 W.
# Representative of the datasheets of motors of this size (values like maxon's and Faulhaber's
# graphite-brushed series), not copied from any one: the entries are made to agree with each
# other as a datasheet's do. Units as datasheets print them (voltarm.actuators.datasheet).
description: "32 mm graphite-brushed DC motor, 24 V, about 40 W"
nominal_voltage: 24.0                     # [V]
no_load_speed: 5504                      # [rpm]
no_load_current: 42                     # [mA]
stall_torque: 511                        # [mN m]
terminal_resistance: 1.95                  # [ohm], at 25 °C
terminal_inductance: 0.415                 # [mH]
torque_constant: 41.5                      # [mN m/A]
speed_constant: 230                       # [rpm/V]
rotor_inertia: 68                         # [g cm^2]
nominal_current: 1.73                      # [A], largest continuous current
thermal_resistance_housing_ambient: 9.2  # [K/W]
thermal_resistance_winding_housing: 3.1  # [K/W]
thermal_time_constant_winding: 26        # [s]
thermal_time_constant_motor: 920         # [s]
max_winding_temperature: 125            # [°C]
