"""HybridController: whole control periods on the Pinocchio model, no simulator.

The Cartesian wrench the robot applies at the TCP is recovered from the torques as
F = (Jᵀ)⁺ (τ − g(q̄)) (static robot, q̄ at the nullspace posture: no damping, no nullspace torque).
"""
import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lwr_hybrid_control import kinestatic, spatial
from lwr_hybrid_control.hybrid_controller import ControllerConfig, HybridController
from lwr_hybrid_control.impedance import (cartesian_inertia, damping_design, impedance_torque, joint_limit_torque,
                                          pose_error)
from lwr_hybrid_control.robot import RobotModel
import pinocchio as pin
from numerics import (EPS, MATRIX_TO_QUATERNION, QUATERNION_TO_MATRIX, assert_close, cond, fixed_point_error,
                      log3_bound, norm, nullspace_bounds, product_error, solve_error)

START = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])   # the simulator's initial posture
DT = 0.001
Z_FORCE = [0, 0, 1, 0, 0, 0]


@pytest.fixture(scope='module')
def robot():
    return RobotModel()


def equilibrium(robot, q=START):
    """Motor positions that hold the link positions q statically (K (θ − q) = g(q))."""
    return q + robot.gravity(q) / robot.K


# the setpoint's leash (setpoint_limits.py) slack: tests that hold θ fixed while the setpoint moves
# centimetres away test the spring and the damper, not the leash
NO_LEASH = {'setpoint_leash': 10.0, 'setpoint_leash_angle': 10.0}
# the setpoint steps to the speed limits towards a single goal (no acceleration ramp, and no
# lowering for the lag such a step would make the TCP lag by: limit_tcp_speed): the tests below
# were written for that profile; the ramp and the TCP speed limit have their own tests
STEP_TO_SPEED = {'max_linear_acceleration': 1e6, 'max_angular_acceleration': 1e6, 'limit_tcp_speed': False}
def contraction(robot, q):
    """An upper bound on L = |K⁻¹ ∂g/∂q|₂ of the q̄ iteration T(q) = θ − K⁻¹ g(q) near q: twice its
    value at q (the iterates stay within 1e-3 rad, where ∂g/∂q changes by far less than that)."""
    dg = pin.computeGeneralizedGravityDerivatives(robot.model, robot.model.createData(), np.asarray(q, float))
    return 2 * float(np.linalg.norm(dg / robot.K[:, None], 2))


def gravity_torque_bound(controller):
    """|τ − g(q̄)| with nothing but gravity to hold: x̃ is p − x_d at rounding level (eps |p|,
    and log3 of R R_dᵀ: 9 eps), K x̃ through Jᵀ, and the three sums of Eq. 10 (eps |g| each)."""
    robot = controller.robot
    x_tilde_bound = EPS * norm(controller.tcp_position) + log3_bound(0.0, 9 * EPS)
    return (norm(robot.J) * max(controller.config.stiffness) * x_tilde_bound + 3 * EPS * norm(robot.g)
            + product_error(robot.J.T, np.full(6, max(controller.config.stiffness) * x_tilde_bound)))


def make(robot, **overrides):
    return HybridController(robot, ControllerConfig(**{**STEP_TO_SPEED, **overrides}))


def world_to_sensor(robot, wrench_world_at_sensor):
    """A wrench in base axes about the sensor origin, as the sensor reports it (sensor axes)."""
    R_s = robot.R_sensor
    return np.concatenate((R_s.T @ wrench_world_at_sensor[:3], R_s.T @ wrench_world_at_sensor[3:]))


def run(controller, theta, steps, t0=0.0, measured_world=None, theta_dot=None):
    """``steps`` periods at fixed θ, fresh F/T data each period (a force in base axes at the
    sensor, None = no data at all). Returns the torques and the time reached."""
    robot = controller.robot
    theta_dot = np.zeros(7) if theta_dot is None else theta_dot
    taus = []
    t = t0
    for _ in range(steps):
        if measured_world is not None and controller._started:
            controller.set_measured_wrench(world_to_sensor(robot, np.asarray(measured_world, float)), t)
        elif measured_world is not None:
            robot.update(robot.q_bar(theta))
            controller.set_measured_wrench(world_to_sensor(robot, np.asarray(measured_world, float)), t)
        taus.append(controller.step(theta, theta_dot, t))
        t += DT
    return np.array(taus), t


def cartesian_wrench(controller, tau):
    robot = controller.robot
    robot.update(controller.q_bar)
    return np.linalg.lstsq(robot.J.T, tau - robot.g, rcond=None)[0]


def wrench_bound(controller, tau, F, setpoint_steps=0):
    """Rounding of F = (Jᵀ)⁺ (τ − g) against its exact value: τ = g + Jᵀ F (Eq. 5, 9, 10) rounds
    by γ₆ |Jᵀ| |F| plus eps (|τ| + |g|) for each of its sums and for τ − g (four), F's own frame
    change (R, r x f) by 6 eps |F|; then the least-squares solve through Jᵀ. A setpoint that
    travelled ``setpoint_steps`` rate-limited increments carries one rounding eps |x_d| per step,
    times the stiffness."""
    robot = controller.robot
    rhs = product_error(robot.J.T, F) + 4 * EPS * (norm(tau) + norm(robot.g)) + 6 * EPS * norm(robot.J.T) * norm(F)
    spring = setpoint_steps * EPS * norm(controller.setpoint_position) * max(controller.config.stiffness)
    return solve_error(robot.J.T, F, rhs) + spring


# ---------------------------------------------------------------------------- start and sign
@pytest.mark.parametrize('selection', [[0] * 6, Z_FORCE, [1, 1, 1, 1, 1, 1]])
def test_start_pose_without_goal_offset_gives_the_gravity_torque(robot, selection):
    controller = make(robot, selection_vector=selection)
    theta = equilibrium(robot)
    taus, _ = run(controller, theta, 20, measured_world=np.zeros(6))
    for tau in taus:
        assert_close(tau, robot.gravity(controller.q_bar), gravity_torque_bound(controller), 'τ = g')
    # q̄'s contraction stops after a step < robot.q_bar_residual (its tolerance, 1e-10)
    assert_close(controller.q_bar, START, fixed_point_error(robot.q_bar_residual + 2 * EPS * norm(theta),
                                                            contraction(robot, START)), 'q̄')
    assert controller.fault_count == 0
    # before any goal the goal is the reference pose: the start pose (through the filter: a
    # pseudo-twist of zero; R to a quaternion and back)
    p, quaternion = controller.filtered_goal
    assert_close(p, controller.tcp_position, 2 * EPS * norm(p), 'goal p')
    assert_close(spatial.quaternion_to_matrix(quaternion), controller.tcp_rotation,
                 2 * MATRIX_TO_QUATERNION + QUATERNION_TO_MATRIX + 9 * EPS, 'goal R')


def test_force_goal_without_contact_presses_towards_the_plate(robot):
    """Goal +10 N along z (the plate below pushes up), nothing measured: the robot pushes down."""
    controller = make(robot, selection_vector=Z_FORCE)
    theta = equilibrium(robot)
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
    taus, _ = run(controller, theta, 300, measured_world=np.zeros(6))
    F = cartesian_wrench(controller, taus[-1])
    assert controller.force.output[2] < 0 and controller.wrench_error[2] < 0
    assert F[2] < -5.0                      # P term alone is −0.5 · 10, plus the integral
    bound = wrench_bound(controller, taus[-1], F)
    assert_close(F[2], controller.force.output[2], bound, 'F_z')
    assert_close(F[[0, 1, 3, 4, 5]], 0.0, bound, 'F others')    # a pure force at the TCP
    # the TCP acceleration this torque produces points down too
    robot.update(controller.q_bar)
    assert (robot.J @ robot.M_inv @ (taus[-1] - robot.g))[2] < 0


