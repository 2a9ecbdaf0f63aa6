"""
sensor_msgs/JointState decoded in bulk, from ROS 2 CDR or ROS 1 serialization, without ROS.

What the monitor reads arrives serialized: from DDS as ROS 2 CDR bytes (taken raw by
monitor_node), from a recording as the same CDR bytes (rosbag2) or as ROS 1 serialization
(``.bag``). :class:`JointStateDecoder` turns a batch of such messages into numpy arrays. A robot
publishes the same joint names in every message, so every message of a stream has the same
byte layout apart from the stamp and the numbers: the first message of a layout is parsed field
by field (:func:`parse_joint_state`, which checks every length and bound and raises
:class:`~crb_stability.errors.MalformedMessage` on anything else), and every later message of
that layout is checked against it byte for byte (all bytes but stamps, numbers and alignment
padding) and read as one numpy record, all messages of the layout at once. Results are the same
as a field by field parse; the speed is that of numpy. Padding and slack after the message are
not part of a layout (:mod:`~crb_stability.serde.cdr`).
"""

from typing import NamedTuple

import numpy as np

from .cdr import CDR_HEADER, CdrWriter, I32_U32, stamp_parts, U32
from ..errors import MalformedMessage

#: Most layouts kept; more distinct name lists than this are a flood of garbage.
MAX_LAYOUTS = 64
#: Most bytes the layouts kept may hold (their index arrays are about 30 times a message):
#: 274 messages of 480 KB, each of its own names, had taken a monitor from 140 MB to 1 GB.
MAX_LAYOUT_BYTES = 64 << 20


#: Most bytes accepted after the last field of a CDR message.
MAX_SLACK = 64
#: Most joint names a JointState may carry: no arm has more, and a flood of distinct large
#: layouts (20 000 names, 760 KB each, 30 s) had taken a live monitor from 149 MB to 995 MB,
#: the names' strings parsed and cached layout by layout.
MAX_NAMES = 1024


def _held_bytes(layout):
    """Return about how many bytes a layout holds (its arrays, names and fixed bytes)."""
    arrays = [layout.fixed] + list(layout.words or ())
    return (sum(np.asarray(a).nbytes for a in arrays) + len(layout.fixed_bytes)
            + sum(len(name) + 56 for name in layout.names) + 64 * len(layout.fixed_ranges))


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
        value = U32.unpack_from(data, pos)[0]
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
    sec, nanosec = I32_U32.unpack_from(data, pos)
    pos += 8
    frame_id = take_string()
    count = take_u32()
    if count > min(size, MAX_NAMES):
        raise MalformedMessage(f'{count} names in {size} bytes (at most {MAX_NAMES})')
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
    out.i32_u32(*stamp_parts(stamp_ns))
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
        #: bytes the layouts hold (at most MAX_LAYOUT_BYTES)
        self.layout_bytes = 0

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
        size = _held_bytes(layout)
        if (sum(len(v) for v in self._layouts.values()) >= MAX_LAYOUTS
                or self.layout_bytes + size > MAX_LAYOUT_BYTES):
            self._layouts, self.layout_bytes = {}, 0     # a flood: start over
        self._layouts.setdefault(layout.length, []).append((layout, self._record_dtype(layout)))
        self.layout_bytes += size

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
