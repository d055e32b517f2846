"""General task models (task_model.py): B given directly, the reciprocal complement a, the
projector identities, the screw, the refusals, and the force law in the coordinates of a (core,
no ROS). Tolerances from test/numerics.py (docs/testing.md)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lwr_hybrid_control import kinestatic as kin
from lwr_hybrid_control import spatial
from lwr_hybrid_control.hybrid_controller import ControllerConfig, HybridController
from lwr_hybrid_control.robot import RobotModel
from lwr_hybrid_control.task_model import TaskModel, force_coordinates
from numerics import EPS, assert_close, cond, log3_bound, norm, product_error, projector_error

I6 = np.eye(6)
PITCH = 0.05                                   # m/rad: 31 cm per turn, a coarse thread
SCREW = [0.0, 0.0, PITCH, 0.0, 0.0, 1.0]       # turning about z of Σ_c couples advancing along it
START_POSTURE = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
PROPERTY_SETTINGS = settings(max_examples=100, deadline=None)


def flat(*columns):
    return [float(v) for column in columns for v in column]


def e(i):
    return list(I6[:, i])


def complement_bound(B, a):
    """Rounding of Bᵀ a for the computed complement a = N e_i / N_ii, N = I − Q Qᵀ from the
    Householder QR of the unit-scaled B: Q̂ is orthonormal to γ = 36 eps and B + ΔB = Q̂ R̂ with
    |ΔB| <= γ |B| (Higham Thm 19.4, m n = 36 for 6 x k), so Bᵀ N̂ is off by 2 γ |B| plus the
    product's rounding; the scaling by 1 / N_ii (>= the pivot's part, squared) multiplies it."""
    unit_B = B / np.abs(B).max(axis=0)
    pivots = [abs(a[i, j]) / np.abs(a[:, j]).max() for j, i in enumerate(np.argmax(np.abs(a), axis=0))]
    scale = np.abs(a).max() / min(pivots)
    return (2 * 36 * EPS * norm(unit_B) + product_error(unit_B.T, I6)) * scale * np.sqrt(a.shape[1])


# ------------------------------------------------------------------ the selection vector's model
@pytest.mark.parametrize('selection', [[0] * 6, [1] * 6, [0, 0, 1, 0, 0, 0], [1, 1, 0, 1, 1, 0]])
def test_from_a_selection_vector_it_is_the_elementary_model(selection):
    task = TaskModel.from_selection_vector(selection)
    B, a = kin.task_model(selection)
    assert np.array_equal(task.B, B) and np.array_equal(task.a, a)
    assert task.elementary and task.selection_vector.tolist() == selection
    assert task.force_mask.tolist() == [bool(v) for v in selection]
    assert task.motion_axes.tolist() == [not v for v in selection]
    assert task.force_coordinates(kin.projector(a, 'identity'), 1.0) is None     # W = I: the law of Sec. II-C


def test_elementary_twists_in_any_order_and_scale_are_the_selection_vectors_model():
    """Twists that are multiples of elementary ones: the same model as s = [0, 0, 1, 0, 0, 0],
    so the filters are the same bit for bit (and the controller takes the same path)."""
    twists = flat([0, 0, 0, 0, 0, 2.0], e(0), [0, -3.0, 0, 0, 0, 0], e(3), e(4))
    task = TaskModel.from_twists(twists)
    assert task.elementary and task.selection_vector.tolist() == [0, 0, 1, 0, 0, 0]
    by_s = kin.KinestaticFilter([0, 0, 1, 0, 0, 0], length_scale=0.3)
    by_B = kin.KinestaticFilter(None, length_scale=0.3, task=task)
    for name in ('B', 'a', 'P_B', 'P_a', '_wrench_filter'):
        assert np.array_equal(getattr(by_s, name), getattr(by_B, name)), name
    assert by_B.force_coordinates is None
    # given wrenches of single axes: the same
    same = TaskModel.from_twists(twists, [0, 0, -5.0, 0, 0, 0])
    assert same.elementary and same.same_as(task)


# ------------------------------------------------------------------ reciprocity and projectors
twist_columns = st.lists(st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6), min_size=1, max_size=5)


def _independent(columns):
    B = np.array(columns, dtype=float).T
    return np.abs(B).max() > 0.1 and np.linalg.svd(B / np.maximum(np.linalg.norm(B, axis=0), 1e-300),
                                                  compute_uv=False)[-1] > 1e-3


@PROPERTY_SETTINGS
@given(twist_columns.filter(_independent))
def test_the_reciprocal_complement_is_reciprocal_and_completes_the_space(columns):
    """Bᵀ a = 0 (Sec. III-A: a consistent wrench does no work on a consistent twist), a has 6 − k
    independent columns, each 1 on its own axis; with the identity metric the two filters then
    split R⁶: P_B + P_a = I, P_a B = 0, both idempotent, P X = X on their subspaces."""
    task = TaskModel.from_twists(flat(*columns))
    B, a = task.B, task.a
    k = B.shape[1]
    assert a.shape == (6, 6 - k)
    assert_close(B.T @ a / np.abs(B).max(axis=0)[:, None], np.zeros((k, 6 - k)), complement_bound(B, a), 'Bᵀ a')
    if 6 - k:
        assert np.linalg.matrix_rank(np.column_stack((B, a))) == 6
        for j, axis in enumerate(task.wrench_axes):
            assert a[axis, j] == 1.0
    P_B, P_a = kin.projector(B, 'identity'), kin.projector(a, 'identity')
    e_B, e_a = projector_error(B, I6), projector_error(a, I6)
    # a spans null(Bᵀ) only to the rounding of Bᵀ a: P_a is the projector onto span(B)⊥ to that,
    # times 1 / σ_min of the unit-scaled a (how far a column can turn for a given residual)
    unit_a = a / np.abs(a).max(axis=0) if 6 - k else a
    sigma = np.linalg.svd(unit_a, compute_uv=False)[-1] if 6 - k else 1.0
    e_span = 2 * complement_bound(B, a) * norm(unit_a) / sigma ** 2
    assert_close(P_B + P_a, I6, e_B + e_a + e_span + 2 * EPS, 'P_B + P_a')
    for P, X, error in ((P_B, B, e_B), (P_a, a, e_a)):
        assert_close(P @ P, P, 2 * norm(P) * error + error + product_error(P, P), 'P P')
        assert_close(P @ X, X, error * norm(X) + product_error(P, X), 'P X')
    assert_close(P_a @ B, np.zeros_like(B), (e_a + e_span) * norm(B) + product_error(P_a, B), 'P_a B')


@PROPERTY_SETTINGS
@given(twist_columns.filter(_independent), st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6),
       st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6))
def test_filtered_twist_and_wrench_do_no_work(columns, twist, wrench):
    """Eq. 14: T_Bᵀ w_a = 0 for any commanded twist and wrench, the filters of a general B."""
    task = TaskModel.from_twists(flat(*columns))
    P_B, P_a = kin.projector(task.B, 'identity'), kin.projector(task.a, 'identity')
    T_B, w_a = P_B @ np.array(twist), P_a @ np.array(wrench)
    unit_a = task.a / np.abs(task.a).max(axis=0) if task.a.shape[1] else task.a
    sigma = np.linalg.svd(unit_a, compute_uv=False)[-1] if task.a.shape[1] else 1.0
    e_span = complement_bound(task.B, task.a) * norm(unit_a) / sigma ** 2 if task.a.shape[1] else 0.0
    bound = ((projector_error(task.B, I6) + projector_error(task.a, I6) + 2 * e_span) * norm(twist) * norm(wrench)
             + norm(w_a) * product_error(P_B, twist) + norm(T_B) * product_error(P_a, wrench)
             + product_error(T_B, w_a))
    assert_close(T_B @ w_a, 0.0, bound, 'T_Bᵀ w_a')


# ------------------------------------------------------------------ the screw
def test_the_screws_reciprocal_wrenches_are_the_elementary_ones_and_a_coupled_z():
    """Pitch h along z: a = e_x, e_y, [0, 0, 1, 0, 0, −h] (a force along z with the moment that
    keeps it from working on the screw: f_z h + m_z = 0), e_rx, e_ry; the free moment axis rz."""
    task = TaskModel.from_twists(SCREW)
    assert task.wrench_axes == (0, 1, 2, 3, 4) and not task.elementary
    assert task.force_mask.tolist() == [True] * 5 + [False]
    assert task.motion_axes.tolist() == [False] * 6      # no axis is free by itself: the leash leaves it
    assert TaskModel.from_twists(flat(e(0), SCREW)).motion_axes.tolist() == [True] + [False] * 5
    expected = np.column_stack([I6[:, 0], I6[:, 1], [0, 0, 1, 0, 0, -PITCH], I6[:, 3], I6[:, 4]])
    # the z column: N e_z / N_zz, N = I − b bᵀ / |b|² to the QR's rounding (complement_bound)
    assert_close(task.a, expected, complement_bound(task.B, task.a), 'a')
    coarse = TaskModel.from_twists([0, 0, 2.0, 0, 0, 1.0])       # h > 1: the moment axis is the pivot
    assert coarse.wrench_axes == (0, 1, 3, 4, 5)
    assert_close(coarse.a[:, 4], [0, 0, -0.5, 0, 0, 1], complement_bound(coarse.B, coarse.a), 'a, h = 2')


@pytest.mark.parametrize('length_scale', [1.0, 0.5])
@pytest.mark.parametrize('angle', [0.3, -1.0])
@pytest.mark.parametrize('above', [0.0, 0.3])
def test_a_commanded_pure_rotation_about_z_comes_out_as_the_screw_motion(length_scale, angle, above):
    """The goal turned by θ about z (no translation), Σ_c's z axis through the tool point (o_c at
    it, or ``above`` it: the same screw axis): the consistent goal turns by φ = θ / (1 + h²) and
    advances h p φ along z (B in pseudo units, Eq. 16: the pitch in metres per radian is h times
    the length scale p), nothing else (Eq. 14, the pseudo-twist of Eq. 16, Eq. 19-20)."""
    task = TaskModel.from_twists(SCREW)
    p_ref, R_ref = np.array([-0.4, 0.0, 0.7]), spatial.exp3([np.pi, 0.0, 0.0])     # a tool pointing down
    f = kin.KinestaticFilter(None, p_ref + [0.0, 0.0, above], np.eye(3), length_scale, task=task)
    f.set_reference(p_ref, R_ref)
    p, R = f.filter_pose(p_ref, spatial.exp3([0.0, 0.0, angle]) @ R_ref)
    phi = angle / (1.0 + PITCH ** 2)
    T = np.array([0, 0, 0, 0, 0, length_scale * angle])
    # rounding: log3 of the goal, P_B (Eq. 13) and its transform to the reference (exact for o_c
    # on the screw axis? no: K has the lever arm; bounded by the projector's error times cond(K)),
    # the exp3 back (24 eps per entry) and the sums
    K = kin.twist_transform(np.eye(3), (f.compliant_position - p_ref) / length_scale)
    e_P = projector_error(task.B, I6) * cond(K) ** 2
    bound = e_P * norm(T) + log3_bound(abs(angle)) * length_scale * 2 + 8 * EPS
    assert_close(p, p_ref + [0.0, 0.0, PITCH * length_scale * phi], bound + EPS * norm(p_ref), 'screw advance')
    assert_close(spatial.log3(R @ R_ref.T), [0.0, 0.0, phi], (bound / length_scale) + log3_bound(abs(phi)) + 24 * EPS,
                 'screw turn')


def test_off_the_screw_axis_the_tool_point_also_swings_about_it():
    """Σ_c's origin 0.2 m beside the tool point along x: the screw axis is Σ_c's z through o_c,
    so the consistent motion turns the tool point about that axis as well (Eq. 19-20, the lever
    arm of K): by φ about z through o_c, i.e. the tool point moves on the circle of radius 0.2 m
    and advances h φ."""
    task = TaskModel.from_twists(SCREW)
    p_ref, R_ref = np.array([-0.4, 0.0, 0.7]), np.eye(3)
    o_c = p_ref + [0.2, 0.0, 0.0]
    f = kin.KinestaticFilter(None, o_c, np.eye(3), 1.0, task=task)
    f.set_reference(p_ref, R_ref)
    # the goal: the exact screw motion by 0.2 rad about the axis through o_c
    phi = 0.2
    R_goal = spatial.exp3([0.0, 0.0, phi])
    p_goal = o_c + R_goal @ (p_ref - o_c) + [0.0, 0.0, PITCH * phi]
    p, R = f.filter_pose(p_goal, R_goal)
    # the pseudo-twist of Eq. 16 is a first-order description: the chord of the swing is not in
    # span(K B) exactly; what stays exact is that the turn and the advance keep the pitch, and the
    # swing's direction (-y for o_c at +x, turning positive about z)
    turn = spatial.log3(R @ R_ref.T)
    assert turn[:2] == pytest.approx([0.0, 0.0], abs=1e-15)
    assert (p - p_ref)[2] == pytest.approx(PITCH * turn[2], rel=1e-12)
    assert (p - p_ref)[1] < -0.01 and turn[2] > 0.1


def test_a_force_along_z_is_filtered_onto_the_coupled_column():
    task = TaskModel.from_twists(SCREW)
    f = kin.KinestaticFilter(None, task=task)
    w_a = f.filter_wrench(np.array([0, 0, 10.0, 0, 0, 0]))
    expected = 10.0 / (1 + PITCH ** 2) * np.array([0, 0, 1, 0, 0, -PITCH])
    assert_close(w_a, expected, projector_error(task.a, I6) * 10.0 + product_error(f._wrench_filter, [0, 0, 10, 0, 0, 0]),
                 'w_a')
    assert abs(np.dot(SCREW, w_a)) < 1e-13                   # no work on the screw motion


# ------------------------------------------------------------------ the force coordinates
@pytest.mark.parametrize('length_scale', [1.0, 0.2])
def test_force_coordinates_of_a_wrench_are_those_of_its_consistent_part(length_scale):
    """W⁻¹ w along the mask = W⁻¹ (filter_wrench w) along the mask, and the consistent part has no
    free coordinates: the PI law sees exactly the consistent part of the wrench error, in N (Nm)
    of each column's axis (the column is 1 there, physical units)."""
    task = TaskModel.from_twists(flat(SCREW, [1.0, 0, 0, 0, 0, 0.5]))
    f = kin.KinestaticFilter(None, length_scale=length_scale, task=task)
    W, W_inv = f.force_coordinates
    for axis in range(6):
        assert W[axis, axis] == 1.0
    w = np.array([3.0, -2.0, 10.0, 0.4, -0.3, 0.2])
    q, q_a = W_inv @ w, W_inv @ f.filter_wrench(w)
    bound = (norm(W_inv) * (projector_error(task.a, I6) * cond(np.diag([1, 1, 1, length_scale] * 1 + [length_scale] * 2))
                            + 6 * EPS * cond(W)) * norm(w))
    assert_close(q[task.force_mask], q_a[task.force_mask], bound, 'mask coordinates')
    assert_close(q_a[~task.force_mask], 0.0, bound, 'free coordinates of w_a')