def test_too_much_contact_force_makes_the_robot_back_off(robot):
    controller = make(robot, selection_vector=Z_FORCE)
    theta = equilibrium(robot)
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
    taus, _ = run(controller, theta, 300, measured_world=[0, 0, 20.0, 0, 0, 0])   # plate pushes 20 N
    # base -> sensor (the test) -> compliant = base (the controller): two rotations by R_s (Pinocchio,
    # orthonormal to 16 eps) and their products (9 eps), the moment's lever |p_s| (6 eps)
    assert_close(controller.measured_wrench_compliant[:3], [0, 0, 20.0],
                 (2 * 16 + 2 * 9 + 6) * EPS * 20.0 * (1 + norm(robot.p_sensor)), 'F_ext')
    assert cartesian_wrench(controller, taus[-1])[2] > 5.0


def test_force_about_the_compliant_origin_option(robot):
    """'compliant_origin': the force through o_c = base origin is, at the TCP, f plus (o_c − p) x f."""
    controller = make(robot, selection_vector=Z_FORCE, force_application_point='compliant_origin',
                      compliant_frame_reference='base')
    theta = equilibrium(robot)
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
    taus, _ = run(controller, theta, 100, measured_world=np.zeros(6))
    F = cartesian_wrench(controller, taus[-1])
    f = np.array([0, 0, controller.force.output[2]])
    assert_close(F, np.concatenate((f, np.cross(-controller.tcp_position, f))), wrench_bound(controller, taus[-1], F),
                 'F')


def test_nullspace_posture_task_exerts_no_cartesian_force(robot):
    """Posture away from the nullspace posture: a joint torque, but J̄ᵀ (τ − g) = 0 at the TCP."""
    posture = START + [0.3, 0, 0.3, 0, -0.2, 0, 0.1]
    controller = make(robot, nullspace_posture=list(posture), nullspace_posture_at_start=False,
                      nullspace_stiffness=10.0, nullspace_damping=0.0)
    taus, _ = run(controller, equilibrium(robot), 3)
    robot.update(controller.q_bar)
    tau_ns = taus[-1] - robot.g
    assert np.abs(tau_ns).max() > 0.5
    Lambda = np.linalg.inv(robot.J @ robot.M_inv @ robot.J.T)
    assert_close(Lambda @ robot.J @ robot.M_inv @ tau_ns, np.zeros(6),
                 _nullspace_force_bound(robot, -10.0 * (controller.q_bar - posture), taus[-1], Lambda), 'J̄ᵀ τ_ns')


def _nullspace_force_bound(robot, tau_0, tau, Lambda_check):
    """J̄ᵀ (τ − g) of a projected τ₀ (numerics.nullspace_bounds with the controller's Λ), plus
    the rounding of τ = g + τ_ns, of τ − g and of the check's own product with its Λ."""
    Lambda, _ = cartesian_inertia(robot.J, robot.M_inv)
    tau_ns = tau - robot.g
    bound = nullspace_bounds(robot.J, robot.M_inv, Lambda, tau_0, tau_ns)[1]
    sums = 2 * EPS * (np.abs(tau) + np.abs(robot.g))
    return (bound + norm(np.abs(Lambda_check) @ np.abs(robot.J) @ np.abs(robot.M_inv) @ sums)
            + product_error(Lambda_check, robot.J, robot.M_inv, tau_ns))


# ---------------------------------------------------------------------------- damper on ẋ − ẋ_d
NO_NULLSPACE = {'nullspace_stiffness': 0.0, 'nullspace_damping': 0.0, 'joint_limit_gain': 0.0}
V_MAX, W_MAX = 0.6, 0.5                                       # config/controller.yaml rate limits


def moving_setpoint(robot, periods, **overrides):
    """A far goal (0.5 m along a slanted direction, turned 1.5 rad about a slanted axis; within the
    workspace, min_elbow_angle: 1 m was beyond, and moved in): the setpoint moves at the rate
    limits, v_max along the direction and w_max about the axis (0.18 m in 300 periods). The
    TCP moves with it: θ̇ = J⁺ ẋ_d at a fixed θ (no nullspace task and no inertia feed-forward, so
    τ_ic is Eq. 5 alone; the feed-forward has its own tests, test_setpoint_feed.py).
    Returns the controller, θ̇ and ẋ_d."""
    # the fixed θ leaves the TCP behind: leash slack
    overrides = {**NO_LEASH, 'inertia_feedforward': 'off', **overrides}
    controller = make(robot, max_linear_speed=V_MAX, max_angular_speed=W_MAX, **NO_NULLSPACE, **overrides)
    theta = equilibrium(robot)
    run(controller, theta, 1)
    direction = np.array([0.6, -0.48, 0.64])                   # unit
    axis = np.array([0.0, 0.8, 0.6])                           # unit
    p0, R0 = controller.tcp_position.copy(), controller.tcp_rotation.copy()
    controller.set_goal_pose(p0 + 0.5 * direction, spatial.matrix_to_quaternion(spatial.exp3(1.5 * axis) @ R0))
    x_dot_d = np.concatenate((V_MAX * direction, W_MAX * axis))
    robot.update(controller.q_bar)
    theta_dot = np.linalg.pinv(robot.J) @ x_dot_d
    run(controller, theta, periods, t0=DT, theta_dot=theta_dot)
    return controller, theta_dot, x_dot_d


def damping_wrench(controller):
    """D-part of Eq. 5 recovered from τ_ic: Jᵀ F = g − τ_ic, F = K_x x̃ + D_x (ẋ − ẋ_d)."""
    robot = controller.robot
    robot.update(controller.q_bar)
    F = np.linalg.lstsq(robot.J.T, robot.g - controller.tau_ic, rcond=None)[0]
    x_tilde = pose_error(controller.tcp_position, controller.tcp_rotation, controller.setpoint_position,
                         controller.setpoint_rotation)
    return F - np.asarray(controller.config.stiffness) * x_tilde


def setpoint_twist_bound(controller, periods):
    """|ẋ_d − [v_max u; w_max a]| after ``periods`` rate-limited steps of moving_setpoint: the step
    is v_max dt along goal − x_d, whose direction carries the roundings of the goal (eps |p|) and of
    every step (eps |p| each) over the distance left; the rotation's step is w_max dt along
    log3(R_goal R_dᵀ), whose entries carry exp3 and the products (33 eps) per step, through log3
    (sensitivity 1.5 + θ, θ <= π/2) over the angle left; + the step's own and 1/dt's roundings."""
    n = periods + 1
    distance_left = 1.0 - V_MAX * DT * periods
    angle_left = 1.5 - W_MAX * DT * periods
    linear = V_MAX * (6 * EPS + 2 * n * EPS * (norm(controller.setpoint_position) + 1.0) / distance_left)
    angular = W_MAX * (6 * EPS + (42 + 33 * n) * EPS * (1.5 + 1.5) / angle_left)
    return linear + angular


