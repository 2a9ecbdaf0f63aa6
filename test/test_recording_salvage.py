"""Cut-off recordings read as far as they go (recording.salvage), written by real writers."""

import shutil

from crb_stability.errors import AnalysisError
from crb_stability.recording import write_messages
from crb_stability.recording.salvage import (MCAP_MAGIC, needs_salvage, SalvagedRecording,
                                             storage_files)
from mcap.writer import IndexType, Writer as McapWriter
import numpy as np
import pytest
from test_mcap_chunks import _mcap_file, _stream_messages
import yaml

LOST = 'the messages being written when it stopped are lost'


@pytest.fixture(scope='module')
def written():
    """1 200 messages of two topics, 3 s at 200 Hz, in receive order."""
    return _stream_messages()


def cut_mcap(path, messages, fraction=0.6, chunk_size=4096):
    """Write an MCAP with the mcap library's Writer and keep ``fraction`` of its bytes."""
    _mcap_file(path, messages, '', chunk_size=chunk_size)
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * fraction)])
    return path


def read_all(recording, connections=None):
    try:
        return [(c.topic, when, data)
                for c, when, data in recording.messages(connections or recording.connections)]
    finally:
        recording.close()


# ---- which recordings need salvage ----------------------------------------------------------


def test_storage_files_come_in_split_order_and_nothing_else_is_one(tmp_path):
    for name in ('run_10.mcap', 'run_2.mcap', 'run_0.db3', 'a.mcap', 'notes.txt',
                 'metadata.yaml', 'run_1.db3-wal'):
        (tmp_path / name).write_bytes(b'')
    assert [p.name for p in storage_files(tmp_path)] == ['a.mcap', 'run_0.db3', 'run_2.mcap',
                                                         'run_10.mcap']


def test_a_folder_with_its_metadata_and_cut_files_names_each_of_them(tmp_path, written):
    bag = tmp_path / 'copy'
    write_messages(bag, 'mcap', written[:10])
    (bag / 'copy.mcap').unlink()
    cut_mcap(bag / 'copy_0.mcap', written[:600])
    cut_mcap(bag / 'copy_1.mcap', written[600:])
    recording = SalvagedRecording([bag])
    note, = recording.notes
    recording.close()
    assert note['message'].startswith(f'{bag} was cut off (copy_0.mcap, copy_1.mcap without its '
                                      'index (footer)): read up to where it ends, ')


def test_a_recording_needs_salvage_where_an_mcap_has_no_footer_or_metadata_is_missing(
        tmp_path, written):
    whole = _mcap_file(tmp_path / 'whole.mcap', written[:100], '')
    cut = cut_mcap(tmp_path / 'cut.mcap', written[:400])
    tiny = tmp_path / 'tiny.mcap'
    tiny.write_bytes(b'\0' * 7 + MCAP_MAGIC)                  # ends with it, but 15 bytes
    assert not needs_salvage(whole) and needs_salvage(cut) and needs_salvage(tiny)
    # Two magics are a whole file by its end: what is in it is rosbags' to judge.
    tiny.write_bytes(MCAP_MAGIC * 2)
    assert not needs_salvage(tiny)
    tiny.write_bytes(MCAP_MAGIC + b'\0' * 4 + MCAP_MAGIC)
    assert not needs_salvage(tiny)
    bag = tmp_path / 'bag'
    write_messages(bag, 'mcap', written[:100])
    assert not needs_salvage(bag)
    storage, = bag.glob('*.mcap')
    storage.write_bytes(storage.read_bytes()[:-1])              # its metadata is no help
    assert needs_salvage(bag)
    sqlite = tmp_path / 'sqlite'
    write_messages(sqlite, 'sqlite3', written[:100])
    database, = sqlite.glob('*.db3')
    assert not needs_salvage(sqlite) and not needs_salvage(database)
    (sqlite / 'metadata.yaml').unlink()
    assert needs_salvage(sqlite)
    empty = tmp_path / 'empty'
    empty.mkdir()
    assert not needs_salvage(empty)                             # no recording to salvage


# ---- reading what is there ------------------------------------------------------------------


