"""
Per-joint stability monitoring from joint-state samples: input checks, estimation, grading.

:class:`StabilityMonitor` is what monitor_node runs, without ROS: it takes joint-state samples
as plain arrays (names, positions, velocities, efforts, stamp), rejects and counts bad ones,
estimates per link the tip acceleration and deflection, and grades stability with a
:class:`~crb_stability.fuzzy.StabilityClassifier`. No rclpy import here.

Input rules (each rejection is counted under its reason, see :data:`REJECTION_REASONS`):

- a message whose position/velocity (and, when used, effort) lengths differ from ``name``, whose
  names repeat or are empty, or that names none of the configured joints is dropped whole;
- a message whose stamp is not after the previous one (repeat or reorder, within
  ``max_sample_gap``) is dropped; a jump of more than ``max_sample_gap`` either way restarts
  the estimators (a publisher restart or a clock jump), and is counted as a restart;
- names that are not configured joints are ignored (counted once per message);
- a joint whose values in the message are NaN or infinite is skipped for that message; the
  other joints are used;
- for the deflection from dual encoders, a joint state is matched with the motor state of the
  nearest stamp within ``motor_state_max_age``; without one the joint's deflection is not
  updated (counted).

A joint is valid once it has an acceleration estimate and a deflection, and stays so while its
last valid sample arrived less than ``stale_timeout`` ago; invalid data never updates it.
"""

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .estimation import repeats_or_reorders, SlidingPolynomialFit
from .params import DEFLECTION_SOURCES

REJECTION_REASONS = (
    'length_mismatch',       # position/velocity/effort length differs from name
    'duplicate_names',       # a joint named twice
    'empty_name',            # no names, or an empty name
    'no_known_joints',       # none of the configured joints in the message
    'stamp_not_increasing',  # stamp repeats or goes back (within max_sample_gap)
    'non_finite',            # a joint's position/velocity (or effort) is NaN or infinite
    'unknown_joint',         # a message names joints that are not configured (ignored)
    'no_motor_state',        # dual encoder: no motor state near the joint-state stamp
)


@dataclass(frozen=True)
class MonitorSettings:
    """Settings of :class:`StabilityMonitor`; times in seconds (see MONITOR_SPECS)."""

    stale_timeout: float = 1.0
    deflection_source: str = 'dual_encoder'
    estimation_window: float = 0.1
    estimation_polyorder: int = 2
    max_sample_gap: float = 0.5
    motor_state_max_age: float = 0.05

    @classmethod
    def from_values(cls, values):
        """Take the settings from validated parameter values."""
        return cls(**{name: values[name] for name in cls.__dataclass_fields__})


class Assessment(NamedTuple):
    """Per-joint state of the monitor, arrays of shape (n,)."""

    valid: np.ndarray              #: bool: graded from data younger than stale_timeout
    acceleration: np.ndarray       #: link tip acceleration |alpha| L [m/s^2]
    deflection: np.ndarray         #: link tip deflection |beta| L [m]
    moment_of_inertia: np.ndarray  #: [kg m^2]
    score: np.ndarray              #: fuzzy stability score
    grade: np.ndarray              #: 'low' / 'medium' / 'high'
    index: np.ndarray              #: crisp index Acc / (MI x deflection)
    age: np.ndarray                #: time since the last valid sample [s]; inf if never
    stamp: float                   #: stamp of the newest joint state used [s], or NaN


class _Layout(NamedTuple):
    """Where the joints of a message's name list go."""

    columns: np.ndarray   # message positions of configured joints
    joints: np.ndarray    # their joint indices
    unknown: bool         # the message names joints that are not configured
    identity: bool        # the message names exactly the configured joints, in order
    present: np.ndarray   # bool (n,): joints in the message

    def scatter(self, values, n_joints):
        """Return the message values per joint (n,), NaN for joints not in the message."""
        if self.identity:
            return np.array(values, dtype=float)
        out = np.full(n_joints, np.nan)
        out[self.joints] = np.asarray(values, dtype=float)[self.columns]
        return out


