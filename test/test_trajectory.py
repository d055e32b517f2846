"""Cyclic goal path of Sec. V-A (Table I): order, smoothness, cycles, orientation, validation."""
import math
import warnings

import numpy as np
import pytest

from lwr_hybrid_control import spatial
from lwr_hybrid_control.trajectory import (TABLE_I_WAYPOINTS, CyclicTrajectory, min_jerk)

S, P1, P2, P3 = TABLE_I_WAYPOINTS
T_SEG = 2.0
DOWN = np.array([1.0, 0.0, 0.0, 0.0])


def table_i(cycles=0, **kwargs):
    return CyclicTrajectory(TABLE_I_WAYPOINTS, T_SEG, cycles, **kwargs)


def test_table_i_values():
    np.testing.assert_array_equal(TABLE_I_WAYPOINTS, [[-0.4, 0.0, 0.7], [-0.1, 0.2, 0.6],
                                                      [-0.2, 0.0, 0.3], [-0.2, -0.2, 0.5]])


def test_waypoints_are_hit_in_the_order_s_1_2_3_1_2_3():
    trajectory = table_i()
    expected = [S, P1, P2, P3, P1, P2, P3, P1, P2, P3, P1]
    for k, point in enumerate(expected):
        position, quaternion, velocity = trajectory.sample(k * T_SEG)
        np.testing.assert_allclose(position, point, rtol=0, atol=1e-12)
        np.testing.assert_allclose(velocity, np.zeros(3), atol=1e-12)  # zero velocity at waypoints
        np.testing.assert_allclose(quaternion, DOWN, atol=1e-15)
    assert [trajectory.segment_waypoints(k) for k in range(5)] == [(0, 1), (1, 2), (2, 3), (3, 1),
                                                                   (1, 2)]


def test_segments_are_straight_lines_with_min_jerk_timing():
    trajectory = table_i()
    for k, (a, b) in enumerate([(S, P1), (P1, P2), (P2, P3), (P3, P1)]):
        for tau in (0.1, 0.25, 0.5, 0.9):
            position, _, velocity = trajectory.sample((k + tau) * T_SEG)
            s, ds = min_jerk(tau)
            np.testing.assert_allclose(position, a + s * (b - a), atol=1e-14)
            np.testing.assert_allclose(velocity, (b - a) * ds / T_SEG, atol=1e-14)
        # the middle of a segment is half way and fastest (1.875 x the mean speed)
        position, _, velocity = trajectory.sample((k + 0.5) * T_SEG)
        np.testing.assert_allclose(position, (a + b) / 2, atol=1e-14)
        assert np.linalg.norm(velocity) == pytest.approx(1.875 * np.linalg.norm(b - a) / T_SEG)


def test_min_jerk_boundary_conditions():
    assert min_jerk(0.0) == (0.0, 0.0)
    assert min_jerk(1.0) == (1.0, 0.0)
    h = 1e-6
    for tau in (0.0, 1.0):  # acceleration d2s/dtau2 vanishes at both ends
        acc = (min_jerk(tau + h)[1] - min_jerk(tau - h)[1]) / (2 * h)
        assert acc == pytest.approx(0.0, abs=1e-5)


def test_velocity_is_the_derivative_and_continuous_at_boundaries():
    trajectory = table_i()
    h = 1e-6
    times = np.linspace(0.01, 5 * T_SEG - 0.01, 997)
    for t in times:
        numeric = (trajectory.sample(t + h).position - trajectory.sample(t - h).position) / (2 * h)
        np.testing.assert_allclose(trajectory.sample(t).velocity, numeric, atol=1e-6)
    # no jump across any boundary: one-sided finite differences agree (both ~ 0)
    for k in range(1, 6):
        t = k * T_SEG
        left = (trajectory.sample(t).position - trajectory.sample(t - h).position) / h
        right = (trajectory.sample(t + h).position - trajectory.sample(t).position) / h
        np.testing.assert_allclose(left, right, atol=1e-5)
        np.testing.assert_allclose(left, np.zeros(3), atol=1e-5)
        np.testing.assert_allclose(trajectory.sample(t - h).velocity,
                                   trajectory.sample(t + h).velocity, atol=1e-9)
    # sampled at 1 kHz the velocity never jumps by more than max|acceleration| * dt
    dt = 1e-3
    velocities = np.array([trajectory.sample(t).velocity for t in np.arange(0.0, 8 * T_SEG, dt)])
    max_step = max(np.linalg.norm(b - a) for a, b in [(S, P1), (P1, P2), (P2, P3), (P3, P1)])
    max_acc = 10.0 / np.sqrt(3.0) * max_step / T_SEG ** 2  # peak of |d2s/dtau2| is 10/sqrt(3)
    assert np.abs(np.diff(velocities, axis=0)).max() <= max_acc * dt * 1.01


