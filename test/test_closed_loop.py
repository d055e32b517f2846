"""Closed loop: simulator + controller nodes in one process, lock-step, simulated time.

Each test drives the system the way a user would (goal topics, parameters, the plate through the
simulator's parameters) and checks the *physical* result in the simulator: the true TCP pose
(``physics.tcp_pose()``) and the true contact force (``physics.contact_force_world()``, the force
the plate exerts on the ball in world axes). Numbers come from the paper's scenarios (Sec. V,
Fig. 5, Eq. 24-25) and docs/DESIGN.md (wrench sign convention).

Every scenario lasts a few simulated seconds (lock-step runs at a few hundred control periods per
wall second); only the topics a test needs are recorded.
"""
import math

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from numerics import EPS
from support import PRESS_SIM, START, Z_FORCE, press_controller, sample

from lwr_hybrid_control import experiment as ex
from lwr_hybrid_control import spatial
from lwr_hybrid_control.harness import System

PLATE_GONE = [-0.25, 0.0, 0.16, 0.0, 0.0, 0.0]  # the same table 0.5 m lower: contact lost
WALL_TIMEOUT = 120.0                            # s of wall time per run_until: a stuck loop fails


def _rpy(quaternion):
    return [float(v) for v in spatial.matrix_to_rpy(spatial.quaternion_to_matrix(quaternion))]


def _system(context, orientation, sim=None, controller=None, record=None):
    """System starting at S with the given tool orientation (as experiment.run does)."""
    sim_values = {'initial_tcp_pose': [float(v) for v in START] + _rpy(orientation)}
    sim_values.update(sim or {})
    return System(context, sim=sim_values, controller=controller or {}, record=record)


def _press_system(context, **controller):
    """The force-z set-up of Sec. V-C: frictionless plate below S, s = z, Table II stiffness."""
    return _system(context, ex.ORIENTATION_PRESS, sim=PRESS_SIM, controller=press_controller(**controller),
                   record={'/controller/measured_wrench': WrenchStamped})


def _tcp(system):
    position, quaternion = system.sim.physics.tcp_pose()
    return np.array(position), spatial.quaternion_to_matrix(quaternion)


def _run(system, t_end):
    system.run_until(t_end, wall_timeout=WALL_TIMEOUT)


def _sample(system, t_end, dt, probe):
    """Run to ``t_end`` in steps of ``dt``; returns (times, [probe() after each step])."""
    return sample(system, t_end, dt, probe, _run)


def _positions(system, t_end, dt=0.005):
    times, values = _sample(system, t_end, dt, lambda: _tcp(system)[0])
    return times, np.array(values).reshape(-1, 3)


def _contact_forces(system, t_end, dt=0.001):
    times, values = _sample(system, t_end, dt, lambda: np.array(system.sim.physics.contact_force_world()))
    return times, np.array(values).reshape(-1, 3)


def _wrench_series(system, topic):
    messages = system.messages(topic)
    t = np.array([m[0] for m in messages])
    w = np.array([[m[1].wrench.force.x, m[1].wrench.force.y, m[1].wrench.force.z,
                   m[1].wrench.torque.x, m[1].wrench.torque.y, m[1].wrench.torque.z]
                  for m in messages]).reshape(-1, 6)
    return t, w


def _controller_torques(system):
    """(times, 7-column torques) the controller published (other publishers' messages dropped)."""
    messages = [(t, list(m.data)) for t, m in system.messages('/motor_torques')]
    kept = [(t, d) for t, d in messages if len(d) == 7]
    t = np.array([t for t, _ in kept])
    return t, np.array([d for _, d in kept]).reshape(-1, 7)


def _rotation_angle(R_a, R_b):
    return float(np.linalg.norm(spatial.log3(R_a @ R_b.T)))


def _rot(axis, angle):
    return spatial.exp3(np.asarray(axis, dtype=float) * angle)


# --------------------------------------------------------------------------- 1. sign convention


