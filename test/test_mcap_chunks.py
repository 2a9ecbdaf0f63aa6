"""The analysis' MCAP fast path: the same messages, in the same order, as rosbags reads them."""

import json

from crb_stability.analyze import AnalysisError, analyze
from crb_stability.model import Stream
from crb_stability.monitor import MONITOR_PARAMETERS
from crb_stability.params import read_params_file, resolve
from crb_stability.recording import (open_recording, serializer, write_messages,
                                     write_stream)
from crb_stability.recording.mcap_chunks import McapChunks
from mcap.writer import CompressionType, Writer as McapWriter
import pytest
from rosbags.rosbag2 import Reader

DEFAULTS = read_params_file(None)
NAMES = tuple(DEFAULTS['joint_names'])
TOPICS = ('/joint_states', '/motor_states')
JOINT_STATE_MSG = 'sensor_msgs/msg/JointState'


def _values(**changes):
    return resolve(dict(DEFAULTS, **changes), MONITOR_PARAMETERS)


def _rosbags_messages(path):
    """Per topic, [(receive time, bytes)] as rosbags' Reader gives them."""
    out = {topic: [] for topic in TOPICS}
    with Reader(path) as reader:
        for connection, when, raw in reader.messages(reader.connections):
            out[connection.topic].append((when, bytes(raw)))
    return out


def _batched_messages(path, size):
    """Per topic, [(receive time, bytes)] as the analysis' batches give them, and the counts."""
    recording = open_recording([path])
    try:
        by_kind = [[c for c in recording.connections if c.topic == topic] for topic in TOPICS]
        out = {topic: [] for topic in TOPICS}
        counts = []
        for batch in recording.batches(by_kind, size):
            counts.append(batch.count)
            assert batch.count == sum(len(t) for t in batch.times)
            if batch.count:
                assert batch.last_time == max(t[-1] for t in batch.times if t)
            for topic, raws, times in zip(TOPICS, batch.raws, batch.times):
                out[topic].extend((when, bytes(raw)) for when, raw in zip(times, raws))
        # Whole chunks of at least ``size`` messages (MCAP), or exactly ``size`` and a last one
        # shorter (rosbags).
        chunks = getattr(recording, 'chunks', None)     # None too: a SalvagedRecording
        if chunks is not None:
            assert all(count >= size for count in counts[:-1])
        else:
            assert all(count == size for count in counts[:-1]) and counts[-1] < size
        return chunks, out, counts
    finally:
        recording.close()


def _mcap_file(path, messages, compression, chunk_size=4096, profile='ros2'):
    """Write ``(topic, receive time, bytes)`` with the mcap library's own Writer (bare .mcap)."""
    store, _ = serializer('mcap')
    definition = store.generate_msgdef(JOINT_STATE_MSG)[0]
    with open(path, 'wb') as f:
        writer = McapWriter(f, chunk_size=chunk_size, compression=compression)
        writer.start(profile=profile, library='test')
        schema = writer.register_schema(JOINT_STATE_MSG, 'ros2msg', definition.encode())
        channels = {topic: writer.register_channel(topic, 'cdr', schema) for topic in TOPICS}
        for sequence, (topic, when, data) in enumerate(messages):
            writer.add_message(channels[topic], log_time=when, data=data, publish_time=when,
                               sequence=sequence)
        writer.finish()
    return path


def _stream_messages(seconds=3.0, rate=200.0):
    stream = Stream(DEFAULTS, rate, seconds, seed=3)
    position, velocity, effort = stream.joint_states()
    motor = stream.motor_states()
    _, serialize = serializer('mcap')
    messages = []
    for k, stamp in enumerate(stream.stamps_ns.tolist()):
        messages.append(('/motor_states', stamp + 1_000_000, serialize(
            stamp, NAMES, motor[0][k], motor[1][k], motor[2][k])))
        messages.append(('/joint_states', stamp + 2_000_000, serialize(
            stamp, NAMES, position[k], velocity[k], effort[k])))
    return messages


