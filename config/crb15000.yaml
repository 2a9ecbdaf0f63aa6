# crb_stability — default parameters: ABB CRB 15000 (GoFa), six joints.
#
# A ROS 2 parameters file. The "/**" section applies to every node, so this one file configures
# sim_node and monitor_node alike:
#   ros2 run crb_stability sim_node --ros-args --params-file crb15000.yaml
#
# Provenance tags used below:
#   [T1]..[T6]  Mustary et al., Computers 2023, 12, 190, Tables 1-6.
#   [DS]        ABB CRB 15000 datasheet as carried by ROS-Industrial abb_crb15000_support
#               (joint limits of the 5 kg / 0.95 m variant).
#   [ASSUMED]   not in the paper; the reasoning is written next to the value and in doc/model.md.
# Per-joint arrays are ordered like joint_names and must all have its length.
# Magnitudes (lengths, masses, stiffness, inertias, gear ratios, Ra, Kt) must lie in
# [1e-12, 1e12] SI units and |joint_damping| <= 1e12 [ASSUMED]: beyond that a value is a typo,
# not an arm, and the model's matrices overflow (joint_stiffness 1e200 simulated to NaN).
/**:
  ros__parameters:
    robot_model: "ABB CRB 15000"
    # Joint names as in ROS-Industrial abb_crb15000_support.
    joint_names: [joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]

    # ---- Link geometry [T1] ----------------------------------------------------------------
    link_length: [0.265, 0.444, 0.110, 0.470, 0.101, 0.08]            # L [m]
    link_mass: [4.21, 6.76, 1.67, 7.2, 1.2, 0.96]                     # m [kg]
    link_inner_diameter: [0.103, 0.0985, 0.0985, 0.0985, 0.074, 0.074]  # d [m]
    link_outer_diameter: [0.135, 0.130, 0.130, 0.130, 0.105, 0.105]     # D [m]

    # ---- Joint spring and damping [T2] -----------------------------------------------------
    # S1..S6. The paper prints the unit "N/m", but S enters PE = 1/2 S beta^2 with beta an
    # angle (eq. 2), so it is a torsional stiffness [N m/rad]. Used as printed.
    joint_stiffness: [0.0533933, 0.0624217, 0.0310255, 0.0644157357, 0.0163124297, 0.0145902]
    # D1..D6, used as the viscous damping Ct on the motor-side speed (eq. 9) [N m s/rad].
    # With the motor's back-EMF k_e it damps only the motor side: the flexible mode of every
    # joint is nearly undamped (zeta 0.0006-0.0053, omega_n 1.6-2.7 rad/s without payload;
    # doc/model.md, "Modes and Lyapunov certificate"). Ct + k_e <= 0 (a negative Ct) makes the model
    # unstable: monitor_node then reports the joint as ERROR on /diagnostics.
    joint_damping: [0.043, 0.019, 0.220, 0.0176, 0.7696, 0.6499]

    # ---- Moments of inertia [T5] -----------------------------------------------------------
    # "Without capacity": the hollow cylinder 1/2 m (r1^2 + r2^2) of [T1] (a test checks this
    # to 4 significant figures). "At capacity": with the rated payload. [kg m^2]
    inertia_without_payload: [0.0151738, 0.0224789, 0.0055532, 0.02394, 0.002475, 0.00198012]
    inertia_at_capacity: [2.6608, 21.322, 0.5051, 57.2572, 0.5998, 0.0061]
    # Chooses the column of [T5] that plays the arm inertia I_arm (sim) and the moment of
    # inertia fed to the fuzzy inference (monitor). Changeable at runtime.
    payload_attached: false
    # I1, the motor-side ("base", eq. 1) inertia [kg m^2]. [ASSUMED] The paper names I1 but gives
    # no value. We take the unloaded link tube of [T5] ("without capacity"), which turns rigidly
    # with the gearbox output, so I1 = I_arm when no payload is attached.
    motor_side_inertia: [0.0151738, 0.0224789, 0.0055532, 0.02394, 0.002475, 0.00198012]

    # ---- Servo motor [T3], [T4] ------------------------------------------------------------
    armature_voltage_max: 24.0     # Va [V] [T3]; profiles and commands are clamped to +/-Va
    gearbox_efficiency: 0.94       # eta_g [-] [T3]
    motor_efficiency: 0.988        # eta_m [-] [T3] prints "98.80": a percentage, so 0.988
    armature_resistance: 12.0      # Ra [ohm] [T4]
    torque_constant: 0.11          # Kt [N m/A] [T4]
    back_emf_constant: 0.11        # Km [V s/rad] [T4], Km = Kt
    # ig [-]. [ASSUMED] The paper does not give it. Chosen per joint so that the no-load speed
    # Va / (ig Km) equals the datasheet's maximum axis speed [DS]: 24/(0.11 x 125 deg/s) for axes
    # 1-2, 24/(0.11 x 140 deg/s) for axis 3, 24/(0.11 x 200 deg/s) for axes 4-6 (a test checks it).
    gear_ratio: [100.007179, 100.007179, 89.292124, 62.504487, 62.504487, 62.504487]

    # ---- Joint limits [DS] -----------------------------------------------------------------
    # Axes 1-2 and 4-6: +/-180 deg; axis 3: -225 deg .. +85 deg. [rad]
    position_lower_limit: [-3.14159265, -3.14159265, -3.92699082, -3.14159265, -3.14159265, -3.14159265]
    position_upper_limit: [3.14159265, 3.14159265, 1.48352986, 3.14159265, 3.14159265, 3.14159265]
    # 125, 125, 140, 200, 200, 200 deg/s [rad/s]
    velocity_limit: [2.18166156, 2.18166156, 2.44346095, 3.49065850, 3.49065850, 3.49065850]

    # ---- both nodes ------------------------------------------------------------------------
    diagnostics_period: 1.0        # period of each node's statuses on /diagnostics [s]
    diagnostic_updater.use_fqn: false   # status names 'node: item' (true: '/ns/node: item')
    hardware_id: ""                # the arm's statuses' hardware_id; empty: robot_model

    # ---- sim_node ----------------------------------------------------------------------------
    rate_hz: 100.0                 # integration and publish rate [Hz]; sustains 1000
    sensor_noise_std: 1.0e-5       # Gaussian noise on published positions [rad] and velocities [rad/s]; 0 = off
    noise_seed: -1                 # seed of the noise generator; -1 = fresh entropy each start
    # Built-in armature voltage profile, used while no /motor_voltages command is fresh.
    voltage_profile: "sine"        # constant | step | sine | chirp | stop_and_go
    voltage_amplitude: [6.0, 6.0, 6.0, 6.0, 6.0, 6.0]   # [V] per joint, clamped to +/-Va
    voltage_frequency: 0.5         # sine frequency, chirp start frequency [Hz]
    chirp_end_frequency: 5.0       # chirp frequency reached at chirp_duration [Hz]
    chirp_duration: 20.0           # chirp sweep length; the sweep repeats [s]
    step_time: 1.0                 # step profile: 0 V before, amplitude after [s]
    command_timeout: 0.5           # /motor_voltages older than this hands back to the profile [s]
    # With robot_description sim_node is the URDF arm's twin (doc/model.md):
    initial_position: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # the pose it starts at rest in and holds [rad]
    joint_controller: true         # motor-side PD + gravity feed-forward; false: the profile alone
    position_gain: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]      # K_p [N m/rad]; 0: the joint's stiffness S
    velocity_gain: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]      # K_d [N m s/rad]; 0: 1.4 sqrt(K_p I1)
    integration_substeps: 0        # RK4 steps per published sample; 0: from the fastest pole

    # ---- monitor_node ----------------------------------------------------------------------
    stability_rate_hz: 10.0        # /stability arrays per second; 0 = one per joint state [Hz]
    stale_timeout: 1.0             # no valid data for this long -> STALE [s]
    # With stability_rate_hz 0 and joint states faster than 250 Hz, inputs wait this long to
    # be taken as one block: each block costs the core as much as ~10 joint states, so at
    # 1 kHz 20 ms takes ~0.7x the CPU of 5 ms, for ~15 ms more latency on /stability
    # (measured, doc/performance.md); a fifth of estimation_window, the grade's own time
    # resolution [ASSUMED: no consumer of /stability needs it sooner]. 0: as they come [s].
    input_hold: 0.02
    # dual_encoder: link - motor position, joint_states paired with motor_states by stamp;
    # torque_sensor: joint_states effort / S (on a real arm the measured torque holds the
    # gravity load too, so this deflection includes the sag under gravity); model: -I_arm
    # alpha / S (eq. 10), joint_states alone [ASSUMED for a real arm: no gravity, no coupling
    # between links, as the model].
    deflection_source: "dual_encoder"
    # ---- The arm from its URDF (doc/model.md, "The arm from its URDF") -------------------
    # The URDF's XML; empty: the constant columns above. With it, the moment of inertia is
    # M_ii(q) at each assessment's pose (Pinocchio), link_length and the two inertia columns
    # come from it (given here, they are not used), and the deflection is split into its
    # static part g(q)/S and the dynamic rest: torque_sensor (tau - g)/S, model the rigid-body
    # torque without gravity over S, dual_encoder beta - g/S. The packaged CRB 15000 URDF:
    # share/crb_stability/config/crb15000.urdf (its stiffnesses here cannot hold it up).
    robot_description: ""
    # A std_msgs/String topic to take it from (robot_state_publisher's robot_description:
    # reliable, transient local); until its first message every joint is STALE. Read-only.
    robot_description_topic: ""
    tool_frame: ""                 # the payload's link or frame; empty: the chain's last link
    payload_mass: 0.0              # on tool_frame while payload_attached [kg]; 0: none
    payload_center_of_mass: [0.0, 0.0, 0.0]              # in tool_frame [m]
    payload_inertia: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]      # ixx ixy ixz iyy iyz izz about it [kg m^2]
    deflection_includes_gravity: false   # grade the whole deflection, the sag under gravity too
    # Local polynomial fit of the link velocity (degree estimation_polyorder), or of the link
    # position (one degree more, second derivative) for messages without velocities [s].
    estimation_window: 0.1
    estimation_polyorder: 2        # its degree
    max_sample_gap: 0.5            # a longer stamp gap (or jump back) restarts the estimator [s]
    # A joint state waits this long for the motor state of its own stamp, then takes the
    # nearest within this stamp difference [s]; it bounds the delay pairing adds.
    motor_state_max_age: 0.05
    # Values bit-identical on every joint this long while stamps advance -> STALE (a driver
    # republishing its last values) [s]; 0 disables. A robot at rest with coarse encoders can
    # trip it: set 0 for such a driver.
    frozen_timeout: 2.0
    # How the grades become the joints' /diagnostics levels (doc/topics.md): auto = grades with
    # a design fitted to the arm (calibrated, .fis, fuzzy.* of one's own), faults with the
    # paper's Table 6 as packaged [ASSUMED: its grades on an arm it was not fitted to would hold
    # a diagnostic_aggregator tree at WARN/ERROR for good]; grades; faults. /stability keeps
    # the grades as levels.
    diagnostics_levels: "auto"

    # ---- monitor_node: vibration monitoring (doc/vibration.md) -----------------------------
    # Each joint's dominant oscillation in the deflection beta (the link acceleration with the
    # model source): frequency, damping ratio, tip amplitude |beta| L, cause, on vibration.
    # The paper's joints are very soft: their flexible modes (0.26-0.43 Hz without payload)
    # lie below min_frequency; the default 0.5 Hz sine drives them, and what is seen is that
    # forced oscillation (cause: command). [A] the band and thresholds below.
    command_topic: "applied_voltages"   # sim_node publishes the voltage it applies (effort) [A]
    vibration:
      enabled: true
      rate_hz: 1.0                 # estimates per second, on the joint states' stamps [Hz]
      window: 30.0                 # longest window a band reads; 3 cycles of min_frequency [s]
      min_frequency: 0.5           # lowest oscillation looked for [Hz]
      max_frequency: 0.0           # highest [Hz]; 0: a quarter of the joint-state rate, <= 100
      amplitude_warn: 0.001        # a sustained tip oscillation above 1 mm is WARN [m] [A]
      min_cycles: 5.0              # for this many cycles (and the recent fit's length) [-]
      command_field: "effort"      # applied_voltages carries the voltage in effort [V]

    # ---- monitor_node: Mamdani fuzzy inference [T6] ------------------------------------------
    # Inputs per link: tip acceleration |alpha| L [m/s^2], moment of inertia [kg m^2] (Table 5
    # column chosen by payload_attached), tip deflection |beta| L [m]. Output: stability [0, 1].
    # Membership functions: 3 breakpoints = triangle, 4 = trapezoid. Each term peaks on the value
    # Table 6 uses for it, with shoulders out to the universe ends, so at every Table 6 input
    # exactly its own rule fires (strength 1) and the row gets its printed state. Mamdani:
    # and = min, implication = min, aggregation = max, exact centroid of the aggregated set. Universes
    # cover the largest values of Tables 2 and 5 (1471.96 m/s^2, 57.2572 kg m^2, 0.0492 m);
    # inputs outside are clipped, NaN goes to the least stable end.
    fuzzy:
      # joint_scale: per joint, the fuzzy system sees input / joint_scale; 1 for the paper's
      # design, which is in physical units ([m/s^2], [kg m^2], [m]). A calibrated design
      # (stability_analyze --calibrate) sets them.
      acceleration:
        joint_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
        universe: [0.0, 1500.0]
        low: [0.0, 0.0, 0.16424, 686.0]
        medium: [0.16424, 686.0, 1472.0]
        high: [686.0, 1472.0, 1500.0, 1500.0]
      moment_of_inertia:
        joint_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
        universe: [0.0, 60.0]
        low: [0.0, 0.0, 0.0061, 27.0]
        medium: [0.0061, 27.0, 57.5]
        high: [27.0, 57.5, 60.0, 60.0]
      deflection:
        joint_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
        universe: [0.0, 0.05]
        low: [0.0, 0.0, 0.00139, 0.025]
        medium: [0.00139, 0.025, 0.0492]
        high: [0.025, 0.0492, 0.05, 0.05]
      # [ASSUMED] The paper shows no output membership functions; three triangles on [0, 1].
      # The grade is the term with the largest membership at the centroid score: low below
      # 0.25, medium up to 0.75, high above (ties go to the lower grade).
      stability:
        universe: [0.0, 1.0]
        low: [0.0, 0.0, 0.5]
        medium: [0.0, 0.5, 1.0]
        high: [0.5, 1.0, 1.0]
      # mamdani: the paper's inference (above). sugeno: zero-order Takagi-Sugeno, the paper's
      # suggested validation (section 5): the same antecedents and rules, each rule's
      # consequent a constant, score = sum(w z) / sum(w); the same grade thresholds.
      method: mamdani
      # A rule's strength from its three memberships: min (the paper's MATLAB design) or
      # product. sugeno + product is the design that is exactly monotone (doc/fuzzy.md, "Fuzzy
      # methods"): the terms of each input sum to 1, so it interpolates the rule table.
      and_method: min
      # Takagi-Sugeno constants per stability term. [ASSUMED] The paper gives none; unset, they
      # are the centroids of the output terms above (1/6, 1/2, 5/6). Set all three or none:
      # sugeno: {low: 0.1667, medium: 0.5, high: 0.8333}
      # A MATLAB Fuzzy Logic Toolbox .fis file (stability_report writes design.fis): its design
      # replaces every fuzzy.* value here but the joint scales. Empty: none.
      fis_file: ""
      # The recording(s) a calibrated design was fitted to: stability_analyze --calibrate
      # writes it, and reports quote it as the design's source. Empty: not a calibrated design.
      calibrated_from: ""
      # Table 6, row by row: "<acceleration> <moment_of_inertia> <deflection> -> <stability>".
      rules: [
        "low low low -> medium", "low low medium -> medium", "low low high -> low",
        "low medium low -> low", "low medium medium -> low", "low medium high -> low",
        "low high low -> low", "low high medium -> low", "low high high -> low",
        "medium low low -> high", "medium low medium -> high", "medium low high -> high",
        "medium medium low -> medium", "medium medium medium -> medium",
        "medium medium high -> low",
        "medium high low -> medium", "medium high medium -> low", "medium high high -> low",
        "high low low -> high", "high low medium -> high", "high low high -> high",
        "high medium low -> medium", "high medium medium -> medium",
        "high medium high -> medium",
        "high high low -> medium", "high high medium -> medium", "high high high -> low"]
