"""Impedance law (Eq. 5-6), damping design, Cartesian inertia and the nullspace projection."""
import numpy as np
import pytest

from lwr_hybrid_control import spatial
from lwr_hybrid_control.impedance import (LAMBDA_INV_EIGENVALUE_FLOOR, cartesian_inertia, damping_design,
                                          impedance_torque, joint_limit_torque, matrix_sqrt_spd,
                                          nullspace_torque, pose_error)
from lwr_hybrid_control.robot import RobotModel
from numerics import (EPS, assert_close, cond, log3_bound, norm, nullspace_bounds, product_error, scaled_cond,
                      solve_error)

START = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])


@pytest.fixture(scope='module')
def robot():
    return RobotModel()


def Rz(angle):
    return spatial.rpy_to_matrix([0.0, 0.0, angle])


def random_spd(rng, n=6, scale=1.0):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T + n * np.eye(n))


# ---------------------------------------------------------------------------- Eq. 6
def test_pose_error_position_and_orientation_signs():
    R_d = spatial.rpy_to_matrix([0.2, -0.3, 0.5])
    # the current orientation is R_d turned by +0.3 rad about base z
    x_tilde = pose_error(np.array([1.0, 2.0, 3.0]), Rz(0.3) @ R_d, np.array([0.5, 2.0, 3.5]), R_d)
    # p − p_d: 1 rounding of |p| <= 3.5; R R_dᵀ: the rpy rotations (6 eps entries each) and two
    # 3x3 products (9 eps each): 30 eps entries, through log3 (numerics.log3_bound)
    assert_close(x_tilde, [0.5, 0.0, -0.5, 0.0, 0.0, 0.3], EPS * 3.5 + log3_bound(0.3, 30 * EPS), 'x̃')
    # about base x by -0.1
    x_tilde = pose_error(np.zeros(3), spatial.rpy_to_matrix([-0.1, 0, 0]) @ R_d, np.zeros(3), R_d)
    assert_close(x_tilde, [0, 0, 0, -0.1, 0, 0], log3_bound(0.1, 30 * EPS), 'x̃ about x')


def test_pose_error_takes_the_short_way():
    # 3.0 rad vs -3.0 rad about z: the current one is 2π − 6 = 0.283 rad short of the desired
    x_tilde = pose_error(np.zeros(3), Rz(3.0), np.zeros(3), Rz(-3.0))
    # 6 − 2π: 1 rounding of 2π
    assert_close(x_tilde[3:], [0.0, 0.0, 6.0 - 2 * np.pi], log3_bound(2 * np.pi - 6, 21 * EPS) + EPS * 2 * np.pi,
                 'short way')
    assert np.linalg.norm(x_tilde[3:]) <= np.pi


def test_pose_error_matches_the_error_quaternion_to_first_order():
    rng = np.random.default_rng(0)
    for _ in range(5):
        R_d = spatial.exp3(rng.normal(size=3))
        e = 1e-3 * rng.normal(size=3)
        R = spatial.exp3(e) @ R_d
        q = spatial.matrix_to_quaternion(R @ R_d.T)        # [x, y, z, w], w >= 0
        angle = np.linalg.norm(e)
        # R = exp3(e) R_d (24 + 9 eps entries), R R_dᵀ (9): 42 eps entries through log3
        rounding = log3_bound(angle, 42 * EPS)
        # 2 sin(θ/2) n vs θ n: the first-order relation is off by θ³/24 (a truncation, not rounding);
        # the quaternion from R R_dᵀ adds its 8 eps (test_spatial), doubled
        assert_close(pose_error(np.zeros(3), R, np.zeros(3), R_d)[3:], 2 * q[:3], angle ** 3 / 24 + rounding
                     + 2 * (8 + 2 * 42) * EPS, 'x̃ = 2 ε')
        assert_close(pose_error(np.zeros(3), R, np.zeros(3), R_d)[3:], e, rounding, 'x̃ = e')


