"""
The flexible-joint arm of Mustary et al. (2023): dynamics, modes, voltage profiles, streams.

- :mod:`.dynamics`: :class:`FlexibleJointArm` (A, B per joint; exact zero-order-hold steps);
- :mod:`.lyapunov`: :func:`analyze` (modes and Lyapunov certificate per joint),
  :func:`analyze_values`, :func:`stored_energy`, :func:`energy_rate`, :func:`reduced_matrix`;
- :mod:`.profiles`: :func:`voltage_profile`, the simulator's built-in armature voltages;
- :mod:`.stream`: :class:`Stream`, a simulated run of sim_node's topics.

Derivations and assumptions: ``doc/model.md``. No rclpy import here.
"""

from .dynamics import FlexibleJointArm, JointOutputs
from .lyapunov import (analyze, analyze_values, energy_matrix, energy_rate, ModalAnalysis,
                       reduced_matrix, stored_energy, with_payload)
from .profiles import voltage_profile
from .stream import Stream

__all__ = [
    'FlexibleJointArm', 'JointOutputs', 'ModalAnalysis', 'Stream', 'analyze', 'analyze_values',
    'energy_matrix', 'energy_rate', 'reduced_matrix', 'stored_energy', 'voltage_profile',
    'with_payload',
]
