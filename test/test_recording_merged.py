"""
Several rosbag2 recordings read as one (recording.merged), as rosbag2 writes them.

Recordings are written by rosbags' writer; a Humble one (sqlite3 schema 3: no message
definitions) and a ros2idl definition with ``#include`` lines, as rosbag2 stores it, are made
from it with sqlite3 itself. Expected values are the messages written, and the analysis of one
plain recording of the same messages.
"""

import json
from pathlib import Path
import sqlite3

from crb_stability.analyze.cli import main
from crb_stability.recording import open_writer, serializer, write_messages
from crb_stability.recording.merged import MergedRecordings
from crb_stability.recording.reader import open_recording
from mcap.writer import Writer as McapWriter
import pytest
from test_mcap_chunks import _stream_messages
from test_recording_salvage import write_all

NAMES = tuple(f'joint_{i}' for i in range(1, 7))
#: rosbag2's ros2idl for a type that includes another: what AnyReader cannot parse.
INCLUDING_IDL = """\
================================================================================
IDL: my_msgs/msg/Tagged
#include "std_msgs/msg/Header.idl"

module my_msgs {
  module msg {
    struct Tagged {
      std_msgs::msg::Header header;
    };
  };
};
"""


@pytest.fixture(scope='module')
def messages():
    """8 s at 100 Hz of joint states and motor states, in receive order."""
    return _stream_messages(8.0, 100.0)


def humble(path):
    """Make a rosbags-written sqlite3 recording as Humble writes it (schema 3); its file."""
    db3, = Path(path).glob('*.db3')
    with sqlite3.connect(db3) as connection:
        connection.execute('DROP TABLE message_definitions')
        connection.execute('UPDATE schema SET schema_version = 3')
    connection.close()
    return db3


def mcap_with_including_idl(path, messages):
    """Write a bare .mcap (the mcap library's Writer) whose /tagged topic has that IDL."""
    store, _ = serializer('mcap')
    definition = store.generate_msgdef('sensor_msgs/msg/JointState')[0]
    with open(path, 'wb') as f:
        writer = McapWriter(f)
        writer.start(profile='ros2', library='test')
        joint = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg',
                                       definition.encode())
        tagged = writer.register_schema('my_msgs/msg/Tagged', 'ros2idl', INCLUDING_IDL.encode())
        channels = {topic: writer.register_channel(topic, 'cdr', joint)
                    for topic in ('/joint_states', '/motor_states')}
        channels['/tagged'] = writer.register_channel('/tagged', 'cdr', tagged)
        for sequence, (topic, when, data) in enumerate(messages):
            writer.add_message(channels[topic], log_time=when, data=data, publish_time=when,
                               sequence=sequence)
        writer.finish()
    return path


def other_type_recordings(tmp_path, storage):
    """Write ``text`` and ``number``: one message each on /joint_states, String and Float64."""
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    paths = []
    for name, msgtype, message in (
            ('text', 'std_msgs/msg/String', store.types['std_msgs/msg/String'](data='a')),
            ('number', 'std_msgs/msg/Float64', store.types['std_msgs/msg/Float64'](data=1.0))):
        writer, add = open_writer(tmp_path / name, storage)
        writer.write(add('/joint_states', msgtype), 1, store.serialize_cdr(message, msgtype))
        writer.close()
        paths.append(tmp_path / name)
    return paths