# ---------------------------------------------------------------------------- Eq. 5
def test_impedance_torque_hand_computed():
    """Two joints; J rows [vx, vy, vz, wx, wy, wz]."""
    J = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    x_tilde = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.1])
    x_dot = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    K_x = np.array([1500.0, 1500.0, 1500.0, 200.0, 200.0, 200.0])
    D_x = 10.0 * np.eye(6)
    g = np.array([1.0, 2.0])
    # K x̃ + D ẋ = [15 + 1, 0, 0, 0, 0, 20];  Jᵀ(...) = [36, 20];  τ = g − Jᵀ(...) = [−35, −18]
    # rounding: K x̃ (1), D ẋ (6), their sum (1), Jᵀ (6), g − (1), on the sizes they produce
    bound = product_error(D_x, x_dot) + product_error(J.T, np.abs(K_x * x_tilde) + np.abs(D_x @ x_dot)) + 2 * EPS * 36
    assert_close(impedance_torque(J, x_tilde, x_dot, K_x, D_x, g), [-35.0, -18.0], bound, 'τ (K diagonal)')
    assert_close(impedance_torque(J, x_tilde, x_dot, np.diag(K_x), D_x, g), [-35.0, -18.0],
                 bound + product_error(J.T, np.diag(K_x), x_tilde), 'τ (K full)')


def test_impedance_damper_on_the_velocity_relative_to_the_setpoint_hand_computed():
    """ẋ_d given: D_x (ẋ − ẋ_d); a TCP moving with the setpoint is not damped."""
    J = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    x_tilde = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.1])
    x_dot = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    x_dot_d = np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    K_x = np.array([1500.0, 1500.0, 1500.0, 200.0, 200.0, 200.0])
    D_x = 10.0 * np.eye(6)
    g = np.array([1.0, 2.0])
    # K x̃ + D (ẋ − ẋ_d) = [15 − 2, 0, 0, 0, 0, 20];  Jᵀ(...) = [33, 20];  τ = g − Jᵀ(...) = [−32, −18]
    relative = x_dot - x_dot_d
    bound = (product_error(D_x, relative) + product_error(J.T, np.abs(K_x * x_tilde) + np.abs(D_x @ relative))
             + 2 * EPS * (36 + norm(D_x) * norm(x_dot_d)))
    assert_close(impedance_torque(J, x_tilde, x_dot, K_x, D_x, g, x_dot_d), [-32.0, -18.0], bound, 'τ (ẋ_d)')
    # ẋ − ẋ = 0 exactly: the same numbers as ẋ = 0
    np.testing.assert_array_equal(impedance_torque(J, x_tilde, x_dot, K_x, D_x, g, x_dot),
                                  impedance_torque(J, x_tilde, np.zeros(6), K_x, D_x, g))
    # None is Eq. 5 as printed (a fixed setpoint)
    np.testing.assert_array_equal(impedance_torque(J, x_tilde, x_dot, K_x, D_x, g, None),
                                  impedance_torque(J, x_tilde, x_dot, K_x, D_x, g))


def test_impedance_spring_pulls_towards_the_setpoint(robot):
    """TCP 1 cm above the setpoint: the Cartesian force F = J̄ᵀ (τ − g) is −K_z x̃ (down)."""
    robot.update(START)
    x_tilde = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    tau = impedance_torque(robot.J, x_tilde, np.zeros(6), np.full(6, 1500.0), np.zeros((6, 6)), robot.g)
    F = np.linalg.lstsq(robot.J.T, tau - robot.g, rcond=None)[0]
    # rounding of τ − g (Jᵀ K x̃, then + g and − g) solved through Jᵀ: a least-squares solve
    tau_error = product_error(robot.J.T, 1500.0 * x_tilde) + 2 * EPS * (norm(tau) + norm(robot.g))
    assert_close(F, [0, 0, -15.0, 0, 0, 0], solve_error(robot.J.T, F, tau_error), 'F')


