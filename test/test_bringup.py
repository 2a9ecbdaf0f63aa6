"""bringup runs both nodes in one process; stability_view prints the live table."""

import pytest

pytestmark = pytest.mark.ros


def test_bringup_with_view_publishes_and_prints(start_node, listener):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    arrays = listener.subscribe(DiagnosticArray, 'stability')
    joints = listener.subscribe(JointState, 'joint_states')
    node = start_node('bringup', '--view')
    assert listener.spin_until(
        lambda: joints and arrays and all(s.level != b'\x03' for s in arrays[-1][1].status),
        20.0)
    listener.spin_for(1.0)
    assert node.stop() == 0, node.stderr      # Ctrl-C: a clean exit
    assert 'joint_1' in node.stdout and 'moment_of_inertia' in node.stdout
    # The table says what the paper's design means for the simulated arm, and how to stop.
    assert "Grades by the paper's Table 6 design" in node.stdout
    assert 'Ctrl-C stops' in node.stdout and ' s since the first array' in node.stdout
    assert "design: the paper's Table 6 (Mustary et al. 2023), as packaged" in node.stderr


def _array(stamp_ns, statuses):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    array = DiagnosticArray()
    array.header.stamp.sec, array.header.stamp.nanosec = divmod(stamp_ns, 10 ** 9)
    for name, level, message, values in statuses:
        array.status.append(DiagnosticStatus(
            level=bytes([level]), name=name, message=message,
            values=[KeyValue(key=k, value=v) for k, v in values]))
    return array


def test_the_table_says_why_a_joint_is_stale_and_what_to_do():
    from crb_stability.monitor import stale_reason
    from crb_stability.ros.view import format_table
    import math
    start = 1_700_000_000 * 10 ** 9
    never, lost = stale_reason(math.inf, math.nan, hint='unnamed'), stale_reason(2.5, math.nan)
    frozen = stale_reason(0.0, 3.0)
    array = _array(start + 12_345_000_000, [
        ('joint_1', 0, 'high stability (score 0.900)',
         [('grade', 'high'), ('score', '0.9'), ('acceleration', '1.5')]),
        ('joint_2', 3, never, [('grade', 'stale')]),
        ('joint_3', 3, lost, [('grade', 'stale')]),
        ('joint_4', 3, frozen, [('grade', 'stale')])])
    text = format_table(array, start, banner=('About the design.',)).splitlines()
    assert text[0] == 'About the design.' and text[1] == '' and text[2].startswith('joint')
    assert text[4].split()[:4] == ['joint_1', 'OK', 'high', '0.9']
    assert text[8:11] == [
        'joint_2 STALE: never named by a joint state -> no joint state has named this joint '
        'yet: check '
        'joint_names against the names on the joint states topic, and that something '
        'publishes there',
        'joint_3 STALE: no valid data for 2.50 s -> its joint states stopped or are rejected: '
        "the monitor's input status on /diagnostics (monitor_node: input) counts why",
        'joint_4 STALE: values frozen for 3.0 s while stamps advance -> the driver repeats old '
        'values while its stamps advance: check the driver and its link to the arm']
    assert text[-2] == ('grades: low = ERROR, medium = WARN, high = OK; what they mean: README, '
                        '"What the grades mean"')
    assert text[-1] == 't 12.3 s since the first array; Ctrl-C stops'
    # The stamp on request (show_stamp), and no banner: the table comes first.
    text = format_table(array, start, show_stamp=True).splitlines()
    assert text[0].startswith('joint')
    assert text[-1] == ('t 12.3 s since the first array (stamp 1700000012.345000000); '
                        'Ctrl-C stops')


def test_a_forged_array_stays_text_and_a_bad_number_is_one_line():
    # A forged score="abc" ended stability_view with a traceback; escape sequences in a name or
    # message reached the terminal raw (the window title was set, the screen cleared).
    from crb_stability.ros.view import format_table
    title, clear = '\x1b]0;pwned\x07', '\x1b[2J\x1b[H'
    array = _array(10 ** 18, [
        ('joint_1' + title, 0, 'high stability', [('grade', 'high'), ('score', 'abc')]),
        ('joint_2', 3, 'no valid data for 1.00 s' + clear + 'x' * 10_000,
         [('grade', 'stale' + clear)]),
        ('joint_3', 0, 'high stability', [('grade', 'high'), ('score', '0.9'),
                                          ('acceleration', 'nan'), ('index', '1e400')])])
    text = format_table(array)
    assert not any(ord(c) < 32 and c != '\n' or c == '\x7f' for c in text)
    lines = text.splitlines()
    assert lines[2].startswith('joint_1\\x1b]0;pwned\\x07')
    assert lines[2].split()[3] == '?'                           # the score column
    assert "joint_1\\x1b]0;pwned\\x07: score 'abc' is not a number" in lines
    assert sum('is not a number' in line for line in lines) == 1
    stale = next(line for line in lines if line.startswith('joint_2 STALE:'))
    assert '\\x1b[2J' in stale and len(stale) < 400
    assert lines[4].split()[3] == '0.9'


def test_a_view_period_that_would_stop_its_timer_is_one_error_line(start_node):
    node = start_node('view', '--ros-args', '-p', 'period:=1e-300')
    code, _, err = node.wait(30.0)
    assert code == 1
    assert err.strip().splitlines()[-1].endswith(
        "invalid parameter 'period': got 1e-300; expected a finite number [s], >= 0.01 and "
        '<= 3600')
    assert 'Traceback' not in err


def test_the_arguments_a_node_takes_are_those_inside_ros_args():
    from crb_stability.ros.node_support import non_ros_arguments
    assert non_ros_arguments(['sim_node']) == []
    assert non_ros_arguments(['sim_node', '--ros-args', '--params-file', 'f.yaml']) == []
    forgotten = non_ros_arguments(['sim_node', '--params-file', 'f.yaml'])
    assert forgotten == ['--params-file', 'f.yaml']
    assert non_ros_arguments(['bringup', '--view', '--ros-args', '-p', 'a:=1', '--', 'x',
                              '--ros-args', '-r', 'b:=c']) == ['--view', 'x']
    assert non_ros_arguments(['sim_node', '--', 'x']) == ['--', 'x']    # not in a ROS section


@pytest.mark.parametrize('module, args', [
    ('sim_node', ['--params-file', 'config/stiff_arm.yaml']),     # --ros-args forgotten
    ('monitor_node', ['-p', 'rate_hz:=5.0']),
    ('view', ['extra', '--ros-args', '-p', 'period:=1.0']),
])
def test_arguments_outside_ros_args_are_one_error_line_not_the_defaults(
        start_node, module, args):
    code, _, err = start_node(module, *args).wait(30.0)
    name = {'view': 'stability_view'}.get(module, module)
    extra = ' '.join(args[:args.index('--ros-args')] if '--ros-args' in args else args)
    assert code == 1 and 'Traceback' not in err
    line, = err.strip().splitlines()
    assert line.endswith(f'[{name}]: unrecognized arguments: {extra} (ROS arguments go after '
                         f'--ros-args, e.g. {name} --ros-args --params-file FILE)')


def test_bringup_with_a_missing_params_file_is_one_line(start_node, tmp_path):
    missing = tmp_path / 'missing.yaml'
    code, _, err = start_node('bringup', '--ros-args', '--params-file', str(missing)).wait(30.0)
    assert code == 1 and 'Traceback' not in err               # rclpy's parser had raised
    line, = err.strip().splitlines()
    assert line.endswith(f"[Errno 2] No such file or directory: '{missing}'")
