"""
CDR as ROS 2 uses it, without ROS: the format's constants and a writer.

XCDR1, little endian: a 4-byte encapsulation header ``00 01 00 00``, then the fields in order,
each aligned to its size (at most 8) relative to the end of the header; strings are a uint32
length counting a terminating NUL, the bytes, the NUL; sequences a uint32 count, then the
elements (an empty sequence has no padding after its count). Padding bytes are not zeroed by
every serializer, and rmw may leave a few bytes of slack after the message. ROS 1
serialization has no header, no alignment, no NUL, and a ``seq`` uint32 before the stamp.
"""

import struct

import numpy as np

CDR_HEADER = b'\x00\x01\x00\x00'


U32 = struct.Struct('<I')


I32_U32 = struct.Struct('<iI')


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
        self.raw(U32.pack(value))

    def i32_u32(self, first, second):
        """Append an aligned int32 and uint32 (a builtin_interfaces/Time)."""
        self._pad(4)
        self.raw(I32_U32.pack(first, second))

    def string(self, text):
        """Append an aligned string."""
        data = text.encode('utf-8')
        self.u32(len(data) + 1)
        self.raw(data + b'\x00')

    def float64s(self, values):
        """Append a sequence of float64."""
        values = np.ascontiguousarray(values, dtype='<f8')
        self.float64s_count(values.size)
        self.raw(values.tobytes())

    def float64s_count(self, count):
        """Append a float64 sequence's count and the padding before its data."""
        self.u32(count)
        if count:
            self._pad(8)

    def getvalue(self):
        """Return the message."""
        return b''.join(self.parts)


def stamp_parts(stamp_ns):
    """Return a stamp [ns] as builtin_interfaces/Time ``(sec, nanosec)``."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return sec, nanosec