def test_setpoint_twist_is_the_rate_limited_setpoint_change_per_period(robot):
    controller, _, x_dot_d = moving_setpoint(robot, 50)
    assert_close(controller.setpoint_twist, x_dot_d, setpoint_twist_bound(controller, 50), 'ẋ_d')
    position, rotation = controller.setpoint_position.copy(), controller.setpoint_rotation.copy()
    controller.step(equilibrium(robot), np.zeros(7), 51 * DT)
    # x_d + step − x_d: two roundings of |x_d|, over dt
    assert_close((controller.setpoint_position - position) / DT, x_dot_d[:3],
                 setpoint_twist_bound(controller, 51) + 2 * EPS * norm(position) / DT, 'Δx_d / dt')
    # exp3(step) R_d R_dᵀ: 33 + 9 eps entries, log3 of a small angle (numerics.log3_bound), over dt
    assert_close(spatial.log3(controller.setpoint_rotation @ rotation.T) / DT, x_dot_d[3:],
                 setpoint_twist_bound(controller, 51) + log3_bound(W_MAX * DT, 42 * EPS) / DT, 'ΔR_d / dt')


def test_damper_acts_on_the_velocity_relative_to_the_moving_setpoint(robot):
    """Setpoint at constant velocity, TCP moving with it: no damping force once the velocity feed
    has settled (its low-pass, T = 10 ms, is within 1e-13 after 0.3 s)."""
    controller, theta_dot, x_dot_d = moving_setpoint(robot, 300)
    assert controller.config.track_setpoint_velocity            # the default
    robot.update(controller.q_bar)
    # θ̇ = J⁺ ẋ_d by SVD: J J⁺ ẋ_d = ẋ_d to 7 eps cond(J) |ẋ_d| (a consistent system), + J θ̇'s rounding
    twist_error = 7 * EPS * cond(robot.J) * norm(x_dot_d) + product_error(robot.J, theta_dot)
    assert_close(robot.J @ theta_dot, x_dot_d, twist_error, 'J θ̇')
    # the low-pass after 299 updates: (T/(T + dt))²⁹⁹ of ẋ_d left, its recursion's rounding
    # (3 eps per update, contracted: 3 eps (T + dt)/dt) and ẋ_d's own (setpoint_twist_bound)
    a = 0.01 / (0.01 + DT)
    feed_error = (a ** 299 + 3 * EPS / (1 - a)) * norm(x_dot_d) + setpoint_twist_bound(controller, 300)
    assert_close(controller.damped_twist, x_dot_d, feed_error, 'low-passed ẋ_d')
    # D_x (J θ̇ − ẋ_d^filtered): both errors through D_x, plus the wrench's recovery (wrench_bound)
    Lambda, A = cartesian_inertia(robot.J, robot.M_inv)
    D_x = damping_design(Lambda, controller.config.stiffness, controller.config.damping_ratio, A)
    F = np.linalg.lstsq(robot.J.T, robot.g - controller.tau_ic, rcond=None)[0]
    assert_close(damping_wrench(controller), np.zeros(6), norm(D_x) * (twist_error + feed_error)
                 + wrench_bound(controller, controller.tau_ic, F), 'D (ẋ − ẋ_d)')
    # not trivially zero: the same motion with Eq. 5 as printed is damped by D_x J θ̇
    Lambda, A = cartesian_inertia(robot.J, robot.M_inv)
    D_x = damping_design(Lambda, controller.config.stiffness, controller.config.damping_ratio, A)
    assert np.linalg.norm((D_x @ x_dot_d)[:3]) > 20.0             # N


def test_without_tracking_the_damper_is_eq5_as_printed(robot):
    controller, theta_dot, x_dot_d = moving_setpoint(robot, 300, track_setpoint_velocity=False)
    robot.update(controller.q_bar)
    Lambda, A = cartesian_inertia(robot.J, robot.M_inv)
    D_x = damping_design(Lambda, controller.config.stiffness, controller.config.damping_ratio, A)
    F = np.linalg.lstsq(robot.J.T, robot.g - controller.tau_ic, rcond=None)[0]
    assert_close(damping_wrench(controller), D_x @ robot.J @ theta_dot, wrench_bound(controller, controller.tau_ic, F)
                 + 2 * product_error(D_x, robot.J, theta_dot), 'D_x J θ̇')
    x_tilde = pose_error(controller.tcp_position, controller.tcp_rotation, controller.setpoint_position,
                         controller.setpoint_rotation)
    expected = impedance_torque(robot.J, x_tilde, robot.J @ theta_dot, controller.config.stiffness, D_x, robot.g)
    # the same Eq. 5 twice: each rounds Jᵀ (K x̃ + D_x J θ̇) and its sums
    spring_damper = (np.abs(np.asarray(controller.config.stiffness) * x_tilde)
                     + np.abs(D_x) @ np.abs(robot.J @ theta_dot))
    assert_close(controller.tau_ic, expected, 2 * (product_error(robot.J.T, spring_damper) + product_error(
        D_x, robot.J, theta_dot) + 2 * EPS * norm(controller.tau_ic)), 'τ_ic')


def test_velocity_feed_is_a_first_order_low_pass_of_the_setpoint_twist(robot):
    """From rest a far goal steps ẋ_d to the rate limits; the feed follows
    v_n = ẋ_d (1 − (T / (T + dt))ⁿ) (no torque step), and decays the same way once x_d stops."""
    T = 0.01
    controller, _, x_dot_d = moving_setpoint(robot, 7, setpoint_velocity_time_constant=T)
    # the first period (t = 0) anchors; the goal arrives before period 1 at t = DT
    # 7 updates of 3 roundings each on |ẋ_d|, the test's power (7) and ẋ_d's own error
    feed_error = (3 * 7 + 7) * EPS * norm(x_dot_d) + setpoint_twist_bound(controller, 7)
    assert_close(controller.damped_twist, x_dot_d * (1 - (T / (T + DT)) ** 7), feed_error, 'v₇')
    controller, _, x_dot_d = moving_setpoint(robot, 7, setpoint_velocity_time_constant=0.0)
    assert_close(controller.damped_twist, x_dot_d, feed_error, 'T = 0')     # T = 0: unfiltered


def test_setpoint_twist_has_no_component_along_a_force_axis(robot):
    controller = make(robot, selection_vector=Z_FORCE)
    theta = equilibrium(robot)
    run(controller, theta, 1)
    controller.set_goal_pose(controller.tcp_position + [0.1, -0.05, 0.2], controller.tcp_pose[1])
    for _ in range(20):
        run(controller, theta, 1, t0=controller._last_time + DT)
        assert controller.setpoint_twist[2] == 0.0 and controller.damped_twist[2] == 0.0
    # v_max dt along the filtered direction: its norm to 4 eps, ÷ dt (2), the step's rounding of |x_d|
    assert np.linalg.norm(controller.setpoint_twist[:2]) == pytest.approx(
        V_MAX, abs=6 * EPS * V_MAX + 2 * EPS * norm(controller.setpoint_position) / DT)


