"""The CDR codec against serializers not ours: rclpy's (needs no rclpy.init) and rosbags'."""

from crb_stability.serde import (encode_diagnostic_array, encode_float64_multi_array,
                                 encode_keyed_statuses,
                                 JointStateDecoder, MalformedMessage, MAX_LAYOUTS, MAX_NAMES,
                                 MAX_SLACK,
                                 parse_joint_state, ros1_joint_state_to_cdr)
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from rosbags.typesys import get_typestore, Stores

ROS2 = get_typestore(Stores.ROS2_JAZZY)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
JOINT_STATE = 'sensor_msgs/msg/JointState'


def _rosbags_message(store, stamp_ns, names, position, velocity, effort, frame_id='', ros1=False):
    types = store.types
    sec, nanosec = divmod(stamp_ns, 10 ** 9)
    stamp = types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)
    header = (types['std_msgs/msg/Header'](seq=7, stamp=stamp, frame_id=frame_id) if ros1
              else types['std_msgs/msg/Header'](stamp=stamp, frame_id=frame_id))
    return types[JOINT_STATE](header=header, name=list(names),
                              position=np.asarray(position, dtype=float),
                              velocity=np.asarray(velocity, dtype=float),
                              effort=np.asarray(effort, dtype=float))


def _random_fields(rng):
    n = int(rng.integers(0, 8))
    names = [''.join(rng.choice(list('abcjoint_123é'), int(rng.integers(1, 12))))
             for _ in range(n)]
    sizes = [n if rng.random() < 0.7 else int(rng.integers(0, 9)) for _ in range(3)]
    arrays = [rng.normal(0.0, 10.0, size) for size in sizes]
    stamp = int(rng.integers(0, 2 ** 31 - 1)) * 10 ** 9 + int(rng.integers(0, 10 ** 9))
    frame = ''.join(rng.choice(list('base_link'), int(rng.integers(0, 9))))
    return stamp, names, *arrays, frame


def _check_batch(decoded, fields):
    assert not decoded.malformed.any(), decoded.errors
    seen = 0
    for group in decoded.groups:
        for row, i in enumerate(group.index):
            stamp, names, position, velocity, effort, _ = fields[i]
            assert group.names == tuple(names)
            assert decoded.stamp_ns[i] == stamp
            np.testing.assert_array_equal(group.position[row], position)
            np.testing.assert_array_equal(group.velocity[row], velocity)
            np.testing.assert_array_equal(group.effort[row], effort)
            seen += 1
    assert seen == len(fields)


@pytest.mark.parametrize('serializer', ['rclpy', 'rosbags_cdr', 'rosbags_ros1'])
def test_joint_states_of_any_shape_decode_as_serialized(serializer):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    rng = np.random.default_rng(3)
    fields = [_random_fields(rng) for _ in range(300)]
    # Repeat some messages with new numbers: the template path, not only the field parser.
    fields += [(f[0] + 1, f[1], *(a + 1.0 for a in f[2:5]), f[5]) for f in fields[:100]]
    blobs = []
    for stamp, names, position, velocity, effort, frame in fields:
        if serializer == 'rclpy':
            msg = JointState(name=names, position=list(position), velocity=list(velocity),
                             effort=list(effort))
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10 ** 9)
            msg.header.frame_id = frame
            blobs.append(serialize_message(msg))
        elif serializer == 'rosbags_cdr':
            blobs.append(ROS2.serialize_cdr(_rosbags_message(
                ROS2, stamp, names, position, velocity, effort, frame), JOINT_STATE))
        else:
            blobs.append(ROS1.serialize_ros1(_rosbags_message(
                ROS1, stamp, names, position, velocity, effort, frame, ros1=True), JOINT_STATE))
    ros1 = serializer == 'rosbags_ros1'
    decoder = JointStateDecoder(ros1=ros1)
    _check_batch(decoder.decode(blobs), fields)
    # One message at a time (the live node's path), and the field-by-field parser.
    for blob, field in zip(blobs, fields):
        _check_batch(decoder.decode([blob]), [field])
        stamp, names, position, velocity, effort = parse_joint_state(blob, ros1=ros1)
        assert (stamp, names) == (field[0], tuple(field[1]))
        np.testing.assert_array_equal(position, field[2])