def test_cycles_are_honoured_then_the_last_point_is_held():
    trajectory = table_i(cycles=2)
    assert trajectory.segment_count == 1 + 2 * 3
    assert trajectory.duration == pytest.approx(7 * T_SEG)
    assert not trajectory.is_done(7 * T_SEG - 1e-9)
    np.testing.assert_allclose(trajectory.sample(6 * T_SEG).position, P3, atol=1e-12)
    assert np.linalg.norm(trajectory.sample(6.5 * T_SEG).velocity) > 0.0
    for t in (7 * T_SEG, 7 * T_SEG + 0.3, 100.0, 1e6):
        assert trajectory.is_done(t)
        position, quaternion, velocity = trajectory.sample(t)
        np.testing.assert_allclose(position, P1, atol=1e-12)  # a cycle ends at 1
        np.testing.assert_array_equal(velocity, np.zeros(3))
    forever = table_i(cycles=0)
    assert forever.duration == math.inf and not forever.is_done(1e9)
    np.testing.assert_allclose(forever.sample(3000 * 3 * T_SEG + T_SEG).position, P1, atol=1e-9)


def test_before_start_holds_s():
    position, quaternion, velocity = table_i().sample(-1.0)
    np.testing.assert_array_equal(position, S)
    np.testing.assert_array_equal(velocity, np.zeros(3))


def test_two_waypoints_hold_the_second_after_the_approach():
    trajectory = CyclicTrajectory([0, 0, 0, 1, 0, 0], 1.0, cycles=2)
    np.testing.assert_allclose(trajectory.sample(1.0).position, [1, 0, 0])
    np.testing.assert_allclose(trajectory.sample(1.5).position, [1, 0, 0])
    assert trajectory.duration == 3.0


def test_constant_orientation_and_normalisation():
    for scale in (2.0, 1e300):       # normalised (1e300: its norm overflows, was the zero quaternion)
        trajectory = table_i(orientation=[0.0, 0.0, scale, 0.0])
        for t in np.linspace(0, 10, 23):
            np.testing.assert_allclose(trajectory.sample(t).quaternion, [0, 0, 1, 0], atol=1e-15)


@pytest.mark.parametrize('waypoints, duration, cycles, message', [
    ([1e308, 0, 0, -1e308, 0, 0], 1.0, 0, r'waypoints 0 -> 1 .* too far apart'),      # step overflows
    ([0, 0, 0, 1, 0, 0, 1e308, 0, 0], 1.0, 0, r'waypoints 1 -> 2 .* too far apart'),   # peak speed
    ([0, 0, 0, 1, 0, 0], 5e-324, 0, r'too far apart for a segment of 4.94066e-324 s'),
    ([0, 0, 0, 1, 0, 0], 10 ** 400, 0, 'segment_duration must be a positive number'),
    ([0, 0, 0, 1, 0, 0], 1.0, 10 ** 400, 'cycles must be a non-negative integer'),
    ([0, 0, 0, 1, 0, 0], 1e300, 10 ** 300, 'the duration overflows'),
    ([0, 0, 0, 1, 0, 0, 2, 0, 0], 1.0, 10 ** 308, 'cycles = an integer of ~309 digits .* the duration overflows'),
    pytest.param([0, 0, 0, 1, 0, 0], 1.0, 10 ** 5000, 'got an integer of ~5001 digits', id='cycles-5001-digits')])
def test_paths_that_overflow_are_refused(waypoints, duration, cycles, message):
    """Finite waypoints 2e308 apart sampled Inf and NaN goals (the node would publish them);
    ints beyond the float range raised OverflowError."""
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(ValueError, match=message):
            CyclicTrajectory(waypoints, duration, cycles=cycles)