def test_a_cut_mcap_gives_the_messages_of_its_whole_chunks_in_order(tmp_path, written):
    cut = cut_mcap(tmp_path / 'cut.mcap', written)
    recording = SalvagedRecording([cut])
    counts = {c.topic: c.msgcount for c in recording.connections}
    assert {c.msgtype for c in recording.connections} == {'sensor_msgs/msg/JointState'}
    assert recording.topics['/joint_states'].msgtype == 'sensor_msgs/msg/JointState'
    start, end = recording.start_time, recording.end_time
    note, = recording.notes
    got = read_all(recording)
    assert 300 < len(got) < 1000 and got == written[:len(got)]     # a prefix, in order
    assert counts == {t: sum(1 for m in got if m[0] == t) for t in counts}
    assert (start, end) == (got[0][1], got[-1][1] + 1)
    total = cut.stat().st_size
    assert note['code'] == 'cut_off' and note['joints'] == []
    head = (f'{cut} was cut off (cut.mcap without its index (footer)): read up to where it '
            f'ends, {len(got)} messages over {(got[-1][1] - got[0][1]) * 1e-9:.1f} s, ')
    assert note['message'].startswith(head) and note['message'].endswith(
        f' of {total:,} bytes; {LOST}')
    read = int(note['message'][len(head):].split(' of ')[0].replace(',', ''))
    assert 0 < read < total


def test_the_wanted_connections_only_and_in_batches(tmp_path, written):
    cut = cut_mcap(tmp_path / 'cut.mcap', written)
    recording = SalvagedRecording([cut])
    joint = [c for c in recording.connections if c.topic == '/joint_states']
    got = read_all(recording, joint)
    assert got and {m[0] for m in got} == {'/joint_states'}
    again = SalvagedRecording([cut])
    try:
        joint = [c for c in again.connections if c.topic == '/joint_states']
        batches = list(again.batches([joint], 100))
    finally:
        again.close()
    assert [b.count for b in batches[:-1]] == [100] * (len(batches) - 1)
    assert [raw for b in batches for raw in b.raws[0]] == [m[2] for m in got]


def test_a_folder_without_metadata_reads_every_file_in_split_order(tmp_path, written):
    # rosbag2 splits: run_0 closed whole, run_1 cut while being written.
    bag = tmp_path / 'run'
    bag.mkdir()
    _mcap_file(bag / 'run_0.mcap', written[:500], '')
    cut_mcap(bag / 'run_1.mcap', written[500:])
    recording = SalvagedRecording([bag])
    note, = recording.notes
    got = read_all(recording)
    assert 700 < len(got) < 1200 and got == written[:len(got)]
    assert note['message'].startswith(
        f'{bag} was cut off (no metadata.yaml: the recorder writes it when it closes; '
        f'run_1.mcap without its index (footer)): read up to where it ends, {len(got)} '
        'messages')
    total = sum(p.stat().st_size for p in bag.iterdir())
    assert f' of {total:,} bytes' in note['message']


def test_a_sqlite_recording_without_metadata_is_read_whole_by_rosbags(tmp_path, written):
    bag = tmp_path / 'sqlite'
    write_messages(bag, 'sqlite3', written[:300])
    (bag / 'metadata.yaml').unlink()
    recording = SalvagedRecording([bag])
    note, = recording.notes
    got = read_all(recording)
    assert got == written[:300]
    database, = bag.glob('*.db3')
    size = database.stat().st_size
    assert note['message'] == (
        f'{bag} was cut off (no metadata.yaml: the recorder writes it when it closes): read up '
        f'to where it ends, 300 messages over {(written[299][1] - written[0][1]) * 1e-9:.1f} s, '
        f'{size:,} of {size:,} bytes; {LOST}')


def test_several_recordings_are_one_with_a_note_each(tmp_path, written):
    first = cut_mcap(tmp_path / 'first.mcap', written[:600])
    second = tmp_path / 'second'
    second.mkdir()
    _mcap_file(second / 'second_0.mcap', written[600:], '')
    recording = SalvagedRecording([first, second])
    paths = [n['message'].split(' was cut off')[0] for n in recording.notes]
    assert paths == [str(first), str(second)]
    got = read_all(recording)
    counts = sum(c.msgcount for c in recording.connections)
    assert counts == len(got)
    assert got[-1] == written[-1] and got == [m for m in written if m in got]
    assert recording.start_time == written[0][1] and recording.end_time == written[-1][1] + 1


def test_a_file_with_no_message_gives_no_topics_and_an_empty_span(tmp_path):
    bare = cut_mcap(tmp_path / 'bare.mcap', [], fraction=0.9)
    recording = SalvagedRecording([bare])
    assert recording.connections == [] and recording.topics == {}
    assert (recording.start_time, recording.end_time) == (0, 1)
    assert ', 0 messages over 0.0 s, ' in recording.notes[0]['message']
    recording.close()