def test_the_force_law_never_pushes_along_the_screw():
    """In the controller the law's output w_fc = W q (Σ_c) is a consistent wrench: it does no
    work on the screw motion (Bᵀ w = 0), whatever the measured wrench and the goal."""
    robot = RobotModel()
    controller = HybridController(robot, ControllerConfig(task_twists=SCREW))
    theta = START_POSTURE + robot.gravity(START_POSTURE) / robot.K
    controller.set_measured_wrench(np.zeros(6), 0.0)
    controller.step(theta, np.zeros(7), 0.0)
    controller.set_goal_wrench([2.0, -1.0, 10.0, 0.3, 0.2, 0.5])
    W = controller.kinestatic_filter.force_coordinates[0]
    for i in range(1, 300):
        controller.set_measured_wrench([0.5, 0.2, 3.0 + i * 0.02, 0.1, -0.05, 0.4], i * 1e-3)
        controller.step(theta, np.zeros(7), i * 1e-3)
        w_fc = W @ controller.force.output
        assert abs(np.dot(SCREW, w_fc)) <= 64 * EPS * norm(W) * norm(controller.force.output)
    assert controller.fault_count == 0
    assert np.abs(controller.force.output).max() > 1.0              # and it does push


# ------------------------------------------------------------------ refusals
@pytest.mark.parametrize('twists, wrenches, message', [
    ([1, 2, 3], [], 'task_twists must have a multiple of 6 values'),
    ([0] * 6, [], 'task_twists column 0 is zero'),
    (flat(SCREW, [0, 0, 2 * PITCH, 0, 0, 2]), [], 'task_twists columns are linearly dependent: column 1'),
    ([0, 0, float('nan'), 0, 0, 1], [], r'task_twists contains NaN or Inf at index 2 \(column 0, z\)'),
    ([0, 0, 0, 0, 0, float('inf')], [], r'NaN or Inf at index 5'),
    (flat(*[e(i) for i in range(6)], e(0)), [], 'at most 6 independent twists'),
    (SCREW, flat(e(0), e(1), e(2), e(3), e(4)), 'task_wrenches column 2 is not reciprocal to task_twists column 0'),
    (SCREW, flat(e(0), e(1), e(3), e(4)), r'task_wrenches must have 6 x \(6 - k\) = 30 values'),
    (SCREW, flat(e(0), e(1), e(3), e(4), e(4)), 'task_wrenches columns are linearly dependent'),
    (SCREW, ['a'] * 30, 'task_wrenches must be numeric'),
    ('0 0 1 0 0 0', [], 'task_twists must be a list of numbers'),
])
def test_refusals_name_the_problem(twists, wrenches, message):
    with pytest.raises(ValueError, match=message):
        TaskModel.from_twists(twists, wrenches)
    with pytest.raises(ValueError, match=r'^task_(twists|wrenches)'):        # the field is named first
        ControllerConfig(task_twists=twists, task_wrenches=wrenches).validated()


