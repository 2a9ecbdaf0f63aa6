"""
Recordings that were cut off: read up to where they end, and say how much that was.

A recorder that is killed, or a machine that crashes, leaves a rosbag2 folder without
``metadata.yaml`` (it is written on close), and an MCAP file without its footer and summary
(its index), which ``rosbags`` cannot open. Such a recording is read here file by file, in the
order of its split index:

- an MCAP file ``rosbags`` can open, and every ``.db3`` file (SQLite commits as it goes; the
  rows of the last, unfinished transaction are not in the file), with ``rosbags``;
- an MCAP file without its footer, with the ``mcap`` library's ``StreamReader``, record by
  record, up to the last whole chunk: the messages of the chunk being written when the
  recorder stopped are lost. So too, read to their end without a warning, a whole MCAP file
  whose header's profile is not ``ros2`` (the ``mcap`` library's writer leaves it empty by
  default; rosbags refuses it), and one whose summary does not index its messages: no chunk
  index (unchunked, or chunks left out of the summary: rosbags scans it and refuses a message
  received before the one written before it, which rosbag2 writes in callback order), or a
  chunk index without message indexes (rosbags reads no message of it, without a word);
- a file compressed whole (``.mcap.zstd``, ``.db3.zstd``: rosbag2's ``--compression-mode
  file`` closes each split so), decompressed to a temporary file within
  :data:`~.decompression.MAX_FILE_BYTES` and read as above;
- messages compressed one by one (``--compression-mode message``), each expanded within
  :data:`~.decompression.MAX_CHUNK_BYTES`.

A whole recording whose metadata.yaml says it is compressed either way is read here too
(:func:`compressed_by_rosbag2`): rosbags would decompress it without a limit.

Each file is read twice: once to count the messages and find the time span (which the index
would have said), once for the analysis. Messages come in the order they were written, which a
recorder writes in receive order.
"""

from dataclasses import dataclass
import io
import os
from pathlib import Path
import re
import tempfile

import yaml

from .batches import batches_of
from .decompression import decompress_chunk, decompress_file, expanded, MAX_CHUNK_BYTES
from ..bounded_yaml import compose_file
from ..errors import AnalysisError, McapChunkError, YamlBoundError

#: The storage files of a rosbag2 folder (and the suffix of one compressed whole).
STORAGE_SUFFIXES, WHOLE_FILE_SUFFIX = ('.mcap', '.db3'), '.zstd'

#: The first and last bytes of an MCAP file (the specification's magic, version 0).
MCAP_MAGIC = b'\x89MCAP0\r\n'
#: An MCAP footer record's bytes: opcode, length, summary start, summary offset start, CRC.
FOOTER_BYTES = 1 + 8 + 8 + 8 + 4
#: The longest summary section looked at for its indexes [bytes] (a recorder's: ~100 bytes a
#: chunk, 1 MiB chunks: 10 KiB a GiB).
MAX_SUMMARY_BYTES = 64 << 20


@dataclass(eq=False)
class SalvagedConnection:
    """A topic of a salvaged recording, as the analysis reads a rosbags connection."""

    topic: str
    msgtype: str
    msgcount: int = 0


@dataclass
class TopicInfo:
    """A topic's type (as ``rosbags`` readers give ``topics``)."""

    msgtype: str


def storage_files(folder):
    """
    Return a rosbag2 folder's storage files in split order (``name_0``, ``name_1``, ...).

    Files compressed whole (``name_0.mcap.zstd``) count, in their place.
    """
    def split_index(path):
        match = re.search(r'_(\d+)$', _storage(path).stem)
        return (int(match.group(1)) if match else -1, path.name)

    return sorted((p for p in Path(folder).iterdir() if _storage(p).suffix in STORAGE_SUFFIXES),
                  key=split_index)


def _storage(path):
    """Return the storage file's name a file compressed whole stands for (else ``path``)."""
    return path.with_suffix('') if path.suffix == WHOLE_FILE_SUFFIX else path


