"""
Offline simulation: joint-steps per second of FlexibleJointArm.simulate vs scipy solve_ivp.

Same problem for both: the default arm (tiled to 600 joints for the large case), a sine voltage
held piecewise constant over 1 ms steps. solve_ivp (RK45, rtol 1e-8) integrates one step at a
time, as a zero-order-hold input requires; its result is checked against simulate's.
"""

import sys
import time

from crb_stability.model import FlexibleJointArm
from crb_stability.params import read_params_file, RobotParams, select_joints
import numpy as np
from scipy.integrate import solve_ivp

from .common import best_time, report

DT = 0.001


def arm_of(n_joints):
    """Return the default arm's joints repeated to ``n_joints``."""
    values = select_joints(read_params_file(None), [i % 6 for i in range(n_joints)],
                           [f'joint_{i + 1}' for i in range(n_joints)])
    return FlexibleJointArm(RobotParams.from_values(values))


def voltages(steps, n_joints):
    """Return a sine voltage sequence, shape (steps, n)."""
    t = np.arange(steps) * DT
    return 6.0 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.ones(n_joints)


def solve_ivp_steps(arm, u, dt):
    """Integrate with solve_ivp one zero-order-hold step at a time; return the final state."""
    n = arm.n_joints
    x = np.zeros(4 * n)
    for k in range(u.shape[0]):
        def rhs(_, y, v=u[k]):
            return (np.einsum('nij,nj->ni', arm.A, y.reshape(n, 4)) + arm.B * v[:, None]).ravel()
        x = solve_ivp(rhs, (0.0, dt), x, rtol=1e-8, atol=1e-12).y[:, -1]
    return x.reshape(n, 4)


def main():
    rows = []
    for n_joints, steps, ivp_steps in ((6, 20000, 200), (600, 2000, 20)):
        arm = arm_of(n_joints)
        u = voltages(steps, n_joints)
        seconds = best_time(lambda: arm.simulate(u, DT), repeat=3, number=1)
        start = time.perf_counter()
        final = solve_ivp_steps(arm, u[:ivp_steps], DT)
        ivp_seconds = (time.perf_counter() - start) / ivp_steps * steps
        exact = arm.simulate(u[:ivp_steps], DT)[-1]
        error = float(np.max(np.abs(final - exact)) / max(np.max(np.abs(exact)), 1e-300))
        rate = n_joints * steps / seconds
        ivp_rate = n_joints * steps / ivp_seconds
        rows.append((n_joints, 'FlexibleJointArm.simulate (ZOH, exact)', rate, 1.0, ''))
        rows.append((n_joints, 'scipy solve_ivp RK45, step by step', ivp_rate, ivp_rate / rate,
                     f'{error:.1e}'))
    report('simulation', 'Offline simulation: joint-steps per second (dt = 1 ms)',
           ('joints', 'integrator', 'joint-steps/s', 'relative', 'max rel. difference'), rows)
    return 0


if __name__ == '__main__':
    sys.exit(main())
