"""
Serialized messages, without ROS: JointState decoded in bulk, DiagnosticArray and arrays encoded.

What the monitor reads (``sensor_msgs/JointState``) arrives serialized: from DDS as ROS 2 CDR
bytes (taken raw by monitor_node), from a recording as the same CDR bytes (rosbag2) or as ROS 1
serialization (``.bag``). :class:`JointStateDecoder` turns a batch of such messages into numpy
arrays. A robot publishes the same joint names in every message, so every message of a stream
has the same byte layout apart from the stamp and the numbers: the first message of a layout
is parsed field by field (:func:`parse_joint_state`, which checks every length and bound and
raises :class:`MalformedMessage` on anything else), and every later message of that layout is
checked against it byte for byte (all bytes but stamps, numbers and alignment padding) and read
as one numpy record, all messages of the layout at once. Results are the same as a field by
field parse; the speed is that of numpy.

The encoders write what the monitor publishes (``diagnostic_msgs/DiagnosticArray``,
``std_msgs/Float64MultiArray``) as the CDR bytes rclpy's ``serialize_message`` gives, byte for
byte but for the padding, which rclpy leaves uninitialised and these zero (tested), so the node
publishes them raw and the offline analyser writes them into a rosbag2 unchanged.

CDR as ROS 2 uses it (XCDR1, little endian): a 4-byte encapsulation header ``00 01 00 00``, then
the fields in order, each aligned to its size (at most 8) relative to the end of the header;
strings are a uint32 length counting a terminating NUL, the bytes, the NUL; sequences a uint32
count, then the elements (an empty sequence has no padding after its count). Padding bytes are
not zeroed by every serializer, and rmw may leave a few bytes of slack after the message: neither
is part of a layout. ROS 1 serialization has no header, no alignment, no NUL, and a
``seq`` uint32 before the stamp.
"""

import struct
from typing import NamedTuple

import numpy as np

CDR_HEADER = b'\x00\x01\x00\x00'
_U32 = struct.Struct('<I')
_I32_U32 = struct.Struct('<iI')
#: Most layouts kept; more distinct name lists than this are a flood of garbage.
MAX_LAYOUTS = 64
#: Most bytes accepted after the last field of a CDR message.
MAX_SLACK = 64


class MalformedMessage(ValueError):
    """Bytes that are not a serialized message of the expected type."""


class JointStateLayout(NamedTuple):
    """Where the fields of a serialized JointState of one shape lie."""

    names: tuple          #: joint names
    frame_id: str         #: header.frame_id
    length: int           #: bytes in a message of this layout
    stamp_offset: int     #: offset of header.stamp (sec int32, nanosec uint32)
    arrays: tuple         #: (offset, count) of position, velocity, effort (float64)
    fixed: np.ndarray     #: offsets of the bytes every message of the layout shares
    fixed_bytes: bytes    #: their values
    fixed_ranges: tuple   #: the same as ((start, end, bytes), ...), contiguous runs
    words: tuple          #: the same as 32-bit words: (index, mask, value) arrays, or None