def test_a_rosbags_recording_is_read_chunk_by_chunk_as_rosbags_reads_it(tmp_path):
    # 20 s at 200 Hz: several of rosbags' 1 MiB chunks.
    path = tmp_path / 'recorded'
    write_stream(path, 'mcap', Stream(DEFAULTS, 200.0, 20.0, seed=2), NAMES)
    chunks, batched, counts = _batched_messages(path, 3000)
    assert chunks is not None                           # the fast path read it
    assert batched == _rosbags_messages(path)
    assert len(batched['/joint_states']) == 4000
    # Whole chunks of at least 3 000 messages each, the last one shorter.
    assert all(count >= 3000 for count in counts[:-1]) and sum(counts) == 8000
    assert len(counts) > 1


@pytest.mark.parametrize('compression', [CompressionType.NONE, CompressionType.ZSTD,
                                         CompressionType.LZ4])
def test_the_mcap_librarys_files_compressed_or_not_give_rosbags_messages(tmp_path, compression):
    """Another writer (its own record layout), 4 KiB chunks, each compression."""
    path = _mcap_file(tmp_path / 'other.mcap', _stream_messages(), compression)
    chunks, batched, _ = _batched_messages(path, 100)
    assert chunks is not None
    assert batched == _rosbags_messages(path)
    assert len(batched['/motor_states']) == 600


def test_messages_out_of_order_in_a_chunk_come_in_time_order_as_rosbags_gives_them(tmp_path):
    messages = _stream_messages(1.0)
    # Topics alternate: message i + 2 is of i's topic. Swap receive times of such pairs (a
    # topic's messages written out of time order), and give three of one topic one receive
    # time before that of the message written before them: rosbags sorts a chunk by time,
    # stably.
    for i in (20, 41, 100, 203):
        (a, t_a, d_a), (b, t_b, d_b) = messages[i], messages[i + 2]
        messages[i], messages[i + 2] = (a, t_b, d_a), (b, t_a, d_b)
    for i in (302, 304, 306):
        messages[i] = (messages[i][0], messages[298][1], messages[i][2])
    path = _mcap_file(tmp_path / 'swapped.mcap', messages, CompressionType.NONE, 1 << 20)
    chunks, batched, _ = _batched_messages(path, 50)
    assert chunks is not None
    expected = _rosbags_messages(path)
    assert batched == expected
    for topic in TOPICS:
        times = [t for t, _ in batched[topic]]
        assert times == sorted(times)
        assert [raw for _, raw in batched[topic]] != [
            data for name, _, data in messages if name == topic]     # reordered


def test_two_messages_of_a_chunk_out_of_order_and_an_empty_one_are_read_as_by_rosbags(tmp_path):
    # One topic, chunks of two messages each, written later one first; and a message with no
    # data at all (its record is only the message header).
    _, serialize = serializer('mcap')
    messages = []
    for k in range(0, 20, 2):
        stamp = 1_700_000_000_000_000_000 + k * 5_000_000
        for j in (1, 0):
            messages.append(('/joint_states', stamp + j * 5_000_000 + 1_000_000, serialize(
                stamp + j * 5_000_000, NAMES, [0.1 * k] * 6, [], [])))
    # The empty one first: the writer closes the first chunk (with the schema) after it, and
    # every later one after two messages (a record is 31 bytes and the data).
    messages.insert(0, ('/motor_states', messages[1][1] - 1_000_000, b''))
    path = _mcap_file(tmp_path / 'pairs.mcap', messages, CompressionType.NONE,
                      chunk_size=2 * len(messages[1][2]) + 40)
    chunks, batched, counts = _batched_messages(path, 1)
    assert chunks is not None and counts == [1] + [2] * 10 + [0]      # whole chunks, then none
    expected = _rosbags_messages(path)
    assert batched == expected
    assert [t for t, _ in batched['/joint_states']] == sorted(m[1] for m in messages
                                                              if m[0] == '/joint_states')
    assert batched['/motor_states'] == [(messages[0][1], b'')]


def test_chunks_that_overlap_in_time_are_left_to_rosbags(tmp_path):
    messages = _stream_messages(2.0)
    # The second half first: its chunks start before the first half's end.
    half = len(messages) // 2
    later = [(topic, when + 5_000_000_000, data) for topic, when, data in messages[:half]]
    path = _mcap_file(tmp_path / 'overlap.mcap', later + messages[half:] + messages[:half],
                      CompressionType.NONE)
    chunks, batched, _ = _batched_messages(path, 100)
    assert chunks is None
    assert batched == _rosbags_messages(path)