def test_a_file_past_saving_is_refused_by_name(tmp_path, written):
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'not a recording at all, no magic here')
    with pytest.raises(AnalysisError, match=f'^{garbage}: cannot read the recording '
                       r'\(not an MCAP file: it does not start with the MCAP magic\)$'):
        SalvagedRecording([garbage])
    bag = tmp_path / 'broken'
    write_messages(bag, 'sqlite3', written[:10])
    database, = bag.glob('*.db3')
    database.write_bytes(b'this is no sqlite database' * 10)
    (bag / 'metadata.yaml').unlink()
    with pytest.raises(AnalysisError, match=rf'^{database}: cannot read the recording '
                       rf'\(ReaderError: Cannot open database {database}: file is not a '
                       r'database\)$'):
        SalvagedRecording([bag])


def test_a_good_file_opened_before_a_bad_one_is_closed(tmp_path, written):
    bag = tmp_path / 'mixed'
    write_messages(bag, 'sqlite3', written[:10])
    (bag / 'metadata.yaml').unlink()
    database, = bag.glob('*.db3')
    shutil.copy(database, bag / 'mixed_1.db3')
    (bag / 'mixed_2.mcap').write_bytes(b'garbage')
    with pytest.raises(AnalysisError):
        SalvagedRecording([bag])
    shutil.rmtree(bag)                   # nothing holds the files open (they can go)
    assert not bag.exists()


def test_messages_received_out_of_order_span_from_the_earliest_to_the_latest(tmp_path, written):
    shuffled = list(written[:600])
    shuffled[0], shuffled[5] = shuffled[5], shuffled[0]     # a callback order step back
    early = cut_mcap(tmp_path / 'early.mcap', shuffled, fraction=0.95)
    late = cut_mcap(tmp_path / 'late.mcap', written[600:], fraction=0.95)
    recording = SalvagedRecording([late, early])            # given latest first
    got = read_all(recording)
    times = [m[1] for m in got]
    assert times != sorted(times)
    assert (recording.start_time, recording.end_time) == (min(times), max(times) + 1)
    solo = SalvagedRecording([early])
    one = read_all(solo)
    assert solo.start_time == min(m[1] for m in one) == written[0][1]


def test_a_channel_without_a_schema_is_a_topic_without_a_type(tmp_path, written):
    path = tmp_path / 'bare.mcap'
    with open(path, 'wb') as f:
        writer = McapWriter(f, chunk_size=1024)
        writer.start(profile='ros2', library='test')
        channel = writer.register_channel('/joint_states', 'cdr', 0)   # schema 0: none
        for topic, when, data in written[:200]:
            writer.add_message(channel, log_time=when, data=data, publish_time=when)
        writer.finish()
    path.write_bytes(path.read_bytes()[:-100])
    recording = SalvagedRecording([path])
    assert [(c.topic, c.msgtype) for c in recording.connections] == [('/joint_states', '')]
    recording.close()


def test_a_sqlite_recordings_wanted_connections_and_batches_in_read_order(tmp_path, written):
    bag = tmp_path / 'sqlite'
    write_messages(bag, 'sqlite3', written[:300])
    (bag / 'metadata.yaml').unlink()
    recording = SalvagedRecording([bag])
    motor = [c for c in recording.connections if c.topic == '/motor_states']
    got = read_all(recording, motor)
    assert got == [m for m in written[:300] if m[0] == '/motor_states']
    again = SalvagedRecording([bag])
    try:
        plain = list(again.batches([motor], 1000))
        ordered = list(again.batches([motor], 1000, keep_order=True))
    finally:
        again.close()
    assert plain[0].ordered is None
    assert [(c.topic, when, data) for c, when, data in ordered[0].ordered] == got


def test_a_file_cut_inside_its_header_is_read_to_nothing_and_says_so(tmp_path):
    stub = tmp_path / 'stub.mcap'
    stub.write_bytes(MCAP_MAGIC + b'\x01\x10')         # the header record's first bytes
    recording = SalvagedRecording([stub])
    assert recording.connections == []
    assert recording.notes[0]['message'].endswith(
        f'0 messages over 0.0 s, 0 of 10 bytes; {LOST}')
    recording.close()


def test_a_whole_mcap_of_another_profile_is_read_in_full_without_a_warning(tmp_path, written):
    # The mcap library's Writer leaves the profile empty by default; rosbags refused such a
    # file ("Profile is not ros2."). Read here to its end, as the same messages in ros2.
    from crb_stability.recording.reader import open_recording
    plain = _mcap_file(tmp_path / 'ros2.mcap', written, 'zstd')
    for profile in ('', 'x-custom'):
        other = _mcap_file(tmp_path / f'other{len(profile)}.mcap', written, 'zstd',
                           profile=profile)
        assert needs_salvage(other) and not needs_salvage(plain)
        recording = open_recording([other])
        assert recording.notes == []
        assert sorted(read_all(recording), key=lambda m: m[1]) == sorted(
            read_all(open_recording([plain])), key=lambda m: m[1])
    # In a folder beside its metadata.yaml, the same.
    bag = tmp_path / 'bag'
    write_messages(bag, 'mcap', written[:300])
    (mcap,) = bag.glob('*.mcap')
    _mcap_file(mcap, written[:300], '', profile='')
    assert needs_salvage(bag)
    recording = open_recording([bag])
    assert recording.notes == [] and len(read_all(recording)) == 300