def test_wrenches_without_twists_are_refused_and_a_refused_change_changes_nothing():
    with pytest.raises(ValueError, match='task_wrenches given without task_twists'):
        ControllerConfig(task_wrenches=e(2)).validated()
    controller = HybridController(RobotModel(), ControllerConfig(task_twists=SCREW))
    before = controller.kinestatic_filter
    with pytest.raises(ValueError, match='not reciprocal'):
        controller.configure({'task_wrenches': flat(e(0), e(1), e(2), e(3), e(4))})
    assert controller.kinestatic_filter is before and controller.config.task_wrenches == ()


def test_given_wrenches_are_the_force_coordinates():
    """Reciprocal wrenches given: their columns (scaled to 1 on their largest entry's axis) are
    the PI law's coordinates; the span, and so the filters, are the complement's."""
    given_a = flat(e(0), e(1), [0, 0, 2.0, 0, 0, -2 * PITCH], e(3), e(4))
    task = TaskModel.from_twists(SCREW, given_a)
    computed = TaskModel.from_twists(SCREW)
    assert task.wrench_axes == computed.wrench_axes
    P, P_computed = kin.projector(task.a, 'identity'), kin.projector(computed.a, 'identity')
    assert_close(P, P_computed, projector_error(task.a, I6) + projector_error(computed.a, I6)
                 + complement_bound(computed.B, computed.a) * 4, 'P_a')


