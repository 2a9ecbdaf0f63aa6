"""
An arm from its URDF (crb_stability.model.description) against closed forms, never itself.

- a planar 2-link arm of point masses: M_11, M_22, g and the RNEA torque in closed form
  (Spong, Hutchinson and Vidyasagar, *Robot Modeling and Control*, section 7.4.1, with
  the gravity of links turning in a vertical plane), a payload by the parallel-axis theorem;
- a 7-joint arm (the Franka Emika Panda) whose URDF bench/urdf_arms.py writes from published
  parameters: its kinematics and inertials as MuJoCo Menagerie's ``franka_emika_panda``
  carries them (Apache-2.0, after franka_description), checked against this file's own
  numpy forward kinematics: M_ii = sum over the links it moves of m |z x (c - o)|^2 +
  z^T R I R^T z, g_i = -sum m g . (z x (c - o)), and M(q) from the links' Jacobians.
"""

from pathlib import Path
import time

from bench.urdf_arms import (FINGER, FINGER_AT, FLANGE, HAND, joint as _joint, link as _link,
                             panda, PANDA_JOINTS, PANDA_LINKS, robot as _robot)
from crb_stability.errors import UrdfError
from crb_stability.model import ArmDescription, Payload, pose_modes, read_tree
from crb_stability.params import load_robot_params
import numpy as np
import pytest

G = 9.81
M1, M2, L1, C1, C2, TOOL = 2.0, 1.5, 1.0, 0.5, 0.4, 0.8


def planar(second='revolute', tool=TOOL):
    """Two links turning about y in the x-z plane; masses at C1 and C2 along each link."""
    return _robot(_link('base'), _link('l1', M1, (C1, 0, 0)), _link('l2', M2, (C2, 0, 0)),
                  _link('tool'), _joint('j1', 'base', 'l1', axis=(0, 1, 0)),
                  _joint('j2', 'l1', 'l2', second, xyz=(L1, 0, 0), axis=(0, 1, 0)),
                  _joint('t', 'l2', 'tool', 'fixed', xyz=(tool, 0, 0)))


def closed_form(q, dq, ddq):
    """Return M_11, M_22, g, tau of the planar arm (about y: a point at x goes to -z)."""
    q1, q2 = q
    m11 = M1 * C1 ** 2 + M2 * (L1 ** 2 + C2 ** 2 + 2 * L1 * C2 * np.cos(q2))
    m12 = M2 * (C2 ** 2 + L1 * C2 * np.cos(q2))
    m22 = M2 * C2 ** 2
    # V = sum m g z, z = -x sin(angle): g_i = dV/dq_i
    g1 = -(M1 * C1 + M2 * L1) * G * np.cos(q1) - M2 * C2 * G * np.cos(q1 + q2)
    g2 = -M2 * C2 * G * np.cos(q1 + q2)
    h = -M2 * L1 * C2 * np.sin(q2)
    tau1 = m11 * ddq[0] + m12 * ddq[1] + h * (2 * dq[0] * dq[1] + dq[1] ** 2) + g1
    tau2 = m12 * ddq[0] + m22 * ddq[1] - h * dq[0] ** 2 + g2
    return np.array([m11, m22]), np.array([g1, g2]), np.array([tau1, tau2])


POSES = np.array([[0.0, 0.0], [0.3, 0.7], [-1.2, 2.5], [2.0, -0.4]])