def compressed_by_rosbag2(path):
    """
    Return whether a rosbag2 folder's metadata.yaml says its messages or files are compressed.

    rosbag2's ``--compression-mode message`` or ``file``: rosbags decompresses each message,
    or each file to a temporary one, without a limit (a 33 KB message of a message-compressed
    recording took the analyser to 2.2 GB), so such a recording is read here, file by file,
    within the caps of :mod:`.decompression`. The metadata is composed within the bounds of
    :mod:`~crb_stability.bounded_yaml` (nothing in it is expanded; a file past them is refused
    in one line, before rosbags' YAML loader would expand it), in block or flow style, its
    keys quoted or not, its value through an alias: as rosbags reads it. Bytes that are no
    UTF-8 (a ``custom_data`` field) do not hide it.
    """
    metadata = Path(path) / 'metadata.yaml'
    if not metadata.is_file():
        return False
    try:
        root = compose_file(metadata, errors='replace')
    except YamlBoundError as err:
        raise AnalysisError(f'{metadata}{"" if err.line is None else f":{err.line}"}: '
                            f'{err.reason}: not a rosbag2 metadata file') from None
    modes = [value.value for info in _values(root, 'rosbag2_bagfile_information')
             for value in _values(info, 'compression_mode')
             if isinstance(value, yaml.ScalarNode)]
    return any(mode.lower() in ('message', 'file') for mode in modes)


def _values(node, key):
    """Return the value nodes of ``key`` in a composed YAML mapping (none: not a mapping)."""
    if not isinstance(node, yaml.MappingNode):
        return []
    return [value for name, value in node.value
            if isinstance(name, yaml.ScalarNode) and name.value == key]


def needs_salvage(path):
    """Return whether ``path`` is a recording that was cut off (see the module docstring)."""
    path = Path(path)
    if path.is_dir():
        # metadata.yaml may be there and its MCAP cut off all the same: the earlier metadata
        # of a split recording, a copy that was interrupted, a disk that filled up.
        files = storage_files(path)
        return bool(files) and (not (path / 'metadata.yaml').is_file() or any(
            _own_mcap(f) for f in files))
    return _own_mcap(path)


def _own_mcap(path):
    """Return whether ``path`` is an MCAP file read here: cut off, not ros2, not indexed."""
    return path.suffix == '.mcap' and (not _has_footer(path) or not _ros2_profile(path)
                                       or not _messages_indexed(path))


def _messages_indexed(path):
    """
    Return whether a whole MCAP file's summary indexes its messages, as rosbags reads them.

    The footer (the last record, before the magic: opcode 0x02, its length, summary start,
    summary offset start, CRC) gives where the summary starts (0: none). Indexed: a chunk
    index (opcode 0x08) at least, each with message index offsets (its map's byte length
    after four uint64, not 0). A summary longer than :data:`MAX_SUMMARY_BYTES`, or a footer
    that is none, is left to rosbags.
    """
    with open(path, 'rb') as f:
        end = f.seek(0, 2) - len(MCAP_MAGIC) - FOOTER_BYTES
        if end < len(MCAP_MAGIC):
            return True
        f.seek(end)
        footer = f.read(FOOTER_BYTES)
        start = int.from_bytes(footer[9:17], 'little')
        if footer[0] != 0x02 or start > end or end - start > MAX_SUMMARY_BYTES:
            return True
        if start < len(MCAP_MAGIC):
            return False                        # no summary
        f.seek(start)
        summary = f.read(end - start)
    chunk_indexes, at = 0, 0
    while at + 9 <= len(summary):
        length = int.from_bytes(summary[at + 1:at + 9], 'little')
        if summary[at] == 0x08:
            chunk_indexes += 1
            if not any(summary[at + 41:at + 45]):
                return False                    # a chunk without message indexes
        at += 9 + length
    return chunk_indexes > 0


def _ros2_profile(path):
    """
    Return whether an MCAP file's header says the ``ros2`` profile (what rosbags reads).

    The header record follows the magic: opcode 0x01, its length (uint64), then the profile
    (uint32 length, UTF-8). A file that does not start so is left to rosbags to refuse.
    """
    start = len(MCAP_MAGIC) + 9
    with open(path, 'rb') as f:
        head = f.read(start + 4 + 16)
    if len(head) < start + 4 or head[len(MCAP_MAGIC)] != 0x01:
        return True
    size = int.from_bytes(head[start:start + 4], 'little')
    return head[start + 4:start + 4 + size] == b'ros2'


def _has_footer(path):
    # A whole MCAP file ends with the magic it starts with, after its footer.
    with open(path, 'rb') as f:
        f.seek(0, 2)
        if f.tell() < 2 * len(MCAP_MAGIC):
            return False
        f.seek(-len(MCAP_MAGIC), 2)
        return f.read() == MCAP_MAGIC