def test_goal_of_plus_10n_along_z_presses_on_the_plate_below_with_10n(ros_context):
    """DESIGN.md: +10 N along z = the plate below pushes up with 10 N; measurement == goal."""
    system = _press_system(ros_context)
    try:
        _run(system, 0.05)
        np.testing.assert_array_equal(system.sim.physics.contact_force_world(), 0.0)   # 4 cm above: no contact
        system.publish_goal_wrench([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
        _run(system, 2.0)
        t, force = _contact_forces(system, 2.5)
        # the plate pushes up (+z world) with the goal force; frictionless: a pure normal force
        assert force[:, 2].mean() == pytest.approx(10.0, abs=0.2)
        # in contact throughout (the simulated contact shows isolated 1 ms spikes and openings at
        # steady press, hence a fraction, not all samples)
        assert np.mean(force[:, 2] > 5.0) > 0.99
        assert np.abs(force[:, :2]).max() < 0.01      # frictionless: ~1e-4 N solver residue
        # the ball (r = 15 mm, centred at the TCP) rests on the face at z = 0.66 m
        p, _ = _tcp(system)
        assert p[2] == pytest.approx(0.66 + 0.015, abs=0.001)
        assert np.linalg.norm(p[:2] - START[:2]) < 0.005
        # the controller's measured wrench (compliant frame = base) reads the same force
        wt, measured = _wrench_series(system, '/controller/measured_wrench')
        window = (wt >= 2.0) & (wt <= 2.5)
        assert window.sum() > 400
        assert measured[window, 2].mean() == pytest.approx(10.0, abs=0.2)
        assert measured[window, 2].mean() == pytest.approx(force[:, 2].mean(), abs=0.1)
        assert np.abs(measured[window, :2].mean(axis=0)).max() < 0.2
    finally:
        system.close()


def test_goal_of_minus_10n_along_z_does_not_press_on_the_plate(ros_context):
    """-10 N along z asks for a pull the plate cannot give: the tool moves away, never presses."""
    system = _press_system(ros_context)
    try:
        _run(system, 0.05)
        system.publish_goal_wrench([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
        t, force = _contact_forces(system, 1.0, dt=0.002)
        np.testing.assert_array_equal(force, 0.0)         # never touched the plate: no contact, no force
        p, _ = _tcp(system)
        assert p[2] > START[2] + 0.02                     # it left upwards (force loop, z up)
        wt, measured = _wrench_series(system, '/controller/measured_wrench')
        assert np.abs(measured[wt > 0.5, 2]).max() < 2.0  # no contact force measured either
    finally:
        system.close()


# --------------------------------------------------------------------------- 2. Fig. 5


def test_motion_along_the_force_axis_is_filtered_fig5(ros_context):
    """s = x, no contact: a goal 5 cm off in x and y moves the tool in y only (Fig. 5a).

    The run is compared with a second one that commands only the y part (s = 0): the filter
    (Eq. 14) must make both the same motion, including the impedance's own transient in x (the
    Cartesian inertia couples the y acceleration into x by ~2 mm at 0.25 m/s; unfiltered, x
    would go 5 cm)."""
    def run(selection, offset, duration):
        system = _system(ros_context, ex.ORIENTATION_MOTION,
                         controller={'selection_vector': selection})
        try:
            _run(system, 0.05)
            R0 = _tcp(system)[1]
            system.publish_goal_pose(START + offset, ex.ORIENTATION_MOTION)
            t, p = _positions(system, duration)
            return t, p, _rotation_angle(_tcp(system)[1], R0)
        finally:
            system.close()

    t, p, turned = run([1, 0, 0, 0, 0, 0], [0.05, 0.05, 0.0], 2.0)
    assert p[-1, 1] - START[1] == pytest.approx(0.05, abs=0.003)         # y followed
    assert abs(p[-1, 0] - START[0]) < 0.002                              # x stayed at S
    assert abs(p[-1, 2] - START[2]) < 0.002
    assert np.abs(p[:, 0] - START[0]).max() < 0.005                      # never near the 5 cm
    assert turned < 0.01
    t_ref, p_ref, _ = run([0, 0, 0, 0, 0, 0], [0.0, 0.05, 0.0], 1.0)
    n = len(t_ref)
    np.testing.assert_array_equal(t[:n], t_ref)                         # the same steps: the same times
    assert np.abs(p[:n] - p_ref).max() < 2e-4


# --------------------------------------------------------------------------- 3. invariance


def test_filtering_follows_a_rotated_and_translated_compliant_frame(ros_context):
    """Sigma_c at S (the task start), turned 45 deg about z, s = x_c: the forbidden direction is the
    rotated x axis."""
    yaw = math.pi / 4
    x_c = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    y_c = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    system = _system(ros_context, ex.ORIENTATION_MOTION,
                     controller={'selection_vector': [1, 0, 0, 0, 0, 0],
                                 'compliant_frame': [0.0, 0.0, 0.0, 0.0, 0.0, yaw]})
    try:
        _run(system, 0.05)
        p0, _ = _tcp(system)
        # a goal 5 cm along x_c: no motion at all
        system.publish_goal_pose(START + 0.05 * x_c, ex.ORIENTATION_MOTION)
        t, p = _positions(system, 1.0)
        assert np.linalg.norm(p - p0, axis=1).max() < 0.002
        # a goal 4 cm along x_c and 4 cm along y_c: the y_c part is followed, the x_c part is not
        # (along the base x axis alone this would be -2.8 mm, along base y +2.8 cm)
        system.publish_goal_pose(START + 0.04 * x_c + 0.04 * y_c, ex.ORIENTATION_MOTION)
        t, p = _positions(system, 2.0)
        step = p[-1] - START
        assert step @ y_c == pytest.approx(0.04, abs=0.003)
        assert abs(step @ x_c) < 0.002
        assert abs(step[2]) < 0.002
    finally:
        system.close()


def test_rotation_about_the_translated_compliant_y_axis_is_filtered_eq24(ros_context):
    """The T'_5 case (Eq. 24-25) closed-loop: insertion task s = [1,1,0,1,1,0], Sigma_c d = 0.2 m
    along x from the TCP. Turning the tool about the compliant y axis (through o_c) is a
    forbidden motion: no translation and no rotation. The selection matrix applied in base axes
    would let d sin(theta) = 2 cm through along z (Eq. 25). Turning about the compliant z axis
    through o_c is a task motion and is followed."""
    d, theta = 0.2, 0.1
    system = _system(ros_context, ex.ORIENTATION_MOTION, sim={'ideal_sensors': True},   # p0 = S exactly
                     controller={'selection_vector': [1, 1, 0, 1, 1, 0],
                                 'compliant_frame': [d, 0.0, 0.0, 0.0, 0.0, 0.0]})   # from the task start S
    try:
        _run(system, 0.05)
        p0, R0 = _tcp(system)
        o_c = START + [d, 0.0, 0.0]
        # forbidden: about y_c through o_c (the goal is 2 cm higher and turned 0.1 rad)
        Ry = _rot([0, 1, 0], theta)
        goal = o_c + Ry @ (p0 - o_c)
        # exactly d sin θ for p0 = S; p0 is S up to the controller's hold, which enters through
        # sin θ and 1 − cos θ (a geometric band), + the rotation's rounding (Ry: 6 eps, product)
        hold = np.abs(p0 - START).max()
        assert goal[2] - p0[2] == pytest.approx(d * math.sin(theta), abs=2 * hold + 16 * EPS * (1 + d))
        system.publish_goal_pose(goal, spatial.matrix_to_quaternion(Ry @ R0))
        t, p = _positions(system, 1.0)
        assert np.linalg.norm(p - p0, axis=1).max() < 0.002
        assert _rotation_angle(_tcp(system)[1], R0) < 0.005
        # allowed: about z_c through o_c -> the tool swings by -d*theta along y and turns theta
        Rz = _rot([0, 0, 1], theta)
        system.publish_goal_pose(o_c + Rz @ (p0 - o_c), spatial.matrix_to_quaternion(Rz @ R0))
        _run(system, 2.0)
        p, R = _tcp(system)
        np.testing.assert_allclose(p - p0, [0.0, -d * theta, 0.0], atol=0.003)
        assert _rotation_angle(R, Rz @ R0) < 0.01
    finally:
        system.close()


# --------------------------------------------------------------------------- 4. live task change


def test_selection_vector_change_mid_motion_is_bumpless(ros_context):
    """Switching z to force control while moving: accepted, no torque step, z stops, y goes on."""
    # the setpoint speed is pinned so that the setpoint itself is still moving at the switch
    # (0.14 m at 0.25 m/s: until t = 0.62 s)
    system = _system(ros_context, ex.ORIENTATION_MOTION,
                     controller={'max_linear_speed': 0.25},          # Sigma_c at S (the task start)
                     record={'/motor_torques': Float64MultiArray})
    limits = system.sim.physics.torque_limits
    try:
        _run(system, 0.05)
        goal = START + [0.0, 0.1, -0.1]
        system.publish_goal_pose(goal, ex.ORIENTATION_MOTION)
        _run(system, 0.3)
        t_change = system.sim_time
        p_change, _ = _tcp(system)
        assert 0.01 < START[2] - p_change[2] < 0.09            # really mid-motion along z
        results = system.set_parameters(system.controller, selection_vector=Z_FORCE)
        assert results[0].successful, results[0].reason
        assert list(system.controller.get_parameter('selection_vector').value) == Z_FORCE
        _run(system, 1.5)
        p_end, _ = _tcp(system)
        assert p_end[1] == pytest.approx(goal[1], abs=0.003)     # y still a motion axis
        assert abs(p_end[2] - p_change[2]) < 0.004               # z: held where the switch was
        assert p_end[2] - goal[2] > 0.02                       # not on to the goal
        t, tau = _controller_torques(system)
        assert len(t) > 1400
        assert np.all(np.isfinite(tau))
        assert np.all(np.abs(tau) <= limits + 1e-9)
        steps = np.abs(np.diff(tau, axis=0)).max(axis=1)
        t_step = t[1:]
        before = steps[(t_step > 0.06) & (t_step <= t_change)].max()
        after = steps[(t_step > t_change) & (t_step <= t_change + 0.5)].max()
        assert after <= 2.0 * before + 0.5, (before, after)
    finally:
        system.close()


# --------------------------------------------------------------------------- 5. bad input


def test_task_changes_while_pressing_keep_the_contact_force(ros_context):
    """In contact with 10 N, the selection vector gains x, then the compliant frame turns 30 deg
    about z and moves: the task re-anchors at the setpoint, whose spring preload against the
    plate (K_z * 2.5 cm = 12.5 N here) stays; the press stays at 10 N throughout. (Re-anchored
    at the TCP pose it peaked at 20.9 N and took ~1 s to come back.)"""
    system = _press_system(ros_context)
    try:
        _run(system, 0.05)
        system.publish_goal_wrench([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
        _run(system, 2.0)
        core = system.controller._core
        preload = core.setpoint_position[2] - _tcp(system)[0][2]
        assert preload > 0.02                          # x_d is 2.5 cm above the pressing TCP
        forces = []
        for change in ([Parameter('selection_vector', value=[1, 0, 1, 0, 0, 0])],
                       [Parameter('compliant_frame', value=[-0.3, 0.1, 0.6, 0.0, 0.0, math.radians(30.0)])]):
            result, = system.controller.set_parameters(change)
            assert result.successful, result.reason
            _, force = _contact_forces(system, system.sim_time + 1.0)
            forces.append(force)
        force = np.concatenate(forces)
        assert force[:, 2].min() > 9.5 and force[:, 2].max() < 10.5
        assert core.setpoint_position[2] - _tcp(system)[0][2] == pytest.approx(preload, abs=1e-3)
    finally:
        system.close()


def test_bad_input_is_refused_and_the_robot_keeps_still(ros_context):
    nan, inf = float('nan'), float('inf')
    system = _system(ros_context, ex.ORIENTATION_MOTION, sim={'ideal_sensors': True},   # steady torque
                     controller={'selection_vector': Z_FORCE},
                     record={'/motor_torques': Float64MultiArray})
    limits = system.sim.physics.torque_limits
    bad_torques = system.driver.create_publisher(Float64MultiArray, 'motor_torques', 10)

    def torques(values):
        msg = Float64MultiArray()
        msg.data = [float(v) for v in values]
        bad_torques.publish(msg)

    away = START + [0.1, 0.05, -0.1]      # every refused goal would move the tool a lot
    q_motion = ex.ORIENTATION_MOTION
    events = [
        (0.25, lambda: system.publish_goal_pose([nan, START[1], START[2]], q_motion)),
        (0.30, lambda: system.publish_goal_pose(away, (0.0, 0.0, 0.0, 0.0))),
        (0.35, lambda: system.publish_goal_pose(away, q_motion, frame_id='world')),
        (0.40, lambda: system.publish_goal_wrench([0.0, 0.0, inf, 0.0, 0.0, 0.0])),
        (0.45, lambda: system.publish_goal_wrench([0.0, 0.0, 20.0, 0.0, 0.0, 0.0], frame_id='tool0')),
        (0.50, lambda: torques([50.0] * 6)),
        (0.55, lambda: torques([50.0] * 8)),
    ]
    try:
        _run(system, 0.2)
        p0, R0 = _tcp(system)
        refused = [
            ({'selection_vector': [0, 0, 2, 0, 0, 0]}, ['selection_vector', 'index 2']),
            ({'stiffness': [1500.0] * 5}, ['stiffness', '6 values', '5']),
            ({'damping_ratio': -0.7}, ['damping_ratio', '-0.7']),
            ({'compliant_frame': [0.0, nan, 0.0, 0.0, 0.0, 0.0]}, ['compliant_frame', 'NaN']),
        ]
        for values, words in refused:
            results = system.set_parameters(system.controller, **values)
            assert len(results) == 1 and not results[0].successful, values
            for word in words:
                assert word in results[0].reason, (values, results[0].reason)
        assert list(system.controller.get_parameter('selection_vector').value) == Z_FORCE
        assert list(system.controller.get_parameter('stiffness').value) == [1500.0, 1500.0, 1500.0,
                                                                            200.0, 200.0, 200.0]
        assert system.controller.get_parameter('damping_ratio').value == 0.7
        assert list(system.controller.get_parameter('compliant_frame').value) == [0.0] * 6
        rejected_before = system.sim.rejected_commands
        positions = []
        for t_event, action in events:
            positions.append(_positions(system, t_event)[1])
            action()
        positions.append(_positions(system, 0.75)[1])
        assert system.sim.rejected_commands - rejected_before == 2
        p = np.concatenate(positions)
        assert len(p) > 100
        assert np.linalg.norm(p - p0, axis=1).max() < 0.002
        p1, R1 = _tcp(system)
        assert _rotation_angle(R1, R0) < 0.002
        t, tau = _controller_torques(system)
        running = t > 0.2
        assert running.sum() > 500                         # the controller kept answering
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limits + 1e-9)
        # the sim applied the controller's torques, not the refused ones: float64 through the topic,
        # the same bits as the last one recorded or, when the run stopped between the simulator's
        # callback and the recorder's (lock-step: which of the two runs first is the executor's
        # choice), as the controller's last published one
        published = system.controller._published_torques
        assert any(np.array_equal(system.sim.command, candidate) for candidate in (tau[-1], published))
    finally:
        system.close()


# --------------------------------------------------------------------------- 6. anti-windup


def test_anti_windup_bounds_the_travel_after_contact_loss(ros_context):
    """Sec. V-C phase IV: the plate disappears; the integral stops at val_max = 100 N, so the tool
    travels about 100 N / 500 N/m = 0.2 m and stops there."""
    system = _press_system(ros_context, anti_windup=True)
    try:
        _run(system, 0.05)
        system.publish_goal_wrench([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
        _run(system, 1.0)
        t, force = _contact_forces(system, 1.2)
        assert force[:, 2].mean() == pytest.approx(10.0, abs=0.5)     # settled on the plate
        results = system.set_parameters(system.sim, surface_pose=PLATE_GONE)
        assert results[0].successful, results[0].reason
        t, p = _positions(system, 3.7, dt=0.01)
        travel = START[2] - p[:, 2]
        assert 0.15 <= travel[-1] <= 0.25
        assert travel.max() <= 0.25
        late = t >= 3.2
        assert np.ptp(p[late, 2]) < 0.002                 # it stopped: no wind-up creep
        assert np.allclose(system.sim.physics.contact_force_world(), 0.0)
    finally:
        system.close()