def unindexed_mcap(path, messages, **layout):
    """Write ``(topic, receive time, bytes)`` in this order with the mcap library's Writer."""
    from crb_stability.recording import serializer
    store, _ = serializer('mcap')
    definition = store.generate_msgdef('sensor_msgs/msg/JointState')[0].encode()
    with open(path, 'wb') as f:
        writer = McapWriter(f, **layout)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', definition)
        channels = {topic: writer.register_channel(topic, 'cdr', schema)
                    for topic in dict.fromkeys(m[0] for m in messages)}
        for sequence, (topic, when, data) in enumerate(messages):
            writer.add_message(channels[topic], log_time=when, data=data, publish_time=when,
                               sequence=sequence)
        writer.finish()
    return path


UNINDEXED = {
    'unchunked': {'use_chunking': False},
    'chunks without any index': {'index_types': IndexType.NONE, 'chunk_size': 4096},
    'chunk indexes without message indexes': {'index_types': IndexType.CHUNK,
                                              'chunk_size': 4096},
}


@pytest.mark.parametrize('layout', list(UNINDEXED))
def test_an_mcap_whose_messages_are_not_indexed_is_read_in_full_in_file_order(
        tmp_path, written, layout):
    # rosbags scanned the first two and refused a message received before the one written
    # before it ("Unindexed MCAP messages are not in timestamp order. Use an indexed file.",
    # rosbag2 writes in callback order); it read no message of the third, without a word.
    from crb_stability.recording.reader import open_recording
    from crb_stability.recording.salvage import _messages_indexed
    stepped = written[:100] + [written[101], written[100]] + written[102:]
    whole = unindexed_mcap(tmp_path / 'whole.mcap', stepped, **UNINDEXED[layout])
    halves = [unindexed_mcap(tmp_path / 'a.mcap', stepped[:600], **UNINDEXED[layout]),
              unindexed_mcap(tmp_path / 'b.mcap', stepped[600:], **UNINDEXED[layout])]
    indexed = unindexed_mcap(tmp_path / 'indexed.mcap', stepped, chunk_size=4096)
    assert not _messages_indexed(whole) and needs_salvage(whole)
    assert _messages_indexed(indexed) and not needs_salvage(indexed)
    for paths in ([whole], halves):
        recording = open_recording(paths)
        assert recording.notes == []
        assert read_all(recording) == stepped


def test_a_footer_that_is_none_or_a_summary_too_long_is_left_to_rosbags(
        tmp_path, written, monkeypatch):
    from crb_stability.recording import salvage
    path = unindexed_mcap(tmp_path / 'x.mcap', written[:50], index_types=IndexType.CHUNK)
    assert not salvage._messages_indexed(path)
    # Its summary is a few hundred bytes: one byte too many looked at is too long.
    data = path.read_bytes()
    footer = data[-len(MCAP_MAGIC) - salvage.FOOTER_BYTES:-len(MCAP_MAGIC)]
    start = int.from_bytes(footer[9:17], 'little')
    end = len(data) - len(MCAP_MAGIC) - salvage.FOOTER_BYTES
    monkeypatch.setattr(salvage, 'MAX_SUMMARY_BYTES', end - start - 1)
    assert salvage._messages_indexed(path)
    monkeypatch.setattr(salvage, 'MAX_SUMMARY_BYTES', end - start)
    assert not salvage._messages_indexed(path)
    # A footer of another opcode, or a summary start past the footer: not an MCAP to judge.
    for bad in (b'\x03' + footer[1:], footer[:9] + (end + 1).to_bytes(8, 'little') + footer[17:]):
        path.write_bytes(data[:end] + bad + MCAP_MAGIC)
        assert salvage._messages_indexed(path)
    # A file too short for a footer.
    path.write_bytes(MCAP_MAGIC + b'\x00' * (salvage.FOOTER_BYTES - 1) + MCAP_MAGIC)
    assert salvage._messages_indexed(path)


def chunk_index(indexes=True):
    """Return a ChunkIndex record: four uint64, its message index offsets (one or none), ..."""
    offsets = (10).to_bytes(4, 'little') + b'\x01\x00' + (99).to_bytes(8, 'little') \
        if indexes else (0).to_bytes(4, 'little')
    body = bytes(32) + offsets + bytes(8) + bytes(4) + bytes(16)
    return b'\x08' + len(body).to_bytes(8, 'little') + body