# ---------------------------------------------------------------------------- joint-limit avoidance
# q1 = 2.85: 0.117 rad from its upper limit. (Not q4: the self-motion of this arm keeps the elbow
# angle, a q4 torque is all Cartesian, its projection is zero.)
NEAR_LIMIT = START + np.array([2.85, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def test_joint_limit_term_exerts_no_cartesian_force(robot):
    """q1 inside the margin: the repulsion is a joint torque of the nullspace, J̄ᵀ Δτ = 0."""
    theta = equilibrium(robot, NEAR_LIMIT)
    taus = {}
    for gain in (0.0, 100.0):
        controller = make(robot, joint_limit_gain=gain, joint_limit_margin=0.25)
        taus[gain], _ = run(controller, theta, 3)
    robot.update(controller.q_bar)
    delta = taus[100.0][-1] - taus[0.0][-1]
    assert np.abs(delta).max() > 1.0                               # Nm: the term is active
    Lambda = np.linalg.inv(robot.J @ robot.M_inv @ robot.J.T)
    tau_limit = joint_limit_torque(controller.q_bar, robot.lower_limits + 0.25, robot.upper_limits - 0.25, 100.0)
    # Δτ = P τ_l: bounded as one projection, plus the other run's τ (the difference of two τ)
    bound = _nullspace_force_bound(robot, tau_limit, taus[100.0][-1], Lambda) + _nullspace_force_bound(
        robot, np.zeros(7), taus[0.0][-1], Lambda)
    assert_close(Lambda @ robot.J @ robot.M_inv @ delta, np.zeros(6), bound, 'J̄ᵀ Δτ')
    # it pushes q1 away from its upper limit: the projected torque accelerates q1 downwards
    assert tau_limit[0] < 0 and (robot.M_inv @ delta)[0] < 0


def test_joint_limit_term_is_zero_outside_the_margin_and_continuous_at_it(robot):
    """q1 from 0.3 rad outside to 1 mrad inside the margin: the torque added by the repulsion is
    exactly zero outside and at most |P|₂ k (depth inside) with P the nullspace projector, so it
    starts from zero at the margin (no step)."""
    margin, gain = 0.25, 100.0
    boundary = robot.upper_limits[0] - margin
    added = []
    for offset in (0.3, 1e-3, 1e-6, -1e-6, -1e-3):                # > 0: outside the margin
        q = START.copy()
        q[0] = boundary - offset
        theta = equilibrium(robot, q)
        tau = make(robot, joint_limit_gain=gain, joint_limit_margin=margin).step(theta, np.zeros(7), 0.0)
        controller = make(robot, joint_limit_gain=0.0, joint_limit_margin=margin)
        added.append(np.abs(tau - controller.step(theta, np.zeros(7), 0.0)).max())
        robot.update(controller.q_bar)
        Lambda = np.linalg.inv(robot.J @ robot.M_inv @ robot.J.T)
        P = np.eye(7) - robot.J.T @ Lambda @ robot.J @ robot.M_inv
        depth = max(0.0, controller.q_bar[0] - boundary)           # q̄ (not θ) inside the margin
        assert added[-1] <= np.linalg.norm(P, 2) * gain * depth + 1e-12, (offset, added[-1], depth)
        if offset > 0:
            assert depth == 0.0 and added[-1] == 0.0                # outside: exactly nothing
    assert added[-2] < 1e-3 and added[-1] > 0.01                    # 1 µrad inside: ~0; 1 mrad: acting


# ---------------------------------------------------------------------------- kinestatic filtering
def test_goal_offset_along_a_force_axis_produces_no_impedance_force(robot):
    theta = equilibrium(robot)
    offset = np.array([0.05, 0.0, 0.1])
    forces = {}
    for name, selection in (('motion', [0] * 6), ('z force', Z_FORCE)):
        controller = make(robot, selection_vector=selection, **NO_LEASH)
        run(controller, theta, 1, measured_world=np.zeros(6))
        start_p, start_q = controller.tcp_pose
        controller.set_goal_pose(start_p + offset, start_q)
        taus, _ = run(controller, theta, 600, t0=DT, measured_world=np.zeros(6))
        forces[name] = cartesian_wrench(controller, taus[-1])
        if name == 'z force':   # the filtered goal and the setpoint keep the reference z
            # the goal's sum, the filter's difference, projection (0/1 in base axes) and sum: 4 eps |p|
            goal_error = 4 * EPS * norm(start_p + offset)
            assert_close(controller.filtered_goal[0], start_p + [0.05, 0, 0], goal_error, 'filtered goal')
            # the setpoint reached it after rate-limited steps (then copied), each step rounding eps |p|
            assert_close(controller.setpoint[0], start_p + [0.05, 0, 0], goal_error + 600 * EPS * norm(start_p),
                         'setpoint')
    bound = max(wrench_bound(controller, F, F, setpoint_steps=600) for F in forces.values())
    assert_close(forces['motion'], [75.0, 0, 150.0, 0, 0, 0], bound, 'motion')   # −K x̃
    assert_close(forces['z force'], [75.0, 0, 0.0, 0, 0, 0], bound, 'z force')


def test_setpoint_is_rate_limited(robot):
    controller = make(robot, max_linear_speed=0.1)
    theta = equilibrium(robot)
    run(controller, theta, 1)
    p0, quaternion = controller.tcp_pose
    controller.set_goal_pose(p0 + [0.0, 0.2, 0.0], quaternion)
    run(controller, theta, 100, t0=DT)
    # 100 steps of 0.1 mm, each rounding the sum (eps |x_d|) and the step (4 eps of 0.1 mm)
    assert_close(controller.setpoint[0], p0 + [0.0, 0.01, 0.0], 100 * EPS * (norm(p0) + 0.01) + EPS * norm(p0),
                 'setpoint')   # 0.1 m/s · 0.1 s


def test_goal_in_the_compliant_frame(robot):
    frame = [0.1, -0.2, 0.3, 0.0, 0.0, np.pi / 2]
    controller = make(robot, compliant_frame=frame, compliant_frame_reference='base')
    run(controller, equilibrium(robot), 1)
    controller.set_goal_pose([0.01, 0.02, 0.03], [0, 0, 0, 1], frame='compliant')
    p_c, R_c = spatial.pose_from_xyzrpy(frame)
    # p_c + R_c v on both sides: the product and the sum (R_c's entries: rpy, 6 eps)
    assert_close(controller._goal_position, p_c + R_c @ [0.01, 0.02, 0.03],
                 2 * (product_error(R_c, [0.01, 0.02, 0.03]) + 6 * EPS * 0.04 + EPS * norm(p_c)), 'goal in Σ_c')
    controller.set_goal_wrench([1, 2, 3, 0.1, 0.2, 0.3], frame='compliant')
    np.testing.assert_array_equal(controller.filtered_wrench, np.zeros(6))   # s = 0: P_a = 0, exactly nothing


def test_goals_beyond_the_core_limits_are_refused_and_the_last_good_goal_stays(robot):
    """Finite but extreme goals (components near 1.8e308) overflowed in the compliant-to-base
    conversion or in the filters (a goal set before the first period only at the anchor, one kept
    across a frame change only there): kept as inf, every later period faulted for good. The core
    now refuses positions beyond POSITION_LIMIT from the base and wrenches beyond WRENCH_LIMIT at
    set time, so no filter product can overflow, before or after the start."""
    from lwr_hybrid_control.hybrid_controller import POSITION_LIMIT, WRENCH_LIMIT
    frame = [0.1, 0.0, 0.3, 0.7, 0.3, 0.2]
    theta = equilibrium(robot)
    for started in (False, True):
        controller = make(robot, compliant_frame=frame, selection_vector=[1, 0, 0, 0, 0, 0],
                          compliant_frame_reference='base')
        t = run(controller, theta, 1)[1] if started else 0.0
        controller.set_goal_pose([0.01, 0.0, 0.0], [0, 0, 0, 1], frame='compliant')
        controller.set_goal_wrench([5.0, 0, 0, 0, 0, 0], frame='compliant')
        goal, wrench = controller._goal_position.copy(), controller._goal_wrench_base.copy()
        for position, where in (([1.7e308, 1.7e308, 0.0], 'compliant'), ([1.7e308] * 3, 'compliant'),
                                ([POSITION_LIMIT * 1.01, 0.0, 0.0], 'base')):
            with pytest.raises(ValueError, match=r'goal position .* m from the base, beyond 1000 m'):
                controller.set_goal_pose(position, [0, 0, 0, 1], frame=where)
        for w in ([1.7e308, 1.7e308, 0, 0, 0, 0], [0, 0, 0, 0, 0, WRENCH_LIMIT * 1.01]):
            with pytest.raises(ValueError, match=r'goal wrench .* beyond 1e\+06'):
                controller.set_goal_wrench(w, frame='compliant')
        np.testing.assert_array_equal(controller._goal_position, goal)
        np.testing.assert_array_equal(controller._goal_wrench_base, wrench)
        # a frame change re-filters the kept goals: still finite
        controller.configure({'compliant_frame': [-0.2, 0.1, 0.4, -0.5, 0.2, 1.0]})
        taus, _ = run(controller, theta, 50, t0=t)
        assert controller.fault_count == 0 and np.isfinite(taus).all()
        assert np.isfinite(controller.filtered_goal[0]).all() and np.isfinite(controller.filtered_wrench).all()
    # a compliant frame beyond the limit is refused as a whole (config unchanged)
    before = controller.config
    for origin in ([1e306, 0, 0], [1e300, 1e300, 0], [POSITION_LIMIT * 1.01, 0, 0]):
        with pytest.raises(ValueError, match='compliant_frame origin .* beyond 1000 m'):
            controller.configure({'compliant_frame': origin + [0, 0, 0.7]})
    assert controller.config == before


@pytest.mark.parametrize('changes, named', [
    ({'length_scale': 5e-324}, 'length_scale'), ({'length_scale': 1e308}, 'length_scale'),
    ({'length_scale': 10 ** 400}, 'length_scale'), ({'stiffness': [10 ** 400] + [1500.0] * 5}, 'stiffness'),
    ({'nullspace_posture': 5.0}, 'nullspace_posture'), ({'damping_ratio': 10 ** 400}, 'damping_ratio')])
def test_extreme_configuration_values_are_refused_naming_the_field(robot, changes, named):
    """A length scale of 5e-324 m made the wrench filter NaN (every period faulted), 1e308 m the
    setpoint; an int beyond the float range raised OverflowError, a scalar posture TypeError."""
    controller = make(robot)
    before = controller.config
    with pytest.raises(ValueError, match=named):
        controller.configure(changes)
    assert controller.config == before


def test_measured_wrench_is_brought_to_the_compliant_frame(robot):
    frame = [-0.3, 0.1, 0.4, 0.2, -0.1, 0.7]
    controller = make(robot, compliant_frame=frame, compliant_frame_reference='base')
    theta = equilibrium(robot)
    w_sensor = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    controller.set_measured_wrench(w_sensor, 0.0)
    controller.step(theta, np.zeros(7), 0.0)
    p_c, R_c = spatial.pose_from_xyzrpy(frame)
    expected = kinestatic.change_wrench_frame(w_sensor, robot.R_sensor, robot.p_sensor, R_c, p_c)
    # two evaluations of one frame change: R_cᵀ R_s (16 eps rotations, 9 eps product), the lever
    # p_s − p_c (eps |p|) in r x f (6 eps), each on |w| (1 + |r|)
    lever = norm(robot.p_sensor - p_c)
    change = ((2 * 16 + 2 * 9) * EPS * (1 + lever) + 6 * EPS * lever + EPS * (norm(robot.p_sensor) + norm(p_c))) * norm(
        w_sensor) * (1 + lever)
    assert_close(controller.measured_wrench_compliant, expected, 2 * change, 'F_ext in Σ_c')


def test_tool_weight_compensation(robot):
    controller = make(robot, tool_weight_compensation=True)
    theta = equilibrium(robot)
    controller.step(theta, np.zeros(7), 0.0)
    f = robot.R_sensor.T @ (0.3 * np.array([0, 0, -9.81]))         # a hanging tool reads its weight
    controller.set_measured_wrench(np.concatenate((f, np.cross([0, 0, 0.08], f))), DT)
    controller.step(theta, np.zeros(7), DT)
    # the weight m g in sensor axes twice (test, controller: R_sᵀ, 9 eps + R_s's 16 eps), the
    # moment com x f (3 eps), their difference (eps), then the frame change to Σ_c (as above)
    weight = 0.3 * 9.81
    lever = norm(robot.p_sensor)
    bound = 2 * ((16 + 9 + 3 + 1) * EPS * weight * (1 + 0.08)) * (1 + lever) + EPS * weight * (1 + lever)
    assert_close(controller.measured_wrench_compliant, np.zeros(6), bound, 'weight removed')


# ---------------------------------------------------------------------------- continuity
def moving_run(controller, steps, t0, events=None):
    """A smooth joint motion with a smooth contact wrench; ``events`` {step: changes}."""
    robot = controller.robot
    theta_eq = equilibrium(robot)
    taus = []
    for i in range(steps):
        t = t0 + i * DT
        theta = theta_eq + 0.03 * np.sin(2 * np.pi * 0.5 * t) * np.array([1, 0.5, -0.5, 1, 0.3, 0.5, 0.2])
        theta_dot = 0.03 * 2 * np.pi * 0.5 * np.cos(2 * np.pi * 0.5 * t) * np.array([1, 0.5, -0.5, 1, 0.3, 0.5, 0.2])
        if controller._started:
            contact = np.array([2.0, -1.0, 8.0 + np.sin(3 * t), 0.2, -0.1, 0.05])
            controller.set_measured_wrench(world_to_sensor(robot, contact), t)
        if events and i in events:
            controller.configure(events[i])
        taus.append(controller.step(theta, theta_dot, t))
    return np.array(taus)


def test_selection_and_frame_changes_mid_motion_keep_the_torque_continuous(robot):
    # the frame of the second event is a pose in the base frame
    controller = make(robot, selection_vector=Z_FORCE, max_linear_speed=0.02, compliant_frame_reference='base')
    run(controller, equilibrium(robot), 1)
    p0, quaternion = controller.tcp_pose
    controller.set_goal_pose(p0 + [0.1, 0.1, -0.05], quaternion)
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0.5])
    events = {300: {'selection_vector': [1, 0, 0, 0, 0, 1]},
              600: {'compliant_frame': [0.2, 0.1, 0.3, 0.0, 0.3, np.pi / 2]},
              900: {'selection_vector': [0, 0, 1, 1, 0, 0], 'force_kp': [1.5] * 6}}
    taus = moving_run(controller, 1200, DT, events)
    steps = np.abs(np.diff(taus, axis=0)).max(axis=1)     # steps[i] = |τ(i+1) − τ(i)|, Nm
    for event in events:
        # the period of the change steps no more than its neighbours (where the motion, the
        # rate-limited goals and the integrators change τ by up to ~0.1 Nm per period); switching
        # without the bumpless transfer steps by 0.5, 1.5 and 17 Nm here
        neighbours = max(steps[event - 2], steps[event])
        assert steps[event - 1] < 1.5 * neighbours + 0.01, (event, steps[event - 2:event + 1])
        # after a hand-over F_d of the new force axes moves from the measured wrench to the goal at
        # max_wrench_rate (50 N/s), fed forward (task_transition.PressRamp): the force law's output
        # moves by up to (1 + K_p) 0.05 N (Nm) per period, ~0.27 Nm at the joints here
        assert steps[event - 1] < 0.3
    assert controller.fault_count == 0
    np.testing.assert_array_equal(controller.kinestatic_filter.selection_vector, [0, 0, 1, 1, 0, 0])