def split(tmp_path, messages, parts, make=None):
    """Write ``messages`` in ``parts`` recordings by receive time; return their folders."""
    size = -(-len(messages) // parts)
    folders = []
    for k in range(parts):
        folder = tmp_path / f'part_{k}'
        write_messages(folder, 'sqlite3', messages[k * size:(k + 1) * size])
        if make is not None:
            make(folder)
        folders.append(folder)
    return folders


def read(paths, topics=None):
    reader = MergedRecordings(paths)
    reader.open()
    try:
        chosen = [c for c in reader.connections if topics is None or c.topic in topics]
        return reader, [(c.topic, when, data) for c, when, data in reader.messages(chosen)]
    finally:
        reader.close()


def test_humble_recordings_given_together_are_read_as_the_messages_written(tmp_path, messages):
    folders = split(tmp_path, messages, 3, humble)
    # Before: "AnyReaderError: Bag contains no type definitions", the folders and the files.
    for paths in (folders, [next(f.glob('*.db3')) for f in folders]):
        reader, got = read(paths)
        assert got == messages
        # (rosbags' end time is one past the last message's.)
        assert reader.start_time == messages[0][1] and reader.end_time == messages[-1][1] + 1
        recording = open_recording(paths)
        assert sum(1 for _ in recording.messages(recording.connections)) == len(messages)
        recording.close()


def test_an_idl_with_includes_on_any_topic_is_no_obstacle(tmp_path, messages):
    # Before: "AnyReaderError: Could not parse: ..." and the IDL in full.
    half = len(messages) // 2
    paths = [mcap_with_including_idl(tmp_path / 'a.mcap', messages[:half]),
             mcap_with_including_idl(tmp_path / 'b.mcap', messages[half:])]
    reader, got = read(paths, {'/joint_states'})
    assert got == [m for m in messages if m[0] == '/joint_states']
    assert reader.topics['/tagged'].msgtype == 'my_msgs/msg/Tagged'
    assert reader.topics['/tagged'].msgcount == 0
    recording = open_recording(paths)
    assert sum(1 for _ in recording.messages(recording.connections)) == len(messages)
    recording.close()


def test_the_analysis_of_split_humble_recordings_is_that_of_one_plain_recording(
        tmp_path, messages):
    write_messages(tmp_path / 'plain', 'mcap', messages)
    folders = split(tmp_path, messages, 3, humble)
    assert main([str(tmp_path / 'plain'), '--out', str(tmp_path / 'expected')]) == 0
    assert main([str(f) for f in folders] + ['--out', str(tmp_path / 'got')]) == 0
    for name in ('stability.csv', 'vibration.csv'):
        assert (tmp_path / 'got' / name).read_text() == \
            (tmp_path / 'expected' / name).read_text()
    summary = json.loads((tmp_path / 'got' / 'summary.json').read_text(encoding='utf-8'))
    assert summary['messages']['received_joint_states'] == len(messages) // 2
    assert summary['messages_listed'] == len(messages) and summary['messages_unread'] == 0


def test_messages_interleaved_across_recordings_come_in_time_order_ties_in_path_order(
        tmp_path, messages):
    # Even messages in one recording, odd in the other; then the same stamps in both.
    joint = [m for m in messages if m[0] == '/joint_states'][:40]
    write_messages(tmp_path / 'even', 'sqlite3', joint[::2])
    write_messages(tmp_path / 'odd', 'sqlite3', joint[1::2])
    _, got = read([tmp_path / 'odd', tmp_path / 'even'])
    assert got == joint
    write_messages(tmp_path / 'first', 'sqlite3', [(t, w, b'a' + d) for t, w, d in joint[:5]])
    write_messages(tmp_path / 'second', 'sqlite3', [(t, w, b'b' + d) for t, w, d in joint[:5]])
    _, tied = read([tmp_path / 'second', tmp_path / 'first'])
    assert [d[:1] for _, _, d in tied] == [b'b', b'a'] * 5


def test_topics_are_merged_and_connections_chosen_are_read_from_their_own_recording(
        tmp_path, messages):
    a, b = split(tmp_path, messages, 2)
    reader = MergedRecordings([a, b])
    reader.open()
    try:
        assert sorted(reader.topics) == ['/joint_states', '/motor_states']
        info = reader.topics['/joint_states']
        assert info.msgtype == 'sensor_msgs/msg/JointState'
        assert info.msgcount == len(messages) // 2
        assert len(info.connections) == 2 and len(reader.connections) == 4
        assert {c.topic for c in info.connections} == {'/joint_states'}
        # The second recording's joint states alone: one reader's connections.
        second = [c for c in reader.connections if c.topic == '/joint_states'][1]
        got = [(c.topic, when, data) for c, when, data in reader.messages([second])]
        assert got == [m for m in messages[len(messages) // 2:] if m[0] == '/joint_states']
        assert all(c is second for c, _, _ in reader.messages([second]))
        # No connections named: every message of every recording.
        assert [(c.topic, w, d) for c, w, d in reader.messages()] == messages
    finally:
        reader.close()


def test_a_topic_of_two_types_is_listed_with_the_first_recordings(tmp_path, messages):
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    first, = split(tmp_path, messages[:20], 1)
    writer, add = open_writer(tmp_path / 'numbers', 'sqlite3')
    writer.write(add('/joint_states', 'std_msgs/msg/Float64'), messages[0][1] + 5,
                 store.serialize_cdr(store.types['std_msgs/msg/Float64'](data=1.0),
                                     'std_msgs/msg/Float64'))
    writer.close()
    reader = MergedRecordings([first, tmp_path / 'numbers'])
    reader.open()
    try:
        info = reader.topics['/joint_states']
        joint = reader.readers[0].topics['/joint_states']
        assert info.msgtype == 'sensor_msgs/msg/JointState' and info.msgdef == joint.msgdef
        assert info.msgcount == 11
        assert [c.msgtype for c in info.connections] == ['sensor_msgs/msg/JointState',
                                                         'std_msgs/msg/Float64']
    finally:
        reader.close()


def test_a_recording_that_cannot_be_opened_closes_those_opened_before_it(tmp_path, messages):
    good, = split(tmp_path, messages[:20], 1)
    bad = tmp_path / 'bad'
    bad.mkdir()
    (bad / 'metadata.yaml').write_text('rosbag2_bagfile_information: [not, a, mapping]\n')
    reader = MergedRecordings([good, bad])
    with pytest.raises(Exception):
        reader.open()
    first = reader.readers[0]
    assert reader._opened == []
    with pytest.raises(Exception, match='not open'):
        list(first.messages())
    reader.close()                            # again: nothing left to close


def test_the_joint_states_of_a_topic_of_two_types_are_selected_and_the_rest_noted(
        tmp_path, messages):
    from crb_stability.errors import AnalysisError
    from crb_stability.recording import select_connections
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    first, = split(tmp_path, messages[:20], 1)
    writer, add = open_writer(tmp_path / 'numbers', 'sqlite3')
    number = store.serialize_cdr(store.types['std_msgs/msg/Float64'](data=1.0),
                                 'std_msgs/msg/Float64')
    for topic, count in (('/joint_states', 3), ('/numbers', 2)):
        connection = add(topic, 'std_msgs/msg/Float64')
        for k in range(count):
            writer.write(connection, messages[0][1] + k, number)
    writer.write(add('/joint_states', 'std_msgs/msg/String'), messages[0][1] + 9,
                 store.serialize_cdr(store.types['std_msgs/msg/String'](data='a'),
                                     'std_msgs/msg/String'))
    writer.close()
    recording = open_recording([first, tmp_path / 'numbers'])
    try:
        joints = select_connections(recording, '/joint_states')
        assert [c.msgtype for c in joints] == ['sensor_msgs/msg/JointState']
        assert recording.notes == [{'code': 'other_types', 'joints': [], 'message': (
            'topic /joint_states also carries std_msgs/msg/Float64, std_msgs/msg/String (4 '
            'message(s), not read): its sensor_msgs/msg/JointState messages are read')}]
        assert len(select_connections(recording, '/motor_states')) == 1
        assert len(recording.notes) == 1
        with pytest.raises(AnalysisError, match='^topic /numbers has type std_msgs/msg/Float64; '
                                                'expected sensor_msgs/msg/JointState$'):
            select_connections(recording, '/numbers')
        with pytest.raises(AnalysisError, match='^no topic /none in the recording; it has: '
                                                '/joint_states'):
            select_connections(recording, '/none')
    finally:
        recording.close()


def test_ros1_bags_are_merged_by_rosbags_and_a_topic_of_other_types_names_them_all(
        tmp_path, messages):
    from crb_stability.errors import AnalysisError
    from crb_stability.recording import select_connections
    _, serialize = serializer('ros1')
    joint = [(t, w, serialize(w, NAMES, [0.0] * 6, [0.0] * 6, [0.0] * 6))
             for t, w, _ in messages[:10] if t == '/joint_states']
    write_messages(tmp_path / 'a.bag', 'ros1', joint[:3])
    write_messages(tmp_path / 'b.bag', 'ros1', joint[3:])
    recording = open_recording([tmp_path / 'a.bag', tmp_path / 'b.bag'])
    assert [w for _, w, _ in recording.messages(recording.connections)] == [
        w for _, w, _ in joint]
    recording.close()
    recording = open_recording(other_type_recordings(tmp_path, 'sqlite3'))
    try:
        with pytest.raises(AnalysisError, match='^topic /joint_states has type '
                                                'std_msgs/msg/Float64, std_msgs/msg/String; '):
            select_connections(recording, '/joint_states')
    finally:
        recording.close()
    writer, _ = open_writer(tmp_path / 'empty', 'sqlite3')
    writer.close()
    recording = open_recording([tmp_path / 'empty', tmp_path / 'number'])
    try:
        with pytest.raises(AnalysisError, match=r'^no topic /x in the recording; it has: '
                                                r'/joint_states \(std_msgs/msg/Float64\)$'):
            select_connections(recording, '/x')
    finally:
        recording.close()
    recording = open_recording([tmp_path / 'empty', tmp_path / 'empty'])
    try:
        with pytest.raises(AnalysisError, match='; it has: no topics$'):
            select_connections(recording, '/x')
    finally:
        recording.close()


def test_a_bare_message_compressed_db3_is_read_as_its_folder_is(tmp_path, messages):
    # rosbag2 --compression-mode message says so in metadata.yaml alone. Before: the bare
    # .db3 (or its folder without the metadata) counted every message rejected_malformed.
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.writer import CompressionFormat, CompressionMode
    store, _ = serializer('sqlite3')
    writer = Writer(tmp_path / 'compressed', version=9, storage_plugin=StoragePlugin.SQLITE3)
    writer.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    write_all(writer, messages, store)
    db3, = (tmp_path / 'compressed').glob('*.db3')
    with sqlite3.connect(db3) as connection:
        stored, = connection.execute('SELECT data FROM messages LIMIT 1').fetchone()
    connection.close()
    assert stored[:4] == b'\x28\xb5\x2f\xfd'                      # zstd frames, each
    assert main([str(tmp_path / 'compressed'), '--out', str(tmp_path / 'folder')]) == 0
    assert main([str(db3), '--out', str(tmp_path / 'bare')]) == 0
    assert (tmp_path / 'bare' / 'stability.csv').read_text() == \
        (tmp_path / 'folder' / 'stability.csv').read_text()
    summary = json.loads((tmp_path / 'bare' / 'summary.json').read_text(encoding='utf-8'))
    assert summary['messages']['rejected_malformed'] == 0
    assert summary['messages']['accepted_joint_states'] == len(messages) // 2
    # Without its metadata, a folder is read as cut off: the same messages.
    (tmp_path / 'compressed' / 'metadata.yaml').unlink()
    recording = open_recording([tmp_path / 'compressed'])
    got = sorted(bytes(raw) for _, _, raw in recording.messages(recording.connections))
    recording.close()
    assert got == sorted(bytes(data) for _, _, data in messages)


def test_a_message_frame_is_expanded_within_its_bound_and_anything_else_passed_on(
        monkeypatch):
    from crb_stability.errors import AnalysisError
    from crb_stability.recording import decompression
    zstd = decompression._zstd()
    plain = b'\x00\x01\x00\x00' + bytes(range(200))
    frame = zstd.compress(plain)
    cut = frame[:-3]
    not_zstd = decompression.ZSTD_MAGIC + b'not a frame'
    got = list(decompression.expanded([('a', 1, frame), ('b', 2, plain), ('c', 3, cut),
                                       ('d', 4, not_zstd), ('e', 5, memoryview(frame))]))
    assert got == [('a', 1, plain), ('b', 2, plain), ('c', 3, cut), ('d', 4, not_zstd),
                   ('e', 5, plain)]
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', len(plain))
    assert list(decompression.expanded([('a', 1, frame)])) == [('a', 1, plain)]
    monkeypatch.setattr(decompression, 'MAX_CHUNK_BYTES', len(plain) - 1)
    with pytest.raises(AnalysisError, match=r'^corrupt recording \(a message decompresses to '
                                            rf'more than the {len(plain) - 1} bytes'):
        list(decompression.expanded([('a', 1, frame)]))


def test_one_recordings_messages_are_those_of_the_connections_asked_for(tmp_path, messages):
    folder, = split(tmp_path, messages, 1)
    recording = open_recording([folder])
    try:
        joint = [c for c in recording.connections if c.topic == '/joint_states']
        got = [(c.topic, when, bytes(data)) for c, when, data in recording.messages(joint)]
    finally:
        recording.close()
    assert got == [(t, w, bytes(d)) for t, w, d in messages if t == '/joint_states']
