# crb_stability: a stiffer CRB 15000 for the vibration example (README, doc/vibration.md).
# Give it after the robot's file: --params-file config/crb15000.yaml --params-file this file.
#
# The paper's joints are so soft (flexible modes 0.26-0.43 Hz) that the default 0.5 Hz sine
# drives them; an arm's own mode rings far higher. Here each joint gets a stiffness that puts
# its flexible mode near 10 Hz [ASSUMED: an example, not a measured arm]:
#   joint_stiffness = I * (2 pi 10 Hz)^2  [N m/rad], I = inertia_without_payload [kg m^2]
# (the motor side adds a little: the model's modes are 10.0-10.9 Hz, on /diagnostics and
# vibration as model_natural_frequency). joint_damping stays the paper's, so the damping ratios
# are 0.014-0.18 (joint_4's mode is damped within a cycle or two: nothing rings there).
/**:
  ros__parameters:
    joint_stiffness: [59.9038, 88.7431, 21.9232, 94.5113, 9.77091, 7.8172]
    # Move and stop, so that the mode rings down after each stop: 6 V for 1.25 s, 0, -6 V, 0
    # (period 1 / voltage_frequency = 5 s).
    voltage_profile: "stop_and_go"
    voltage_frequency: 0.2
    # The acceleration the grades rest on must be true at the 10 Hz mode. A degree-4 fit over
    # 0.05 s is (gain within 5 %, phase within 10 deg) up to 12.2 Hz with velocities and
    # 11.3 Hz positions only; the default (0.1 s, degree 2) only up to 1.15 Hz: at 10 Hz it is
    # 46 % too high and 100 deg late (doc/model.md). The price: about 13x the default's noise.
    estimation_window: 0.05
    estimation_polyorder: 4