def test_axis_leaving_the_force_subspace_fades(robot):
    controller = make(robot, selection_vector=Z_FORCE)
    theta = equilibrium(robot)
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
    _, t = run(controller, theta, 300, measured_world=np.zeros(6))
    held = controller.force.output[2]
    controller.configure({'selection_vector': [0] * 6})
    run(controller, theta, 200, t0=t, measured_world=np.zeros(6))     # 0.2 s = one fade time
    # 200 factors exp(−dt/τ), each rounded (3 eps) (test_force), vs exp(−1)
    assert controller.force.output[2] == pytest.approx(held * np.exp(-1.0), rel=(3 * 200 + 4) * EPS)


# ---------------------------------------------------------------------------- F/T staleness
def test_stale_force_torque_data_freezes_the_force_loop(robot):
    controller = make(robot, selection_vector=Z_FORCE, ft_timeout=0.05)
    theta = equilibrium(robot)
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
    taus, t = run(controller, theta, 200, measured_world=np.zeros(6))
    assert not controller.ft_stale
    last_fresh = taus[-1]
    waiting, t = run(controller, theta, 40, t0=t)            # no new data: within the timeout
    assert not controller.ft_stale                           # the last reading is still used
    assert np.abs(waiting[0] - last_fresh).max() < 0.1        # one period of integration
    stale_taus, t = run(controller, theta, 100, t0=t)
    assert controller.ft_stale
    integral = controller.force_integral[2]
    more, t = run(controller, theta, 100, t0=t)
    assert controller.force_integral[2] == integral           # held
    assert controller.force.output[2] == integral             # P term zero
    np.testing.assert_array_equal(more[-1], stale_taus[-1])
    back, _ = run(controller, theta, 5, t0=t, measured_world=np.zeros(6))
    assert not controller.ft_stale
    assert np.abs(back[0] - more[-1]).max() < 0.1             # data returns: no jump (the P term is 5 N)