def summary_file(path, summary, start=None):
    """Write MCAP magic, ``summary`` (from ``start``), a footer pointing at it, the magic."""
    start = len(MCAP_MAGIC) if start is None else start
    footer = b'\x02' + (20).to_bytes(8, 'little') + start.to_bytes(8, 'little') + bytes(12)
    path.write_bytes(MCAP_MAGIC + summary + footer + MCAP_MAGIC)
    return path


def test_chunk_indexes_right_after_the_magic_are_read_to_the_summarys_end(tmp_path):
    from crb_stability.recording.salvage import _messages_indexed
    path = tmp_path / 'x.mcap'
    assert _messages_indexed(summary_file(path, chunk_index() + chunk_index()))
    assert not _messages_indexed(summary_file(path, chunk_index() + chunk_index(False)))
    # A last record of a bare header: a chunk index with nothing in it has no message index.
    assert not _messages_indexed(summary_file(path, chunk_index() + b'\x08' + bytes(8)))
    assert _messages_indexed(summary_file(path, chunk_index() + b'\x09' + bytes(8)))
    # No record at all between the magic and the footer, the shortest file with a footer.
    assert not _messages_indexed(summary_file(path, b''))
    assert not _messages_indexed(summary_file(path, b'', start=0))


def test_a_summary_without_chunk_indexes_or_none_is_no_index(tmp_path, written):
    from crb_stability.recording import salvage
    # A summary start of 0 (none), and one pointing at the footer itself (empty).
    path = unindexed_mcap(tmp_path / 'x.mcap', written[:50], chunk_size=4096)
    assert salvage._messages_indexed(path)
    data = path.read_bytes()
    end = len(data) - len(MCAP_MAGIC) - salvage.FOOTER_BYTES
    footer = data[end:end + salvage.FOOTER_BYTES]
    for start in (0, end):
        path.write_bytes(data[:end] + footer[:9] + start.to_bytes(8, 'little') + footer[17:]
                         + MCAP_MAGIC)
        assert not salvage._messages_indexed(path)


def test_a_cut_off_split_recordings_files_compressed_whole_are_read_too(tmp_path, written,
                                                                        monkeypatch):
    # rosbag2 --compression-mode file closes each split as name_k.mcap.zstd; the split being
    # written when the recorder stopped is a plain .mcap without its footer, and there is no
    # metadata.yaml. The closed splits were skipped without a word (451 of 2 000 joint states).
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.writer import CompressionFormat, CompressionMode
    from crb_stability.recording import serializer
    from crb_stability.recording.reader import open_recording
    import tempfile
    store, _ = serializer('mcap')
    copies = tmp_path / 'copies'
    copies.mkdir()
    monkeypatch.setattr(tempfile, 'tempdir', str(copies))      # where the copy goes
    bag = tmp_path / 'split'
    writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
    writer.open()
    connections = {}
    for topic, when, data in written[:700]:
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, 'sensor_msgs/msg/JointState',
                                                       typestore=store)
        writer.write(connections[topic], when, data)
    writer.close()
    (closed,) = bag.glob('*.mcap.zstd')
    closed.rename(bag / 'split_0.mcap.zstd')
    (bag / 'metadata.yaml').unlink()
    cut_mcap(bag / 'split_1.mcap', written[700:], fraction=0.7, chunk_size=1024)
    assert [p.name for p in storage_files(bag)] == ['split_0.mcap.zstd', 'split_1.mcap']
    recording = open_recording([bag])
    got = read_all(recording)
    assert got[:700] == written[:700]                  # the compressed split, whole
    assert 700 < len(got) < len(written)               # and the cut one up to where it ends
    assert 'split_1.mcap without its index' in recording.notes[0]['message']
    assert not list(copies.iterdir())                  # the decompressed copy is deleted


def test_a_file_compressed_whole_decompresses_within_its_cap(tmp_path):
    from crb_stability.errors import McapChunkError
    from crb_stability.recording import decompression
    zstd = decompression._zstd()
    source = tmp_path / 'big.mcap.zstd'
    source.write_bytes(zstd.compress(b'\0' * (3 << 20)))
    with open(tmp_path / 'out', 'wb') as target:
        assert decompression.decompress_file(source, target, 'big', cap=3 << 20) == 3 << 20
    with open(tmp_path / 'out', 'wb') as target, pytest.raises(McapChunkError, match='big: '):
        decompression.decompress_file(source, target, 'big', cap=(3 << 20) - 1)
    # Over several steps of 16 MiB (the decompressor holding output back between them).
    many = tmp_path / 'many.zstd'
    many.write_bytes(zstd.compress(bytes(range(256)) * (160 << 10)))    # 40 MiB
    with open(tmp_path / 'out', 'wb') as target:
        assert decompression.decompress_file(many, target, 'many') == 40 << 20
    assert (tmp_path / 'out').read_bytes() == bytes(range(256)) * (160 << 10)
    with open(tmp_path / 'out', 'wb') as target, pytest.raises(McapChunkError):
        decompression.decompress_file(many, target, 'many', cap=(40 << 20) - 1)
    # Cut inside its frame: what came before the cut.
    cut = tmp_path / 'cut.zstd'
    cut.write_bytes(zstd.compress(bytes(range(256)) * 4096)[:-50])
    with open(tmp_path / 'out', 'wb') as target:
        assert 0 <= decompression.decompress_file(cut, target, 'cut') < 256 * 4096


