"""
The flexible-joint arm of Mustary et al. (2023): dynamics, modes, voltage profiles, streams.

- :mod:`.dynamics`: :class:`FlexibleJointArm` (A, B per joint; exact zero-order-hold steps),
  :func:`state_matrix`;
- :mod:`.lyapunov`: :func:`analyze` (modes and Lyapunov certificate per joint),
  :func:`analyze_values`, :func:`pose_modes` (the modes against a pose's inertia),
  :func:`stored_energy`, :func:`energy_rate`, :func:`reduced_matrix`;
- :mod:`.profiles`: :func:`voltage_profile`, the simulator's built-in armature voltages;
- :mod:`.stream`: :class:`Stream`, a simulated run of sim_node's topics;
- :mod:`.description`: :class:`ArmDescription`, an arm's rigid-body dynamics from its URDF
  (Pinocchio, imported on first use), with :mod:`.urdf`'s checks of the file;
- :mod:`.twin`: :class:`FlexibleJointTwin`, Spong's flexible-joint model on a URDF arm with a
  joint controller (sim_node's twin), :func:`twin_of` its parameters.

Derivations and assumptions: ``doc/model.md``. No rclpy import here.
"""

from ..lazy import exports

#: The names of each submodule (imported on first use: :mod:`crb_stability.lazy`).
_EXPORTS = {
    'description': ('ArmDescription', 'Payload'),
    'dynamics': ('FlexibleJointArm', 'JointOutputs', 'state_matrix'),
    'lyapunov': ('analyze', 'analyze_values', 'at_pose', 'energy_matrix', 'energy_rate',
                 'ModalAnalysis', 'pose_modes', 'reduced_matrix', 'stored_energy',
                 'with_payload'),
    'profiles': ('voltage_profile',),
    'stream': ('Stream',),
    'twin': ('automatic_gains', 'ControllerGains', 'FlexibleJointTwin', 'twin_of'),
    'urdf': ('read_tree',),
}

__all__ = [
    'ArmDescription', 'ControllerGains', 'FlexibleJointArm', 'FlexibleJointTwin', 'JointOutputs',
    'ModalAnalysis', 'Payload', 'Stream', 'analyze', 'analyze_values', 'at_pose',
    'automatic_gains', 'energy_matrix', 'energy_rate', 'pose_modes', 'read_tree',
    'reduced_matrix', 'state_matrix', 'stored_energy', 'twin_of', 'voltage_profile',
    'with_payload',
]

__getattr__, __dir__ = exports(__name__, _EXPORTS)