def test_no_data_at_all_is_stale(robot):
    controller = make(robot, selection_vector=Z_FORCE)
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
    taus, _ = run(controller, equilibrium(robot), 50)
    assert controller.ft_stale
    assert_close(taus[-1], robot.gravity(controller.q_bar), gravity_torque_bound(controller), 'τ = g (stale)')


# ---------------------------------------------------------------------------- configure / goals
BAD_CHANGES = [
    ({'stiffness': [1500.0, 1500.0, 1500.0]}, 'stiffness'),
    ({'selection_vector': [0, 0, 2, 0, 0, 0]}, 'selection_vector'),
    ({'stiffness': [1500.0, -1.0, 1500.0, 200.0, 200.0, 200.0]}, 'stiffness'),
    ({'force_kp': [0.5, 0.5, float('nan'), 0.5, 0.5, 0.5]}, 'force_kp'),
    ({'damping_ratio': -0.1}, 'damping_ratio'),
    ({'metric': 'euclid'}, 'metric'),
    ({'torque_limits': [200.0] * 7}, 'torque_limits'),
    ({'joint_stiffness': [0.0] * 7}, 'joint_stiffness'),
    ({'nullspace_posture': [0.0] * 6}, 'nullspace_posture'),
    ({'anti_windup': 'yes'}, 'anti_windup'),
    ({'ft_timeout': 0.0}, 'ft_timeout'),
    ({'compliant_frame': [0.0] * 5}, 'compliant_frame'),
    ({'max_linear_speed': float('inf')}, 'max_linear_speed'),
    ({'force_application_point': 'flange'}, 'force_application_point'),
    ({'no_such_parameter': 1.0}, 'no_such_parameter'),
    ({'stiffness': [1600.0] * 6, 'integral_limit': [-1.0] * 6}, 'integral_limit'),   # atomic
    ({'track_setpoint_velocity': 'yes'}, 'track_setpoint_velocity'),
    ({'track_setpoint_velocity': 1}, 'track_setpoint_velocity'),
    ({'setpoint_velocity_time_constant': -0.01}, 'setpoint_velocity_time_constant'),
    ({'setpoint_velocity_time_constant': float('nan')}, 'setpoint_velocity_time_constant'),
    ({'joint_limit_margin': -0.1}, 'joint_limit_margin'),
    ({'joint_limit_margin': 1.5}, 'joint_limit_margin'),
    ({'joint_limit_margin': [0.3] * 7}, 'joint_limit_margin'),
    ({'joint_limit_gain': -1.0}, 'joint_limit_gain'),
    ({'joint_limit_gain': float('inf')}, 'joint_limit_gain'),
    ({'joint_limit_gain': True}, 'joint_limit_gain'),
]


@pytest.mark.parametrize('changes, field', BAD_CHANGES)
def test_bad_configure_is_refused_naming_the_field_and_changes_nothing(robot, changes, field):
    theta = equilibrium(robot)
    controller, twin = make(robot, selection_vector=Z_FORCE), make(robot, selection_vector=Z_FORCE)
    for c in (controller, twin):
        c.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
        run(c, theta, 20, measured_world=np.zeros(6))
        c.set_goal_pose(c.tcp_position + [0.05, 0, 0], c.tcp_pose[1])
    before = dataclasses.replace(controller.config)
    with pytest.raises(ValueError, match=field):
        controller.configure(changes)
    assert controller.config == before
    a, _ = run(controller, theta, 20, t0=0.02, measured_world=np.zeros(6))
    b, _ = run(twin, theta, 20, t0=0.02, measured_world=np.zeros(6))
    np.testing.assert_array_equal(a, b)


def test_good_configure_takes_effect(robot):
    theta = equilibrium(robot)
    # the spring force is read 83 ms after the setpoint stopped: without the (decaying) velocity
    # feed of the damper, i.e. Eq. 5 as printed, it is K x̃ alone
    controller = make(robot, track_setpoint_velocity=False)
    run(controller, theta, 1)
    controller.set_goal_pose(controller.tcp_position + [0, 0, 0.01], controller.tcp_pose[1])
    taus, t = run(controller, theta, 100, t0=DT)
    F = cartesian_wrench(controller, taus[-1])
    assert_close(F[2], 15.0, wrench_bound(controller, taus[-1], F, setpoint_steps=100), 'K_z 1 cm')
    controller.configure({'stiffness': [1500.0, 1500.0, 500.0, 200.0, 200.0, 200.0]})
    # ramped over impedance_ramp_time T (0.5 s): one period later K_z = 1500 - 1000 DT / T
    ramp_time = controller.config.impedance_ramp_time
    periods = round(ramp_time / DT)
    # the ramp's K_z: at most a rounding of |K| per period of it (an increment or a blend) and 4
    # for the blend's own arithmetic, times x̃ = 0.01 m
    ramp = (periods + 4) * EPS * 1500.0 * 0.01
    taus, t = run(controller, theta, 1, t0=t)
    F = cartesian_wrench(controller, taus[-1])
    assert_close(F[2], (1500.0 - 1000.0 * DT / ramp_time) * 0.01,
                 wrench_bound(controller, taus[-1], F, setpoint_steps=101) + ramp, 'K_z ramping')
    taus, _ = run(controller, theta, periods, t0=t)
    F = cartesian_wrench(controller, taus[-1])
    assert_close(F[2], 5.0, wrench_bound(controller, taus[-1], F, setpoint_steps=101 + periods) + ramp,
                 'K_z after the ramp')
    assert controller.config.stiffness == (1500.0, 1500.0, 500.0, 200.0, 200.0, 200.0)


