"""
URDF arms written from published parameters, for the benchmarks and the tests.

:func:`panda`: the Franka Emika Panda (7 joints, a hand, two prismatic fingers): its kinematics
and inertials as MuJoCo Menagerie's ``franka_emika_panda`` carries them (Apache-2.0, after
franka_description). :func:`link`, :func:`joint` and :func:`robot` write URDF elements.
:func:`panda_twin_values`: the parameters of a twin of it (sim_node's, crb_stability.model.twin);
:func:`crb15000_twin_values`: those of the packaged CRB 15000 URDF's twin.
"""

import numpy as np

__all__ = ['FINGER', 'FINGER_AT', 'FLANGE', 'HAND', 'joint', 'link', 'panda', 'PANDA_JOINTS',
           'PANDA_LINKS', 'PANDA_POSE', 'crb15000_twin_values', 'panda_twin_values', 'robot']

#: A pose of the Panda's seven joints [rad] within its limits, elbow bent.
PANDA_POSE = (0.0, -0.3, 0.0, -2.0, 0.0, 1.6, 0.8)


def link(name, mass=None, com=(0, 0, 0), inertia=(0,) * 6, shape=False):
    inertial = '' if mass is None else (
        f'<inertial><origin xyz="{" ".join(map(str, com))}"/><mass value="{mass}"/>'
        '<inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/></inertial>'.format(
            *inertia))
    visual = '<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>' if shape else ''
    return f'<link name="{name}">{inertial}{visual}</link>'


def joint(name, parent, child, kind='revolute', xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1)):
    limit = '<limit lower="-3" upper="3" effort="1" velocity="1"/>' if kind in (
        'revolute', 'prismatic') else ''
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{" ".join(map(str, xyz))}" '
            f'rpy="{" ".join(map(str, rpy))}"/><axis xyz="{" ".join(map(str, axis))}"/>'
            f'{limit}</joint>')


def robot(*parts):
    return '<robot name="test">' + ''.join(parts) + '</robot>'


# The Panda's kinematics (joint origins xyz, rpy; every axis z) and links (mass [kg], centre
# of mass [m], inertia ixx ixy ixz iyy iyz izz [kg m^2] about it), as MuJoCo Menagerie's
# franka_emika_panda carries them. The hand and fingers: franka_description's masses (0.73,
# 0.015 kg), their centres and inertias assumed (the tests need them only to be rigid bodies).
HALF_PI = np.pi / 2
PANDA_JOINTS = [((0, 0, 0.333), (0, 0, 0)), ((0, 0, 0), (-HALF_PI, 0, 0)),
                ((0, -0.316, 0), (HALF_PI, 0, 0)), ((0.0825, 0, 0), (HALF_PI, 0, 0)),
                ((-0.0825, 0.384, 0), (-HALF_PI, 0, 0)), ((0, 0, 0), (HALF_PI, 0, 0)),
                ((0.088, 0, 0), (HALF_PI, 0, 0))]
PANDA_LINKS = [
    (4.970684, (0.003875, 0.002081, -0.04762), (0.70337, -0.000139, 0.006772, 0.70661,
                                                0.019169, 0.009117)),
    (0.646926, (-0.003141, -0.02872, 0.003495), (0.007962, -0.003925, 0.010254, 0.02811,
                                                 0.000704, 0.025995)),
    (3.228604, (0.027518, 0.039252, -0.066502), (0.037242, -0.004761, -0.011396, 0.036155,
                                                 -0.012805, 0.01083)),
    (3.587895, (-0.05317, 0.104419, 0.027454), (0.025853, 0.007796, -0.001332, 0.019552,
                                                0.008641, 0.028323)),
    (1.225946, (-0.011953, 0.041065, -0.038437), (0.035549, -0.002117, -0.004037, 0.029474,
                                                  0.000229, 0.008627)),
    (1.666555, (0.060149, -0.014117, -0.010517), (0.001964, 0.000109, -0.001158, 0.004354,
                                                  0.000341, 0.005433)),
    (0.735522, (0.010517, -0.004252, 0.061597), (0.012516, -0.000428, -0.001196, 0.010027,
                                                 -0.000741, 0.004815)),
]
HAND = (0.73, (0, 0, 0.03), (0.001, 0, 0, 0.0025, 0, 0.0017))
FINGER = (0.015, (0, 0.01, 0.02), (2e-6, 0, 0, 2e-6, 0, 1e-6))
FLANGE, FINGER_AT = 0.107, 0.0584