# ------------------------------------------------------------------ the controller
def _run(config, change=None, periods=1200):
    robot = RobotModel()
    controller = HybridController(robot, config)
    theta = START_POSTURE + robot.gravity(START_POSTURE) / robot.K
    controller.set_measured_wrench(np.zeros(6), 0.0)
    controller.step(theta, np.zeros(7), 0.0)
    p, q = controller.tcp_pose
    controller.set_goal_pose(p + np.array([0.05, 0.02, -0.03]), q)
    controller.set_goal_wrench([3.0, 1.0, 10.0, 0.2, 0.1, 0.3])
    torques = []
    for i in range(1, periods):
        t = i * 1e-3
        controller.set_measured_wrench(np.array([0.5, -0.3, 8.0 * min(t, 1.0), 0.05, 0.02, 0.01])
                                       * (1 + 0.1 * np.sin(7 * t)), t)
        controller.step(theta + 0.001 * np.sin(t * np.arange(1, 8)), 0.01 * np.cos(t * np.arange(1, 8)), t)
        torques.append(controller.tau.copy())
        if change is not None and i == periods // 2:
            controller.configure(change)
    assert controller.fault_count == 0, controller.last_fault
    return np.array(torques)


def test_twists_equivalent_to_the_selection_vector_give_the_same_torques_bit_for_bit():
    """s = z versus the five elementary twists of its motion axes, and a switch between the two
    forms while pressing: a change that means nothing moves nothing (the same torques, exactly)."""
    motion_of_z = flat(e(0), e(1), e(3), e(4), e(5))
    by_s = _run(ControllerConfig(selection_vector=[0, 0, 1, 0, 0, 0]))
    assert np.array_equal(_run(ControllerConfig(task_twists=motion_of_z)), by_s)
    assert np.array_equal(_run(ControllerConfig(selection_vector=[0, 0, 1, 0, 0, 0]),
                               {'task_twists': motion_of_z}), by_s)
    assert np.array_equal(_run(ControllerConfig(selection_vector=[0, 1, 0, 0, 0, 0], task_twists=motion_of_z),
                               {'task_twists': [], 'selection_vector': [0, 0, 1, 0, 0, 0]}), by_s)
    # while task_twists is set, the selection vector means nothing
    assert np.array_equal(_run(ControllerConfig(task_twists=motion_of_z), {'selection_vector': [1, 1, 1, 0, 0, 0]}),
                          by_s)