def test_a_file_with_records_outside_chunks_is_read_in_file_order_as_rosbags_reads_it(
        tmp_path):
    # Not by the chunk reader: unindexed, it is read record by record (recording.salvage).
    path = tmp_path / 'unchunked.mcap'
    with open(path, 'wb') as f:
        writer = McapWriter(f, use_chunking=False)
        writer.start(profile='ros2', library='test')
        store, _ = serializer('mcap')
        schema = writer.register_schema(JOINT_STATE_MSG, 'ros2msg',
                                        store.generate_msgdef(JOINT_STATE_MSG)[0].encode())
        channels = {topic: writer.register_channel(topic, 'cdr', schema) for topic in TOPICS}
        for topic, when, data in _stream_messages(1.0):
            writer.add_message(channels[topic], log_time=when, data=data, publish_time=when)
        writer.finish()
    chunks, batched, _ = _batched_messages(path, 100)
    assert chunks is None
    assert batched == _rosbags_messages(path) and len(batched['/joint_states']) == 200


def _first_chunk(data):
    """Return the offset of the first Chunk record's content (records: opcode, uint64, content)."""
    at = 8
    while data[at] != 0x06:
        at += 9 + int.from_bytes(data[at + 1:at + 9], 'little')
    return at + 9


def test_a_message_record_shorter_than_its_header_is_a_corrupt_recording(tmp_path):
    path = tmp_path / 'short'
    write_messages(path, 'mcap', _stream_messages(1.0))
    storage, = path.glob('*.mcap')
    data = bytearray(storage.read_bytes())
    # rosbags writes chunks uncompressed without a checksum: records right after the header.
    chunk = _first_chunk(data)
    at = chunk + 32 + int.from_bytes(data[chunk + 28:chunk + 32], 'little') + 8
    while data[at] != 0x05:
        at += 9 + int.from_bytes(data[at + 1:at + 9], 'little')
    data[at + 1:at + 9] = (10).to_bytes(8, 'little')
    storage.write_bytes(bytes(data))
    with pytest.raises(AnalysisError, match='corrupt or truncated recording .*McapChunkError: '
                                            'chunk at byte [0-9]+: a message record of 10 bytes'):
        analyze([path], _values(), progress=False)


def _damage_100th_record(path, opcode):
    """Make the first chunk's 100th record of a rosbags recording ``opcode``, past the end."""
    storage, = path.glob('*.mcap')
    data = bytearray(storage.read_bytes())
    chunk = _first_chunk(data)
    at = chunk + 32 + int.from_bytes(data[chunk + 28:chunk + 32], 'little') + 8
    for _ in range(100):
        at += 9 + int.from_bytes(data[at + 1:at + 9], 'little')
    data[at] = opcode
    data[at + 1:at + 9] = (1 << 40).to_bytes(8, 'little')
    storage.write_bytes(bytes(data))


def test_a_damaged_chunk_ends_there_and_the_next_ones_are_read_as_by_rosbags(tmp_path):
    path = tmp_path / 'damaged'
    write_stream(path, 'mcap', Stream(DEFAULTS, 200.0, 20.0, seed=2), NAMES)
    _damage_100th_record(path, 0x07)            # a message index record
    chunks, batched, _ = _batched_messages(path, 100)
    assert chunks is not None
    expected = _rosbags_messages(path)
    assert batched == expected
    read = len(expected['/joint_states']) + len(expected['/motor_states'])
    assert 4000 < read < 8000                   # the later chunks are all there


def test_a_message_record_past_its_chunks_end_is_a_corrupt_recording(tmp_path):
    path = tmp_path / 'damaged'
    write_stream(path, 'mcap', Stream(DEFAULTS, 200.0, 5.0, seed=2), NAMES)
    _damage_100th_record(path, 0x05)
    with pytest.raises(AnalysisError, match='corrupt or truncated recording .*McapChunkError: '
                                            'chunk at byte [0-9]+: a message record past its '
                                            'end'):
        analyze([path], _values(), progress=False)
    with pytest.raises(Exception, match='Truncated record'):    # rosbags: an error too
        _rosbags_messages(path)