def _parse(data, ros1):
    """
    Parse one serialized JointState; return its layout and the stamp [ns].

    Raises MalformedMessage for bytes that are not one.
    """
    size = len(data)
    base = 0 if ros1 else 4
    if not ros1 and (size < 4 or data[:2] != CDR_HEADER[:2]):
        raise MalformedMessage('not little-endian CDR (encapsulation header '
                               f'{bytes(data[:4]).hex() or "missing"})')
    fixed = [] if ros1 else [(0, 2)]   # (start, end) of the bytes that define the layout
    pos = base

    def align(n):
        nonlocal pos
        if not ros1:
            pos += (-(pos - base)) % n

    def take_u32():
        nonlocal pos
        align(4)
        if pos + 4 > size:
            raise MalformedMessage(f'truncated at byte {pos} of {size}')
        fixed.append((pos, pos + 4))
        value = _U32.unpack_from(data, pos)[0]
        pos += 4
        return value

    def take_string():
        nonlocal pos
        length = take_u32()
        end = pos + length
        if end > size or (not ros1 and (length == 0 or data[end - 1] != 0)):
            raise MalformedMessage(f'bad string of length {length} at byte {pos - 4}')
        raw = bytes(data[pos:end - (0 if ros1 else 1)])
        fixed.append((pos, end))
        pos = end
        try:
            return raw.decode('utf-8')
        except UnicodeDecodeError:
            raise MalformedMessage(f'string at byte {pos - length} is not UTF-8') from None

    if ros1:
        take_u32()                         # header.seq, shared by no two messages: not fixed
        fixed.pop()
    align(4)
    stamp_offset = pos
    if pos + 8 > size:
        raise MalformedMessage(f'truncated at byte {pos} of {size}')
    sec, nanosec = _I32_U32.unpack_from(data, pos)
    pos += 8
    frame_id = take_string()
    count = take_u32()
    if count > size:
        raise MalformedMessage(f'{count} names in {size} bytes')
    names = tuple(take_string() for _ in range(count))
    arrays = []
    for _ in range(3):                     # position, velocity, effort
        count = take_u32()
        if count:                          # an empty sequence has no alignment padding
            align(8)
        end = pos + 8 * count
        if end > size:
            raise MalformedMessage(f'{count} values at byte {pos} overrun {size} bytes')
        arrays.append((pos, count))
        pos = end
    # rmw serializers may leave a few bytes of slack after the last field (seen here: 8 after
    # empty sequences); more than that is not a JointState.
    if size - pos > (0 if ros1 else MAX_SLACK):
        raise MalformedMessage(f'{size - pos} bytes after the message')
    runs = []
    for start, end in fixed:
        if runs and runs[-1][1] == start:
            runs[-1][1] = end
        elif end > start:
            runs.append([start, end])
    # Never empty: frame_id's length, at least, is part of every layout.
    fixed_offsets = np.concatenate([np.arange(a, b) for a, b in runs])
    raw = np.frombuffer(bytes(data), np.uint8)
    words = None
    if size % 4 == 0:             # compare whole words: four times fewer comparisons
        mask = np.zeros(size, np.uint8)
        mask[fixed_offsets] = 0xFF
        word_mask = mask.view('<u4')
        index = np.flatnonzero(word_mask)
        words = (index, word_mask[index], (raw.view('<u4') & word_mask)[index])
    layout = JointStateLayout(names, frame_id, size, stamp_offset, tuple(arrays), fixed_offsets,
                              bytes(raw[fixed_offsets]),
                              tuple((a, b, bytes(data[a:b])) for a, b in runs), words)
    return layout, sec * 1_000_000_000 + nanosec


def parse_joint_state(data, ros1=False):
    """
    Decode one serialized sensor_msgs/JointState field by field.

    Parameters
    ----------
    data : bytes-like
        ROS 2 CDR bytes, or ROS 1 serialization with ``ros1``.
    ros1 : bool
        The bytes are ROS 1 serialization.

    Returns
    -------
    stamp_ns : int
        header.stamp [ns].
    names : tuple of str
    position, velocity, effort : ndarray
        float64 arrays of the lengths the message carries.

    Raises
    ------
    MalformedMessage
        If the bytes are not a JointState (truncated, inconsistent lengths, trailing bytes).

    """
    layout, stamp_ns = _parse(data, ros1)
    buffer = bytes(data)
    arrays = [np.frombuffer(buffer, '<f8', count, offset).copy()
              for offset, count in layout.arrays]
    return (stamp_ns, layout.names, *arrays)


