# crb_stability — template: monitoring YOUR OWN ROBOT with monitor_node or stability_analyze.
#
# Copy this file, replace the example values (a 7-joint torque-sensing arm, illustrative numbers,
# not a datasheet) with your robot's, and run:
#   ros2 run crb_stability monitor_node --ros-args --params-file my_robot.yaml
#   ros2 run crb_stability stability_analyze my_recording/ --out report/ --params-file my_robot.yaml
# Only what monitoring uses is here; the simulator's arrays (masses, motor constants, gear
# ratios, limits) are not needed. Every parameter not given keeps the default of
# config/crb15000.yaml, except per-joint arrays: for joint names other than the CRB 15000's they
# must all be given (a missing one is an error naming it). Units are SI; lengths, stiffness and
# inertias must lie in [1e-12, 1e12] (beyond that a value is a typo, and the model overflows).
/**:
  ros__parameters:
    # Reported as hardware_id of every status.
    robot_model: "my 7-joint arm"
    # Exactly as your driver names them in sensor_msgs/JointState.name. Every per-joint array
    # below follows this order. Joints your driver publishes but that are not listed here are
    # ignored (counted as unknown_joint); listed joints missing from the messages go STALE.
    joint_names: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6, joint_7]

    # Link length L [m]: from the joint axis to the next joint axis (or, for the last joint, to
    # the tool point), from the robot's DH/kinematic table or URDF. Tip acceleration and
    # deflection are angle x L.
    link_length: [0.333, 0.316, 0.0825, 0.384, 0.088, 0.107, 0.103]

    # Joint torsional stiffness S [N m/rad]: the gearbox's (harmonic drive, cycloid) torsional
    # stiffness from its datasheet (the slope of the torque/windup curve, often K3 for the
    # high-torque range), or measured: a known torque divided by the link/motor encoder
    # difference it causes. Needed by deflection_source torque_sensor and model, not by
    # dual_encoder.
    joint_stiffness: [4.4e4, 4.4e4, 3.1e4, 3.1e4, 1.0e4, 1.0e4, 1.0e4]

    # Moment of inertia of the link [kg m^2] about its joint axis, without payload and with the
    # rated payload at the flange: from the URDF's inertials (parallel-axis theorem to the
    # joint axis) or the CAD model. payload_attached chooses the column; it can change at
    # runtime (ros2 param set /monitor_node payload_attached true).
    inertia_without_payload: [0.70, 0.45, 0.18, 0.12, 0.030, 0.010, 0.002]
    inertia_at_capacity: [1.10, 0.85, 0.40, 0.30, 0.080, 0.035, 0.012]
    payload_attached: false

    # Where the link deflection beta comes from:
    #   dual_encoder  beta = link position (joint_states) - motor position (motor_states; the
    #                 motor-side angle after the gearbox), paired by stamp. Arms with encoders
    #                 on both sides of the gearbox.
    #   torque_sensor beta = joint_states effort / joint_stiffness. Only where effort IS the
    #                 joint torque: KUKA LBR iiwa (measured joint torque) and Franka (tau_J) are;
    #                 UR's effort is motor current [A] (not a torque: use model); the KUKA FRI
    #                 broadcaster's external torque is not the total joint torque (use model).
    #                 The measured torque holds the gravity load too: this deflection includes
    #                 the joint's sag under gravity, which the grades then see at rest.
    #   model         beta = -I_arm alpha / S from the estimated link acceleration (eq. 10 of
    #                 the paper): any arm, positions alone. It assumes the paper's model: no
    #                 gravity, no coupling between links; on a real arm it is the inertial
    #                 part of the deflection only.
    deflection_source: "torque_sensor"

    # /stability arrays per second; 0 = one per joint state used [Hz].
    stability_rate_hz: 10.0
    # A joint without valid data for this long is STALE [s]. Above the driver's message period.
    stale_timeout: 1.0
    # Period of the node's statuses on /diagnostics [s].
    diagnostics_period: 1.0
    # How grades become /diagnostics levels: auto (grades once the design is fitted to your
    # arm: --calibrate; the paper's packaged design keeps graded joints OK, their grade in the
    # message), grades, or faults. /stability always carries the grades as levels.
    diagnostics_levels: "auto"
    # Status names 'monitor_node: joint_1' (true: the fully qualified '/ns/monitor_node: ...').
    diagnostic_updater.use_fqn: false
    # hardware_id of the arm's statuses; empty: robot_model.
    hardware_id: ""
    # A stamp gap (or jump back) longer than this restarts the estimator [s]: above the
    # driver's message period, so that a dropped message or two are bridged.
    max_sample_gap: 0.5
    # Degree of the local polynomial fit of the link velocity (2: the acceleration may change
    # linearly within the window).
    estimation_polyorder: 2
    # Drivers that publish positions only (empty velocity), such as ABB's RWS state publisher
    # (5 Hz by default): the acceleration is the second derivative of a position fit, which
    # needs estimation_polyorder + 3 samples in the window; at 5 Hz that is 1 s. The monitor
    # says so (input status, stability_analyze) when the window is too short. [s]
    estimation_window: 0.1
    # Franka's default /joint_states (30 Hz) comes from a joint_state_publisher that
    # republishes the last values: this makes a dead source go STALE. A robot at rest whose
    # encoders are coarse (RWS reports rounded degrees) trips it: set 0 for such drivers. [s]
    frozen_timeout: 2.0
    # Two independently stamped topics (motor and joint states from different drivers) never
    # pair exactly: each joint state then waits this long; lower it for them. [s]
    motor_state_max_age: 0.05

    # Vibration monitoring (doc/vibration.md): each joint's dominant oscillation, on the
    # vibration topic. The cause ("command" or "mechanical") needs the command: a JointState
    # topic of the desired positions (sensor_msgs/JointState; a controller that publishes
    # another type, e.g. a control_msgs controller state, needs a small relay to JointState);
    # empty: the cause is "unknown". [A] the band below: set it to your arm's modes.
    command_topic: ""
    vibration:
      enabled: true
      rate_hz: 1.0               # estimates per second [Hz]
      window: 30.0               # [s]; the longest a band reads; 3 cycles of min_frequency
      min_frequency: 0.5         # [Hz]
      max_frequency: 0.0         # [Hz]; 0: a quarter of the joint-state rate (<= 100 Hz)
      amplitude_warn: 0.001      # tip amplitude of a sustained oscillation that is WARN [m]
      min_cycles: 5.0            # cycles it must last [-]
      command_field: "position"  # the command topic's field that carries the command

    # The paper's fuzzy design (the default) fits the CRB 15000 of Table 6 (686 m/s^2 is a
    # "medium" acceleration); on most arms every joint reads "medium". Fit a design to your
    # robot from a recording of normal operation:
    #   ros2 run crb_stability stability_analyze normal_run/ --out report/ \
    #       --params-file my_robot.yaml --calibrate my_robot_fuzzy.yaml
    # and give both files, in that order:
    #   --params-file my_robot.yaml --params-file my_robot_fuzzy.yaml