@pytest.mark.parametrize('field, change, error', [
    ('records length', 1 << 30, 'its records run past its end'),
    ('uncompressed size', 1, '[0-9]+ bytes, its header says [0-9]+'),
    ('compression', b'zstX', "unsupported chunk compression 'zstX'"),
])
def test_a_chunk_header_that_lies_is_a_corrupt_recording(tmp_path, field, change, error):
    path = _mcap_file(tmp_path / 'lies.mcap', _stream_messages(), CompressionType.ZSTD)
    data = bytearray(path.read_bytes())
    # Chunk content: start, end time, uncompressed size (uint64 each), crc (uint32),
    # compression (uint32 length + text), records length (uint64), records.
    chunk = _first_chunk(data)
    text = int.from_bytes(data[chunk + 28:chunk + 32], 'little')
    if field == 'records length':
        at = chunk + 32 + text
        data[at:at + 8] = (int.from_bytes(data[at:at + 8], 'little') + change).to_bytes(
            8, 'little')
    elif field == 'uncompressed size':
        size = int.from_bytes(data[chunk + 16:chunk + 24], 'little')
        data[chunk + 16:chunk + 24] = (size + change).to_bytes(8, 'little')
    else:
        data[chunk + 32:chunk + 32 + text] = change
    path.write_bytes(bytes(data))
    with pytest.raises(AnalysisError, match=f'corrupt or truncated recording .*McapChunkError: '
                                            f'chunk at byte [0-9]+: {error}'):
        analyze([path], _values(), progress=False)


def test_a_corrupt_chunk_is_a_corrupt_recording(tmp_path):
    path = _mcap_file(tmp_path / 'corrupt.mcap', _stream_messages(), CompressionType.NONE)
    data = bytearray(path.read_bytes())
    # The last byte of the first chunk's records (the writer's CRC covers them).
    chunk = _first_chunk(data)
    data[chunk + int.from_bytes(data[chunk - 8:chunk], 'little') - 1] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(AnalysisError, match='corrupt or truncated recording .*McapChunkError: '
                                            'chunk at byte [0-9]+: checksum mismatch'):
        analyze([path], _values(), progress=False)


def test_the_analysis_of_an_mcap_recording_equals_that_of_its_sqlite3_twin(tmp_path):
    """The fast path (MCAP) against rosbags' message iterator (sqlite3): every output equal."""
    stream = Stream(DEFAULTS, 200.0, 30.0, seed=5)
    outputs = {}
    for storage in ('mcap', 'sqlite3'):
        write_stream(tmp_path / storage, storage, stream, NAMES)
        out = tmp_path / f'out_{storage}'
        out.mkdir()
        _, monitor, summary = analyze([tmp_path / storage], _values(), out_dir=out,
                                      progress=False)
        summary.pop('bags')
        outputs[storage] = (json.dumps(summary, sort_keys=True, default=str),
                            (out / 'stability.csv').read_text(),
                            (out / 'vibration.csv').read_text())
        assert monitor.accepted['joint_states'] == 6000
    assert open_recording([tmp_path / 'mcap']).chunks is not None
    assert open_recording([tmp_path / 'sqlite3']).chunks is None
    assert outputs['mcap'] == outputs['sqlite3']


def _zeros_mcap(path, megabytes):
    """Write an MCAP (zstd, the mcap library's Writer) whose chunk inflates ``megabytes`` MB."""
    messages = _stream_messages(0.1)
    messages.insert(1, ('/joint_states', messages[0][1] + 1, bytes(megabytes << 20)))
    return _mcap_file(path, messages, CompressionType.ZSTD, chunk_size=1 << 30)


def _chunk_size_field(data):
    return _first_chunk(data) + 16              # start, end time, then the uncompressed size


def test_a_chunk_that_inflates_past_its_header_stops_there(tmp_path):
    # A 406 KB file whose chunk decompressed to 3 GB reached 3.26 GB RSS: the size a chunk
    # claims is now checked before, and decompression stops one byte past it.
    path = _zeros_mcap(tmp_path / 'bomb.mcap', 16)
    assert path.stat().st_size < 100_000
    data = bytearray(path.read_bytes())
    at = _chunk_size_field(data)
    data[at:at + 8] = (300_000).to_bytes(8, 'little')      # the header lies: 300 KB
    path.write_bytes(bytes(data))
    with pytest.raises(AnalysisError, match='McapChunkError: chunk at byte [0-9]+: 300001 '
                                            'bytes or more, its header says 300000'):
        analyze([path], _values(), progress=False)