def ros1_joint_state_to_cdr(data):
    """
    Convert a ROS 1 serialized sensor_msgs/JointState into ROS 2 CDR (``header.seq`` dropped).

    Raises MalformedMessage for bytes that are not one.
    """
    layout, stamp_ns = _parse(data, ros1=True)
    buffer = bytes(data)
    out = CdrWriter()
    out.i32_u32(*_stamp_parts(stamp_ns))
    out.string(layout.frame_id)
    out.u32(len(layout.names))
    for name in layout.names:
        out.string(name)
    for offset, count in layout.arrays:
        out.float64s(np.frombuffer(buffer, '<f8', count, offset))
    return out.getvalue()


class JointStateGroup(NamedTuple):
    """The messages of one layout in a decoded batch."""

    names: tuple             #: joint names of every message of the group
    index: np.ndarray        #: positions of the messages in the batch, increasing
    position: np.ndarray     #: (g, len(position)) float64
    velocity: np.ndarray     #: (g, len(velocity)) float64
    effort: np.ndarray       #: (g, len(effort)) float64


class DecodedBatch(NamedTuple):
    """A batch of serialized JointStates, decoded."""

    stamp_ns: np.ndarray     #: (k,) int64 header stamps; 0 for a malformed message
    groups: list             #: JointStateGroup per layout present
    malformed: np.ndarray    #: (k,) bool: not a JointState (see ``errors``)
    errors: dict             #: batch position -> why it is malformed


class JointStateDecoder:
    """
    Decodes batches of serialized JointStates, remembering the layouts it has seen.

    Parameters
    ----------
    ros1 : bool
        ROS 1 serialization instead of ROS 2 CDR.

    """

    def __init__(self, ros1=False):
        self.ros1 = ros1
        self._layouts = {}          # length -> list of (layout, record dtype)

    def _record_dtype(self, layout):
        names = ['stamp']
        formats = [np.dtype([('sec', '<i4'), ('nanosec', '<u4')])]
        offsets = [layout.stamp_offset]
        for field, (offset, count) in zip(('position', 'velocity', 'effort'), layout.arrays):
            names.append(field)
            formats.append(np.dtype(('<f8', (count,))))
            offsets.append(offset)
        return np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                         'itemsize': layout.length})

    def _learn(self, data):
        layout, _ = _parse(data, self.ros1)
        if sum(len(v) for v in self._layouts.values()) >= MAX_LAYOUTS:
            self._layouts = {}
        self._layouts.setdefault(layout.length, []).append((layout, self._record_dtype(layout)))

    def decode(self, messages):
        """
        Decode a batch.

        Parameters
        ----------
        messages : sequence of bytes-like
            Serialized JointStates, in arrival order.

        Returns
        -------
        DecodedBatch

        """
        k = len(messages)
        if 0 < k <= 16:
            few = self._decode_few(messages)
            if few is not None:
                return few
        stamps = np.zeros(k, dtype=np.int64)
        malformed = np.zeros(k, dtype=bool)
        errors = {}
        groups = []
        lengths = np.fromiter(map(len, messages), dtype=np.intp, count=k)
        for length in np.unique(lengths):
            positions = np.flatnonzero(lengths == length)
            rows = np.frombuffer(b''.join([bytes(messages[i]) for i in positions]),
                                 np.uint8).reshape(positions.size, length)
            unmatched = np.ones(positions.size, dtype=bool)
            learned = 0
            tried = None
            while unmatched.any():
                for layout, dtype in self._layouts.get(int(length), [])[learned:]:
                    if layout.words is not None:
                        index, mask, value = layout.words
                        same = (rows.view('<u4')[:, index] & mask) == value
                    else:
                        same = rows[:, layout.fixed] == np.frombuffer(layout.fixed_bytes,
                                                                      np.uint8)
                    match = unmatched & same.all(axis=1)
                    if match.any():
                        unmatched &= ~match
                        records = rows[match].view(dtype).reshape(-1)
                        index = positions[match]
                        stamp = records['stamp']
                        stamps[index] = (stamp['sec'].astype(np.int64) * 1_000_000_000
                                         + stamp['nanosec'])
                        groups.append(JointStateGroup(layout.names, index, *(
                            np.asarray(records[f], dtype=float).reshape(index.size, -1)
                            for f in ('position', 'velocity', 'effort'))))
                learned = len(self._layouts.get(int(length), []))
                # The first message left is of a layout not seen yet, or not a JointState.
                first = int(np.argmax(unmatched)) if unmatched.any() else None
                if first is None:
                    break
                try:
                    if first == tried:         # its own layout did not match it
                        raise MalformedMessage('inconsistent layout')
                    tried = first
                    self._learn(rows[first].tobytes())
                    learned = len(self._layouts.get(int(length), [])) - 1
                except MalformedMessage as err:
                    unmatched[first] = False
                    malformed[positions[first]] = True
                    errors[int(positions[first])] = str(err)
        groups.sort(key=lambda g: g.index[0])
        return DecodedBatch(stamps, groups, malformed, errors)

    def _decode_few(self, messages):
        """
        Decode a few messages of one known layout (the live path), else None.

        Each is checked against the layout's fixed bytes directly, without joining them.
        """
        candidates = self._layouts.get(len(messages[0]), ())
        for layout, dtype in candidates:
            ranges = layout.fixed_ranges
            if all(len(data) == layout.length and all(data[a:b] == fixed for a, b, fixed in ranges)
                   for data in messages):
                records = (np.frombuffer(messages[0], dtype, 1) if len(messages) == 1 else
                           np.frombuffer(b''.join(messages), dtype))
                stamp = records['stamp']
                k = len(messages)
                return DecodedBatch(
                    stamp['sec'].astype(np.int64) * 1_000_000_000 + stamp['nanosec'],
                    [JointStateGroup(layout.names, np.arange(k), records['position'],
                                     records['velocity'], records['effort'])],
                    np.zeros(k, dtype=bool), {})
        return None


