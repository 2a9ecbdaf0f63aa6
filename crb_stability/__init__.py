"""
crb_stability: joint-by-joint stability monitoring of an industrial arm, after Mustary et al.

A plain numpy/scipy core, usable offline and without ROS, and a thin ROS 2 shell:

- :mod:`crb_stability.params`: the parameter table, ROS 2 parameters files, validation;
- :mod:`crb_stability.model`: the flexible-joint model, its modes, the simulator's inputs;
- :mod:`crb_stability.fuzzy`: fuzzy designs and the vectorised inference (Table 6);
- :mod:`crb_stability.monitor`: the monitor's core (admission, pairing, estimation, grading);
- :mod:`crb_stability.serde`: JointState decoded in bulk, diagnostics encoded;
- :mod:`crb_stability.recording`: bags read and written (rosbags), simulated recordings;
- :mod:`crb_stability.analyze`: ``stability_analyze``; :mod:`crb_stability.design_report`:
  ``stability_report``;
- :mod:`crb_stability.ros`: the nodes (the only subpackage that imports rclpy);
- :mod:`crb_stability.targets`: outputs that never replace what the tool did not write;
- :mod:`crb_stability.errors`: the exceptions.

The Python API: ``doc/api.md``.
"""

__version__ = '0.1.0'

__all__ = ['__version__']