def test_a_chunk_that_claims_more_than_the_cap_is_corrupt_before_any_decompression(
        tmp_path, monkeypatch):
    import crb_stability.recording.decompression as decompression
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', 1 << 20)   # 1 MiB here, 256 MiB
    path = _zeros_mcap(tmp_path / 'big.mcap', 4)
    with pytest.raises(AnalysisError, match=r'McapChunkError: chunk at byte [0-9]+: claims '
                                            r'[0-9]+ bytes, more than the 1048576 a chunk '
                                            'may hold'):
        analyze([path], _values(), progress=False)
    # Decompressed, it would not have held even its own header's 4 MiB: refused unread.
    with pytest.raises(decompression.McapChunkError, match='claims 3000000000 bytes'):
        decompression.decompress_chunk(b'\x28\xb5\x2f\xfd', 'zstd', 3_000_000_000, 'x')


def test_a_file_rosbags_reads_has_its_chunks_checked_first(tmp_path):
    # Chunks that overlap in time go to rosbags, which decompresses without a limit.
    messages = _stream_messages(1.0)
    messages = messages[1::2] + messages[0::2]                # two runs: chunks overlap
    messages.insert(3, ('/joint_states', messages[2][1], bytes(16 << 20)))
    path = _mcap_file(tmp_path / 'overlap.mcap', messages, CompressionType.ZSTD)
    assert McapChunks.scan(path) is None                     # rosbags reads it
    data = bytearray(path.read_bytes())
    at = _chunk_size_field(data)
    data[at:at + 8] = (300_000).to_bytes(8, 'little')
    path.write_bytes(bytes(data))
    with pytest.raises(AnalysisError, match=r'corrupt recording \(.*overlap.mcap: chunk at '
                                            'byte [0-9]+: 300001 bytes or more, its header '
                                            'says 300000\\)'):
        analyze([path], _values(), progress=False)


def test_a_cut_off_file_with_a_bomb_ends_at_the_bomb(tmp_path):
    # Cut off before its footer (salvage), the same file had run 7.5 minutes at 3.26 GB.
    from crb_stability.recording import SalvagedRecording
    path = _zeros_mcap(tmp_path / 'cut.mcap', 16)
    data = bytearray(path.read_bytes())
    at = _chunk_size_field(data)
    data[at:at + 8] = (300_000).to_bytes(8, 'little')
    chunk = _first_chunk(data)
    end = chunk + int.from_bytes(data[chunk - 8:chunk], 'little')
    path.write_bytes(bytes(data[:end + 20]))                  # the footer gone
    recording = SalvagedRecording([path])
    try:
        note, = recording.notes
        assert (f'read no further than a chunk it refused: {path}: a chunk: 300001 bytes or '
                'more, its header says 300000') in note['message']
    finally:
        recording.close()


@pytest.mark.parametrize('compression', ['', 'zstd', 'lz4'])
def test_a_chunk_decompresses_to_exactly_its_claim_and_stops_one_byte_past_a_lie(compression):
    from crb_stability.recording.decompression import decompress_chunk, McapChunkError
    records = bytes(range(256)) * 4096                        # 1 MiB
    if compression == 'zstd':
        from backports import zstd
        data = zstd.compress(records)
    elif compression == 'lz4':
        import lz4.frame
        data = lz4.frame.compress(records)
    else:
        data = records
    assert decompress_chunk(data, compression, len(records), 'x') == records
    if compression:                      # a lying header: stopped one byte past its claim
        with pytest.raises(McapChunkError, match='^x: 1001 bytes or more, its header says '
                                                 '1000$'):
            decompress_chunk(data, compression, 1000, 'x')
    with pytest.raises(McapChunkError, match=f'^x: {len(records)} bytes, its header says '
                                             f'{len(records) + 1}$'):
        decompress_chunk(data, compression, len(records) + 1, 'x')


def test_a_chunk_of_exactly_the_cap_is_read_one_byte_more_is_not(monkeypatch):
    import crb_stability.recording.decompression as decompression
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', 4096)
    assert decompression.decompress_chunk(bytes(4096), '', 4096, 'x') == bytes(4096)
    for data, size in ((bytes(4097), 4097), (bytes(4097), 4096), (bytes(4096), 4097)):
        with pytest.raises(decompression.McapChunkError, match='^x: claims 4097 bytes, more '
                                                               'than the 4096 a chunk may hold$'):
            decompression.decompress_chunk(data, '', size, 'x')