def test_messages_of_one_length_but_other_names_are_told_apart():
    a = ROS2.serialize_cdr(_rosbags_message(ROS2, 5, ['joint_1', 'joint_2'], [1.0, 2.0],
                                            [3.0, 4.0], []), JOINT_STATE)
    b = ROS2.serialize_cdr(_rosbags_message(ROS2, 6, ['joint_2', 'joint_1'], [5.0, 6.0],
                                            [7.0, 8.0], []), JOINT_STATE)
    assert len(a) == len(b)
    decoded = JointStateDecoder().decode([a, b, a])
    by_names = {g.names: g for g in decoded.groups}
    assert set(by_names) == {('joint_1', 'joint_2'), ('joint_2', 'joint_1')}
    np.testing.assert_array_equal(by_names[('joint_2', 'joint_1')].position, [[5.0, 6.0]])
    np.testing.assert_array_equal(by_names[('joint_1', 'joint_2')].index, [0, 2])


def _valid_blob():
    message = _rosbags_message(ROS2, 123, ['a', 'bb'], [1.0, 2.0], [3.0], [4.0, 5.0], 'base')
    return bytes(ROS2.serialize_cdr(message, JOINT_STATE))


def test_every_truncation_is_malformed_and_nothing_raises():
    blob = _valid_blob()
    cut = [blob[:size] for size in range(len(blob))]
    decoded = JointStateDecoder().decode(cut + [blob])
    assert decoded.malformed.tolist() == [True] * len(cut) + [False]
    assert set(decoded.errors) == set(range(len(cut)))
    for size in range(len(blob)):
        with pytest.raises(MalformedMessage):
            parse_joint_state(blob[:size])


def test_slack_after_the_message_is_accepted_up_to_the_limit():
    blob = _valid_blob()
    decoded = JointStateDecoder().decode([blob + b'\0' * MAX_SLACK,
                                          blob + b'\0' * (MAX_SLACK + 1)])
    assert decoded.malformed.tolist() == [False, True]
    assert 'bytes after the message' in decoded.errors[1]
    # ROS 1 serialization has no slack.
    ros1 = bytes(ROS1.serialize_ros1(_rosbags_message(ROS1, 1, ['a'], [1.0], [], [],
                                                      ros1=True), JOINT_STATE))
    assert JointStateDecoder(ros1=True).decode([ros1, ros1 + b'\0']).malformed.tolist() == \
        [False, True]


def test_big_endian_and_foreign_bytes_are_malformed():
    blob = _valid_blob()
    decoded = JointStateDecoder().decode([b'\x00\x00' + blob[2:], b'', b'\xff' * 40])
    assert decoded.malformed.all()
    assert 'encapsulation' in decoded.errors[0]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 200), st.integers(0, 255)), max_size=6),
       st.integers(0, 3))
def test_corrupted_bytes_never_raise_and_agree_with_the_field_parser(flips, learned):
    blob = bytearray(_valid_blob())
    for position, value in flips:
        if position < len(blob):
            blob[position] = value
    decoder = JointStateDecoder()
    # Teach the decoder the valid layout first: a corrupted copy must not pass as it.
    decoder.decode([_valid_blob()] * learned)
    decoded = decoder.decode([bytes(blob)])
    try:
        stamp, names, position, velocity, effort = parse_joint_state(bytes(blob))
    except MalformedMessage:
        assert decoded.malformed[0]
        return
    assert not decoded.malformed[0]
    group, = decoded.groups
    assert group.names == names and decoded.stamp_ns[0] == stamp
    np.testing.assert_array_equal(group.position[0], position)
    np.testing.assert_array_equal(group.velocity[0], velocity)
    np.testing.assert_array_equal(group.effort[0], effort)


