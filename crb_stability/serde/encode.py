"""
What the monitor publishes, serialized without ROS: DiagnosticArray and Float64MultiArray.

The encoders write ``diagnostic_msgs/DiagnosticArray`` and ``std_msgs/Float64MultiArray`` as
the CDR bytes rclpy's ``serialize_message`` gives, byte for byte but for the padding, which
rclpy leaves uninitialised and these zero (tested), so the node publishes them raw and the
offline analyser writes them into a rosbag2 unchanged.
"""

import numpy as np

from .cdr import CDR_HEADER, CdrWriter, I32_U32, stamp_parts, U32

#: diagnostic_msgs/DiagnosticStatus levels.
OK, WARN, ERROR, STALE = 0, 1, 2, 3

_STRINGS = {}          # text -> its CDR string without padding (length, bytes, NUL)


_PAD = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')    # to the next multiple of 4, by size % 4


def _cdr_string(text):
    chunk = _STRINGS.get(text)
    if chunk is None:
        data = text.encode('utf-8')
        chunk = U32.pack(len(data) + 1) + data + b'\x00'
        if len(_STRINGS) < 4096:      # names, keys and grades repeat; numbers rarely do
            _STRINGS[text] = chunk
    return chunk


def encode_diagnostic_array(stamp_ns, statuses, frame_id=''):
    """
    Serialize a diagnostic_msgs/DiagnosticArray.

    Parameters
    ----------
    stamp_ns : int
        header.stamp [ns].
    statuses : iterable of (level, name, message, hardware_id, values)
        ``level`` an int 0..3, ``values`` a sequence of (key, value) strings.
    frame_id : str
        header.frame_id.

    Returns
    -------
    bytes
        CDR, as rclpy's ``serialize_message`` gives it (padding zeroed).

    """
    # Every string and sequence length is a uint32 aligned to 4: the padding before one
    # follows from the size so far (the level octet needs none). One pass, one join.
    string = _cdr_string
    statuses = list(statuses)
    head = I32_U32.pack(*stamp_parts(stamp_ns)) + string(frame_id)
    size = len(head)                          # bytes after the encapsulation header
    pad = _PAD[size % 4]
    parts = [CDR_HEADER, head, pad, U32.pack(len(statuses))]
    size += len(pad) + 4
    append = parts.append
    for level, name, message, hardware_id, values in statuses:
        append(bytes((level,)))
        size += 1
        for text in (name, message, hardware_id):
            pad = _PAD[size % 4]
            chunk = string(text)
            append(pad)
            append(chunk)
            size += len(pad) + len(chunk)
        pad = _PAD[size % 4]
        append(pad)
        append(U32.pack(len(values)))
        size += len(pad) + 4
        for key, value in values:
            for text in (key, value):
                pad = _PAD[size % 4]
                chunk = string(text)
                append(pad)
                append(chunk)
                size += len(pad) + len(chunk)
    return b''.join(parts)


def encode_float64_multi_array(data, label):
    """
    Serialize a std_msgs/Float64MultiArray with one dimension ``label`` (size len(data)).

    The stride is the size, as the MultiArrayLayout convention has it for 1-D data.
    """
    data = np.asarray(data, dtype=float)
    out = CdrWriter()
    out.u32(1)                                   # layout.dim: one MultiArrayDimension
    out.string(label)
    out.u32(data.size)
    out.u32(data.size)                           # stride
    out.u32(0)                                   # layout.data_offset
    out.float64s(data)
    return out.getvalue()