class _MotorHistory:
    """The last few motor-side positions, to match joint states by stamp."""

    def __init__(self, n_joints, size=32):
        self.times = np.full(size, np.inf)      # empty slots are infinitely far from any stamp
        self.positions = np.full((size, n_joints), np.nan)
        self._next = 0

    def push(self, time, positions):
        self.times[self._next] = time
        self.positions[self._next] = positions
        self._next = (self._next + 1) % self.times.size

    def nearest(self, time, max_age):
        """Return positions (n,) nearest ``time`` within ``max_age``, or None."""
        distance = np.abs(self.times - time)
        nearest = np.argmin(distance)
        return self.positions[nearest] if distance[nearest] <= max_age else None


class StabilityMonitor:
    """
    Joint-by-joint stability from a stream of joint states (and motor states).

    Parameters
    ----------
    robot : crb_stability.params.RobotParams
        Joint names, link lengths, stiffness, inertia columns and ``payload_attached``.
    classifier : crb_stability.fuzzy.StabilityClassifier
    settings : MonitorSettings

    """

    def __init__(self, robot, classifier, settings=MonitorSettings()):
        if settings.deflection_source not in DEFLECTION_SOURCES:
            raise ValueError(f'deflection_source must be one of {DEFLECTION_SOURCES}')
        self.robot = robot
        self.classifier = classifier
        self.settings = settings
        n = robot.n_joints
        self._index_of = {name: i for i, name in enumerate(robot.joint_names)}
        self._velocity_fit = SlidingPolynomialFit(
            n, settings.estimation_window, settings.estimation_polyorder,
            settings.max_sample_gap)
        self._motor = _MotorHistory(n)
        self._deflection_angle = np.full(n, np.nan)     # beta [rad] of the last valid sample
        self._link_acceleration = np.full(n, np.nan)    # alpha [rad/s^2], last estimate
        self._last_valid_arrival = np.full(n, -np.inf)  # caller's clock [s]
        self._newest_stamp = np.nan
        self._last_motor_stamp = None
        self.received = {'joint_states': 0, 'motor_states': 0}
        self.accepted = {'joint_states': 0, 'motor_states': 0}
        self.rejected = dict.fromkeys(REJECTION_REASONS, 0)
        self._layout_cache = {}

    @property
    def newest_stamp(self):
        """Return the stamp of the newest joint state used [s], NaN before the first."""
        return self._newest_stamp

    @property
    def estimator_restarts(self):
        """Return the number of estimator restarts (gaps, stamps jumping back)."""
        return self._velocity_fit.restarts

    def reconfigure(self, robot=None, classifier=None):
        """Swap parameters that need no new estimator state (payload, fuzzy design, ...)."""
        if robot is not None:
            if robot.joint_names != self.robot.joint_names:
                raise ValueError('joint_names cannot change at runtime')
            self.robot = robot
        if classifier is not None:
            self.classifier = classifier

    def _layout(self, names, arrays):
        """
        Return the _Layout of a message's names, or a rejection reason.

        ``arrays`` are the value fields the message must carry, one value per name.
        """
        key = tuple(names)
        if any(len(a) != len(key) for a in arrays):
            return 'length_mismatch'
        cached = self._layout_cache.get(key)
        if cached is not None:
            return cached
        if not key or not all(isinstance(n, str) and n for n in key):
            return 'empty_name'
        if len(set(key)) != len(key):
            return 'duplicate_names'
        columns = [c for c, name in enumerate(key) if name in self._index_of]
        if not columns:
            return 'no_known_joints'
        joints = np.array([self._index_of[key[c]] for c in columns])
        present = np.zeros(self.robot.n_joints, dtype=bool)
        present[joints] = True
        identity = key == self.robot.joint_names
        layout = _Layout(np.array(columns), joints, len(columns) != len(key), identity, present)
        if len(self._layout_cache) >= 64:      # many layouts: a flood of garbage names
            self._layout_cache.clear()
        self._layout_cache[key] = layout
        return layout

    def _count(self, reason):
        self.rejected[reason] += 1
        return reason

    def add_motor_state(self, stamp, names, position):
        """
        Take one motor-side state (sensor_msgs/JointState of motor_states).

        ``stamp`` [s], ``names`` and ``position`` [rad] are the message fields. Returns None if
        accepted, else the rejection reason (counted).
        """
        self.received['motor_states'] += 1
        layout = self._layout(names, (position,))
        if isinstance(layout, str):
            return self._count(layout)
        if repeats_or_reorders(self._last_motor_stamp, stamp, self.settings.max_sample_gap):
            return self._count('stamp_not_increasing')
        self._last_motor_stamp = stamp
        values = layout.scatter(position, self.robot.n_joints)
        values[~np.isfinite(values)] = np.nan
        self._motor.push(stamp, values)
        self.accepted['motor_states'] += 1
        if layout.unknown:
            self._count('unknown_joint')
        return None

    def add_joint_state(self, stamp, names, position, velocity, effort, arrival):
        """
        Take one link-side joint state (sensor_msgs/JointState of joint_states).

        Parameters
        ----------
        stamp : float
            header.stamp [s].
        names, position, velocity, effort : sequences
            The message fields; effort is needed only with ``deflection_source`` torque_sensor.
        arrival : float
            Receive time on the caller's clock [s], for staleness.

        Returns
        -------
        str or None
            None if the message was used, else the rejection reason (counted).

        """
        self.received['joint_states'] += 1
        torque = self.settings.deflection_source == 'torque_sensor'
        arrays = (position, velocity, effort) if torque else (position, velocity)
        layout = self._layout(names, arrays)
        if isinstance(layout, str):
            return self._count(layout)
        n = self.robot.n_joints
        link_velocity = layout.scatter(velocity, n)
        if torque:
            beta = layout.scatter(effort, n) / self.robot.joint_stiffness
        else:
            motor_position = self._motor.nearest(stamp, self.settings.motor_state_max_age)
            beta = (layout.scatter(position, n) - motor_position if motor_position is not None
                    else np.full(n, np.nan))
        finite = np.isfinite(link_velocity) & np.isfinite(beta)
        link_velocity[~finite] = np.nan
        if not self._velocity_fit.push(stamp, link_velocity):
            return self._count('stamp_not_increasing')
        if layout.unknown:
            self._count('unknown_joint')
        if not finite[layout.present].all():
            if not torque and motor_position is None:
                self._count('no_motor_state')
            else:
                self._count('non_finite')
        self._newest_stamp = stamp
        self.accepted['joint_states'] += 1
        self._deflection_angle[finite] = beta[finite]
        self._last_valid_arrival[finite] = arrival
        return None

    def assess(self, now):
        """
        Grade every joint from the data so far.

        Parameters
        ----------
        now : float
            Current time on the clock of ``arrival`` [s].

        Returns
        -------
        Assessment

        """
        # Keep the last estimate through an estimator restart (until the joint goes stale).
        estimate = self._velocity_fit.estimate(1)
        np.copyto(self._link_acceleration, estimate, where=np.isfinite(estimate))
        length = self.robot.link_length
        acceleration = np.abs(self._link_acceleration) * length
        deflection = np.abs(self._deflection_angle) * length
        inertia = self.robot.arm_inertia
        result = self.classifier.evaluate(acceleration, inertia, deflection)
        age = now - self._last_valid_arrival
        valid = (age <= self.settings.stale_timeout) & np.isfinite(acceleration) \
            & np.isfinite(deflection)
        return Assessment(valid=valid, acceleration=acceleration, deflection=deflection,
                          moment_of_inertia=inertia, score=result.score, grade=result.grade,
                          index=result.index, age=age, stamp=self._newest_stamp)
