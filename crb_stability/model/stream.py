"""
A simulated stream: what sim_node publishes, computed offline for a whole run at once.

:class:`Stream` integrates the built-in voltage profile through the model and gives the joint
and motor states of every step (sensor noise as sim_node adds it); :mod:`crb_stability.recording`
writes it to a bag.
"""

import numpy as np

from .dynamics import FlexibleJointArm
from .profiles import voltage_profile
from ..params import RobotParams


class Stream:
    """A simulated stream: stamps [ns] and the sensor readings of every step."""

    def __init__(self, values, rate_hz, seconds, start_ns=1_700_000_000_000_000_000,
                 noise_std=None, seed=0):
        robot = RobotParams.from_values(values)
        arm = FlexibleJointArm(robot)
        steps = int(round(seconds * rate_hz))
        dt = 1.0 / rate_hz
        time = np.arange(steps) * dt
        voltages = np.array([voltage_profile(
            values['voltage_profile'], t, values['voltage_amplitude'],
            robot.armature_voltage_max, values['voltage_frequency'],
            values['chirp_end_frequency'], values['chirp_duration'], values['step_time'])
            for t in time])
        #: the armature voltage applied over each step [V], (steps, n)
        self.voltages = voltages
        self.states = arm.simulate(voltages, dt)[1:]            # state k holds at (k + 1) dt
        self.outputs = arm.outputs(self.states, voltages)
        self.link_acceleration = arm.link_acceleration(self.states)
        self.robot = robot
        self.stamps_ns = start_ns + np.round(np.arange(1, steps + 1) * dt * 1e9).astype(np.int64)
        std = values['sensor_noise_std'] if noise_std is None else noise_std
        rng = np.random.default_rng(seed)
        self.noise = rng.normal(0.0, std, size=(4,) + self.states.shape[:2]) if std > 0 else \
            np.zeros((4,) + self.states.shape[:2])

    def joint_states(self):
        """Return (position, velocity, effort) of joint_states, each (steps, n)."""
        out = self.outputs
        return (out.link_position + self.noise[0], out.link_velocity + self.noise[1],
                out.spring_torque)

    def motor_states(self):
        """Return (position, velocity, effort) of motor_states, each (steps, n)."""
        out = self.outputs
        return (out.motor_position + self.noise[2], out.motor_velocity + self.noise[3],
                out.motor_torque)
