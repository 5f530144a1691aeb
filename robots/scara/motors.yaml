# Motor table of the reference SCARA (docs/scara.md): one geared permanent-magnet
# DC motor per active joint (joint1, joint2, joint3). A scalar applies to every joint; a list gives
# one value per joint, in the order of the model's active joints.
R: 1.6        # armature resistance [ohm]
L: 4.8e-3     # armature inductance [H]
Kb: 0.26      # back-EMF constant [V s/rad]
Km: 0.26      # torque constant [N m/A]
J: 2.0e-4     # rotor inertia [kg m^2]
B: 1.0e-3     # rotor viscous damping [N m s/rad]
r: 0.01       # gear ratio joint/motor [-] (100:1; m/rad for the prismatic joint3)
v_max: 40.0   # amplifier voltage limit [V]