def test_a_switch_to_the_screw_while_pressing_is_a_hand_over():
    """s = z pressing -> the screw (z coupled with rz): the torque does not step beyond the
    max_torque_step bound at the switch, and the law's output is the same physical wrench in
    the period of the switch (rebased into the coordinates of a)."""
    torques = _run(ControllerConfig(selection_vector=[0, 0, 1, 0, 0, 0], max_torque_step=0.0),
                   {'task_twists': SCREW}, periods=1200)
    steps = np.abs(np.diff(torques, axis=0)).max(axis=1)
    # the scenario's own ripple (the measured wrench and theta oscillate) before the switch, and
    # at the switch no more than it
    assert steps[599:602].max() <= 1.5 * steps[400:598].max(), (steps[599:602], steps[400:598].max())


# ------------------------------------------------------------------ the selection matrix, a screw
@pytest.mark.parametrize('d', [0.0, 0.2, -0.35])
def test_the_selection_matrix_filter_of_a_screw_is_the_euclidean_projector_and_not_invariant(d):
    """task_filter 'selection_matrix' with a general task model (the screw): at the reference
    point (d = 0, K = I) it is the kinestatic filter; with Σ_c d along x from it, its P_B is the
    Euclidean projector onto span(K B) of Eqs. 22-23 (symmetric, idempotent, K B passes), and a
    twist the task forbids, K n with n ⊥ B (the kinestatic filter's kernel, Eq. 19), comes through
    in proportion to d (Eq. 25's counterpart): not invariant, where the kinestatic filter gives 0."""
    task = TaskModel.from_twists(SCREW)
    p_ref, R_ref = np.array([-0.4, 0.0, 0.7]), spatial.exp3([np.pi, 0.0, 0.0])
    o_c = p_ref + [d, 0.0, 0.0]
    kinestatic = kin.KinestaticFilter(None, o_c, np.eye(3), 1.0, task=task)
    selection = kin.SelectionMatrixFilter(None, o_c, np.eye(3), 1.0, task=task)
    for f in (kinestatic, selection):
        f.set_reference(p_ref, R_ref)
    K = kin.twist_transform(np.eye(3), o_c - p_ref)
    KB = K @ task.B
    P = selection.P_B_base
    bound = projector_error(KB, I6) * cond(K) ** 2 + product_error(K, task.B)
    assert_close(P, P.T, bound, 'symmetric')
    assert_close(P @ P, P, bound + product_error(P, P), 'idempotent')
    assert_close(P @ KB, KB, bound * norm(KB) + product_error(P, KB), 'K B passes')
    assert_close(kinestatic.P_B_base @ KB, KB, bound * norm(KB) + product_error(kinestatic.P_B_base, KB),
                 'K B passes the kinestatic filter too')
    # the forbidden twists: K times the complement of B (Euclidean in pseudo units: metric I)
    n = np.linalg.svd(task.B.T)[2][task.B.shape[1]:].T          # 6 x 5, orthonormal, Bᵀ n = 0
    forbidden = K @ n
    assert_close(kinestatic.P_B_base @ forbidden, np.zeros_like(forbidden),
                 bound * norm(forbidden) + product_error(kinestatic.P_B_base, forbidden), 'kinestatic: nothing')
    leak = float(np.abs(selection.P_B_base @ forbidden).max())
    if d == 0.0:
        assert_close(selection.P_B_base, kinestatic.P_B_base, bound, 'K = I: the same filter')
    else:
        # the lever arm d turns rotations about y, z into translations the screw's axis sees
        assert leak > 0.5 * abs(d), leak