def test_a_flood_of_layouts_keeps_the_cache_bounded():
    decoder = JointStateDecoder()
    blobs = [ROS2.serialize_cdr(_rosbags_message(ROS2, k, [f'j{k}'], [float(k)], [], []),
                                JOINT_STATE) for k in range(3 * MAX_LAYOUTS)]
    decoded = decoder.decode(blobs)
    assert not decoded.malformed.any() and decoded.malformed.dtype == bool
    assert sum(len(v) for v in decoder._layouts.values()) <= MAX_LAYOUTS
    assert [g.names for g in decoded.groups] == [(f'j{k}',) for k in range(3 * MAX_LAYOUTS)]
    # The cache is emptied when it holds MAX_LAYOUTS and one more is learned.
    counted = JointStateDecoder()
    counted.decode(blobs[:MAX_LAYOUTS])
    assert sum(len(v) for v in counted._layouts.values()) == MAX_LAYOUTS
    counted.decode(blobs[MAX_LAYOUTS:MAX_LAYOUTS + 1])
    assert sum(len(v) for v in counted._layouts.values()) == 1


def test_a_flood_of_distinct_large_layouts_keeps_the_cache_bounded_in_bytes():
    # 274 messages of 480 KB, each with names of its own, had taken a monitor from 140 MB to
    # about 1 GB, held afterwards: 64 layouts each about 30 times its message.
    from crb_stability.monitor import Layouts
    from crb_stability.monitor.layouts import MAX_LAYOUT_BYTES as NAMES_BYTES
    from crb_stability.monitor.rules import InputCounts
    from crb_stability.serde.joint_state import MAX_LAYOUT_BYTES
    decoder = JointStateDecoder()
    layouts = Layouts([f'joint_{j}' for j in range(6)], InputCounts())
    held = []
    for k in range(24):
        # As many names as a JointState may have (MAX_NAMES), long ones: 1 MB a message.
        names = [f'n{k}_{i}_' + 'x' * 1000 for i in range(1023)] + ['joint_1']
        blob = ROS2.serialize_cdr(_rosbags_message(ROS2, k, names, np.zeros(len(names)), [],
                                                   []), JOINT_STATE)
        decoded = decoder.decode([blob])
        group, = decoded.groups
        assert group.names == tuple(names) and group.position.shape == (1, len(names))
        layouts.layout(group.names)
        held.append(decoder.layout_bytes)
        assert decoder.layout_bytes <= MAX_LAYOUT_BYTES and layouts._held <= NAMES_BYTES
    assert min(held) < max(held) and max(held) > MAX_LAYOUT_BYTES / 2    # it did start over
    assert sum(len(v) for v in decoder._layouts.values()) < 24


def test_a_known_layout_is_learned_once():
    """Stamps, numbers, the CDR options and ROS 1's seq vary within one layout."""
    blob = _valid_blob()
    decoder = JointStateDecoder()
    options = bytearray(blob)
    options[2] = 1                     # encapsulation options: not part of the layout
    for batch in ([blob] * 20, [blob] * 20, [blob], [blob] * 3, [bytes(options)] * 2):
        decoded = decoder.decode(batch)
        assert decoded.malformed.dtype == bool and not decoded.malformed.any()
        assert sum(len(v) for v in decoder._layouts.values()) == 1
    # The encapsulation kind is: big-endian CDR (01 00 → 00 00 here) never matches the layout.
    kind = bytearray(blob)
    kind[1] = 0
    assert decoder.decode([blob, bytes(kind)]).malformed.tolist() == [False, True]
    assert decoder.decode([bytes(kind)] * 2).malformed.tolist() == [True, True]
    ros1 = JointStateDecoder(ros1=True)
    types = ROS1.types
    for batch in range(3):
        messages = []
        for seq in range(10 * batch, 10 * batch + 10):
            header = types['std_msgs/msg/Header'](
                seq=seq, stamp=types['builtin_interfaces/msg/Time'](sec=seq, nanosec=0),
                frame_id='')
            messages.append(bytes(ROS1.serialize_ros1(types[JOINT_STATE](
                header=header, name=['a'], position=np.array([float(seq)]),
                velocity=np.zeros(0), effort=np.zeros(0)), JOINT_STATE)))
        decoded = ros1.decode(messages)
        assert decoded.stamp_ns.tolist() == [10 ** 9 * s for s in range(10 * batch,
                                                                        10 * batch + 10)]
        assert sum(len(v) for v in ros1._layouts.values()) == 1