def test_a_compressed_split_that_is_no_zstd_or_too_big_is_one_line(tmp_path, monkeypatch):
    from crb_stability.recording import decompression
    from crb_stability.recording.reader import open_recording
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'run_0.mcap.zstd').write_bytes(b'not zstd at all')
    with pytest.raises(AnalysisError, match=r'run_0.mcap.zstd: cannot read the recording '
                                            r'\(not a whole zstd file: ZstdError: '):
        open_recording([bag])
    # A whole zstd file of something that is no MCAP: the same, naming the split.
    (bag / 'run_0.mcap.zstd').write_bytes(decompression._zstd().compress(b'no mcap' * 100))
    with pytest.raises(AnalysisError, match=r'run_0.mcap.zstd: cannot read the recording '
                                            r'\(.*not an MCAP file'):
        open_recording([bag])
    (bag / 'run_0.mcap.zstd').write_bytes(decompression._zstd().compress(b'\0' * 100_000))
    monkeypatch.setattr(decompression, 'MAX_FILE_BYTES', 50_000)
    with pytest.raises(AnalysisError, match=r'corrupt recording \(.*run_0.mcap.zstd: '
                                            r'decompresses to more than the 50000 bytes a '
                                            r'storage file may hold\)'):
        open_recording([bag])


# ---- recordings rosbag2 compressed, with their metadata ---------------------------------------


def write_all(writer, messages, store):
    """Open rosbags' ``writer``, write JointState ``messages`` (topic, time, data), close it."""
    writer.open()
    connections = {}
    for topic, when, data in messages:
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, 'sensor_msgs/msg/JointState',
                                                       typestore=store)
        writer.write(connections[topic], when, data)
    writer.close()


