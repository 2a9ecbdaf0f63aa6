"""
Serialization without ROS: JointState decoded in bulk, what the monitor publishes encoded.

- :mod:`.joint_state`: :class:`JointStateDecoder` (ROS 2 CDR and ROS 1 bytes to arrays),
  :func:`parse_joint_state`, :func:`ros1_joint_state_to_cdr`;
- :mod:`.encode`: :func:`encode_diagnostic_array`, :func:`encode_keyed_statuses` (statuses
  sharing a hardware_id and keys, in fewer steps), :func:`encode_float64_multi_array`;
- :mod:`.cdr`: the CDR format and :class:`CdrWriter`.

No rclpy import here.
"""

from .cdr import CDR_HEADER, CdrWriter
from .encode import (encode_diagnostic_array, encode_float64_multi_array, encode_keyed_statuses,
                     ERROR, OK, STALE, WARN)
from .joint_state import (DecodedBatch, JointStateDecoder, JointStateGroup, JointStateLayout,
                          MAX_LAYOUTS, MAX_NAMES, MAX_SLACK, parse_joint_state,
                          ros1_joint_state_to_cdr)
from ..errors import MalformedMessage

__all__ = [
    'CDR_HEADER', 'CdrWriter', 'DecodedBatch', 'ERROR', 'JointStateDecoder', 'JointStateGroup',
    'JointStateLayout', 'MAX_LAYOUTS', 'MAX_NAMES', 'MAX_SLACK', 'MalformedMessage', 'OK',
    'STALE', 'WARN',
    'encode_diagnostic_array', 'encode_float64_multi_array', 'encode_keyed_statuses',
    'parse_joint_state',
    'ros1_joint_state_to_cdr',
]
