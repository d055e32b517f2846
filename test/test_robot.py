"""RobotModel: the LWR4 facts read from the URDF, q̄ by contraction, FK/J, dynamics, IK."""
import numpy as np
import pinocchio as pin
import pytest

from lwr_hybrid_control import spatial
from lwr_hybrid_control.robot import RobotModel
from numerics import EPS, assert_close, fixed_point_error, log3_bound, norm, product_error, scaled_cond

START = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])   # the simulator's initial posture


@pytest.fixture(scope='module')
def robot():
    return RobotModel()


def contraction(robot, q):
    """An upper bound on L = |K⁻¹ ∂g/∂q|₂ of the q̄ iteration T(q) = θ − K⁻¹ g(q) near q: twice its
    value at q (the iterates stay within 1e-3 rad, where ∂g/∂q changes by far less than that)."""
    dg = pin.computeGeneralizedGravityDerivatives(robot.model, robot.model.createData(), np.asarray(q, float))
    return 2 * float(np.linalg.norm(dg / robot.K[:, None], 2))


def q_bar_bound(robot, q, theta):
    """|q̄ − q*| after the contraction stopped with step robot.q_bar_residual (its tolerance), plus
    the rounding of θ (and of each iterate, 2 eps |θ|) carried to the fixed point."""
    return fixed_point_error(robot.q_bar_residual + 2 * EPS * norm(theta), contraction(robot, q))


def gravity_scale(robot):
    """Σ m_i |g| reach: an upper bound on |g(q)| and on the potential energy (Nm, J), reach 1.35 m."""
    return sum(inertia.mass for inertia in robot.model.inertias) * 9.81 * 1.35


def fk_error(position):
    """Rounding of a Pinocchio forward kinematics over 7 joints + 3 fixed frames: each placement
    composes a rotation (cos/sin, 9 eps products) and a translation: 10 × 25 eps on |p| + 1 m."""
    return 10 * 25 * EPS * (norm(position) + 1.0)


def random_postures(robot, count, seed=1):
    rng = np.random.default_rng(seed)
    return [rng.uniform(0.9 * robot.lower_limits, 0.9 * robot.upper_limits) for _ in range(count)]


def test_limits_are_the_lwr4_facts(robot):
    assert robot.joint_names == [f'lwr_joint_{i}' for i in range(1, 8)]
    limits_deg = np.array([170, 120, 170, 120, 170, 120, 170], dtype=float)
    # the URDF writes radians with 10 decimals (5e-11 rad), then degrees(): 2 roundings
    digits = np.degrees(0.5e-10) + 2 * EPS * 204.0
    np.testing.assert_allclose(np.degrees(robot.upper_limits), limits_deg, rtol=0, atol=digits)
    np.testing.assert_allclose(np.degrees(robot.lower_limits), -limits_deg, rtol=0, atol=digits)
    np.testing.assert_array_equal(robot.effort_limits, [176, 176, 100, 100, 100, 38, 38])
    np.testing.assert_allclose(np.degrees(robot.velocity_limits), [110, 110, 128, 128, 204, 184, 184], rtol=0,
                               atol=digits)


def test_default_joint_stiffness_comes_from_the_controller_config(robot):
    np.testing.assert_array_equal(robot.K, [15000, 15000, 10000, 10000, 10000, 5000, 5000])
    with pytest.raises(ValueError, match='joint_stiffness'):
        RobotModel(joint_stiffness=[1.0] * 6)
    with pytest.raises(ValueError, match='joint_stiffness'):
        RobotModel(joint_stiffness=[1.0] * 6 + [0.0])


def test_tool_mass_properties_below_the_sensor(robot):
    assert robot.tool_mass == pytest.approx(0.3, rel=4 * EPS)                 # a sum of the URDF's masses
    np.testing.assert_allclose(robot.tool_com, [0.0, 0.0, 0.08], rtol=0, atol=8 * EPS * 0.08)   # Σ m c / Σ m


def test_q_bar_recovers_the_link_position_at_equilibrium(robot):
    """θ = q + K⁻¹ g(q) is the motor position holding q statically; q̄(θ) must give q back."""
    for q in random_postures(robot, 10) + [START]:
        theta = q + robot.gravity(q) / robot.K
        q_bar = robot.q_bar(theta)                   # cold start at θ
        assert robot.q_bar_residual < 1e-10          # its stopping rule (tol = 1e-10)
        assert_close(q_bar, q, q_bar_bound(robot, q, theta), 'q̄')
        # and it is the equilibrium of the elastic joint: K (θ − q̄) = g(q̄), to K times the last
        # step (K (θ − q̄) − g(q̄) = K (T(q̄) − q̄)) and the rounding of θ − q̄ and g
        assert_close(robot.K * (theta - q_bar), robot.gravity(q_bar), robot.K.max() * (
            robot.q_bar_residual + 2 * EPS * norm(theta)) + 42 * EPS * gravity_scale(robot), 'K (θ − q̄) = g')