def compressed_recording(path, messages, mode, storage):
    """Write ``messages`` with rosbags' writer, compressed per ``mode`` (message / file)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.writer import CompressionFormat, CompressionMode
    from crb_stability.recording import serializer
    store, _ = serializer(storage)
    writer = Writer(path, version=9, storage_plugin=StoragePlugin[storage.upper()])
    writer.set_compression(CompressionMode[mode.upper()], CompressionFormat.ZSTD)
    write_all(writer, messages, store)
    return path


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
@pytest.mark.parametrize('mode', ['message', 'file'])
def test_a_recording_compressed_by_message_or_file_is_read_here_whole(tmp_path, written, mode,
                                                                      storage):
    # rosbags decompresses these without a limit; they are read here, within the caps, and
    # give the messages written, without a cut_off note.
    from crb_stability.recording.reader import open_recording
    from crb_stability.recording.salvage import compressed_by_rosbag2
    bag = compressed_recording(tmp_path / 'bag', written, mode, storage)
    assert compressed_by_rosbag2(bag)
    recording = open_recording([bag])
    assert isinstance(recording, SalvagedRecording) and recording.notes == []
    assert {c.topic: c.msgcount for c in recording.connections} == {
        '/joint_states': len(written) // 2, '/motor_states': len(written) // 2}
    got = read_all(recording)
    assert sorted(got, key=lambda m: (m[1], m[0])) == sorted(written, key=lambda m: (m[1], m[0]))


def test_the_compression_mode_is_read_from_the_metadata_as_rosbags_reads_it(tmp_path):
    from crb_stability.recording.salvage import compressed_by_rosbag2
    assert not compressed_by_rosbag2(tmp_path)                    # no metadata.yaml
    block = 'rosbag2_bagfile_information:\n'
    for text, compressed in ((block + "  compression_mode: ''\n", False),
                             (block + '  compression_mode: none\n', False),
                             (block + '  compression_mode: MESSAGE\n', True),
                             (block + '  compression_mode: "file"\n', True),
                             (block + "  compression_mode: 'FILE'\n", True),
                             (block + '  compression_mode:\n', False),
                             (block + '  compression_format: zstd\n  mode: file\n', False),
                             (block + '  other: 1\n# compression_mode: file\n', False),
                             (block + '  compression_mode: [file]\n', False),
                             ('other:\n  compression_mode: file\n', False),
                             # Flow style, a quoted key, an alias, a repeated key: rosbags'
                             # YAML loader reads each as compressed (the text search did not).
                             ('{rosbag2_bagfile_information: {version: 8, '
                              'compression_mode: message}}\n', True),
                             (block + '  "compression_mode": file\n', True),
                             ('mode: &m message\n' + block + '  compression_mode: *m\n', True),
                             (block + '  compression_mode: none\n  compression_mode: file\n',
                              True)):
        (tmp_path / 'metadata.yaml').write_text(text)
        assert compressed_by_rosbag2(tmp_path) == compressed, text[:60]
    # Bytes that are no UTF-8 before it (a custom_data field) do not hide it.
    (tmp_path / 'metadata.yaml').write_bytes(b'rosbag2_bagfile_information:\n  custom: \xff\xfe'
                                             b'\n  compression_mode: message\n')
    assert compressed_by_rosbag2(tmp_path)


@pytest.mark.parametrize('text, reason', [
    ('a: &a [x, x, x, x, x, x, x, x, x, x]\n' + ''.join(
        f'{chr(98 + k)}: &{chr(98 + k)} [' + ', '.join([f'*{chr(97 + k)}'] * 10) + ']\n'
        for k in range(8)) + 'rosbag2_bagfile_information:\n  topics: *i\n',
     ':1: more than 100000 values (its aliases expand them): not a rosbag2 metadata file'),
    ('rosbag2_bagfile_information: ' + '[' * 40 + ']' * 40 + '\n',
     ':1: nested deeper than 32 levels: not a rosbag2 metadata file'),
    ('rosbag2_bagfile_information: ' + '[' * 20_000 + ']' * 20_000 + '\n',
     ': nested too deep: not a rosbag2 metadata file'),
    ('rosbag2_bagfile_information: [\n',
     ":2: not a YAML file: expected the node content, but found '<stream end>': not a "
     'rosbag2 metadata file'),
])
def test_a_metadata_bomb_or_a_broken_metadata_is_one_line_before_rosbags_reads_it(
        tmp_path, written, text, reason):
    # A whole recording whose metadata.yaml is a 600-byte "billion laughs": rosbags' YAML
    # loader would expand it. (A recording cut off is read without its metadata.)
    from crb_stability.recording import open_recording
    bag = tmp_path / 'bag'
    write_messages(bag, 'mcap', written[:50])
    (bag / 'metadata.yaml').write_text(text)
    with pytest.raises(AnalysisError) as raised:
        open_recording([bag])
    assert str(raised.value) == f'{bag / "metadata.yaml"}{reason}'


@pytest.mark.parametrize('flow', [False, True])
def test_a_message_that_decompresses_past_its_cap_is_one_line_naming_its_file(
        tmp_path, written, monkeypatch, capsys, flow):
    # A message-compressed recording (its metadata says so) with one message a zstd bomb:
    # through rosbags, a 33 KB message of 1 GiB took the analyser to 2.2 GB. Here the cap
    # (256 MiB; 1 MiB for the test) ends it in one line. The messages are written compressed
    # by rosbags' writer without compression, and the metadata made to say it, in block or
    # flow style (a text search had missed the flow style's mode, and rosbags decompressed
    # the bomb without a cap).
    from crb_stability.analyze.cli import main
    from crb_stability.recording import decompression
    zstd = decompression._zstd()
    messages = [(t, w, zstd.compress(bytes(d))) for t, w, d in written]
    k = next(i for i in range(600, len(messages)) if messages[i][0] == '/joint_states')
    messages[k] = (messages[k][0], messages[k][1], zstd.compress(bytes(4 << 20)))
    bag = tmp_path / 'bomb'
    write_messages(bag, 'mcap', messages)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())
    info['rosbag2_bagfile_information'].update(compression_format='zstd',
                                               compression_mode='message')
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(info, default_flow_style=flow))
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', 1 << 20)
    assert main([str(bag), '--out', str(tmp_path / 'out'), '-p',
                 'deflection_source:=torque_sensor']) == 1
    (storage,) = bag.glob('*.mcap')
    assert capsys.readouterr().err == (
        f'stability_analyze: {storage}: corrupt recording (a message decompresses to more '
        f'than the {1 << 20} bytes a message may hold)\n')
    # Under the cap, the same recording is read whole.
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', 8 << 20)
    assert main([str(bag), '--out', str(tmp_path / 'out2'), '-p',
                 'deflection_source:=torque_sensor']) == 0


# ---- ROS 1 bags' compressed chunks -----------------------------------------------------------


def ros1_bag(path, messages, compression, chunk_threshold=1 << 16):
    """Write ROS 1 ``messages`` with rosbags' rosbag1 writer, its chunks compressed so."""
    from rosbags.rosbag1 import Writer
    from crb_stability.recording import serializer
    store, _ = serializer('ros1')
    writer = Writer(path)
    if compression != 'none':
        writer.set_compression(Writer.CompressionFormat[compression.upper()])
    writer.chunk_threshold = chunk_threshold
    write_all(writer, messages, store)
    return path