@pytest.mark.parametrize('call, match', [
    (lambda c: c.set_goal_pose([np.nan, 0, 0], [0, 0, 0, 1]), 'position'),
    (lambda c: c.set_goal_pose([0, 0, np.inf], [0, 0, 0, 1]), 'position'),
    (lambda c: c.set_goal_pose([0, 0, 0.5], [0, 0, 0, 0]), 'zero'),
    (lambda c: c.set_goal_pose([0, 0, 0.5], [0, 0, np.nan, 1]), 'quaternion'),
    (lambda c: c.set_goal_pose([0, 0, 0.5], [0, 0, 0, 1], frame='world'), 'frame'),
    (lambda c: c.set_goal_wrench([0, 0, np.nan, 0, 0, 0]), 'wrench'),
    (lambda c: c.set_goal_wrench([0, 0, 1.0]), 'wrench'),
    (lambda c: c.set_goal_wrench([0] * 6, frame='tool'), 'frame'),
    (lambda c: c.set_measured_wrench([0, 0, np.inf, 0, 0, 0], 0.0), 'measured'),
])
def test_bad_goals_are_refused_and_the_last_valid_goal_kept(robot, call, match):
    controller = make(robot, selection_vector=Z_FORCE)
    run(controller, equilibrium(robot), 1)
    goal = controller.tcp_position + [0.02, 0.0, 0.0]
    controller.set_goal_pose(goal, [0, 0, 0, 1])
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
    pose_before = controller.filtered_goal
    wrench_before = controller.filtered_wrench.copy()
    with pytest.raises(ValueError, match=match):
        call(controller)
    np.testing.assert_array_equal(controller.filtered_goal[0], pose_before[0])
    np.testing.assert_array_equal(controller.filtered_goal[1], pose_before[1])
    np.testing.assert_array_equal(controller.filtered_wrench, wrench_before)


def test_non_unit_quaternion_is_normalised(robot):
    controller = make(robot)
    run(controller, equilibrium(robot), 1)
    quaternion = np.array([0.1, 0.2, 0.3, 0.9])
    for scale in (3.0, 1e300):       # 1e300: its norm overflows; was refused as a 'zero' quaternion
        controller.set_goal_pose([-0.5, 0.1, 0.5], scale * quaternion)
        # normalised (7 eps), to R (16), through the filter (a zero rotation of the pseudo-twist
        # would be exact; here the goal's own: log3/exp3 of R R_refᵀ, 36 + 24 + 2 · 9 eps) and back
        # to a quaternion (MATRIX_TO_QUATERNION); the test's own normalisation (7 eps)
        assert_close(controller.filtered_goal[1], quaternion / np.linalg.norm(quaternion),
                     2 * 7 * EPS + QUATERNION_TO_MATRIX + (36 + 24 + 18 + 24 * 2.5) * EPS + MATRIX_TO_QUATERNION,
                     'normalised goal')


def test_non_finite_inputs_hold_the_last_good_torque(robot):
    controller = make(robot)
    theta = equilibrium(robot)
    good = controller.step(theta, np.zeros(7), 0.0)
    bad = controller.step(theta * np.nan, np.zeros(7), DT)
    np.testing.assert_array_equal(bad, good)
    assert controller.fault_count == 1 and 'non-finite' in controller.last_fault
    np.testing.assert_array_equal(controller.step(theta, np.zeros(6), 2 * DT), good)   # wrong shape
    # before any good step: the gravity torque... of nothing known yet: zeros, finite
    fresh = make(robot)
    assert np.all(np.isfinite(fresh.step([np.inf] * 7, np.zeros(7), 0.0)))


# ---------------------------------------------------------------------------- property test
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_torques_are_finite_and_within_limits_for_any_state_and_goal(robot, data):
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    selection = data.draw(st.lists(st.integers(0, 1), min_size=6, max_size=6))
    reference = data.draw(st.sampled_from(['task_start', 'base']))
    controller = make(robot, selection_vector=selection, anti_windup=data.draw(st.booleans()),
                      compliant_frame=list(rng.uniform(-1, 1, 6)), compliant_frame_reference=reference)
    # with 'task_start' the compliant frame is placed at the first good period: goals in it before are refused
    unplaced = lambda frame: frame == 'compliant' and reference == 'task_start' and not controller._started
    q = rng.uniform(robot.lower_limits, robot.upper_limits)
    theta = q + robot.gravity(q) / robot.K
    t = 0.0
    for step in range(data.draw(st.integers(2, 30))):
        frame = ('base', 'compliant')[step % 2]
        if data.draw(st.booleans()):
            position = rng.uniform(-1.5, 1.5, 3)
            quaternion = rng.normal(size=4)
            if unplaced(frame):
                with pytest.raises(ValueError, match='before the first control period'):
                    controller.set_goal_pose(position, quaternion, frame=frame)
            else:
                controller.set_goal_pose(position, quaternion, frame=frame)
        if data.draw(st.booleans()):
            if unplaced(frame):
                with pytest.raises(ValueError, match='before the first control period'):
                    controller.set_goal_wrench(rng.uniform(-500, 500, 6), frame=frame)
            else:
                controller.set_goal_wrench(rng.uniform(-500, 500, 6), frame=frame)
        if data.draw(st.booleans()):
            controller.set_measured_wrench(rng.uniform(-1000, 1000, 6), t)
        theta_dot = rng.uniform(-3, 3, 7)
        theta = theta + rng.normal(0, 0.05, 7)
        if data.draw(st.integers(0, 9)) == 0:
            theta[rng.integers(7)] = np.nan
        t += data.draw(st.sampled_from([DT, 0.0, -DT, 0.5]))
        tau = controller.step(theta, theta_dot, t)
        assert tau.shape == (7,)
        assert np.all(np.isfinite(tau))
        assert np.all(np.abs(tau) <= controller._torque_limits)


def test_common_projector_spans_the_shared_directions():
    from lwr_hybrid_control.task_transition import common_projector as _common_projector
    e = np.eye(3)
    # an SVD of Aᵀ B (backward stable: U orthonormal to 6 · 3 eps), U's columns through A and
    # C Cᵀ (9 eps each): 3 (18 + 9 + 9) eps on entries <= 1; R's own 6 eps (rpy) through A
    bound = 3 * (18 + 9 + 9) * EPS + 2 * 6 * EPS
    assert_close(_common_projector(e[:, [2]], e[:, [0, 2]]), np.diag([0.0, 0.0, 1.0]), bound, 'z ∩ xz')
    np.testing.assert_array_equal(_common_projector(e[:, [0, 1]], e[:, [2]]), np.zeros((3, 3)))   # cos 0: none
    np.testing.assert_array_equal(_common_projector(e, e[:, :0]), np.zeros((3, 3)))
    R = spatial.rpy_to_matrix([0.0, 0.0, 0.5])                 # x-y plane turned about z
    assert_close(_common_projector(e[:, [0, 1]], R[:, [0, 1]]), np.diag([1.0, 1.0, 0.0]), bound, 'xy ∩ Rxy')
    np.testing.assert_array_equal(_common_projector(e[:, [0]], R[:, [0]]), np.zeros((3, 3)))   # cos 0.5 rad: none