def test_q_bar_warm_start_and_data_g_is_gravity_at_the_returned_iterate(robot):
    q = START
    theta = q + robot.gravity(q) / robot.K
    q_bar = robot.q_bar(theta, q_init=q + 1e-3)
    assert_close(q_bar, q, q_bar_bound(robot, q, theta), 'q̄ (warm start)')
    np.testing.assert_array_equal(robot.data.g, robot.gravity(q_bar))
    # stopped early: the iterate returned is the one whose gravity is in data.g
    q_early = robot.q_bar(theta, q_init=q + 1e-2, max_iter=2)
    assert robot.q_bar_residual > 1e-10
    np.testing.assert_array_equal(robot.data.g, robot.gravity(q_early))
    # joint stiffness matters: a softer joint sags more for the same θ
    soft = RobotModel(joint_stiffness=robot.K / 10)
    assert np.abs(soft.q_bar(theta) - q).max() > 1e-3


def test_fk_straight_up_and_gravity_free(robot):
    """All joints at zero = arm straight up: TCP on the z axis at the sum of the offsets."""
    robot.update(np.zeros(7))
    # cos 0 = 1, sin 0 = 0: the rotations are exact, the positions sums of the offsets (6 + 6 roundings)
    offsets = 6 * EPS * 1.35 + 6 * EPS * 1.35
    assert_close(robot.p, [0.0, 0.0, 0.3105 + 0.4 + 0.39 + 0.078 + 0.035 + 0.135], offsets, 'p straight up')
    np.testing.assert_array_equal(robot.R, np.eye(3))
    # every centre of mass on the axis: lever arms of zero, up to the URDF origins' own rounding
    assert_close(robot.g, np.zeros(7), 42 * EPS * gravity_scale(robot), 'g straight up')
    assert_close(robot.p_sensor, [0.0, 0.0, 1.2135], offsets + EPS * 1.35, 'p_sensor straight up')


def test_jacobian_against_finite_differences(robot):
    h = 1e-7
    for q in random_postures(robot, 5, seed=2):
        robot.update(q)
        J, p0, R0 = robot.J.copy(), robot.p.copy(), robot.R.copy()
        J_fd = np.zeros((6, 7))
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = h
            p_plus, R_plus = robot.forward_kinematics(q + dq)
            p_minus, R_minus = robot.forward_kinematics(q - dq)
            J_fd[:3, i] = (p_plus - p_minus) / (2 * h)
            # angular velocity in base axes: R(q+h) = exp([w h]) R(q)
            J_fd[3:, i] = (spatial.log3(R_plus @ R0.T) - spatial.log3(R_minus @ R0.T)) / (2 * h)
        # central differences: truncation h² |∂³x/∂q³| / 6 (|∂³p| <= reach 1.35 m, |∂³R| <= 1) and
        # the rounding of two FKs (fk_error; log3 of R R₀ᵀ: log3_bound) and of q ± h (eps |q|) over 2h
        truncation = h ** 2 * 1.35 / 6
        linear = truncation + (2 * fk_error(p0) + 2 * EPS * norm(q) * 1.35) / (2 * h) + EPS * 1.35
        angular = truncation + (2 * log3_bound(h, 2 * fk_error(p0) + 9 * EPS) + 2 * EPS * norm(q)) / (2 * h)
        assert_close(J[:3], J_fd[:3], linear, 'J_v vs finite differences')
        assert_close(J[3:], J_fd[3:], angular, 'J_w vs finite differences')
        p_fk, R_fk = robot.forward_kinematics(q)
        # the same kinematics on another data (computeJointJacobians' vs framesForwardKinematics' pass)
        assert_close(p0, p_fk, 2 * fk_error(p0), 'p')
        assert_close(R0, R_fk, 2 * fk_error(np.zeros(3)), 'R')


