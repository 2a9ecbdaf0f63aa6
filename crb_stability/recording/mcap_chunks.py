"""
Whole MCAP files read chunk by chunk, into the analysis' batches: its fast path.

``rosbags`` gives an MCAP's messages one at a time through a heap of its chunks; the analysis
wants each topic's raw messages of many chunks at once (:class:`~.batches.Batch`). This reads
each chunk once and lays its messages out by kind, with the same messages in the same order as
``rosbags`` gives them, for the files recorders write (rosbags, ros2 bag, the ``mcap``
library): every message, schema and channel in a chunk, and chunks that follow one another in
time in file order (by the times their headers state, which a writer takes from the messages).
Any other file (messages or channels outside chunks, chunks that overlap in time) returns None
from :meth:`McapChunks.scan`, and ``rosbags`` reads it. Damage is met as ``rosbags`` meets it:
a chunk ends at a record other than a message that runs past its end; a message record that
runs past it or is shorter than a message's header, a chunk failing its checksum and a chunk
header that does not add up are errors (:class:`McapChunkError`).

Records as the MCAP specification defines them (https://mcap.dev/spec): an opcode (1 byte), a
length (uint64) and the content; integers little-endian, strings uint32-length-prefixed.
"""

from binascii import crc32
import struct

import numpy as np

from .batches import Batch
from .decompression import COMPRESSIONS, decompress_chunk, MAX_CHUNK_BYTES
from .salvage import MCAP_MAGIC
from ..errors import McapChunkError

SCHEMA, CHANNEL, MESSAGE, CHUNK, DATA_END, FOOTER = 0x03, 0x04, 0x05, 0x06, 0x0F, 0x02
_RECORD = struct.Struct('<BQ')                 # opcode, content length
_CHUNK = struct.Struct('<QQQI')                # start, end time [ns], size, uncompressed crc
_MESSAGE = struct.Struct('<HIQQ')              # channel, sequence, log time, publish time
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')


def _string(buffer, at):
    """Return (str, offset after) of the string at ``at``."""
    (length,) = _U32.unpack_from(buffer, at)
    return bytes(buffer[at + 4:at + 4 + length]).decode(), at + 4 + length


def check_chunks(path):
    """
    Decompress every chunk of an MCAP file once, within its header's size, or raise.

    For the files ``rosbags`` reads (it decompresses without a limit): a chunk at a time, so
    memory stays within :data:`MAX_CHUNK_BYTES`; a file cut short ends the check quietly (its
    reader reports it).
    """
    with open(path, 'rb') as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            return
        while True:
            head = f.read(_RECORD.size)
            if len(head) < _RECORD.size:
                return
            opcode, length = _RECORD.unpack(head)
            start = f.tell()
            if opcode in (DATA_END, FOOTER):
                return
            if opcode == CHUNK:
                header = f.read(min(length, _CHUNK.size + 4 + 64))
                if len(header) < _CHUNK.size + 4:
                    return
                _, _, size, _ = _CHUNK.unpack_from(header, 0)
                (name_length,) = _U32.unpack_from(header, _CHUNK.size)
                compression = header[_CHUNK.size + 4:_CHUNK.size + 4 + name_length].decode(
                    errors='replace')
                f.seek(start + _CHUNK.size + 4 + name_length)
                (compressed_size,) = _U64.unpack(f.read(_U64.size) or bytes(8))
                where = f'{path}: chunk at byte {start}'
                if compression not in COMPRESSIONS:
                    raise McapChunkError(f'{where}: unsupported chunk compression')
                if compressed_size > MAX_CHUNK_BYTES:
                    raise McapChunkError(f'{where}: claims {compressed_size} bytes, more than '
                                         f'the {MAX_CHUNK_BYTES} a chunk may hold')
                decompress_chunk(f.read(compressed_size), compression, size, where)
            f.seek(start + length)