def panda():
    """Return the Panda's URDF: 7 arm joints, a hand, two prismatic fingers, a TCP frame."""
    parts = [link('panda_link0', 0.629769, (-0.041018, -0.00014, 0.049974),
                  (0.00315, 0, 0.00015, 0.00388, 0, 0.004285), shape=True)]
    for k, ((xyz, rpy), (mass, com, inertia)) in enumerate(zip(PANDA_JOINTS, PANDA_LINKS)):
        parts += [link(f'panda_link{k + 1}', mass, com, inertia, shape=True),
                  joint(f'panda_joint{k + 1}', f'panda_link{k}', f'panda_link{k + 1}',
                        xyz=xyz, rpy=rpy)]
    parts += [link('panda_link8'), link('panda_hand', *HAND, shape=True),
              link('panda_leftfinger', *FINGER, shape=True),
              link('panda_rightfinger', *FINGER, shape=True), link('panda_hand_tcp'),
              joint('panda_joint8', 'panda_link7', 'panda_link8', 'fixed', xyz=(0, 0, FLANGE)),
              joint('panda_hand_joint', 'panda_link8', 'panda_hand', 'fixed',
                    rpy=(0, 0, -np.pi / 4)),
              joint('panda_finger_joint1', 'panda_hand', 'panda_leftfinger', 'prismatic',
                    xyz=(0, 0, FINGER_AT), axis=(0, 1, 0)),
              joint('panda_finger_joint2', 'panda_hand', 'panda_rightfinger', 'prismatic',
                    xyz=(0, 0, FINGER_AT), axis=(0, -1, 0)),
              joint('panda_hand_tcp_joint', 'panda_hand', 'panda_hand_tcp', 'fixed',
                    xyz=(0, 0, 0.1034))]
    return robot(*parts)


def panda_twin_values():
    """
    Return parameter values of a twin of the Panda: its URDF, joints of the benchmarks' choosing.

    The motor of the packaged arm (config/crb15000.yaml, its joints 1-6 and 6 again), 300 V,
    and [ASSUMED] motor-side inertias and stiffnesses that give modes of 2-40 Hz at
    :data:`PANDA_POSE`, which it starts at and holds; limits of +/-3 rad.
    """
    from crb_stability.params import read_params_file, select_joints
    names = [f'panda_joint{k + 1}' for k in range(7)]
    values = select_joints(read_params_file(None), [0, 1, 2, 3, 4, 5, 5], names)
    values.update(robot_description=panda(), armature_voltage_max=300.0,
                  motor_side_inertia=[0.4, 0.4, 0.2, 0.2, 0.05, 0.05, 0.05],
                  joint_stiffness=[3000.0, 3000.0, 1500.0, 1500.0, 300.0, 300.0, 100.0],
                  initial_position=list(PANDA_POSE),
                  position_lower_limit=[-3.0] * 7, position_upper_limit=[3.0] * 7)
    return values


def crb15000_twin_values():
    """Return the packaged CRB 15000 URDF's twin: config/crb15000.yaml, _urdf.yaml, the URDF."""
    from pathlib import Path
    from crb_stability.params import read_params_files
    config = Path(__file__).resolve().parent.parent / 'config'
    values = read_params_files([config / 'crb15000.yaml', config / 'crb15000_urdf.yaml'])
    values['robot_description'] = (config / 'crb15000.urdf').read_text()
    return values
