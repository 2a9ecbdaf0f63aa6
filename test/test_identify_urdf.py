"""
``stability_analyze --identify`` with the arm's URDF: each ringdown at its own pose's M_ii(q).

The planar 2-link arm of test_model_description (point masses, gravity acting) holds three
poses that differ in q2, so that M_11(q2) = m1 c1^2 + m2 (l1^2 + c2^2 + 2 l1 c2 cos q2) runs
from 1.1 to 3.4 kg m^2, while M_22 = m2 c2^2 stays 0.24. Its joint torque sensors read the
closed-form rigid-body torque M q'' + C q' + g of the moves between the poses, and at each
pose two ringdowns of the flexible-joint mode that M_ii(q) gives: the roots of
lambda^3 + (c/I1) lambda^2 + S (1/I1 + 1/I_arm) lambda + c S / (I1 I_arm) (numpy's, as
test_vibration_identification's ``mode_of``). Joint 1's mode moves from 4.9 to 7.5 Hz with
the pose; its stiffness does not. The bag is written by rosbags.
"""

from crb_stability.analyze.cli import main
from crb_stability.params import MODEL_SPECS, read_params_file
from crb_stability.recording import serializer, write_messages
import numpy as np
import pytest
from test_model_description import closed_form, planar
from test_vibration_identification import mode_of
import yaml

T0 = 1_700_000_000 * 10 ** 9
RATE_HZ = 500.0
NAMES = ['j1', 'j2']
STIFFNESS = np.array([2000.0, 1000.0])
MOTOR_SIDE_INERTIA = np.array([5.0, 1.0])      # kg m^2: heavy, so the arm's inertia matters
JOINT_DAMPING = np.array([30.0, 30.0])          # N m s/rad
POSES = np.array([[0.3, 0.0], [0.3, 1.5], [0.3, 2.8]])
HOLD_S, MOVE_S = 10.0, 2.0
ONSETS_S = (1.0, 5.5)                           # into each hold
BETA0 = 2e-3                                    # rad, each ringdown's start


def model_values():
    """Return the paper's model constants of two joints, with this arm's I1, Ct and S."""
    paper = read_params_file(None)
    given = {spec.name: (paper[spec.name][:2] if spec.kind == 'joint_array'
                         else paper[spec.name])
             for spec in MODEL_SPECS if spec.name not in (
                 'joint_names', 'joint_stiffness', 'link_length', 'inertia_without_payload',
                 'inertia_at_capacity')}
    given.update(joint_names=NAMES, joint_stiffness=STIFFNESS.tolist(),
                 motor_side_inertia=MOTOR_SIDE_INERTIA.tolist(),
                 joint_damping=JOINT_DAMPING.tolist(), deflection_source='torque_sensor')
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in given.items()}


def back_emf_damping(v):
    """k_e = eta_m eta_g kt N^2 kb / Ra [N m s/rad] (doc/model.md), by hand."""
    ratio = np.array(v['gear_ratio'])
    return (v['motor_efficiency'] * v['gearbox_efficiency'] * v['torque_constant'] * ratio ** 2
            * v['back_emf_constant'] / v['armature_resistance'])


def pose_modes(v):
    """Return (f [Hz], zeta) (poses, 2) of the flexible mode at each pose (numpy's roots)."""
    c = JOINT_DAMPING + back_emf_damping(v)
    out = np.zeros((len(POSES), 2, 2))
    for k, pose in enumerate(POSES):
        inertia = closed_form(pose, np.zeros(2), np.zeros(2))[0]
        for j in range(2):
            out[k, j] = mode_of(MOTOR_SIDE_INERTIA[j], inertia[j], STIFFNESS[j], c[j])[:2]
    return out


def minimum_jerk(s):
    """Return the path share, its rate and its acceleration at s in [0, 1] (per unit time)."""
    return (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5, 30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4,
            60 * s - 180 * s ** 2 + 120 * s ** 3)


def arm_stream(v, seed=0):
    """Return stamps [ns], q, dq, effort (K, 2): holds with ringdowns, moves between them."""
    rng = np.random.default_rng(seed)
    modes = pose_modes(v)
    q, dq, ddq, beta = [], [], [], []
    for k, pose in enumerate(POSES):
        if k:
            s = np.arange(int(MOVE_S * RATE_HZ)) / (MOVE_S * RATE_HZ)
            share, rate, acceleration = minimum_jerk(s)
            step = pose - POSES[k - 1]
            q.append(POSES[k - 1] + share[:, None] * step)
            dq.append(rate[:, None] * step / MOVE_S)
            ddq.append(acceleration[:, None] * step / MOVE_S ** 2)
            beta.append(np.zeros((s.size, 2)))
        t = np.arange(int(HOLD_S * RATE_HZ)) / RATE_HZ
        q.append(np.tile(pose, (t.size, 1)))
        dq.append(np.zeros((t.size, 2)))
        ddq.append(np.zeros((t.size, 2)))
        ring = np.zeros((t.size, 2))
        for onset in ONSETS_S:
            after = np.clip(t - onset, 0.0, None)
            for j in range(2):
                f, zeta = modes[k, j]
                w = 2 * np.pi * f
                ring[:, j] += np.where(t >= onset, BETA0 * np.exp(-zeta * w * after) * np.sin(
                    w * np.sqrt(1 - zeta ** 2) * after), 0.0)
        beta.append(ring)
    q, dq, ddq, beta = (np.concatenate(part) for part in (q, dq, ddq, beta))
    torque = np.array([closed_form(*row)[2] for row in zip(q, dq, ddq)])
    effort = torque + STIFFNESS * beta + rng.normal(0, 1e-3, beta.shape)
    stamps = T0 + np.round(np.arange(len(q)) / RATE_HZ * 1e9).astype(np.int64)
    return stamps, q, dq, effort