def test_a_task_change_keeps_the_setpoint_offset_along_common_force_axes_and_hands_the_rest_to_the_force_law(robot):
    """Hand-over (task_transition): along z (force-controlled before and after) the setpoint stays
    and the reference keeps its offset (the spring's preload against a plate stays); along x
    (motion before, force after; no F/T data: all of the spring force taken for a press) the
    setpoint moves onto the TCP and the force law takes over its spring; along y (motion in both)
    the setpoint stays, the reference is the TCP. Then x and z leave: the setpoint moves onto the
    TCP along them."""
    controller = make(robot, selection_vector=Z_FORCE)
    theta = equilibrium(robot)
    run(controller, theta, 1)
    p0, quaternion = controller.tcp_pose
    controller.set_goal_pose(p0 + [0.02, 0.01, 0.0], quaternion)
    run(controller, theta, 200, t0=DT)                        # the setpoint moves in x, y; theta held
    offset = controller.setpoint_position - controller.tcp_position
    assert abs(offset[0]) > 0.01 and abs(offset[1]) > 0.005
    controller.setpoint_position = controller.setpoint_position + [0.0, 0.0, 0.025]   # as in contact
    setpoint = controller.setpoint_position.copy()
    controller.configure({'selection_vector': [1, 0, 1, 0, 0, 0]})
    reference = np.asarray(controller.kinestatic_filter.reference_position)
    # reference = p + P_common (x_d − p), and x_d's hand-over along x: the common projector's
    # rounding (test above) on the offset, and the sums
    bound = 3 * (18 + 9 + 9) * EPS * norm(setpoint - controller.tcp_position) + 2 * EPS * norm(controller.tcp_position)
    assert_close(controller.setpoint_position, [controller.tcp_position[0], setpoint[1], setpoint[2]], bound,
                 'setpoint hand-over')
    assert_close(reference[:2], controller.tcp_position[:2], bound, 'reference x, y')
    assert reference[2] == pytest.approx(setpoint[2], abs=bound)
    # the rotation re-anchored the same way on log3(R_d Rᵀ) (no rotational force axis: the TCP's),
    # exp3 back: log3/exp3 rounding (numerics.log3_bound, 24 + 9 eps)
    assert_close(controller.kinestatic_filter.reference_rotation, controller.tcp_rotation,
                 log3_bound(0.0, 33 * EPS) + 33 * EPS, 'reference R')
    controller.configure({'selection_vector': [0] * 6})
    assert_close(controller.setpoint_position[[0, 2]], controller.tcp_position[[0, 2]], bound, 'x, z leave')
    assert controller.setpoint_position[1] == setpoint[1]


def test_a_single_far_goal_gets_a_trapezoidal_speed_profile(robot):
    """Towards a goal that is not streamed the setpoint accelerates at max_linear_acceleration to
    max_linear_speed, cruises, and brakes to stop at the goal (v <= √(2 a d)): no overshoot."""
    controller = make(robot, max_linear_speed=0.6, max_linear_acceleration=2.0, **NO_LEASH)
    theta = equilibrium(robot)
    run(controller, theta, 1)
    p0, quaternion = controller.tcp_pose
    direction = np.array([0.0, 0.6, -0.8])
    controller.set_goal_pose(p0 + 0.3 * direction, quaternion)
    speeds, travelled = [], []
    for k in range(1, 1000):
        controller.step(theta, np.zeros(7), k * DT)
        speeds.append(float(np.linalg.norm(controller.setpoint_twist[:3])))
        travelled.append(float(direction @ (controller.setpoint_position - p0)))
    speeds = np.array(speeds)
    assert speeds[0] == pytest.approx(2.0 * DT)                      # a dt from rest
    assert np.diff(speeds).max() <= 2.0 * DT * (1 + 1e-9)            # accelerating: at most a dt
    assert speeds.max() == pytest.approx(0.6)                        # cruises at the speed limit
    assert max(travelled) <= 0.3 + 1e-12                             # never beyond the goal
    assert travelled[-1] == pytest.approx(0.3, abs=1e-12) and speeds[-1] == 0.0
    # 0.3 s up, 0.3 s down (0.18 m), 0.12 m at 0.6 m/s: at the goal after ~0.8 s
    assert 0.78 <= DT * (np.argmax(np.array(travelled) >= 0.3 - 1e-12) + 1) <= 0.82


def test_torque_is_the_sum_of_the_impedance_and_force_torques(robot):
    """τ (before Eq. 10's clipping, which does not act here) = τ_ic + τ_fc: the period multiplies
    the sum of its wrenches (force law, spring and damper, the nullspace's J̄ᵀτ₀) by Jᵀ once,
    τ_ic and τ_fc are each term's own product, computed on demand. They differ by the rounding
    of the products, Jᵀ of the summed wrenches and of each (Higham 3.13), and of the sums
    (fails when the force law's wrench is left out of the sum: 7.4 Nm; measured 4e-15 Nm)."""
    theta = equilibrium(robot)
    controller = make(robot, selection_vector=[0, 0, 1, 0, 0, 0], nullspace_stiffness=5.0)
    run(controller, theta, 1, measured_world=[0, 0, 3.0, 0, 0, 0])
    controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
    p0 = controller.tcp_position.copy()
    controller.set_goal_pose(p0 + np.array([0.05, 0.0, 0.0]), controller.tcp_pose[1])
    run(controller, theta + 0.01, 300, t0=DT, measured_world=[0, 0, 3.0, 0, 0, 0], theta_dot=np.full(7, 0.05))
    J, g, w_tcp, spring, tau_ff, tau_0, w_ns = controller._torque_parts
    assert tau_0 is not None and np.abs(w_tcp).max() > 1.0           # every term is busy
    tau_sum = controller.tau_ic + controller.tau_fc
    assert np.all(np.abs(controller.tau) < np.asarray(controller.config.torque_limits))
    parts = [w_tcp, spring, w_ns]
    bound = (2 * product_error(J.T, np.abs(w_tcp) + np.abs(spring) + np.abs(w_ns))
             + sum(product_error(J.T, w) for w in parts)
             + 8 * EPS * norm(np.abs(g) + np.abs(tau_0) + np.abs(J.T) @ sum(np.abs(w) for w in parts)
                              + (0.0 if tau_ff is None else np.abs(tau_ff))))
    assert_close(controller.tau, tau_sum, bound, 'τ − (τ_ic + τ_fc)')


def test_a_checked_step_is_the_step_and_an_unchecked_one_still_refuses(robot):
    """step(..., checked=True) and set_measured_wrench(..., checked=True) (the controller node's
    calls: it has checked θ, θ̇, the wrench and the times) skip only the input checks: the same
    inputs give the same torques bit for bit; the public calls still refuse a wrong length or NaN
    (the step holds the last torque, the wrench the last reading)."""
    theta = equilibrium(robot)
    rng = np.random.default_rng(11)
    a, b = (make(robot, selection_vector=[0, 0, 1, 0, 0, 0]) for _ in range(2))
    for controller in (a, b):
        controller.set_measured_wrench([0, 0, 3.0, 0, 0, 0], 0.0)
    for k in range(200):
        q, q_dot = theta + 1e-3 * rng.standard_normal(7), 0.05 * rng.standard_normal(7)
        if k == 20:
            for controller in (a, b):
                controller.set_goal_wrench([0, 0, 10.0, 0, 0, 0])
        if k >= 50:                                  # fresh readings from here, pressing harder
            wrench = np.array([0.1, -0.2, 3.0 + 0.05 * k, 0.01, 0.0, -0.02])
            a.set_measured_wrench(wrench.tolist(), k * DT)
            b.set_measured_wrench(wrench, k * DT, checked=True)
        np.testing.assert_array_equal(a.step(q, q_dot, k * DT), b.step(q, q_dot, k * DT, checked=True))
    last = b.step(q, q_dot, 200 * DT, checked=True)
    np.testing.assert_array_equal(a.step(q, q_dot, 200 * DT), last)
    for bad in (np.full(6, 0.1), np.full(7, np.nan)):
        np.testing.assert_array_equal(b.step(bad, q_dot, 201 * DT), last)
    assert b.fault_count == 2 and a.fault_count == 0
    for bad_wrench, bad_time in ((np.full(5, 1.0), 0.2), ([0, 0, np.nan, 0, 0, 0], 0.2), (np.zeros(6), np.inf)):
        with pytest.raises(ValueError):
            b.set_measured_wrench(bad_wrench, bad_time)
    # nothing refused entered: b goes on as a, which never saw the bad calls
    np.testing.assert_array_equal(a.step(q, q_dot, 202 * DT), b.step(q, q_dot, 202 * DT, checked=True))
    np.testing.assert_array_equal(a.measured_wrench_compliant, b.measured_wrench_compliant)