def test_the_caches_of_the_encoder_are_bounded():
    from crb_stability.serde import encode as cdr
    from uuid import uuid4
    for k in range(5000):          # scores are new strings every time: more than the bound
        cdr.encode_diagnostic_array(k, [(0, 'j', '', '', [('score', f'{uuid4().hex}')])])
    assert len(cdr._STRINGS) == 4096
    for k in range(100):           # a label per topic: more than the bound, also kept bounded
        cdr.encode_float64_multi_array([1.0], f'{uuid4().hex}')
    assert len(cdr._MULTI_ARRAY_HEADS) == 64


def _rosbags_array(stamp_ns, statuses, frame_id=''):
    types = ROS2.types
    sec, nanosec = divmod(stamp_ns, 10 ** 9)
    return bytes(ROS2.serialize_cdr(types['diagnostic_msgs/msg/DiagnosticArray'](
        header=types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
            frame_id=frame_id),
        status=[types['diagnostic_msgs/msg/DiagnosticStatus'](
            level=lv, name=n, message=m, hardware_id=h,
            values=[types['diagnostic_msgs/msg/KeyValue'](key=k, value=v) for k, v in kv])
            for lv, n, m, h, kv in statuses]), 'diagnostic_msgs/msg/DiagnosticArray'))


def test_keyed_statuses_encode_as_rosbags_at_every_alignment():
    from uuid import uuid4
    fresh = uuid4().hex                       # strings the encoder has not cached yet
    for shift in range(4):
        keys = tuple(f'k{"é" * shift}' + 'y' * c for c in range(3))
        names = [f'n{fresh[:j]}' for j in range(5)]
        messages = ['m' * ((j + shift) % 5) for j in range(5)]
        columns = [[f'{fresh[:(j + c + shift) % 7]}v' for j in range(5)] for c in range(3)]
        levels = [j % 4 for j in range(5)]
        hardware_id = 'h' * shift
        statuses = [(levels[j], names[j], messages[j], hardware_id,
                     [(keys[c], columns[c][j]) for c in range(3)]) for j in range(5)]
        for frame in ('', 'ab'):
            stamp = 1_797_000_000_123_456_789 + shift
            encoded = encode_keyed_statuses(stamp, levels, names, messages, hardware_id, keys,
                                            columns, frame)
            assert encoded == _rosbags_array(stamp, statuses, frame)
            assert encoded == encode_diagnostic_array(stamp, statuses, frame)


