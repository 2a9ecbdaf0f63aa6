# diagnostic_aggregator analyzers for crb_stability's statuses on /diagnostics (doc/topics.md,
# "/diagnostics"). Run beside the nodes:
#   ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file diagnostic_aggregator.yaml
# Names are diagnostic_updater's ("monitor_node: joint_1"; with diagnostic_updater.use_fqn the
# fully qualified "/ns/monitor_node: joint_1": adapt the patterns then). std::regex_match: the
# whole name must match. remove_prefix strips "monitor_node" and the ": " after it.
analyzers:
  ros__parameters:
    path: Arm
    stability:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Stability
      # Every joint's grade status: not the input status, not a vibration status.
      regex: ['monitor_node: (?!input$)(?!.* vibration$).+']
      remove_prefix: ['monitor_node']
      timeout: 5.0
    vibration:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Vibration
      regex: ['monitor_node: .+ vibration']
      remove_prefix: ['monitor_node']
      timeout: 5.0
    monitor:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Monitor input
      # Expected: a monitor that stops reporting shows as missing (ERROR / STALE), not as gone.
      expected: ['monitor_node: input']
      remove_prefix: ['monitor_node']
      timeout: 5.0
    simulator:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Simulator
      startswith: ['sim_node:']
      remove_prefix: ['sim_node']
      timeout: 5.0