@pytest.fixture(scope='module')
def identified(tmp_path_factory):
    root = tmp_path_factory.mktemp('identify_urdf')
    v = model_values()
    stamps, q, dq, effort = arm_stream(v)
    _, serialize = serializer('mcap')
    bag = root / 'posed'
    write_messages(bag, 'mcap', [('/joint_states', int(s) + 10 ** 6,
                                  serialize(int(s), NAMES, p, d, e))
                                 for s, p, d, e in zip(stamps, q, dq, effort)])
    urdf = root / 'arm.urdf'
    urdf.write_text(planar())
    params = root / 'arm.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': dict(
        v, vibration={'enabled': True, 'rate_hz': 10.0})}}))
    out = {}
    for name, extra in (('posed', ['--robot-description', str(urdf)]), ('constant', [])):
        target = root / f'{name}.yaml'
        args = [str(bag), '--out', str(root / f'out_{name}'), '--params-file', str(params),
                '--identify', str(target)]
        if name == 'constant':
            # The same arm without its URDF: the inertia columns fixed at M_ii(q = 0).
            inertia = closed_form(np.zeros(2), np.zeros(2), np.zeros(2))[0].tolist()
            args += ['-p', f'link_length:={[1.0, 0.8]}', '-p',
                     f'inertia_without_payload:={inertia}', '-p',
                     f'inertia_at_capacity:={inertia}']
        assert main(args + extra) == 0
        out[name] = target.read_text()
    return out, v


def _stiffness(text):
    return np.array(yaml.safe_load(text)['/**']['ros__parameters']['joint_stiffness'])


def test_the_modes_move_with_the_pose_and_the_stiffness_is_found_at_each_pose(identified):
    texts, v = identified
    modes = pose_modes(v)
    assert modes[0, 0, 0] < 5.0 and modes[2, 0, 0] > 7.4          # joint 1's mode moves
    np.testing.assert_allclose(modes[:, 1, 0], modes[0, 1, 0])     # joint 2's does not
    np.testing.assert_allclose(_stiffness(texts['posed']), STIFFNESS, rtol=0.03)


def test_without_the_urdf_one_inertia_biases_the_stiffness_of_the_joint_whose_mode_moves(
        identified):
    texts, _ = identified
    constant = _stiffness(texts['constant'])
    assert constant[0] > 1.2 * STIFFNESS[0]                         # pooled 5-7.5 Hz at 3.4
    assert constant[1] == pytest.approx(STIFFNESS[1], rel=0.03)


def test_the_comments_give_the_intervals_and_the_poses_inertia_range(identified):
    texts, v = identified
    lines = [x for x in texts['posed'].splitlines() if x.startswith('#     joint_stiffness')]
    assert len(lines) == 2
    low = closed_form(POSES[2], np.zeros(2), np.zeros(2))[0][0]
    high = closed_form(POSES[0], np.zeros(2), np.zeros(2))[0][0]
    words = lines[0].split()
    s, s_half = float(words[2]), float(words[4])
    assert abs(s - STIFFNESS[0]) <= max(s_half, 0.03 * STIFFNESS[0])
    assert lines[0].endswith(f'each ringdown at its own pose, I_arm {low:.4g} to {high:.4g} '
                             'kg m^2')
    assert lines[1].endswith('each ringdown at its own pose, I_arm 0.24 to 0.24 kg m^2')
    assert "(with a URDF: M_ii at each ringdown's pose)" in texts['posed']
    # The modes' line gives their range over the poses (2 ringdowns at each, or more where one
    # is estimated from two onsets), no mean of them.
    modes = pose_modes(v)
    line = next(x for x in texts['posed'].splitlines() if x.startswith('#   j1: '))
    words = line.split()
    assert int(words[2]) >= 6 and words[3:6] == ['ringdown(s)', 'at', 'their']
    low_f, high_f = float(words[8]), float(words[10])
    assert low_f == pytest.approx(modes[0, 0, 0], rel=0.01)
    assert high_f == pytest.approx(modes[2, 0, 0], rel=0.01)