# ---------------------------------------------------------------------------- damping design
def test_damping_design_for_a_point_mass_is_the_textbook_value():
    m, zeta = 3.0, 0.7
    k = np.array([1500.0, 1500.0, 500.0, 200.0, 200.0, 200.0])
    D = damping_design(m * np.eye(6), k, zeta)
    # Λ^½ by eigh: backward error 6 eps |Λ| on Λ = m I, through the square root's derivative
    # 1/(2√m), then scaled by 2 ζ √k: 2 · 6 eps |Λ|/(2√m) · √k_max, plus the products' rounding
    bound = 6 * EPS * norm(m * np.eye(6)) / np.sqrt(m) * np.sqrt(k.max()) + product_error(np.sqrt(m) * np.eye(6),
                                                                                          np.sqrt(k))
    assert_close(D, np.diag(2 * zeta * np.sqrt(m * k)), bound, 'D')
    # per-axis damping ratios
    zetas = np.array([0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
    assert_close(damping_design(m * np.eye(6), k, zetas), np.diag(2 * zetas * np.sqrt(m * k)), bound, 'D(ζ)')


def test_damping_design_is_symmetric_positive_definite_and_matches_the_factors():
    rng = np.random.default_rng(1)
    for _ in range(5):
        Lambda = random_spd(rng, scale=0.5)
        k = rng.uniform(100, 2000, 6)
        D = damping_design(Lambda, k, 0.7)
        np.testing.assert_array_equal(D, D.T)                # X + Xᵀ is symmetric in floating point too
        assert np.linalg.eigvalsh(D).min() > 0
        A, K1 = matrix_sqrt_spd(Lambda), np.diag(np.sqrt(k))
        # eigh's backward error 6 eps |Λ| through the root's derivative 1/(2√λ_min) (|δA|), then
        # A A: 2 |A| |δA| + its rounding; D = 0.7 (A K₁ + K₁ A): 2 · 0.7 |δA| |K₁| + rounding
        lam = np.linalg.eigvalsh(Lambda)
        delta_A = 6 * EPS * norm(Lambda) / (2 * np.sqrt(lam[0])) + product_error(A, np.sqrt(lam), A)
        assert_close(A @ A, Lambda, 2 * norm(A) * delta_A + product_error(A, A), 'A A')
        d_bound = 1.4 * delta_A * norm(K1) + 2 * product_error(A, 0.7 * K1)
        assert_close(D, 0.7 * (A @ K1 + K1 @ A), d_bound, 'D')
        # a full (non-diagonal) K_x gives the same for a diagonal one: its own root K₁ by eigh
        # (on K_x: |δK₁| = 6 eps |K_x| / (2 √k_min)) enters through 2 · 0.7 |A|
        delta_K1 = 6 * EPS * norm(k) / (2 * np.sqrt(k.min())) + product_error(np.eye(6), np.sqrt(k), np.eye(6))
        assert_close(damping_design(Lambda, np.diag(k), 0.7), D, 2 * d_bound + 1.4 * norm(A) * delta_K1, 'D(K full)')


# ---------------------------------------------------------------------------- Λ and the nullspace
def test_cartesian_inertia_is_exact_away_from_singularities(robot):
    robot.update(START)
    Lambda_inv = robot.J @ robot.M_inv @ robot.J.T
    assert np.linalg.eigvalsh(Lambda_inv).min() > LAMBDA_INV_EIGENVALUE_FLOOR    # the floor does not act
    Lambda, A = cartesian_inertia(robot.J, robot.M_inv)
    exact = np.linalg.inv(Lambda_inv)
    # both invert the same Λ⁻¹ backward stably (eigh, LU): 6 eps cond(Λ⁻¹) |Λ| each, plus the
    # rounding of V diag(1/√μ) Vᵀ and of A A (relative to |Λ|: 6 eps each)
    bound = 2 * 6 * EPS * cond(Lambda_inv) * norm(Lambda) + 2 * product_error(A, A)
    assert_close(Lambda, exact, bound, 'Λ')
    assert_close(A @ A, Lambda, 2 * product_error(A, A), 'A A')          # the same product twice
    assert_close(A, A.T, product_error(A, A), 'A symmetric')             # V D Vᵀ, rounded per entry


def test_cartesian_inertia_is_bounded_at_a_singularity(robot):
    robot.update(np.zeros(7))        # straight up: J loses rank
    assert np.linalg.matrix_rank(robot.J, tol=1e-9) < 6
    Lambda, A = cartesian_inertia(robot.J, robot.M_inv)
    assert np.all(np.isfinite(Lambda))
    assert np.linalg.eigvalsh(Lambda).max() <= 1.0 / LAMBDA_INV_EIGENVALUE_FLOOR * (1 + 1e-9)
    assert np.linalg.eigvalsh(Lambda).min() > 0


# ---------------------------------------------------------------------------- joint-limit repulsion
LOWER, UPPER = np.array([-2.0, -1.0]), np.array([2.0, 3.0])


def test_joint_limit_torque_is_zero_outside_the_margin():
    for q in ([0.0, 1.0], [-1.7, 2.7], [1.7, -0.7], [-1.0, 0.5]):       # all >= 0.3 from both limits
        np.testing.assert_array_equal(joint_limit_torque(np.array(q), LOWER + 0.3, UPPER - 0.3, 100.0), [0.0, 0.0])


def test_joint_limit_torque_is_a_spring_from_the_margin_pushing_away_from_the_limit():
    # joint 1 0.1 rad from its lower limit (0.2 inside the margin), joint 2 0.05 from its upper
    tau = joint_limit_torque(np.array([-1.9, 2.95]), LOWER + 0.3, UPPER - 0.3, 100.0)
    # k (clip(q) − q): the margin's sum, the difference (of numbers <= 3.1) and the product
    bound = 100.0 * 2 * EPS * 3.1 + EPS * 40.0
    assert_close(tau, [100.0 * 0.2, -100.0 * 0.25], bound, 'τ inside the margin')
    # beyond the limit it keeps growing linearly
    assert_close(joint_limit_torque(np.array([-2.1, 3.1]), LOWER + 0.3, UPPER - 0.3, 100.0), [40.0, -40.0], bound,
                 'τ beyond the limit')


def test_joint_limit_torque_is_continuous_at_the_margin():
    """No step when a joint enters the margin: |τ| <= k · depth, from zero at the margin."""
    for edge, sign in ((LOWER[0] + 0.3, 1.0), (UPPER[0] - 0.3, -1.0)):
        for depth in (0.0, 1e-9, 1e-6, 1e-3):
            q = np.array([edge - sign * depth, 0.0])
            tau = joint_limit_torque(q, LOWER + 0.3, UPPER - 0.3, 100.0)
            # the test's edge ± depth and the code's difference: 2 roundings of |q| <= 2, times k
            assert tau[0] == pytest.approx(sign * 100.0 * depth, abs=100.0 * 2 * EPS * 2.0 + EPS * 100.0 * depth)
            assert tau[1] == 0.0
        q_out = np.array([edge + sign * 1e-9, 0.0])                      # just outside
        assert joint_limit_torque(q_out, LOWER + 0.3, UPPER - 0.3, 100.0)[0] == 0.0
    # margin 0 or gain 0: nothing, even at the limit
    np.testing.assert_array_equal(joint_limit_torque(np.array([-1.99, 2.99]), LOWER, UPPER, 100.0), [0, 0])
    np.testing.assert_array_equal(joint_limit_torque(np.array([-1.99, 2.99]), LOWER + 0.3, UPPER - 0.3, 0.0), [0, 0])


def test_joint_limit_repulsion_projected_in_the_nullspace_produces_no_cartesian_force(robot):
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(0.8 * robot.lower_limits, 0.8 * robot.upper_limits)
        q[0] = robot.upper_limits[0] - 0.1                               # inside a 0.3 rad margin
        q[5] = robot.lower_limits[5] + 0.05
        robot.update(q)
        J, M_inv = robot.J, robot.M_inv
        Lambda, _ = cartesian_inertia(J, M_inv)
        tau_limits = joint_limit_torque(q, robot.lower_limits + 0.3, robot.upper_limits - 0.3, 100.0)
        assert tau_limits[0] < 0 < tau_limits[5]
        tau = nullspace_torque(J, None, Lambda, q, q, np.zeros(7), 0.0, 0.0, M_inv=M_inv, tau_extra=tau_limits)
        assert np.linalg.norm(tau) > 0.1 * np.linalg.norm(tau_limits)     # not trivially zero
        J_bar = M_inv @ J.T @ Lambda
        _, force_bound, _ = nullspace_bounds(J, M_inv, Lambda, tau_limits, tau)
        assert_close(J_bar.T @ tau, np.zeros(6), force_bound, 'J̄ᵀ τ')
        # the same projector as the posture task: projecting the sum = the sum of the projections
        q_ns, dq = q + rng.normal(0, 0.3, 7), rng.normal(0, 1.0, 7)
        both = nullspace_torque(J, None, Lambda, q, q_ns, dq, 10.0, 1.0, M_inv=M_inv, tau_extra=tau_limits)
        posture = nullspace_torque(J, None, Lambda, q, q_ns, dq, 10.0, 1.0, M_inv=M_inv)
        tau_0 = -10.0 * (q - q_ns) - 1.0 * dq
        # linear in τ₀: the difference is the rounding of the three evaluations (and of the sums)
        sum_bound = sum(nullspace_bounds(J, M_inv, Lambda, t, t)[2] for t in (tau_0 + tau_limits, tau_0, tau_limits))
        assert_close(both, posture + tau, sum_bound + EPS * (norm(both) + norm(tau)), 'P(τ₀ + τ_l) − P τ₀ − P τ_l')


def test_nullspace_torque_produces_no_cartesian_force(robot):
    rng = np.random.default_rng(2)
    for _ in range(3):
        q = rng.uniform(0.8 * robot.lower_limits, 0.8 * robot.upper_limits)
        robot.update(q)
        J, M, M_inv = robot.J, robot.M, robot.M_inv
        Lambda, _ = cartesian_inertia(J, M_inv)
        q_ns, dq = q + rng.normal(0, 0.3, 7), rng.normal(0, 1.0, 7)
        tau_ns = nullspace_torque(J, M, Lambda, q, q_ns, dq, 10.0, 1.0)
        J_bar = M_inv @ J.T @ Lambda                      # dynamically consistent inverse
        tau_0 = -10.0 * (q - q_ns) - 1.0 * dq
        assert np.linalg.norm(tau_ns) > 0.1 * np.linalg.norm(tau_0)   # not trivially zero
        assert np.linalg.eigvalsh(J @ M_inv @ J.T).min() > LAMBDA_INV_EIGENVALUE_FLOOR   # Λ exact, not floored
        # tau_ns used np.linalg.inv(M), the checks Pinocchio's M⁻¹: each accurate to 7 eps
        # scaled_cond(M) |M⁻¹| (Cholesky/LU of an SPD matrix lose its diagonally scaled condition
        # number: 20-90 here, while the plain cond(M) is 10⁴ from the light wrist)
        inverse_error = 2 * 7 * EPS * scaled_cond(M) * np.abs(M_inv)
        acceleration_bound, force_bound, tau_bound = nullspace_bounds(J, M_inv, Lambda, tau_0, tau_ns, inverse_error)
        assert_close(J_bar.T @ tau_ns, np.zeros(6), force_bound, 'J̄ᵀ τ')
        assert_close(J @ M_inv @ tau_ns, np.zeros(6), acceleration_bound, 'J M⁻¹ τ')   # no TCP acceleration
        assert_close(nullspace_torque(J, None, Lambda, q, q_ns, dq, 10.0, 1.0, M_inv=M_inv), tau_ns,
                     tau_bound + nullspace_bounds(J, M_inv, Lambda, tau_0, tau_ns)[2], 'τ(M⁻¹) − τ(M)')
