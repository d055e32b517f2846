"""Timing of one control period of HybridController.step (the 1 kHz hot path), no simulator.

    PYTHONPATH=. python benchmarks/bench_controller.py [--steps 20000] [--profile]

Runs one scenario (a force-controlled z axis with fresh F/T data approaching its 10 N goal, a goal
pose 0.25 m away that the TCP, θ held near one posture, never reaches: the setpoint runs ahead to
the leash, is reported out of reach after 0.5 s and is held, the leash watching every period; a
non-zero joint velocity) and reports the median / p99 / max of the wall-clock time per ``step``
call as the controller node calls it (``checked=True``: the node has checked θ, θ̇ and the time),
the same for the public call with its input checks, and the main stages measured separately.
``--profile`` adds a cProfile listing of the hot path (cumulative and internal time).
"""
import argparse
import cProfile
import os
import pstats
import time

import numpy as np
import pinocchio as pin

from lwr_hybrid_control.hybrid_controller import ControllerConfig, HybridController
from lwr_hybrid_control.impedance import cartesian_inertia, damping_design, nullspace_torque, pose_error
from lwr_hybrid_control.robot import RobotModel

START_POSTURE = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])


def make_scenario():
    robot = RobotModel()
    config = ControllerConfig(selection_vector=[0, 0, 1, 0, 0, 0])
    controller = HybridController(robot, config)
    theta = START_POSTURE + robot.gravity(START_POSTURE) / robot.K
    controller.set_measured_wrench(np.zeros(6), 0.0)
    controller.step(theta, np.zeros(7), 0.0)
    p, quaternion = controller.tcp_pose
    controller.set_goal_pose(p + np.array([0.2, 0.1, -0.1]), quaternion)   # far: setpoint keeps moving
    controller.set_goal_wrench([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    return robot, controller, theta


def percentiles(samples_us):
    samples = np.asarray(samples_us)
    return np.median(samples), np.percentile(samples, 99), samples.max()


def time_steps(controller, theta, steps, dt=0.001, checked=True):
    rng = np.random.default_rng(0)
    theta_dot = 0.05 * rng.standard_normal(7)
    wrench = np.array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0])
    samples, cpu = np.empty(steps), np.empty(steps)
    t = 0.0
    for i in range(steps):
        t += dt
        controller.set_measured_wrench(wrench, t)
        start, start_cpu = time.perf_counter(), time.thread_time()
        controller.step(theta + 1e-4 * np.sin(i * 1e-2), theta_dot, t, checked=checked)
        samples[i] = (time.perf_counter() - start) * 1e6
        cpu[i] = (time.thread_time() - start_cpu) * 1e6
    return samples, cpu


def time_stages(robot, controller, theta, repeats):
    """Median time of the main stages, each run on its own (µs)."""
    q = robot.q_bar(theta)
    robot.update(q)
    J, M_inv = robot.J, robot.M_inv
    Lambda, A = cartesian_inertia(J, M_inv)
    K_x = np.array(controller.config.stiffness)
    theta_last = controller.q_bar + controller._deflection         # θ of the last period
    predicted = theta_last - (2.0 * controller._deflection - controller._deflection_prev)
    force, mask, desired = controller.force, controller._mask, controller.desired_wrench
    measured = controller.measured_wrench_compliant.copy()
    p, R = robot.p.copy(), robot.R.copy()
    stages = {
        'q_bar (contraction, predicted start)': lambda: robot.q_bar(theta_last, predicted),
        'pinocchio computeGeneralizedGravity': lambda: pin.computeGeneralizedGravity(robot.model, robot.data, q),
        'robot.update (FK, J, M, M^-1, g)': lambda: robot.update(q, gravity_is_current=True),
        'cartesian_inertia (Lambda, A: Eigen)': lambda: cartesian_inertia(J, M_inv),
        'damping_design (D_x)': lambda: damping_design(Lambda, K_x, 0.7, A),
        'pose_error (Eq. 6)': lambda: pose_error(p, R, controller.setpoint_position, controller.setpoint_rotation),
        'nullspace_torque': lambda: nullspace_torque(J, None, Lambda, q, q, theta, 10.0, 1.0, M_inv=M_inv),
        'measured wrench -> Sigma_c': controller._measured_in_compliant,
        'ForceController.step (Eq. 7-9)': lambda: force.step(measured, desired, mask, 0.001),
        'setpoint rate limit (moving)': lambda: controller._advance_setpoint(1e-9),
    }
    result = {}
    for name, function in stages.items():
        samples = np.empty(repeats)
        for i in range(repeats):
            start = time.perf_counter()
            function()
            samples[i] = (time.perf_counter() - start) * 1e6
        result[name] = np.median(samples)
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=20000)
    parser.add_argument('--profile', action='store_true')
    args = parser.parse_args()

    robot, controller, theta = make_scenario()
    time_steps(controller, theta, 2000)                     # warm-up
    wall, cpu = time_steps(controller, theta, args.steps)
    median, p99, worst = percentiles(wall)
    print(f'HybridController.step over {args.steps} periods: median {median:.1f} us, '
          f'p99 {p99:.1f} us, max {worst:.1f} us wall clock (faults: {controller.fault_count})')
    median, p99, _ = percentiles(cpu)
    print(f'  thread CPU time: median {median:.1f} us, p99 {p99:.1f} us (excludes preemption by other '
          f'processes; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs)')
    median, p99, _ = percentiles(time_steps(controller, theta, args.steps, checked=False)[0])
    print(f'  the public call, its inputs checked (checked=False): median {median:.1f} us, p99 {p99:.1f} us')
    print('  stages, each timed alone (wall clock):')
    for name, value in time_stages(robot, controller, theta, 5000).items():
        print(f'    {name:40s} {value:6.1f} us (median)')

    if args.profile:
        profiler = cProfile.Profile()
        profiler.enable()
        time_steps(controller, theta, 5000)
        profiler.disable()
        stats = pstats.Stats(profiler).strip_dirs()
        stats.sort_stats('tottime').print_stats(20)


if __name__ == '__main__':
    main()
