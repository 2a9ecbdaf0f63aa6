"""
Recordings: bags read and written with the ``rosbags`` library, and simulated recordings.

- :mod:`.reader`: :func:`open_recording` (rosbag2 directories, bare ``.mcap``/``.db3``,
  ROS 1 ``.bag``; several read as one), :func:`select_connections`;
- :mod:`.batches`: :class:`Batch`, the analysis' blocks of messages by kind; :mod:`.mcap_chunks`
  reads them straight from a whole MCAP file's chunks;
- :mod:`.salvage`: :class:`SalvagedRecording`, a recording that was cut off, read as far as it
  goes (``rosbags`` and the ``mcap`` library's stream reader);
- :mod:`.merged`: :class:`MergedRecordings`, several rosbag2 recordings read as one (without
  the typestore that ``rosbags``' AnyReader refuses some of them for);
- :mod:`.writer`: :func:`open_writer`, :func:`serializer`, :func:`write_messages`;
- :mod:`.bag_output`: :class:`BagOutput`, the analyser's ``--write-bag`` (its mark:
  :func:`is_marked_bag`);
- :mod:`.simulated`: :func:`write_stream`, what sim_node publishes as ``ros2 bag record``
  would write it; ``python -m crb_stability.recording OUT`` (:mod:`.cli`) makes one.

No rclpy import here (rosbags and mcap are pure Python).
"""

from .bag_output import BAG_OUTPUT_MARK, bag_output_target, BagOutput
from .batches import Batch
from .merged import MergedRecordings
from .reader import (JOINT_STATE, open_recording, recorded_text, Recording,
                     select_connections)
from .salvage import needs_salvage, SalvagedRecording
from .simulated import ARRIVAL_DELAY_NS, write_stream
from .writer import is_marked_bag, MARK_KEY, open_writer, serializer, STORAGES, write_messages

__all__ = [
    'ARRIVAL_DELAY_NS', 'BAG_OUTPUT_MARK', 'BagOutput', 'Batch', 'JOINT_STATE', 'MARK_KEY',
    'MergedRecordings', 'Recording', 'STORAGES', 'SalvagedRecording', 'bag_output_target',
    'is_marked_bag', 'needs_salvage', 'open_recording', 'open_writer', 'recorded_text',
    'select_connections', 'serializer', 'write_messages', 'write_stream',
]
