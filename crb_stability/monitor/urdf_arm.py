"""
The arm from its URDF, as the monitor's parameters give it (``robot_description``, ...).

:func:`arm_description` builds the :class:`~crb_stability.model.description.ArmDescription` in
force (with the payload while ``payload_attached``); :func:`described_values` puts what the
URDF gives in place of the constant parameters it replaces: ``link_length`` (the lever arms of
its kinematics) and the two inertia columns (M_ii at q = 0, without and with the payload: what
the modal analysis and a calibration read). Pinocchio is imported on first use.
"""

import numpy as np

from .estimation import last_finite_rows
from ..errors import ParameterError, UrdfError
from ..params import ARM_SPECS

__all__ = ['arm_description', 'described_values', 'DESCRIBED', 'pose_of', 'require_undescribed',
           'with_description']

#: Parameters the URDF replaces (with it, given values are not used).
DESCRIBED = ('link_length', 'inertia_without_payload', 'inertia_at_capacity')
#: The payload's parameters and how many numbers each holds.
_PAYLOAD_SIZES = {'payload_center_of_mass': 3, 'payload_inertia': 6}


def arm_description(values):
    """
    Return the ArmDescription of validated ``values``, or None without ``robot_description``.

    The payload (``payload_mass`` at ``payload_center_of_mass``, ``payload_inertia``) is on
    while ``payload_attached`` and ``payload_mass`` > 0.

    Raises
    ------
    ParameterError
        Naming ``robot_description``, ``joint_names``, ``tool_frame`` or a payload parameter.

    """
    text = values.get('robot_description') or ''
    if not text:
        return None
    for name, size in _PAYLOAD_SIZES.items():
        if len(values[name]) != size:
            raise ParameterError(name, f'got {len(values[name])} numbers; expected {size}')
    from ..model.description import ArmDescription, Payload
    try:
        description = ArmDescription.from_urdf(text, values['joint_names'],
                                               values['tool_frame'] or '')
    except UrdfError as error:
        reason = error.reason
        name = next((n for n in ('joint_names', 'tool_frame') if reason.startswith(n)),
                    'robot_description')
        raise ParameterError(name, reason) from None       # an XML error says its line
    if values['payload_attached'] and values['payload_mass'] > 0:
        description = description.with_payload(Payload(
            values['payload_mass'], tuple(values['payload_center_of_mass']),
            tuple(values['payload_inertia'])))
    return description


def described_values(values, description):
    """
    Return ``values`` with what ``description`` replaces: the link lengths, the inertias at 0.

    ``inertia_without_payload`` is M_ii(0) of the arm alone, ``inertia_at_capacity`` with the
    payload in force (the arm alone without one).
    """
    zeros = np.zeros(description.n_joints)
    loaded = description.moment_of_inertia(zeros)
    alone = description.with_payload(None).moment_of_inertia(zeros)
    return dict(values, link_length=description.link_length, inertia_without_payload=alone,
                inertia_at_capacity=loaded)


def with_description(values):
    """
    Return ``(values, description)``: with a URDF what it gives in the values and its arm.

    Without one, ``(values, None)`` once the constants it would give are checked present;
    while one is awaited on ``robot_description_topic``, with ones in their place and vibration
    monitoring off (the monitor grades nothing until it comes).
    """
    description = arm_description(values)
    if description is None and values.get('robot_description_topic'):
        # Awaited on its topic: every joint STALE until it comes (what it would give is not
        # read meanwhile), no vibration estimated (its tip amplitudes need the link lengths).
        waiting = {name: np.ones(len(values['joint_names'])) for name in DESCRIBED}
        return dict(values, **waiting, **{'vibration.enabled': False}), None
    if description is None:
        require_undescribed(values)
        return values, None
    return described_values(values, description), description


def require_undescribed(values):
    """Raise ParameterError for a parameter of :data:`DESCRIBED` missing without a URDF."""
    for spec in ARM_SPECS:
        if spec.name in DESCRIBED and values.get(spec.name) is None:
            raise ParameterError(spec.name, f'missing; expected {spec.expected()} (or a '
                                 'robot_description, which gives it)')


def pose_of(history, newest, held):
    """
    Return the positions and velocities (K, n) of the newest sample as of K instants, and ``held``.

    ``history`` the estimator's SampleHistory, ``newest`` (K,) its index of each instant's
    newest sample (-1: none), ``held`` (n,) each joint's last finite position [rad] before
    them. A position a sample lacks (a joint without that interface: NaN) is the joint's last
    finite one (in the history, else ``held``; 0 before any); a missing velocity is 0, so a
    position-only stream's C(q, dq) dq is left out of the ``model`` source's torque
    (doc/model.md). Returns ``(q, dq, held)``, ``held`` as of the last instant.
    """
    n = held.size
    q = np.full((newest.size, n), np.nan)
    dq = np.zeros((newest.size, n))
    have = newest >= 0
    if have.any():
        positions = history.values['position']
        q[have] = positions[newest[have]]
        dq[have] = history.values['velocity'][newest[have]]
        if not np.isfinite(q[have]).all():          # (rare: the usual path stays cheap)
            # each joint's last finite position up to the sample (NaN where none is)
            q[have] = positions[last_finite_rows(positions)[newest[have]], np.arange(n)]
    if not np.isfinite(q).all():
        # what the history lacks: each joint's last finite position before, across instants
        filled = np.vstack([held[None, :], q])
        q = filled[last_finite_rows(filled), np.arange(n)][1:]
    return q, np.where(np.isfinite(dq), dq, 0.0), (q[-1].copy() if q.size else held)