class _RosbagsFile:
    """A storage file rosbags can open (a .db3, a whole .mcap)."""

    def __init__(self, path):
        from rosbags.rosbag2 import Reader
        self.path = path
        self.reader = Reader(path)
        self.reader.open()
        self.read_bytes = path.stat().st_size

    def scan(self):
        """Return {(topic, msgtype): [count, first time, last time]}."""
        spans = {}
        for c in self.reader.connections:
            spans[(c.topic, c.msgtype)] = [c.msgcount, self.reader.start_time,
                                           self.reader.end_time - 1]
        return spans

    def messages(self, wanted):
        """Yield ``((topic, msgtype), receive time [ns], bytes)`` of the wanted topics."""
        connections = [c for c in self.reader.connections if (c.topic, c.msgtype) in wanted]
        for c, when, data in self.reader.messages(connections=connections):
            yield (c.topic, c.msgtype), when, data

    def close(self):
        """Close the file."""
        self.reader.close()


class _StreamedMcap:
    """An MCAP file without its footer, read record by record (``mcap.StreamReader``)."""

    def __init__(self, path):
        self.path = path
        self.read_bytes = 0
        self.refused = None                      # a chunk refused (a bomb, a lying header)

    def _records(self):
        from mcap.records import Chunk
        from mcap.stream_reader import StreamReader
        schemas, channels = {}, {}
        with open(self.path, 'rb') as f:
            # Chunks come whole and are decompressed here, within their header's size (the
            # reader's own decompression has no limit: a bomb ran 7.5 minutes at 3.26 GB).
            reader = StreamReader(f, skip_magic=False, emit_chunks=True,
                                  record_size_limit=MAX_CHUNK_BYTES)
            try:
                for record in reader.records:
                    if isinstance(record, Chunk):
                        inner = _chunk_records(decompress_chunk(
                            record.data, record.compression, record.uncompressed_size,
                            f'{self.path}: a chunk'))
                    else:
                        inner = (record,)
                    yield from self._of(inner, schemas, channels)
                    self.read_bytes = f.tell()
            except McapChunkError as err:          # a bomb, or a chunk that lies: said
                self.refused = str(err)
            except Exception:
                # The end of a cut-off file: a record or chunk that was never finished (the
                # mcap library's errors, EOFError, ValueError; zstd / lz4 on a half-written
                # chunk). The note says how far the file was read.
                return

    @staticmethod
    def _of(records, schemas, channels):
        """Yield ``((topic, msgtype), log time, data)`` of the messages among ``records``."""
        from mcap.records import Channel, Message, Schema
        for record in records:
            if isinstance(record, Message):
                channel = channels.get(record.channel_id)
                if channel is not None:
                    yield channel, record.log_time, record.data
            elif isinstance(record, Channel):
                schema = schemas.get(record.schema_id)
                channels[record.id] = (record.topic, schema.name if schema else '')
            elif isinstance(record, Schema):
                schemas[record.id] = record

    def scan(self):
        """Return {(topic, msgtype): [count, first time, last time]}."""
        spans = {}
        for key, when, _ in self._records():
            span = spans.get(key)
            if span is None:
                spans[key] = [1, when, when]
            else:
                span[0] += 1
                span[1] = min(span[1], when)
                span[2] = max(span[2], when)
        return spans

    def messages(self, wanted):
        """Yield ``((topic, msgtype), receive time [ns], bytes)`` of the wanted topics."""
        for key, when, data in self._records():
            if key in wanted:
                yield key, when, data

    def close(self):
        """Nothing stays open between passes."""


class _Decompressed:
    """A storage file compressed whole, read from its decompressed copy (deleted on close)."""

    def __init__(self, path, open_storage):
        self.path = path
        handle, name = tempfile.mkstemp(suffix=_storage(path).suffix, prefix='crb_stability_')
        self._copy = Path(name)
        try:
            with os.fdopen(handle, 'wb') as target:
                decompress_file(path, target, str(path))
            self._inner = open_storage(self._copy)
        except BaseException:
            self._copy.unlink(missing_ok=True)
            raise
        self.refused = getattr(self._inner, 'refused', None)
        self.read_bytes = path.stat().st_size

    def scan(self):
        """Return the decompressed file's spans (as the other files)."""
        return self._inner.scan()

    def messages(self, wanted):
        """Return the decompressed file's messages of the wanted topics (as the other files)."""
        return self._inner.messages(wanted)

    def close(self):
        """Close the copy and delete it."""
        self._inner.close()
        self._copy.unlink(missing_ok=True)


def _chunk_records(data):
    """
    Yield the records of a chunk's decompressed ``data`` up to its end.

    A stream reader raises EndOfFile when asked for a record past the end; at a chunk's end
    that is no cut, and reading on would end the whole file at its first chunk.
    """
    from mcap.stream_reader import StreamReader
    if not data:
        return
    stream = io.BytesIO(data)
    for record in StreamReader(stream, skip_magic=True, record_size_limit=MAX_CHUNK_BYTES).records:
        yield record
        if stream.tell() >= len(data):
            return