def test_the_controller_filters_a_screw_task_by_the_chosen_filter():
    """The controller with task_twists = the screw, Σ_c 0.2 m along the TCP's x at the task start
    and task_filter 'kinestatic' or 'selection_matrix': it builds that filter, its consistent goal
    is that filter's (Eq. 14) for a goal turned 0.1 rad about Σ_c's y, and the two differ (the
    selection matrix's lever-arm leak above); both step without a fault."""
    robot = RobotModel()
    theta = START_POSTURE + robot.gravity(START_POSTURE) / robot.K
    filtered = {}
    for name in ('kinestatic', 'selection_matrix'):
        controller = HybridController(robot, ControllerConfig(
            task_twists=SCREW, task_filter=name, compliant_frame=[0.2, 0.0, 0.0, 0.0, 0.0, 0.0]))
        controller.step(theta, np.zeros(7), 0.0)
        f = controller.kinestatic_filter
        assert type(f) is kin.task_filter_class(name)
        p0, R0 = controller.tcp_position.copy(), controller.tcp_rotation.copy()
        turned = R0 @ spatial.exp3([0.0, 0.1, 0.0])
        controller.set_goal_pose(p0, spatial.matrix_to_quaternion(turned))
        p, R = f.filter_pose(p0, turned)
        assert_close(controller.filtered_goal_position, p, 64 * EPS * norm(p), f'{name}: its filter')
        filtered[name] = p
        controller.step(theta, np.zeros(7), 1e-3)
        assert controller.fault_count == 0
    # 0.2 mm apart here; the rounding of either is ~1e-15 m
    assert np.linalg.norm(filtered['kinestatic'] - filtered['selection_matrix']) > 1e-5, filtered