def test_update_dynamics_and_sensor_frame(robot):
    for q in random_postures(robot, 5, seed=3):
        robot.update(q)
        M = robot.M
        np.testing.assert_array_equal(M, M.T)          # crba fills one triangle, the other is a copy
        assert np.linalg.eigvalsh(M).min() > 0
        # M⁻¹ from M's Cholesky factors: |M⁻¹ M − I| <= 7 eps scaled_cond(M) |M⁻¹| |M| (van der
        # Sluis: the light wrist makes cond(M) 10⁴, the diagonally scaled one ~20-90), plus the product
        residual_bound = (7 * EPS * scaled_cond(M) * norm(np.abs(robot.M_inv) @ np.abs(M))
                          + product_error(robot.M_inv, M))
        assert_close(robot.M_inv @ M, np.eye(7), residual_bound, 'M⁻¹ M')
        # the same algorithm on fresh data: at most its rounding, a sum over the 7 bodies of 6x6
        # spatial products per entry (γ₄₂ |M|), should Eigen pick another vector path
        assert_close(M, pin.crba(robot.model, robot.model.createData(), q), 42 * EPS * norm(M), 'crba')
        # the same RNEA on another data: at most its rounding, 7 bodies of 6-vector products (42 eps)
        assert_close(robot.g, robot.gravity(q), 42 * EPS * gravity_scale(robot), 'g')
        p_s, R_s = robot.forward_kinematics(q, 'lwr_ft_sensor')
        # p_sensor = p + R p_tcp→sensor (a constant transform) vs the sensor frame's own FK
        assert_close(robot.p_sensor, p_s, 2 * fk_error(p_s) + product_error(robot.R, [0, 0, 0.135]), 'p_sensor')
        assert_close(robot.R_sensor, R_s, 2 * fk_error(np.zeros(3)) + 9 * EPS, 'R_sensor')
        # the TCP is 0.135 m along the sensor's z axis
        assert_close(robot.p, p_s + 0.135 * R_s[:, 2], 2 * fk_error(p_s) + 2 * EPS * (norm(p_s) + 0.135), 'p_tcp')


def test_gravity_is_the_potential_energy_gradient(robot):
    q = START
    h = 1e-6
    data = robot.model.createData()

    def energy(x):
        return pin.computePotentialEnergy(robot.model, data, x)
    gradient = np.array([(energy(q + h * e) - energy(q - h * e)) / (2 * h) for e in np.eye(7)])
    # truncation h² |∂³V| / 6 (|∂³V| <= gravity_scale), the two energies' rounding (FK on the
    # heights, Σ m g z: 42 eps of gravity_scale) and of q ± h (eps |q| × |g|) over 2h
    scale = gravity_scale(robot)
    bound = h ** 2 * scale / 6 + 2 * (42 * EPS * scale + EPS * norm(q) * scale) / (2 * h) + 42 * EPS * scale
    assert_close(robot.gravity(q), gradient, bound, 'g = ∂V/∂q')


def test_inverse_kinematics_round_trip(robot):
    rng = np.random.default_rng(4)
    for q in random_postures(robot, 4, seed=5):
        p, R = robot.forward_kinematics(q)
        q_init = np.clip(q + rng.normal(0, 0.2, 7), robot.lower_limits, robot.upper_limits)
        q_ik = robot.inverse_kinematics(p, R, q_init)
        assert robot.within_limits(q_ik)
        p_ik, R_ik = robot.forward_kinematics(q_ik)
        # the IK stops when max |[p − p_d; log3(R R_dᵀ)]| < tol = 1e-10 (its default): |δR| <= the
        # angle; + the two FKs' rounding
        assert_close(p_ik, p, 1e-10 + 2 * fk_error(p), 'IK p')
        assert_close(R_ik, R, np.sqrt(3) * 1e-10 + 2 * fk_error(np.zeros(3)), 'IK R')


def test_inverse_kinematics_unreachable_raises(robot):
    with pytest.raises(ValueError, match='unreachable'):
        robot.inverse_kinematics([2.0, 0.0, 0.5], np.eye(3), START, restarts=1, max_iter=100)
    with pytest.raises(ValueError, match='position'):
        robot.inverse_kinematics([np.nan, 0.0, 0.5], np.eye(3), START)


def test_the_controller_models_the_simulators_drives_by_default():
    """One robot: the controller's defaults for the joint stiffness (Eq. 3) and the rotor inertia
    B (Eq. 2) it models are the simulator's (config/controller.yaml and config/sim.yaml hold them
    side by side; a change of one alone fails here)."""
    from lwr_hybrid_control.hybrid_controller import ControllerConfig
    from lwr_sim.physics import SimConfig
    sim, controller = SimConfig.from_yaml(), ControllerConfig()
    assert list(controller.joint_stiffness) == list(sim.joint_stiffness)
    assert list(controller.motor_inertia) == list(sim.rotor_inertia)