def _merge(spans, more):
    """Add ``more`` {key: [count, first, last]} into ``spans``."""
    for key, (count, first, last) in more.items():
        span = spans.setdefault(key, [0, first, last])
        span[0] += count
        span[1] = min(span[1], first)
        span[2] = max(span[2], last)


class SalvagedRecording:
    """
    A cut-off recording read as far as it goes, with the interface of :class:`Recording`.

    ``notes`` holds one ``cut_off`` warning per recording path that was cut off (see
    :mod:`crb_stability.analyze.findings`) that says how much was read.
    """

    ros1 = False

    def __init__(self, paths):
        self.files = []
        self.notes = []
        spans = {}
        try:
            for path in paths:
                path = Path(path)
                files = storage_files(path) if path.is_dir() else [path]
                opened = []
                for f in files:
                    opened.append(self._open(f))
                    self.files.append(opened[-1])
                own = {}
                for source in opened:
                    _merge(own, source.scan())
                _merge(spans, own)
                note = self._note(path, opened, own)
                if note is not None:
                    self.notes.append(note)
        except Exception:
            self.close()
            raise
        self.connections = [SalvagedConnection(topic, msgtype, count)
                            for (topic, msgtype), (count, _, _) in spans.items()]
        self.topics = {c.topic: TopicInfo(c.msgtype) for c in self.connections}
        times = [span[1:] for span in spans.values()]
        self.start_time = min((t[0] for t in times), default=0)
        self.end_time = max((t[1] for t in times), default=0) + 1

    @staticmethod
    def _open(path):
        if path.suffix == WHOLE_FILE_SUFFIX:
            try:
                return _Decompressed(path, SalvagedRecording._open)
            except McapChunkError as err:
                raise AnalysisError(f'corrupt recording ({err})') from None
            except (OSError, AnalysisError) as err:
                raise AnalysisError(f'{path}: cannot read the recording ({err})') from None
            except Exception as err:      # zstd's errors: not a zstd file, a corrupt frame
                raise AnalysisError(f'{path}: cannot read the recording (not a whole zstd '
                                    f'file: {type(err).__name__}: {err})') from None
        if _own_mcap(path):
            with open(path, 'rb') as f:
                if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                    raise AnalysisError(f'{path}: cannot read the recording (not an MCAP file: '
                                        'it does not start with the MCAP magic)')
            return _StreamedMcap(path)
        try:
            return _RosbagsFile(path)
        except Exception as err:          # rosbags, sqlite errors: a file past saving
            raise AnalysisError(f'{path}: cannot read the recording ({type(err).__name__}: '
                                f'{err})') from None

    @staticmethod
    def _note(path, opened, spans):
        streamed = [f for f in opened if isinstance(f, _StreamedMcap)]
        cut = [f for f in streamed if not _has_footer(f.path)]
        read = sum(f.read_bytes for f in opened)
        total = sum(f.path.stat().st_size for f in opened)
        messages = sum(span[0] for span in spans.values())
        first = min((span[1] for span in spans.values()), default=0)
        last = max((span[2] for span in spans.values()), default=0)
        what = []
        if path.is_dir() and not (path / 'metadata.yaml').is_file():
            what.append('no metadata.yaml: the recorder writes it when it closes')
        if cut:
            what.append(f'{", ".join(f.path.name for f in cut)} without its index (footer)')
        what += [f'read no further than a chunk it refused: {f.refused}'
                 for f in streamed if f.refused]
        if not what:                 # whole files of another profile: nothing was cut off
            return None
        return {'code': 'cut_off', 'joints': [], 'message': (
            f'{path} was cut off ({"; ".join(what)}): read up to where it ends, {messages} '
            f'messages over {max(last - first, 0) * 1e-9:.1f} s, {read:,} of {total:,} bytes; '
            'the messages being written when it stopped are lost')}

    def messages(self, connections):
        """Yield ``(connection, receive time [ns], raw bytes)``, file by file."""
        by_key = {(c.topic, c.msgtype): c for c in connections}
        for source in self.files:
            # Messages compressed one by one (rosbag2's --compression-mode message), in any
            # file: expanded within a cap.
            try:
                for key, when, data in expanded(source.messages(by_key)):
                    yield by_key[key], when, data
            except AnalysisError as err:
                raise AnalysisError(f'{source.path}: {err}') from None

    def batches(self, connections_by_kind, size, keep_order=False):
        """Yield the messages of the connections as Batches (:func:`.batches_of`)."""
        return batches_of(self, connections_by_kind, size, keep_order)

    def close(self):
        """Close the files."""
        for source in self.files:
            source.close()
