"""
Several rosbag2 recordings read as one, in receive-time order, without a typestore.

rosbags' ``AnyReader`` merges recordings too, but first builds a typestore from every
connection's type definition, and refuses what it cannot build one from:

- recordings without any definition, as Humble and Foxy write sqlite3 (``Bag contains no
  type definitions``);
- any topic's ``ros2idl`` definition with ``#include`` lines, as rosbag2 stores one
  (``Could not parse``, the IDL in full).

Nothing here deserializes through a typestore (:mod:`crb_stability.serde` reads the CDR of
the messages it uses), so the recordings are opened each with ``rosbags.rosbag2.Reader`` and
their messages merged by receive time.
"""

from heapq import merge

__all__ = ['MergedRecordings']


class MergedRecordings:
    """
    Several rosbag2 recordings read as one, with the interface of ``rosbags.rosbag2.Reader``.

    ``connections``, ``topics``, ``start_time``, ``end_time`` [ns] once open; ``messages``
    yields ``(connection, receive time [ns], raw bytes)`` in time order (ties in the order of
    the paths).
    """

    def __init__(self, paths):
        from rosbags.rosbag2 import Reader
        self.readers = [Reader(path) for path in paths]
        self._opened = []

    def open(self):  # noqa: A003 (the interface of rosbags' readers, which open_recording opens)
        """Open every recording (those opened are closed again if one fails)."""
        from rosbags.interfaces import TopicInfo
        try:
            for reader in self.readers:
                reader.open()
                self._opened.append(reader)
        except BaseException:
            self.close()
            raise
        self._owner = {id(c): reader for reader in self.readers for c in reader.connections}
        self.connections = [c for reader in self.readers for c in reader.connections]
        self.topics = {}
        for topic in dict.fromkeys(c.topic for c in self.connections):
            mine = [c for c in self.connections if c.topic == topic]
            self.topics[topic] = TopicInfo(mine[0].msgtype, mine[0].msgdef,
                                           sum(c.msgcount for c in mine), mine)
        self.start_time = min(reader.start_time for reader in self.readers)
        self.end_time = max(reader.end_time for reader in self.readers)

    def messages(self, connections=()):
        """Yield the messages of ``connections`` (all: empty), merged by receive time."""
        if not connections:
            generators = [reader.messages() for reader in self.readers]
        else:
            generators = []
            for reader in self.readers:
                mine = [c for c in connections if self._owner.get(id(c)) is reader]
                if mine:
                    generators.append(reader.messages(connections=mine))
        yield from merge(*generators, key=lambda message: message[1])

    def close(self):
        """Close the recordings that are open."""
        opened, self._opened = self._opened, []
        for reader in opened:
            reader.close()
