# crb_stability: the CRB 15000 as its URDF (config/crb15000.urdf) with joints that hold it up.
# Give it after the robot's file, with the URDF as robot_description (or its topic):
#   ros2 run crb_stability monitor_node --ros-args --params-file config/crb15000.yaml \
#     --params-file config/crb15000_urdf.yaml -p robot_description:="$(cat config/crb15000.urdf)"
#
# The paper's stiffnesses (0.015-0.064 N m/rad, flexible modes of 0.26-0.43 Hz against its link
# tubes) cannot hold the URDF arm up: under gravity axis 2 would sag hundreds of radians. And
# its motor-side inertia (I1 = the link tubes' own, 0.002-0.024 kg m^2) is so light against the
# URDF's M_ii (up to 6.6 kg m^2) that the model's mode would be the motor side's. Both are
# replaced here, [ASSUMED] values, not measured on a GoFa (ABB publishes neither):
#
# motor_side_inertia I1 = J N^2, the rotor's inertia reflected through the gear (gear_ratio N of
#   config/crb15000.yaml): J = 1e-4 kg m^2 for axes 1-3 and 2e-5 kg m^2 for axes 4-6, the class
#   of a frameless servo rotor of their power [ASSUMED].
# joint_stiffness S: the model's flexible mode (pose_modes, the reduced per-joint model with the
#   paper's joint_damping and motor constants) at 10.0 Hz at the URDF's home pose q = 0 [ASSUMED:
#   an example of a cobot's first mode, as config/stiff_arm.yaml], solved to 1e-10 Hz.
#
# What follows from them (test/test_config_urdf.py checks each figure):
#   damping ratios at q = 0: 0.040, 0.062, 0.047, 0.088, 0.049, 0.0062;
#   the mode over poses within the joint limits: 7.9-26.6, 9.8-12.1, 10.0-10.5, 9.5-10.6,
#     10.0, 10.0 Hz (joint_1's M_11 spans 0.083-6.6 kg m^2 as the arm reaches in and out);
#   the static deflection g(q)/S at most 0.028, 0.015, 0.013, 0.024 rad on axes 2-5 (axes 1 and
#     6 carry no gravity), 12.5 mm at the tip of link 2: soft for an industrial arm, whose sag
#     is a fraction of a millimetre; a stiffer S puts the mode higher.
# armature_voltage_max Va: 300 V, a servo drive on the DC bus of rectified 230 V AC [ASSUMED]. The
#   paper's motor (Kt 0.11 N m/A, Ra 12 ohm: 0.85 N m/V on axes 1-2) at its 24 V gives 20 N m,
#   and the URDF arm needs 27.7 N m on axes 2 and 3 at q = 0, 146 N m (172 V) on axis 2 with the
#   rated 5 kg at the worst pose within the joint limits. Only sim_node's twin reads it.
# With the URDF as robot_description sim_node is its twin (Spong's model on the URDF's dynamics,
# doc/model.md): it starts at rest at initial_position and holds it.
/**:
  ros__parameters:
    motor_side_inertia: [1.00014359, 1.00014359, 0.79730834, 0.07813622, 0.07813622, 0.07813622]
    joint_stiffness: [2153.04, 3298.45, 1954.69, 104.131, 58.1469, 7.70619]
    armature_voltage_max: 300.0
