"""What the monitor takes: blocks of decoded messages of one topic, with their arrival times."""

from typing import NamedTuple

import numpy as np

from ..serde import DecodedBatch, JointStateGroup


class Messages(NamedTuple):
    """A block of messages of one topic: decoded, and when each arrived."""

    batch: object             #: crb_stability.serde.DecodedBatch (or :func:`batch_of`)
    arrival_ns: np.ndarray    #: (k,) int64 arrival times [ns] on the caller's clock


def batch_of(messages):
    """
    Build a decoded batch from message fields.

    What :class:`~crb_stability.serde.JointStateDecoder` gives from serialized messages;
    ``messages`` are ``(stamp_ns, names, position, velocity, effort)`` tuples.
    """
    stamps = np.array([m[0] for m in messages], dtype=np.int64)
    shapes = {}
    for i, (_, names, *arrays) in enumerate(messages):
        key = (tuple(names),) + tuple(len(a) for a in arrays)
        shapes.setdefault(key, []).append(i)
    groups = []
    for key, index in shapes.items():
        index = np.array(index, dtype=np.intp)
        fields = [np.array([messages[i][2 + f] for i in index], dtype=float).reshape(
            index.size, key[1 + f]) for f in range(3)]
        groups.append(JointStateGroup(key[0], index, *fields))
    groups.sort(key=lambda g: g.index[0])
    return DecodedBatch(stamps, groups, np.zeros(len(messages), dtype=bool), {})