@pytest.fixture(scope='module')
def ros1_messages():
    """Return 1 200 ROS 1 joint states at 200 Hz (receive order)."""
    from crb_stability.recording import serializer
    _, serialize = serializer('ros1')
    names = [f'joint_{i}' for i in range(1, 7)]
    stamps = 10 ** 18 + 5 * 10 ** 6 * np.arange(1200)
    return [('/joint_states', int(t) + 10 ** 5,
             serialize(int(t), names, [0.01 * k] * 6, [0.0] * 6, [0.5] * 6))
            for k, t in enumerate(stamps)]


@pytest.mark.parametrize('compression', ['bz2', 'lz4'])
def test_a_ros1_bags_compressed_chunks_are_read_within_their_claims(tmp_path, ros1_messages,
                                                                    compression, monkeypatch):
    # rosbags decompresses a ROS 1 chunk without a limit. Within its header's size: read as
    # written; a chunk that claims more than the cap is refused before anything is read.
    from crb_stability.recording import decompression
    from crb_stability.recording.reader import open_recording
    bag = ros1_bag(tmp_path / 'run.bag', ros1_messages, compression)
    recording = open_recording([bag])
    got = read_all(recording)
    assert [(t, w, bytes(d)) for t, w, d in got] == [
        (t, w, bytes(d)) for t, w, d in ros1_messages]
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', 1 << 10)
    with pytest.raises(AnalysisError, match=rf'corrupt recording \({bag}: the chunk at byte '
                                            r'\d+ claims \d+ bytes, more than the 1024 a '
                                            r'chunk may hold\)'):
        open_recording([bag])
    # The claim is the decompressed size: a cap between it and the compressed size refuses.
    stored, claimed = ros1_chunk_sizes(bag)
    assert max(stored) < max(claimed)
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', (max(stored) + max(claimed)) // 2)
    with pytest.raises(AnalysisError, match='a chunk may hold'):
        open_recording([bag])


def ros1_chunk_sizes(bag):
    """Return each chunk's stored and claimed (decompressed) size, read with rosbags."""
    from rosbags.rosbag1 import Reader
    from rosbags.rosbag1.reader import Header, RecordType
    with Reader(bag) as reader:
        stored, claimed = [], []
        for position, chunk in reader.chunks.items():
            reader.bio.seek(position)
            claimed.append(Header.read(reader.bio, RecordType.CHUNK).get_uint32('size'))
            stored.append(chunk.datasize)
    return stored, claimed


def test_an_uncompressed_ros1_chunk_may_be_as_large_as_the_cap(tmp_path, ros1_messages,
                                                               monkeypatch):
    from crb_stability.recording import decompression
    from crb_stability.recording.reader import open_recording
    bag = ros1_bag(tmp_path / 'run.bag', ros1_messages, 'none')
    stored, claimed = ros1_chunk_sizes(bag)
    assert stored == claimed
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', max(claimed))
    assert len(read_all(open_recording([bag]))) == len(ros1_messages)
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', max(claimed) - 1)
    with pytest.raises(AnalysisError, match='a chunk may hold'):
        open_recording([bag])


def test_a_ros1_chunk_that_inflates_past_its_claim_is_refused_when_read(tmp_path, ros1_messages):
    # The chunk header's size is made to claim 1 000 bytes less than its records: what
    # rosbags would have decompressed whole is cut at the claim, and the file refused.
    from crb_stability.errors import McapChunkError
    from crb_stability.recording.reader import open_recording
    bag = ros1_bag(tmp_path / 'run.bag', ros1_messages, 'bz2', chunk_threshold=1 << 30)
    data = bytearray(bag.read_bytes())
    at = data.index(b'size=') + len(b'size=')
    claimed = int.from_bytes(data[at:at + 4], 'little')
    data[at:at + 4] = (claimed - 1000).to_bytes(4, 'little')
    bag.write_bytes(bytes(data))
    recording = open_recording([bag])
    with pytest.raises(McapChunkError, match=rf'{bag}: the chunk at byte \d+: '
                                             rf'{claimed - 999} bytes or more, its header says '
                                             rf'{claimed - 1000}'):
        read_all(recording)