class McapChunks:
    """
    An MCAP file whose messages are all in chunks that follow one another in time.

    Use :meth:`scan`; :meth:`batches` then reads it.
    """

    def __init__(self, path, chunks):
        self.path = path
        self._chunks = chunks              # (offset of the content, length) in file order

    @classmethod
    def scan(cls, path):
        """Return the file's McapChunks, or None when rosbags must read it (module docstring)."""
        chunks = []
        previous_end = None
        with open(path, 'rb') as f:
            if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                return None
            while True:
                head = f.read(_RECORD.size)
                if len(head) < _RECORD.size:
                    return None                      # no DataEnd: not a whole file
                opcode, length = _RECORD.unpack(head)
                start = f.tell()
                if opcode in (DATA_END, FOOTER):
                    break
                if opcode in (MESSAGE, SCHEMA, CHANNEL):
                    return None                      # outside chunks
                if opcode == CHUNK:
                    first, last, _, _ = _CHUNK.unpack(f.read(_CHUNK.size))
                    if previous_end is not None and first < previous_end:
                        return None                  # overlaps the chunk before it in time
                    previous_end = last
                    chunks.append((start, length))
                f.seek(start + length)
        return cls(path, chunks)

    def batches(self, kinds, count, size):
        """
        Yield Batches of at least ``size`` messages (whole chunks; the last one shorter).

        Parameters
        ----------
        kinds : mapping
            ``(topic, message type)``: kind index, of the topics to read.
        count : int
            How many kinds there are.
        size : int
            Messages per batch, at least.

        """
        channels, schemas = {}, {}
        kind_of_channel = {}

        def kind_of(channel):
            if channel not in kind_of_channel:
                # A channel comes before its messages (the specification): one not (yet)
                # defined is of no topic read.
                topic, schema = channels.get(channel, (None, None))
                kind_of_channel[channel] = kinds.get((topic, schemas.get(schema)))
            return kind_of_channel[channel]

        def empty():
            return tuple([] for _ in range(count)), tuple([] for _ in range(count))

        raws, times = empty()
        held = 0
        last_time = None
        unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE.unpack_from
        with open(self.path, 'rb') as f:
            for offset, length in self._chunks:
                f.seek(offset)
                content = f.read(length)
                if len(content) != length:
                    raise McapChunkError(f'chunk at byte {offset} cut short')
                records = self._records(content, offset)
                chunk_raws, chunk_times = empty()
                at, end = 0, len(records)
                while at < end:
                    opcode, record_length = unpack_record(records, at)
                    body = at + _RECORD.size
                    at = body + record_length
                    if at > end:
                        if opcode == MESSAGE:
                            raise McapChunkError(f'chunk at byte {offset}: a message record '
                                                 'past its end')
                        # Another record: the chunk ends there, as rosbags reads it; the
                        # index's counts say how many messages were lost (messages_unread).
                        break
                    if opcode == MESSAGE:
                        if record_length < _MESSAGE.size:
                            raise McapChunkError(f'chunk at byte {offset}: a message record '
                                                 f'of {record_length} bytes')
                        channel, _, log_time, _ = unpack_message(records, body)
                        kind = kind_of(channel)
                        if kind is not None:
                            chunk_raws[kind].append(records[body + _MESSAGE.size:at])
                            chunk_times[kind].append(log_time)
                    elif opcode in (SCHEMA, CHANNEL):
                        _parse_definition(opcode, records, body, channels, schemas)
                        kind_of_channel.clear()
                for kind in range(count):
                    _sort_by_time(chunk_raws[kind], chunk_times[kind])
                    raws[kind].extend(chunk_raws[kind])
                    times[kind].extend(chunk_times[kind])
                    held += len(chunk_times[kind])
                    if chunk_times[kind]:
                        newest = chunk_times[kind][-1]
                        last_time = newest if last_time is None else max(last_time, newest)
                if held >= size:
                    yield Batch(raws, times, held, last_time)
                    raws, times = empty()
                    held = 0
                    last_time = None
        yield Batch(raws, times, held, last_time)

    @staticmethod
    def _records(content, offset):
        """Return the chunk's records, uncompressed."""
        _, _, size, crc = _CHUNK.unpack_from(content, 0)
        compression, at = _string(content, _CHUNK.size)
        if compression not in COMPRESSIONS:
            raise McapChunkError(f'chunk at byte {offset}: unsupported chunk compression '
                                 f'{compression!r}')
        (compressed_size,) = _U64.unpack_from(content, at)
        at += _U64.size
        if at + compressed_size > len(content):
            raise McapChunkError(f'chunk at byte {offset}: its records run past its end')
        records = decompress_chunk(content[at:at + compressed_size], compression, size,
                                   f'chunk at byte {offset}')
        if crc and crc32(records) != crc:
            raise McapChunkError(f'chunk at byte {offset}: checksum mismatch')
        return records


def _parse_definition(opcode, buffer, body, channels, schemas):
    """Keep a Schema's name or a Channel's topic and schema id."""
    (key,) = _U16.unpack_from(buffer, body)
    if opcode == SCHEMA:
        schemas[key] = _string(buffer, body + 2)[0]
    else:
        (schema,) = _U16.unpack_from(buffer, body + 2)
        channels[key] = (_string(buffer, body + 4)[0], schema)


def _sort_by_time(raws, times):
    """Order one kind's messages of a chunk by receive time, stably (as rosbags does)."""
    if len(times) > 1:
        stamps = np.fromiter(times, dtype=np.int64, count=len(times))
        if np.any(stamps[1:] < stamps[:-1]):
            order = np.argsort(stamps, kind='stable').tolist()
            raws[:] = [raws[i] for i in order]
            times[:] = [times[i] for i in order]