def test_diagnostic_array_encodes_what_rclpy_and_rosbags_decode():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.serialization import deserialize_message, serialize_message
    from uuid import uuid4
    # Strings never encoded before (the encoder caches them) and of every length modulo 4.
    fresh = uuid4().hex
    statuses = [(level, f'joint_{level}é{fresh[:level]}', 'm' * level, 'ABB CRB 15000',
                 [('grade', 'low'), ('score', repr(0.1 * level)), ('', 'x' * level + fresh)])
                for level in range(4)] + [(0, '', '', '', [])]
    encoded = encode_diagnostic_array(1_797_000_000_123_456_789, statuses, frame_id='f')
    # Byte for byte rosbags' serialization (zeroed padding), before rclpy reads it.
    types = ROS2.types
    reference = types['diagnostic_msgs/msg/DiagnosticArray'](
        header=types['std_msgs/msg/Header'](stamp=types['builtin_interfaces/msg/Time'](
            sec=1_797_000_000, nanosec=123_456_789), frame_id='f'),
        status=[types['diagnostic_msgs/msg/DiagnosticStatus'](
            level=lv, name=n, message=m, hardware_id=h,
            values=[types['diagnostic_msgs/msg/KeyValue'](key=k, value=v) for k, v in kv])
            for lv, n, m, h, kv in statuses])
    assert encoded == bytes(ROS2.serialize_cdr(reference, 'diagnostic_msgs/msg/DiagnosticArray'))
    # Every alignment of what follows the header, and of the values after a hardware_id.
    varied = [(1, 'n', 'm', 'h' * k, [('key', 'v' * k)]) for k in range(4)]
    # A status without values amid others: the next level follows its count, aligned.
    bare = [(0, 'a', 'b', 'c', [('k', 'vv')]), (1, 'e', '', '', []), (2, 'x', 'y', 'z', [])]
    assert encode_diagnostic_array(5, bare) == encode_diagnostic_array(5, bare, frame_id='')
    for frame in ('', 'a', 'ab', 'abc'):
        for some in ([], statuses[1:3], varied, bare):
            assert encode_diagnostic_array(5, some, frame) == bytes(ROS2.serialize_cdr(
                types['diagnostic_msgs/msg/DiagnosticArray'](
                    header=types['std_msgs/msg/Header'](
                        stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=5),
                        frame_id=frame),
                    status=[types['diagnostic_msgs/msg/DiagnosticStatus'](
                        level=lv, name=n, message=m, hardware_id=h, values=[
                            types['diagnostic_msgs/msg/KeyValue'](key=k, value=v)
                            for k, v in kv]) for lv, n, m, h, kv in some]),
                'diagnostic_msgs/msg/DiagnosticArray'))
    expected = DiagnosticArray()
    expected.header.stamp.sec, expected.header.stamp.nanosec = 1_797_000_000, 123_456_789
    expected.header.frame_id = 'f'
    expected.status = [DiagnosticStatus(level=bytes([lv]), name=n, message=m, hardware_id=h,
                                        values=[KeyValue(key=k, value=v) for k, v in kv])
                       for lv, n, m, h, kv in statuses]
    assert deserialize_message(encoded, DiagnosticArray) == expected
    # Byte for byte as rclpy's, but for padding: rclpy leaves it uninitialised.
    reference = serialize_message(expected)
    assert len(encoded) == len(reference)
    decoded = ROS2.deserialize_cdr(encoded, 'diagnostic_msgs/msg/DiagnosticArray')
    assert [s.name for s in decoded.status] == [s[1] for s in statuses]
    assert [s.level for s in decoded.status] == [0, 1, 2, 3, 0]


def test_float64_multi_array_encodes_what_rclpy_decodes():
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray
    from uuid import uuid4
    data = [0.5, float('nan'), -1e300, 2.0]
    # Byte for byte rosbags' serialization (zeroed padding), before rclpy reads it: rclpy's
    # deserializer may hang on bytes that are not a message. Labels never encoded before (the
    # encoder keeps each label's header) and of every length modulo 8; integers as floats.
    types = ROS2.types
    fresh = uuid4().hex
    for values in (data, [], [1, 2, 3]):
        for label in ('joints', *(fresh[:k] for k in range(8))):
            expected = types['std_msgs/msg/Float64MultiArray'](
                layout=types['std_msgs/msg/MultiArrayLayout'](dim=[
                    types['std_msgs/msg/MultiArrayDimension'](label=label, size=len(values),
                                                              stride=len(values))],
                    data_offset=0), data=np.array(values, dtype=float))
            reference = bytes(ROS2.serialize_cdr(expected, 'std_msgs/msg/Float64MultiArray'))
            assert encode_float64_multi_array(values, label) == reference
            assert encode_float64_multi_array(values, label) == reference   # its header kept
    decoded = deserialize_message(encode_float64_multi_array(data, 'joints'), Float64MultiArray)
    np.testing.assert_array_equal(decoded.data, data)
    dim, = decoded.layout.dim
    assert (dim.label, dim.size, dim.stride, decoded.layout.data_offset) == ('joints', 4, 4, 0)
    empty = deserialize_message(encode_float64_multi_array([], 'joints'), Float64MultiArray)
    assert list(empty.data) == [] and empty.layout.dim[0].size == 0


