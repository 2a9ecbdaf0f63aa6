"""
A recording's messages in batches, laid out by kind (joint states, motor states, commands).

The analysis takes each batch as one block per kind: the raw messages of each kind in receive
order with their receive times. :func:`batches_of` makes batches of any reader's messages;
:mod:`.mcap_chunks` makes the same batches straight from an MCAP file's chunks.
"""

import itertools
from typing import NamedTuple


class Batch(NamedTuple):
    """Messages read together, in receive order."""

    #: per kind, the raw messages (bytes-like)
    raws: tuple
    #: per kind, their receive times [ns] (ints)
    times: tuple
    #: how many messages, of every kind
    count: int
    #: the batch's latest receive time [ns] (None: an empty batch)
    last_time: object
    #: ``(connection, receive time [ns], raw)`` in the order read (only when asked for)
    ordered: object = None


def batches_of(reader, connections_by_kind, size, keep_order=False):
    """
    Yield Batches of ``size`` messages (the last one shorter, maybe empty) from ``reader``.

    Parameters
    ----------
    reader : Recording or SalvagedRecording
        Its ``messages(connections)`` yields ``(connection, receive time [ns], raw)`` in
        receive order.
    connections_by_kind : sequence of sequences of connections
        The connections of each kind: the messages read.
    size : int
        Messages per batch.
    keep_order : bool
        Also give each batch's messages as read (``Batch.ordered``).

    """
    kind_of = {id(c): kind for kind, connections in enumerate(connections_by_kind)
               for c in connections}
    kinds = len(connections_by_kind)
    messages = reader.messages([c for group in connections_by_kind for c in group])
    while True:
        raws = tuple([] for _ in range(kinds))
        times = tuple([] for _ in range(kinds))
        ordered = [] if keep_order else None
        count, when = 0, None
        # Message by message, not a list of them first: each tuple is freed as it is taken
        # (a batch of 16 384 live tuples made the garbage collector 10 % of an analysis).
        for message in itertools.islice(messages, size):
            connection, when, raw = message
            kind = kind_of[id(connection)]
            raws[kind].append(raw)
            times[kind].append(when)
            if ordered is not None:
                ordered.append(message)
            count += 1
        yield Batch(raws, times, count, when, ordered)
        if count < size:
            return
