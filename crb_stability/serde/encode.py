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

_STRINGS = {}          # text -> its CDR string, zero-padded to a multiple of 4 bytes

#: The NUL that ends a string of n bytes and the zeros after it, by n % 4: a string starts
#: aligned (a uint32 length), so this makes its end aligned for whatever uint32 follows.
_ENDS = (b'\x00' * 4, b'\x00' * 3, b'\x00' * 2, b'\x00')

#: A status' level octet and the padding after it, by level and by the offset % 4 it sits at
#: (right after the previous status' last string, which CDR does not pad before an octet).
_LEVELS = tuple(tuple(bytes((level,)) + b'\x00' * ((3 - offset) % 4) for offset in range(4))
                for level in range(256))


def _padded_string(text):
    """Return ``text`` as a CDR string that starts aligned, zero-padded to end aligned."""
    chunk = _STRINGS.get(text)
    if chunk is None:
        data = text.encode('utf-8')
        chunk = U32.pack(len(data) + 1) + data + _ENDS[len(data) % 4]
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
    # Every string and sequence length is a uint32 aligned to 4, so each string is written
    # padded to end aligned; only a status' last string is followed by an octet (the next
    # level) or by nothing, where CDR writes no padding: there the padding is cut off.
    padded = _padded_string
    cached = _STRINGS.get               # a hit without the call (names, keys, grades repeat)
    statuses = list(statuses)
    parts = [CDR_HEADER, I32_U32.pack(*stamp_parts(stamp_ns)), padded(frame_id),
             U32.pack(len(statuses))]
    append = parts.append
    offset = 0                             # of the last string's end, % 4, in CDR's layout
    for level, name, message, hardware_id, values in statuses:
        append(_LEVELS[level][offset])
        append(cached(name) or padded(name))
        append(cached(message) or padded(message))
        append(cached(hardware_id) or padded(hardware_id))
        append(U32.pack(len(values)))
        offset = 0
        for key, value in values:
            append(cached(key) or padded(key))
            append(cached(value) or padded(value))
        if values:
            offset = parts[-1][0] & 3     # the length's low byte: (bytes + NUL) % 4
            if offset:
                parts[-1] = parts[-1][:offset - 4]
    return b''.join(parts)


_KEYED_HEADS = {}          # (hardware_id, keys) -> the constant chunks before each value


def encode_keyed_statuses(stamp_ns, levels, names, messages, hardware_id, keys, columns,
                          frame_id=''):
    """
    Serialize a diagnostic_msgs/DiagnosticArray whose statuses share a hardware_id and keys.

    The bytes :func:`encode_diagnostic_array` gives for the statuses ``(levels[i], names[i],
    messages[i], hardware_id, [(keys[c], columns[c][i]) for each c])``, in fewer steps: what
    does not change (the hardware_id, the count, the keys) is joined once per
    ``(hardware_id, keys)``, and only the values are looked up or encoded per status.

    Parameters
    ----------
    stamp_ns : int
        header.stamp [ns].
    levels : sequence of int, length m
        Each status' level, 0..3.
    names : sequence of str, length m
        Each status' name.
    messages : sequence of str, length m
        Each status' message.
    hardware_id : str
        The hardware_id of every status.
    keys : tuple of str, length c >= 1
        The keys of every status' values, in order.
    columns : sequence of c sequences of str, each of length m
        ``columns[c][i]``: the value of ``keys[c]`` in status i.
    frame_id : str
        header.frame_id.

    Returns
    -------
    bytes
        CDR, as rclpy's ``serialize_message`` gives it (padding zeroed).

    """
    heads = _KEYED_HEADS.get((hardware_id, keys))
    if heads is None:
        # Before the first value: the hardware_id, the count and the first key; before each
        # later value: its key.
        heads = ([_padded_string(hardware_id) + U32.pack(len(keys)) + _padded_string(keys[0])]
                 + [_padded_string(key) for key in keys[1:]])
        if len(_KEYED_HEADS) < 64:
            _KEYED_HEADS[hardware_id, keys] = heads
    padded = _padded_string
    cached = _STRINGS.get
    pack = U32.pack
    ends = _ENDS
    parts = [CDR_HEADER, I32_U32.pack(*stamp_parts(stamp_ns)), padded(frame_id),
             pack(len(names))]
    append = parts.append
    offset = 0
    for i, (level, name, message) in enumerate(zip(levels, names, messages)):
        append(_LEVELS[level][offset])
        append(cached(name) or padded(name))
        append(cached(message) or padded(message))
        for head, column in zip(heads, columns):
            append(head)
            value = column[i]
            chunk = cached(value)
            if chunk is None:                  # a number, new each time: not cached
                data = value.encode()
                chunk = pack(len(data) + 1) + data + ends[len(data) & 3]
            append(chunk)
        offset = chunk[0] & 3                  # the last value's (bytes + NUL) % 4
        if offset:
            parts[-1] = chunk[:offset - 4]
    return b''.join(parts)


_MULTI_ARRAY_HEADS = {}    # (label, size) -> the message up to its data


def encode_float64_multi_array(data, label):
    """
    Serialize a std_msgs/Float64MultiArray with one dimension ``label`` (size len(data)).

    The stride is the size, as the MultiArrayLayout convention has it for 1-D data.
    """
    data = np.ascontiguousarray(data, dtype='<f8')
    head = _MULTI_ARRAY_HEADS.get((label, data.size))
    if head is None:
        out = CdrWriter()
        out.u32(1)                               # layout.dim: one MultiArrayDimension
        out.string(label)
        out.u32(data.size)
        out.u32(data.size)                       # stride
        out.u32(0)                               # layout.data_offset
        out.float64s_count(data.size)
        head = out.getvalue()
        if len(_MULTI_ARRAY_HEADS) < 64:
            _MULTI_ARRAY_HEADS[label, data.size] = head
    return head + data.tobytes()