def test_a_time_beyond_the_segment_count_is_refused():
    trajectory = CyclicTrajectory([0, 0, 0, 1, 0, 0], 1e-300)
    with pytest.raises(ValueError, match='beyond what segments of 1e-300 s can count'):
        trajectory.sample(1e10)


def test_per_waypoint_orientations_are_slerped():
    q_identity = [0.0, 0.0, 0.0, 1.0]
    q_z90 = [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)]
    orientations = [q_identity, q_z90, q_identity, q_z90]
    trajectory = table_i(orientation=orientations)
    R_at = lambda t: spatial.quaternion_to_matrix(trajectory.sample(t).quaternion)  # noqa: E731
    for k, q in enumerate([q_identity, q_z90, q_identity, q_z90, q_z90]):
        np.testing.assert_allclose(R_at(k * T_SEG), spatial.quaternion_to_matrix(q), atol=1e-12)
    # mid segment S -> 1 the rotation is half way (45 deg about z), at tau the angle follows s(tau)
    np.testing.assert_allclose(spatial.log3(R_at(0.5 * T_SEG)), [0, 0, np.pi / 4], atol=1e-12)
    for tau in (0.1, 0.3, 0.8):
        np.testing.assert_allclose(spatial.log3(R_at(tau * T_SEG)),
                                   [0, 0, min_jerk(tau)[0] * np.pi / 2], atol=1e-12)
    # segment 3 -> 1 has the same orientation at both ends: constant
    np.testing.assert_allclose(R_at(3.5 * T_SEG), spatial.quaternion_to_matrix(q_z90), atol=1e-12)
    flat = table_i(orientation=np.ravel(orientations))
    np.testing.assert_allclose(flat.sample(0.7).quaternion, trajectory.sample(0.7).quaternion)


@pytest.mark.parametrize('kwargs, message', [
    (dict(waypoints=[0.0, 0.0, 0.0]), 'at least 2 points'),
    (dict(waypoints=[]), 'at least 2 points'),
    (dict(waypoints=[0.0, 0.0, 0.0, 1.0, 1.0]), 'length 5 is not a multiple of 3'),
    (dict(waypoints=np.zeros((3, 2))), '3 coordinates'),
    (dict(waypoints=[0, 0, 0, 1, np.nan, 0]), r'NaN or Inf \(waypoint 1'),
    (dict(waypoints=[0, 0, 0, 1, 0, np.inf]), r'NaN or Inf \(waypoint 1'),
    (dict(waypoints=['a', 0, 0, 1, 0, 0]), 'waypoints must be numbers'),
    (dict(segment_duration=0.0), 'segment_duration must be positive'),
    (dict(segment_duration=-1.0), 'segment_duration must be positive'),
    (dict(segment_duration=np.nan), 'segment_duration must be positive'),
    (dict(segment_duration='fast'), 'segment_duration must be a positive number'),
    (dict(cycles=-1), 'cycles must be non-negative'),
    (dict(cycles=1.5), 'cycles must be a non-negative integer'),
    (dict(cycles=True), 'cycles must be a non-negative integer'),
    (dict(orientation=[0, 0, 0, 0]), 'orientation quaternion .* is zero'),
    (dict(orientation=[0, 0, np.nan, 1]), 'orientation quaternion .* NaN or Inf'),
    (dict(orientation=[0, 0, 1]), 'one quaternion x y z w'),
    (dict(orientation=[[0, 0, 0, 1]] * 3), r'one per waypoint \(16 values for 4 waypoints\)'),
    (dict(orientation=[[0, 0, 0, 1]] * 3 + [[0, 0, 0, 0]]), 'orientation of waypoint 3 is zero'),
])
def test_bad_input_is_refused_with_a_reason(kwargs, message):
    arguments = dict(waypoints=TABLE_I_WAYPOINTS, segment_duration=T_SEG, cycles=0,
                     orientation=DOWN)
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        CyclicTrajectory(**arguments)


def test_non_finite_time_is_refused():
    with pytest.raises(ValueError, match='time must be finite'):
        table_i().sample(np.nan)