@pytest.mark.parametrize('second', ['revolute', 'continuous'])
def test_a_planar_two_link_arm_has_its_closed_form_inertia_gravity_and_torque(second):
    arm = ArmDescription.from_urdf(planar(second))
    assert arm.joint_names == ('j1', 'j2') and arm.tool_frame == 'tool'
    rng = np.random.default_rng(1)
    dq, ddq = rng.normal(size=(2, len(POSES), 2))
    inertia, gravity, torque = np.moveaxis(
        np.array([closed_form(q, v, a) for q, v, a in zip(POSES, dq, ddq)]), 1, 0)
    np.testing.assert_allclose(arm.moment_of_inertia(POSES), inertia, rtol=1e-12)
    np.testing.assert_allclose(arm.gravity_torque(POSES), gravity, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(arm.rigid_torque(POSES, dq, ddq), torque, rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(arm.rigid_torque(POSES, dq, ddq, gravity=False),
                               torque - gravity, rtol=1e-12, atol=1e-12)
    # The joint at 90 degrees holds nothing up: the links hang along gravity.
    np.testing.assert_allclose(arm.gravity_torque([np.pi / 2, 0.0]), 0.0, atol=1e-12)


def test_a_payload_adds_its_mass_at_its_distance_and_its_own_inertia():
    arm = ArmDescription.from_urdf(planar())
    mass, beyond, iyy = 3.0, 0.1, 0.02
    loaded = arm.with_payload(Payload(mass, (beyond, 0.0, 0.05), (0.01, 0, 0, iyy, 0, 0.03)))
    assert loaded.payload.mass == mass and arm.payload is None
    for q in POSES:
        # the payload's centre: along link 2 at TOOL + beyond, 0.05 off it along z (the axis
        # y is normal to both): r^2 from each axis by the parallel-axis theorem
        along, off = TOOL + beyond, 0.05
        r2_second = along ** 2 + off ** 2
        x = L1 + along * np.cos(q[1]) + off * np.sin(q[1])
        z = -along * np.sin(q[1]) + off * np.cos(q[1])
        r2_first = x ** 2 + z ** 2
        expected = closed_form(q, (0, 0), (0, 0))[0] + mass * np.array([r2_first, r2_second])
        np.testing.assert_allclose(loaded.moment_of_inertia(q), expected + iyy, rtol=1e-12)
    # A payload replaces the one before it; None takes it off.
    again = loaded.with_payload(Payload(mass, (beyond, 0.0, 0.05), (0.01, 0, 0, iyy, 0, 0.03)))
    np.testing.assert_allclose(again.moment_of_inertia(POSES), loaded.moment_of_inertia(POSES))
    np.testing.assert_allclose(loaded.with_payload(None).moment_of_inertia(POSES),
                               arm.moment_of_inertia(POSES), rtol=1e-15)
    # Its weight at the end of the arm: g gains m g times its horizontal lever arm.
    q = np.array([0.0, 0.0])
    lever = np.array([L1 + TOOL + beyond, TOOL + beyond])
    np.testing.assert_allclose(loaded.gravity_torque(q) - arm.gravity_torque(q),
                               -mass * G * lever, rtol=1e-12)


def test_the_results_keep_the_shape_of_the_poses_and_refuse_the_wrong_joints():
    arm = ArmDescription.from_urdf(planar())
    poses = np.zeros((3, 4, 2))
    assert arm.moment_of_inertia(poses).shape == (3, 4, 2)
    assert arm.gravity_torque(np.zeros(2)).shape == (2,)
    assert arm.rigid_torque(poses, 0.0, 0.0).shape == (3, 4, 2)
    with pytest.raises(ValueError, match=r'shape \(4, 3\).*the 2 joints of joint_names'):
        arm.moment_of_inertia(np.zeros((4, 3)))
    # A joint without a position (JSB's NaN) gives NaN where it matters, nothing raised.
    torque = arm.gravity_torque([np.nan, 0.0])
    assert np.all(np.isnan(torque))


def test_link_lengths_are_the_distances_from_each_axis_to_what_it_carries():
    assert ArmDescription.from_urdf(planar()).link_length.tolist() == [L1, TOOL]
    # A vertical axis, the next joint's origin on it (passed over), the one after off it by
    # 0.5 m; then a roll about the link with the tool on its axis: the radius of gyration of
    # what it turns, a point mass 0.07 m off the axis, is 0.07.
    arm = ArmDescription.from_urdf(_roll_arm())
    np.testing.assert_allclose(arm.link_length, [0.5, 0.5, 0.07], rtol=1e-12)


def _rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _rpy(roll, pitch, yaw):
    return _rotation((0, 0, 1), yaw) @ _rotation((0, 1, 0), pitch) @ _rotation((1, 0, 0), roll)


def _tensor(ixx, ixy, ixz, iyy, iyz, izz):
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def panda_bodies(q):
    """
    Return the Panda's joints (origin, axis in the world) and bodies (mass, centre, R I R^T).

    Each body with the index of the last joint that moves it; the fingers at 0 (closed).
    """
    rotation, position = np.eye(3), np.zeros(3)
    joints, bodies = [], [(0.629769, np.array([-0.041018, -0.00014, 0.049974]),
                           _tensor(0.00315, 0, 0.00015, 0.00388, 0, 0.004285), -1)]
    for k, ((xyz, rpy), (mass, com, inertia)) in enumerate(zip(PANDA_JOINTS, PANDA_LINKS)):
        position = position + rotation @ np.array(xyz)
        rotation = rotation @ _rpy(*rpy)
        joints.append((position.copy(), rotation[:, 2].copy()))
        rotation = rotation @ _rotation((0, 0, 1), q[k])
        bodies.append((mass, position + rotation @ np.array(com),
                       rotation @ _tensor(*inertia) @ rotation.T, k))
    position = position + rotation @ np.array([0, 0, FLANGE])
    rotation = rotation @ _rotation((0, 0, 1), -np.pi / 4)
    for mass, com, inertia in (HAND, FINGER, FINGER):
        at = np.zeros(3) if mass == HAND[0] else np.array([0, 0, FINGER_AT])
        bodies.append((mass, position + rotation @ (at + com),
                       rotation @ _tensor(*inertia) @ rotation.T, 6))
    return joints, bodies


def panda_by_hand(q):
    """Return M (7, 7) and g (7,) of the Panda at q from its bodies' Jacobians."""
    joints, bodies = panda_bodies(q)
    mass_matrix, gravity = np.zeros((7, 7)), np.zeros(7)
    for mass, center, inertia, last in bodies:
        linear, angular = np.zeros((3, 7)), np.zeros((3, 7))
        for i in range(last + 1):
            origin, axis = joints[i]
            linear[:, i] = np.cross(axis, center - origin)
            angular[:, i] = axis
        mass_matrix += mass * linear.T @ linear + angular.T @ inertia @ angular
        gravity -= mass * linear.T @ np.array([0, 0, -G])
    return mass_matrix, gravity


def test_a_seven_joint_arm_matches_its_inertia_and_gravity_summed_by_hand():
    arm = ArmDescription.from_urdf(panda())
    assert arm.joint_names == tuple(f'panda_joint{k}' for k in range(1, 8))
    assert arm.locked_joints == ('panda_finger_joint1', 'panda_finger_joint2')
    assert arm.tool_frame == 'panda_hand_tcp'
    rng = np.random.default_rng(7)
    poses = rng.uniform(-2.5, 2.5, size=(20, 7))
    by_hand = [panda_by_hand(q) for q in poses]
    np.testing.assert_allclose(arm.moment_of_inertia(poses),
                               [np.diag(m) for m, _ in by_hand], rtol=1e-10)
    np.testing.assert_allclose(arm.gravity_torque(poses), [g for _, g in by_hand],
                               rtol=1e-10, atol=1e-10)
    ddq = rng.normal(size=(20, 7))
    np.testing.assert_allclose(arm.rigid_torque(poses, 0.0, ddq),
                               [m @ a + g for (m, g), a in zip(by_hand, ddq)],
                               rtol=1e-10, atol=1e-10)
    # The inertia about an axis changes with the pose by a large factor: joint 1 (vertical)
    # between the arm folded and stretched out.
    inertia = arm.moment_of_inertia(rng.uniform(-2.5, 2.5, size=(500, 7)))
    assert inertia[:, 0].max() / inertia[:, 0].min() > 3
    # Link lengths from the joint origins: joint 1's next two lie on its axis (passed over),
    # the one after is 0.0825 m off; joint 4's next is 0.0825 m across and 0.384 m along.
    np.testing.assert_allclose(arm.link_length[:4], [0.0825, 0.316, 0.0825,
                                                     np.hypot(0.0825, 0.384)], rtol=1e-9)


def test_joint_names_choose_and_order_the_monitored_joints():
    text = panda()
    arm = ArmDescription.from_urdf(text, joint_names=['panda_joint7', 'panda_joint1'],
                                   tool_frame='panda_link8')
    assert arm.joint_names == ('panda_joint7', 'panda_joint1')
    assert arm.locked_joints[:5] == tuple(f'panda_joint{k}' for k in range(2, 7))
    poses = np.random.default_rng(3).uniform(-2, 2, size=(5, 2))
    full = np.zeros((5, 7))
    full[:, 6], full[:, 0] = poses[:, 0], poses[:, 1]
    expected = [np.diag(panda_by_hand(q)[0])[[6, 0]] for q in full]
    np.testing.assert_allclose(arm.moment_of_inertia(poses), expected, rtol=1e-10)


def test_light_links_are_named_and_frames_are_not():
    # l2: a body (a collision shape) without inertial; l3: one with a visual only; weight:
    # Gazebo's 1e-5 kg placeholder, a frame otherwise; tool: a frame.
    text = _robot(_link('base'), _link('l1', 2.0, (0.5, 0, 0)),
                  _link('l2').replace('</link>', '<collision/></link>'), _link('l3', shape=True),
                  _link('weight', 1e-5, (0.1, 0, 0)), _link('tool'),
                  _joint('j1', 'base', 'l1'), _joint('j2', 'l1', 'l2', xyz=(1, 0, 0)),
                  _joint('j3', 'l2', 'l3', xyz=(1, 0, 0)),
                  _joint('w', 'l3', 'weight', 'fixed'),
                  _joint('t', 'l3', 'tool', 'fixed', xyz=(0.2, 0, 0)))
    assert ArmDescription.from_urdf(text).light_links == ('l2', 'l3', 'weight')
    assert ArmDescription.from_urdf(text, joint_names=['j3']).light_links == ('l3', 'weight')


def _pair(joint_xml='', child_xml=''):
    """Return a URDF of links a, b and one continuous joint j, with extra XML in each."""
    return _robot(_link('a'), f'<link name="b">{child_xml}</link>',
                  '<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
                  f'{joint_xml}</joint>')


INERTIA = '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
BAD = [
    ('', 'empty: a URDF is the XML of one <robot> element'),
    ('<robot name="x"><link name="a"></robot>', 'not XML: mismatched tag: line 1, column 33'),
    ('<model/>', 'the root element is <model>, not <robot>'),
    ('<robot><link/></robot>', 'a <link> has no name'),
    (_robot(_link('a'), '<link name="a"/>'), "two links are named 'a'"),
    (_robot(_link('a'), '<joint type="fixed"/>'), 'a <joint> has no name'),
    (_robot(_link('a'), '<joint name="j" type="hinge"/>'),
     "joint 'j' has type 'hinge'; a URDF joint is one of revolute, continuous, prismatic, "
     'fixed, floating, planar'),
    (_robot(_link('a'), '<joint name="j" type="fixed"><parent link="a"/></joint>'),
     """joint 'j' has no <child link="..."/>"""),
    (_robot(_link('a'), '<joint name="j" type="fixed"><child link="a"/></joint>'),
     """joint 'j' has no <parent link="..."/>"""),
    (_robot(_link('a'), _joint('j', 'a', 'b')),
     "joint 'j': its child link 'b' is not a <link> of the URDF"),
    (_robot(_link('b'), _joint('j', 'a', 'b')),
     "joint 'j': its parent link 'a' is not a <link> of the URDF"),
    (_robot(_link('a'), _link('b'), _joint('j', 'a', 'b').replace('<limit', '<x')),
     "joint 'j' is revolute and has no <limit> (URDF requires one)"),
    (_robot(_link('a'), _link('b'), _joint('j', 'a', 'b', 'prismatic').replace(
        'effort="1" ', '')), """joint 'j': <limit effort="..."> needs 1 number, got None"""),
    (_robot(_link('a'), _link('b'), _joint('j', 'a', 'b').replace('velocity="1"',
                                                                  'velocity="fast"')),
     """joint 'j': <limit velocity="..."> needs 1 number, got 'fast'"""),
    (_pair('<limit lower="x"/>'), """joint 'j': <limit lower="..."> needs 1 number, got 'x'"""),
    (_pair('<origin xyz="1 2"/>'),
     """joint 'j': <origin xyz="..."> needs 3 numbers, got '1 2'"""),
    (_pair('<origin rpy="0 0 0 0"/>'),
     """joint 'j': <origin rpy="..."> needs 3 numbers, got '0 0 0 0'"""),
    (_pair('<axis xyz="x y z"/>'),
     """joint 'j': <axis xyz="..."> needs 3 numbers, got 'x y z'"""),
    (_pair('<dynamics friction="x"/>'),
     """joint 'j': <dynamics friction="..."> needs 1 number, got 'x'"""),
    (_pair(child_xml=f'<inertial><mass value="heavy"/>{INERTIA}</inertial>'),
     """link 'b': <mass value="..."> needs 1 number, got 'heavy'"""),
    (_pair(child_xml=f'<inertial>{INERTIA}</inertial>'),
     "link 'b': <inertial> has no <mass> (URDF requires one)"),
    (_pair(child_xml='<inertial><mass value="1"/></inertial>'),
     "link 'b': <inertial> has no <inertia> (URDF requires one)"),
    (_pair(child_xml='<inertial><mass value="1"/><inertia ixx="1"/></inertial>'),
     """link 'b': <inertia ixy="..."> needs 1 number, got None"""),
    (_pair(child_xml=f'<inertial><origin xyz="0 0"/><mass value="1"/>{INERTIA}</inertial>'),
     """link 'b': <origin xyz="..."> needs 3 numbers, got '0 0'"""),
    (_robot(_link('a'), _link('b'), _link('c'), _joint('j', 'a', 'b', 'continuous'),
            _joint('j', 'b', 'c', 'continuous')), "two joints are named 'j'"),
    (_pair('<limit upper="x"/>'), """joint 'j': <limit upper="..."> needs 1 number, got 'x'"""),
    (_pair('<dynamics damping="1 2"/>'),
     """joint 'j': <dynamics damping="..."> needs 1 number, got '1 2'"""),
    (_pair(child_xml=f'<inertial><origin rpy="0"/><mass value="1"/>{INERTIA}</inertial>'),
     """link 'b': <origin rpy="..."> needs 3 numbers, got '0'"""),
    (_pair(child_xml=f'<inertial><mass/>{INERTIA}</inertial>'),
     """link 'b': <mass value="..."> needs 1 number, got None"""),
    (_pair(child_xml=f'<inertial><mass value="0"/>{INERTIA}</inertial>'),
     'joint(s) j move no mass: every link they move has no <inertial>, a mass of 0, or its '
     'mass on the axis'),
    (_robot(_link('a'), _link('b'), _link('c'), _joint('j', 'a', 'b', 'continuous'),
            _joint('k', 'c', 'b', 'continuous')),
     "link 'b' is the child of two joints, 'j' and 'k'"),
    (_robot(_link('a'), _link('b'), _link('c'), _joint('j', 'a', 'b', 'continuous')),
     "the links must form one tree; its roots (links no joint has as child): ['a', 'c']"),
    (_robot(_link('a'), _link('b'), _joint('j', 'a', 'b', 'fixed')),
     'no revolute or continuous joint: nothing to monitor'),
    (_pair('<mimic/>'),
     'Pinocchio cannot build it (The XML stream does not contain a valid URDF model.); '
     "urdfdom's reason is on stderr"),
    (_pair(child_xml=f'<inertial><mass value="1"/>{INERTIA}</inertial>').replace(
        '<inertia ixx="1"', '<inertia ixx="0"').replace('iyy="1"', 'iyy="0"').replace(
        'izz="1"', 'izz="0"'),
     'joint(s) j move no mass: every link they move has no <inertial>, a mass of 0, or its '
     'mass on the axis'),
]


@pytest.mark.parametrize('text, error', BAD)
def test_a_urdf_that_cannot_be_an_arm_is_one_error_naming_what(text, error):
    with pytest.raises(UrdfError) as raised:
        ArmDescription.from_urdf(text, source='arm.urdf')
    line = ':1' if error.startswith('not XML') else ''
    assert str(raised.value) == f'arm.urdf{line}: {error}'
    assert raised.value.source == 'arm.urdf' and raised.value.reason == error
    with pytest.raises(UrdfError, match='^robot_description'):     # where it came from
        ArmDescription.from_urdf(text)


def test_a_transmissions_joints_are_not_the_arms():
    transmission = ('<transmission name="t"><joint name="j2"><hardwareInterface>x'
                    '</hardwareInterface></joint></transmission>')
    arm = ArmDescription.from_urdf(planar().replace('</robot>', transmission + '</robot>'))
    assert arm.joint_names == ('j1', 'j2')


def test_joint_names_and_tool_frames_the_urdf_lacks_are_named_with_what_it_has():
    text = planar()

    def error(**kwargs):
        with pytest.raises(UrdfError) as raised:
            ArmDescription.from_urdf(text, source='arm.urdf', **kwargs)
        return str(raised.value)

    assert error(joint_names=['j1', 'j9']) == (
        "arm.urdf: joint_names has 'j9', which is not a joint of the URDF; its movable "
        "joints: ['j1', 'j2']")
    assert error(joint_names=['j1', 'j2', 'j1']) == (
        "arm.urdf: joint_names repeats a joint: ['j1', 'j2', 'j1']")
    assert error(joint_names=['t']) == (
        "arm.urdf: joint 't' is fixed: the monitor grades revolute and continuous joints only")
    assert error(tool_frame='hand') == (
        "arm.urdf: tool_frame 'hand' is no link or frame of the URDF; its links: ['base', "
        "'l1', 'l2', 'tool']")
    assert error(tool_frame='base') == (
        "arm.urdf: tool_frame 'base' is moved by none of joint_names")
    slider = text.replace('<joint name="j2" type="revolute"', '<joint name="j2" type="prismatic"')
    with pytest.raises(UrdfError, match=r"joint 'j2' is prismatic"):
        ArmDescription.from_urdf(slider, joint_names=['j1', 'j2'])
    # Two joints that move no mass, named together.
    massless = _robot(_link('base'), _link('a'), _link('b'), _joint('j1', 'base', 'a'),
                      _joint('j2', 'a', 'b', xyz=(1, 0, 0)))
    with pytest.raises(UrdfError, match=r'joint\(s\) j1, j2 move no mass'):
        ArmDescription.from_urdf(massless)


def test_an_entity_bomb_is_refused_by_the_parser_at_once():
    entities = '<!ENTITY a0 "0123456789">' + ''.join(
        f'<!ENTITY a{k} "{f"&a{k - 1};" * 10}">' for k in range(1, 9))
    bomb = f'<?xml version="1.0"?><!DOCTYPE robot [{entities}]><robot name="&a8;"/>'
    start = time.monotonic()
    with pytest.raises(UrdfError, match='amplification'):
        read_tree(bomb, 'robot_description')
    assert time.monotonic() - start < 5.0


def test_the_pose_modes_are_roots_of_the_joints_characteristic_polynomial():
    robot = load_robot_params()
    arm_inertia = np.outer([0.5, 1.0, 4.0], robot.inertia_at_capacity)    # (3 poses, 6)
    natural, ratio = pose_modes(robot, arm_inertia)
    assert natural.shape == ratio.shape == (3, 6)
    # lambda^3 + (c/I1) lambda^2 + S (1/I1 + 1/I_arm) lambda + c S / (I1 I_arm) (doc/model.md)
    b = (robot.motor_efficiency * robot.gearbox_efficiency * robot.torque_constant
         * robot.gear_ratio / robot.armature_resistance)
    c = robot.joint_damping + b * robot.gear_ratio * robot.back_emf_constant
    i1, s = robot.motor_side_inertia, robot.joint_stiffness
    root = natural * (-ratio + 1j * np.sqrt(1 - ratio ** 2))
    terms = np.array([root ** 3, c / i1 * root ** 2, s * (1 / i1 + 1 / arm_inertia) * root,
                      c * s / (i1 * arm_inertia) + 0j * root])
    assert np.all(np.abs(terms.sum(axis=0)) < 1e-12 * np.abs(terms).sum(axis=0))
    # A heavier pose turns slower.
    assert np.all(np.diff(natural, axis=0) < 0)


def _roll_arm():
    """Return a yaw, a pitch and a wrist roll whose tool lies on the roll's axis."""
    return _robot(_link('base'), _link('a'), _link('b', 1.0, (0.2, 0, 0)),
                  _link('c', 0.5, (0, 0.07, 0)), _link('tool'),
                  _joint('yaw', 'base', 'a'), _joint('pitch', 'a', 'b', xyz=(0, 0, 0.3),
                                                     axis=(0, 1, 0)),
                  _joint('roll', 'b', 'c', xyz=(0.5, 0, 0), axis=(1, 0, 0)),
                  _joint('flange', 'c', 'tool', 'fixed', xyz=(0.1, 0, 0)))


def test_a_payload_keeps_the_link_lengths_of_the_unloaded_arm():
    arm = ArmDescription.from_urdf(_roll_arm())
    loaded = arm.with_payload(Payload(2.0, (0.0, 0.3, 0.0)))
    # the roll now turns 2 kg 0.3 m off its axis too: a radius of gyration would change
    assert loaded.moment_of_inertia([0, 0, 0])[2] > 10 * arm.moment_of_inertia([0, 0, 0])[2]
    np.testing.assert_array_equal(loaded.link_length, arm.link_length)


def test_an_origin_one_millimetre_from_the_axis_lies_on_it():
    def arm(offset):
        return ArmDescription.from_urdf(_robot(
            _link('base'), _link('a'), _link('b', 1.0, (0.4, 0, 0)), _link('tool'),
            _joint('yaw', 'base', 'a'), _joint('pitch', 'a', 'b', xyz=(offset, 0, 0.3),
                                               axis=(0, 1, 0)),
            _joint('flange', 'b', 'tool', 'fixed', xyz=(0.6, 0, 0))))
    # yaw (z through the origin): pitch's origin at 1 mm is on its axis, the tool beyond
    assert arm(0.001).link_length[0] == pytest.approx(0.601)
    assert arm(0.0011).link_length[0] == pytest.approx(0.0011)


def test_a_link_of_one_gram_is_no_placeholder():
    def light(mass):
        text = _robot(_link('base'), _link('l1', 2.0, (0.5, 0, 0)),
                      _link('l2', mass, (0.1, 0, 0), shape=True), _link('tool'),
                      _joint('j1', 'base', 'l1'), _joint('j2', 'l1', 'l2', xyz=(1, 0, 0)),
                      _joint('t', 'l2', 'tool', 'fixed', xyz=(0.2, 0, 0)))
        return ArmDescription.from_urdf(text).light_links
    assert light(1e-3) == () and light(0.99e-3) == ('l2',)


def test_a_joint_off_the_tools_path_measures_to_what_its_branch_carries():
    # j1 carries the arm (j2 to the tool) and a side branch: j3, then j4 0.25 m off j3's
    # axis, then a frame 0.1 m off j4's axis.
    text = _robot(_link('base'), _link('l1', 1.0, (0.1, 0, 0)), _link('l2', 1.0, (0.3, 0, 0)),
                  _link('l3', 1.0, (0, 0.1, 0)), _link('l4', 1.0, (0, 0.05, 0)),
                  _link('tool'), _link('marker'),
                  _joint('j1', 'base', 'l1'), _joint('j2', 'l1', 'l2', xyz=(0.2, 0, 0)),
                  _joint('t', 'l2', 'tool', 'fixed', xyz=(0.7, 0, 0)),
                  _joint('j3', 'l1', 'l3', xyz=(0, 0, 0.1)),
                  _joint('j4', 'l3', 'l4', xyz=(0, 0.25, 0)),
                  _joint('m', 'l4', 'marker', 'fixed', xyz=(0.1, 0, 0)))
    arm = ArmDescription.from_urdf(text, tool_frame='tool')
    assert arm.joint_names == ('j1', 'j2', 'j3', 'j4')
    np.testing.assert_allclose(arm.link_length, [0.2, 0.7, 0.25, 0.1], rtol=1e-12)


def test_the_packaged_crb15000_is_table_1s_tubes_on_ros_industrials_kinematics():
    path = Path(__file__).resolve().parents[1] / 'config' / 'crb15000.urdf'
    arm = ArmDescription.from_urdf(path.read_text(), source=str(path))
    assert arm.joint_names == tuple(f'joint_{k}' for k in range(1, 7))
    assert arm.tool_frame == 'tool0' and arm.light_links == () and arm.locked_joints == ()
    # Table 1 (config/crb15000.yaml): mass, inner and outer diameter, length of each tube.
    mass = np.array([4.21, 6.76, 1.67, 7.2, 1.2, 0.96])
    inner = np.array([0.103, 0.0985, 0.0985, 0.0985, 0.074, 0.074]) / 2
    outer = np.array([0.135, 0.130, 0.130, 0.130, 0.105, 0.105]) / 2
    length = np.array([0.265, 0.444, 0.110, 0.470, 0.101, 0.08])
    axial = 0.5 * mass * (inner ** 2 + outer ** 2)
    transverse = mass * (3 * (inner ** 2 + outer ** 2) + length ** 2) / 12
    # At q = 0 the arm stands up (links 1-3 on axis 1), the forearm (link 4), the wrist
    # (link 5) and the flange tube (link 6) reach out along x, centred at these distances.
    reach = np.array([0.235, 0.47 + 0.101 / 2, 0.571 - 0.04])
    home = arm.moment_of_inertia(np.zeros(6))
    reaching = transverse[3:] + mass[3:] * reach ** 2
    assert home[0] == pytest.approx(axial[:3].sum() + reaching.sum(), rel=1e-9)
    assert home[5] == pytest.approx(axial[5], rel=1e-9)   # Table 5's "without capacity"
    assert home[5] == pytest.approx(0.00198012, rel=1e-5)
    # Gravity at q = 0: axes 2 and 3 hold the outstretched links' weight, axis 5 the wrist's.
    gravity = arm.gravity_torque(np.zeros(6))
    np.testing.assert_allclose(gravity[[1, 2]], -G * (mass[3:] * reach).sum(), rtol=1e-9)
    assert gravity[4] == pytest.approx(-G * (mass[4:] * (reach[1:] - 0.47)).sum(), rel=1e-9)
    np.testing.assert_allclose(gravity[[0, 3, 5]], 0.0, atol=1e-12)
    # The paper's L (0.265, 0.444, 0.110, 0.470, 0.101, 0.08) are the links' own lengths; the
    # lever arms from the kinematics differ for axes 1, 4, 5 and 6.
    np.testing.assert_allclose(arm.link_length, [0.47, 0.444, 0.110, 0.08, np.hypot(0.101, 0.08),
                                                 np.sqrt(axial[5] / mass[5])], rtol=1e-9)