class CdrWriter:
    """Builds CDR bytes; offsets align relative to the end of the encapsulation header."""

    def __init__(self):
        self.parts = [CDR_HEADER]
        self.size = 0               # bytes after the header

    def _pad(self, n):
        pad = (-self.size) % n
        if pad:
            self.parts.append(b'\x00' * pad)
            self.size += pad

    def raw(self, data):
        """Append bytes as they are."""
        self.parts.append(data)
        self.size += len(data)

    def u32(self, value):
        """Append an aligned uint32."""
        self._pad(4)
        self.raw(_U32.pack(value))

    def i32_u32(self, first, second):
        """Append an aligned int32 and uint32 (a builtin_interfaces/Time)."""
        self._pad(4)
        self.raw(_I32_U32.pack(first, second))

    def string(self, text):
        """Append an aligned string."""
        data = text.encode('utf-8')
        self.u32(len(data) + 1)
        self.raw(data + b'\x00')

    def float64s(self, values):
        """Append a sequence of float64."""
        values = np.ascontiguousarray(values, dtype='<f8')
        self.u32(values.size)
        if values.size:
            self._pad(8)
            self.raw(values.tobytes())

    def getvalue(self):
        """Return the message."""
        return b''.join(self.parts)


def _stamp_parts(stamp_ns):
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return sec, nanosec


_STRINGS = {}          # text -> its CDR string without padding (length, bytes, NUL)
_PAD = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')    # to the next multiple of 4, by size % 4


def _cdr_string(text):
    chunk = _STRINGS.get(text)
    if chunk is None:
        data = text.encode('utf-8')
        chunk = _U32.pack(len(data) + 1) + data + b'\x00'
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
    head = _I32_U32.pack(*_stamp_parts(stamp_ns)) + string(frame_id)
    size = len(head)                          # bytes after the encapsulation header
    pad = _PAD[size % 4]
    parts = [CDR_HEADER, head, pad, _U32.pack(len(statuses))]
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
        append(_U32.pack(len(values)))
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
