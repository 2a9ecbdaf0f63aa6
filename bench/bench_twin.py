"""
The twin of a URDF arm (sim_node with robot_description): its integration error and its cost.

- accuracy: the CRB 15000 URDF twin (config/crb15000_urdf.yaml) held at q = 0, a 10 V step on
  every joint for 0.2 s then released, 2 s at 1 kHz with 1, 2, 4 and the automatic substeps,
  against 32 substeps: the largest error of the link positions and of the deflections; the
  energy kept over 10 s without controller or damping (the arm falls), relative to the largest
  kinetic energy;
- core: CPU per published sample [us] of a step of the twin (the CRB 15000 and the 7-joint
  Panda of bench/urdf_arms.py, automatic substeps) and of the paper's model, in this process;
- sim_node at 1 kHz, real processes: the paper's model, the CRB 15000 twin and the Panda twin:
  achieved rate and the node's CPU share, and the twins' ratio to the paper's model.

``python -m bench.bench_twin [--seconds S]``
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np

from .common import best_time, report
from .harness import collector, CpuMeter, isolate, params_file, start, stop
from .urdf_arms import crb15000_twin_values, PANDA_POSE, panda_twin_values

DT = 1e-3
WARM_UP_S = 4.0


def crb_values(**changes):
    return dict(crb15000_twin_values(), **changes)


def twin_of_values(values):
    from crb_stability.model import ArmDescription, twin_of
    description = ArmDescription.from_urdf(values['robot_description'], values['joint_names'])
    return twin_of(values, description)


def accuracy():
    """Return rows (substeps, position error [rad], deflection error [rad]) and energy kept."""
    twin = twin_of_values(crb_values())
    pose = np.zeros(6)

    def run(substeps):
        x, out = twin.rest_state(pose), []
        for k in range(2000):
            x = twin.step(x, np.full(6, 10.0) if k < 200 else np.zeros(6), DT, substeps)
            out.append(x)
        return np.array(out)

    automatic = twin.substeps(pose, DT)
    reference = run(32)
    rows = []
    for substeps in sorted({1, 2, 4, automatic}):
        states = run(substeps)
        deflection = (states[:, 1] - states[:, 0]) - (reference[:, 1] - reference[:, 0])
        rows.append((substeps, 'automatic' if substeps == automatic else '',
                     float(np.abs(states[:, 0] - reference[:, 0]).max()),
                     float(np.abs(deflection).max())))
    free = twin_of_values(crb_values(joint_damping=[0.0] * 6, back_emf_constant=0.0,
                                     joint_controller=False))
    x = free.rest_state(pose)
    x[1] = x[0]
    start_energy, drift, kinetic = free.energy(x), 0.0, 0.0
    substeps = free.substeps(pose, DT)
    for k in range(10000):
        x = free.step(x, np.zeros(6), DT, substeps)
        if k % 20 == 0:
            drift = max(drift, abs(free.energy(x) - start_energy))
            kinetic = max(kinetic, 0.5 * x[2] @ free.description.mass_matrix(x[0]) @ x[2])
    return rows, drift / kinetic, substeps


def core_costs():
    """Return rows (model, joints, substeps, us per sample, ratio to the paper's model)."""
    from crb_stability.model import FlexibleJointArm
    from crb_stability.params import load_robot_params
    paper = FlexibleJointArm(load_robot_params())
    paper.discretize(DT)
    state, volts = np.zeros((6, 4)), np.full(6, 6.0)
    paper_us = best_time(lambda: paper.step(state, volts, DT)) * 1e6
    rows = [('paper model (FlexibleJointArm.step)', 6, 1, paper_us, 1.0)]
    for name, values, pose in (('CRB 15000 URDF twin', crb_values(), np.zeros(6)),
                               ('Panda twin', panda_twin_values(), np.array(PANDA_POSE))):
        twin = twin_of_values(values)
        substeps = twin.substeps(pose, DT)
        x, zero = twin.rest_state(pose), np.zeros(len(pose))
        us = best_time(lambda: twin.step(x, zero, DT, substeps)) * 1e6
        rows.append((name, len(pose), substeps, us, us / paper_us))
    return rows


def node_share(rclpy, node, values, seconds):
    """Return (achieved rate [Hz], sim_node CPU share) of sim_node at 1 kHz with ``values``."""
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    arrivals = []
    subscription = node.create_subscription(JointState, 'joint_states',
                                            lambda _: arrivals.append(time.monotonic()),
                                            qos_profile_sensor_data)
    path = params_file(dict(values, rate_hz=1000.0))
    sim = start('crb_stability.ros.sim_node', '--ros-args', '--params-file', path)
    try:
        end = time.monotonic() + WARM_UP_S
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        cpu = CpuMeter(sim=sim)
        arrivals.clear()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        share = cpu.shares()['sim']
    finally:
        stop(sim)
        node.destroy_subscription(subscription)
        Path(path).unlink()
    rate = (len(arrivals) - 1) / (arrivals[-1] - arrivals[0]) if len(arrivals) > 1 else 0.0
    return rate, share


def main(argv=None):
    parser = argparse.ArgumentParser(description='the twin of a URDF arm')
    parser.add_argument('--seconds', type=float, default=10.0, help='node window [s]')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    rows, energy, substeps = accuracy()
    report('twin_accuracy', 'The CRB 15000 twin at 1 kHz: error against 32 substeps',
           ('substeps', '', 'link position error [rad]', 'deflection error [rad]'), rows,
           {'energy kept over 10 s, no controller or damping (relative to the largest kinetic '
            f'energy), {substeps} substeps': f'{energy:.2e}'})
    report('twin_core', 'CPU per published sample at 1 kHz, in one process',
           ('model', 'joints', 'substeps', 'us / sample', 'x paper model'), core_costs())
    isolate()
    rclpy, node = collector('bench_twin')
    try:
        rows, paper = [], None
        for name, values in (('paper model', {}), ('CRB 15000 URDF twin', crb_values()),
                             ('Panda twin (7 joints)', panda_twin_values())):
            rate, share = node_share(rclpy, node, values, args.seconds)
            paper = share if paper is None else paper
            rows.append((name, rate, share, share / paper))
        report('twin_node', 'sim_node at 1 kHz: the paper model and two twins',
               ('model', 'achieved [Hz]', 'sim CPU [core]', 'x paper model'), rows)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