def test_ros1_joint_states_convert_to_the_cdr_rosbags_writes():
    """header.seq dropped; zeroed padding, so the bytes equal rosbags' CDR exactly."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        stamp, names, position, velocity, effort, frame = _random_fields(rng)
        ros1 = ROS1.serialize_ros1(_rosbags_message(ROS1, stamp, names, position, velocity,
                                                    effort, frame, ros1=True), JOINT_STATE)
        expected = ROS2.serialize_cdr(_rosbags_message(ROS2, stamp, names, position, velocity,
                                                       effort, frame), JOINT_STATE)
        assert ros1_joint_state_to_cdr(ros1) == bytes(expected)
    with pytest.raises(MalformedMessage):
        ros1_joint_state_to_cdr(bytes(ros1)[:-1])


def test_malformed_messages_say_why_and_where():
    def why(data, ros1=False):
        with pytest.raises(MalformedMessage) as caught:
            parse_joint_state(data, ros1=ros1)
        return str(caught.value)

    blob = _valid_blob()
    assert why(b'') == 'not little-endian CDR (encapsulation header missing)'
    assert why(blob[:4]) == 'truncated at byte 4 of 4'           # the header alone
    assert why(blob[:12]) == 'truncated at byte 12 of 12'        # the stamp alone
    assert why(blob[:21]) == 'truncated at byte 24 of 21'        # cut right after frame_id
    names = bytearray(blob)
    names[24:28] = len(blob).to_bytes(4, 'little')               # as many names as bytes
    assert why(bytes(names)) == 'bad string of length 0 at byte 52'   # read on, not refused
    assert why(b'\x00\x00\x00\x00' + blob[4:]) == \
        'not little-endian CDR (encapsulation header 00000000)'
    assert why(blob[:11]) == 'truncated at byte 4 of 11'        # the stamp
    assert why(blob[:14]) == 'truncated at byte 12 of 14'       # frame_id's length
    # frame_id 'base': length 5 at byte 12; cut inside it, or without its NUL.
    assert why(blob[:19]) == 'bad string of length 5 at byte 12'
    no_nul = bytearray(blob)
    no_nul[20] = ord('x')
    assert why(bytes(no_nul)) == 'bad string of length 5 at byte 12'
    empty = bytearray(blob)
    empty[12:16] = (0).to_bytes(4, 'little')
    assert why(bytes(empty)) == 'bad string of length 0 at byte 12'
    latin = bytearray(blob)
    latin[16] = 0xE9                                             # 'é' in Latin-1
    assert why(bytes(latin)) == 'string at byte 16 is not UTF-8'
    many = bytearray(blob)
    many[24:28] = (len(blob) + 1).to_bytes(4, 'little')         # the name count
    assert why(bytes(many)) == (f'{len(blob) + 1} names in {len(blob)} bytes (at most '
                                f'{MAX_NAMES})')
    # More names than any arm has, each a byte: refused before one is read.
    crowd = ROS2.serialize_cdr(_rosbags_message(ROS2, 1, ['j'] * (MAX_NAMES + 1), [], [], []),
                               JOINT_STATE)
    assert why(bytes(crowd)) == (f'{MAX_NAMES + 1} names in {len(crowd)} bytes (at most '
                                 f'{MAX_NAMES})')
    full = ROS2.serialize_cdr(_rosbags_message(ROS2, 1, ['j'] * MAX_NAMES, [], [], []),
                              JOINT_STATE)
    assert len(parse_joint_state(bytes(full))[1]) == MAX_NAMES
    assert why(blob + b'\x00' * (MAX_SLACK + 1)) == f'{MAX_SLACK + 1} bytes after the message'
    # The position count (at 44; its values aligned to 8 from 52): more than there are bytes.
    overrun = bytearray(blob)
    overrun[44:48] = (9).to_bytes(4, 'little')
    assert why(bytes(overrun)) == f'9 values at byte 52 overrun {len(blob)} bytes'
    ros1 = bytes(ROS1.serialize_ros1(_rosbags_message(ROS1, 1, ['a'], [1.0], [], [],
                                                      ros1=True), JOINT_STATE))
    assert why(ros1 + b'\x00', ros1=True) == '1 bytes after the message'
    assert why(ros1[:6], ros1=True) == 'truncated at byte 4 of 6'


def test_a_few_messages_of_a_known_layout_decode_without_joining():
    """The live path (1 to 16 messages of one known layout) gives the general path's result."""
    blobs = [bytes(ROS2.serialize_cdr(_rosbags_message(
        ROS2, 10 ** 9 * k + 5, ['a', 'b'], [k, -k], [2.0 * k, 1.0], [0.5, 0.25 * k]),
        JOINT_STATE)) for k in range(40)]
    decoder = JointStateDecoder()
    general = decoder.decode(blobs[:17])                         # learns the layout
    for k in (1, 2, 16, 17):
        few = decoder.decode(blobs[20:20 + k])
        group, = few.groups
        assert few.stamp_ns.tolist() == [10 ** 9 * i + 5 for i in range(20, 20 + k)]
        assert few.stamp_ns.dtype == np.int64 and few.malformed.dtype == bool
        assert few.malformed.tolist() == [False] * k
        assert few.errors == {} and group.names == ('a', 'b')
        np.testing.assert_array_equal(group.index, np.arange(k))
        np.testing.assert_array_equal(group.position, [[i, -i] for i in range(20, 20 + k)])
        np.testing.assert_array_equal(group.velocity, [[2.0 * i, 1.0] for i in range(20, 20 + k)])
        np.testing.assert_array_equal(group.effort, [[0.5, 0.25 * i] for i in range(20, 20 + k)])
    assert len(general.groups) == 1
    # A known length but other bytes (another name), or a message of another length among
    # them: the general path sorts them out.
    other = ROS2.serialize_cdr(_rosbags_message(ROS2, 7, ['a', 'c'], [1.0, 2.0],
                                                [3.0, 4.0], [5.0, 6.0]), JOINT_STATE)
    mixed = decoder.decode([blobs[1], other, blobs[2] + b'\x00' * 8])
    assert [(g.names, g.index.tolist()) for g in mixed.groups] == [
        (('a', 'b'), [0]), (('a', 'c'), [1]), (('a', 'b'), [2])]   # slack: a layout of its own
    assert mixed.stamp_ns.tolist() == [10 ** 9 + 5, 7, 2 * 10 ** 9 + 5]
    assert JointStateDecoder().decode([]).groups == []


def test_messages_of_a_length_not_a_multiple_of_4_match_byte_by_byte():
    """A layout's bytes compare as words only when the length allows; else byte by byte."""
    def ros1(stamp, name):
        return bytes(ROS1.serialize_ros1(_rosbags_message(ROS1, stamp, [name], [], [], [],
                                                          ros1=True), JOINT_STATE))

    odd = [ros1(k, 'j') for k in range(20)]                   # ROS 1: no alignment
    assert len(odd[0]) % 4 != 0
    renamed = ros1(99, 'k')
    decoder = JointStateDecoder(ros1=True)
    decoded = decoder.decode(odd + [renamed])
    assert [g.names for g in decoded.groups] == [('j',), ('k',)]
    assert decoded.stamp_ns.tolist() == list(range(20)) + [99]
    layout, = [entry[0] for entry in decoder._layouts[len(odd[0])] if entry[0].names == ('j',)]
    assert layout.words is None
