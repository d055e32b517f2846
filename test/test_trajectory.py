"""Cyclic goal path of Sec. V-A (Table I): order, smoothness, cycles, orientation, validation."""
import math
import warnings

import numpy as np
import pytest

from lwr_hybrid_control import spatial
from lwr_hybrid_control.trajectory import (TABLE_I_WAYPOINTS, CyclicTrajectory, min_jerk)
from numerics import EPS, norm

S, P1, P2, P3 = TABLE_I_WAYPOINTS
T_SEG = 2.0
DOWN = np.array([1.0, 0.0, 0.0, 0.0])
STEP = max(norm(b - a) for a, b in [(S, P1), (P1, P2), (P2, P3), (P3, P1)])   # longest segment, m
V_MAX = 1.875 * STEP / T_SEG                      # peak speed: max ds/dτ = 1.875
J_MAX = 60.0 * STEP / T_SEG ** 3                  # peak jerk: max |d³s/dτ³| = 60


def position_bound(t):
    """Rounding of sample(t).position = a + s(τ) (b − a), τ = t/T − k: the sum and product round by
    2 eps (|a| + |b − a|) (|a| <= 1 m here), s(τ) (a quintic, s <= 1) by 8 eps, τ by eps t/T,
    which moves the point along the path at up to 1.875 |b − a| per unit of τ."""
    return EPS * (2 * (1.0 + STEP) + (8 + 1.875 * max(t / T_SEG, 1.0)) * STEP)


def velocity_bound(t):
    """Rounding of sample(t).velocity = (b − a) ds/dτ / T: ds = 30 τ² (1 − 2τ + τ²) loses 4 eps
    in the bracket (120 eps), the division and product 2, τ's eps t/T error through
    |d²s/dτ²| <= 10/√3."""
    return EPS * STEP / T_SEG * (120 + 2 * 1.875 + 5.78 * max(t / T_SEG, 1.0))


def finite_difference_bound(t, h, one_sided=False):
    """|(x(t + h) − x(t − h)) / 2h − ẋ(t)| <= h² J_MAX / 6 (truncation, J_MAX the peak jerk) + the
    rounding of the two positions and of t ± h (eps t, at up to V_MAX) over 2h; one-sided
    (x(t) − x(t − h)) / h where ẋ = ẍ = 0 (a waypoint): the same truncation, the rounding over h."""
    rounding = 2 * (position_bound(t + h) + EPS * (t + h) * V_MAX)
    return h ** 2 * J_MAX / 6 + rounding / (h if one_sided else 2 * h)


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
        np.testing.assert_allclose(position, point, rtol=0, atol=position_bound(k * T_SEG))
        np.testing.assert_allclose(velocity, np.zeros(3), rtol=0, atol=velocity_bound(k * T_SEG))   # at rest
        np.testing.assert_array_equal(quaternion, DOWN)       # one orientation for all: the waypoint's, copied
    assert [trajectory.segment_waypoints(k) for k in range(5)] == [(0, 1), (1, 2), (2, 3), (3, 1),
                                                                   (1, 2)]


def test_segments_are_straight_lines_with_min_jerk_timing():
    trajectory = table_i()
    for k, (a, b) in enumerate([(S, P1), (P1, P2), (P2, P3), (P3, P1)]):
        for tau in (0.1, 0.25, 0.5, 0.9):
            position, _, velocity = trajectory.sample((k + tau) * T_SEG)
            s, ds = min_jerk(tau)
            t = (k + tau) * T_SEG                                   # both sides round a + s (b − a)
            np.testing.assert_allclose(position, a + s * (b - a), rtol=0, atol=2 * position_bound(t))
            np.testing.assert_allclose(velocity, (b - a) * ds / T_SEG, rtol=0, atol=2 * velocity_bound(t))
        # the middle of a segment is half way and fastest (1.875 x the mean speed)
        position, _, velocity = trajectory.sample((k + 0.5) * T_SEG)
        np.testing.assert_allclose(position, (a + b) / 2, rtol=0, atol=2 * position_bound((k + 0.5) * T_SEG))
        assert np.linalg.norm(velocity) == pytest.approx(1.875 * np.linalg.norm(b - a) / T_SEG,
                                                         abs=2 * velocity_bound((k + 0.5) * T_SEG))


def test_min_jerk_boundary_conditions():
    assert min_jerk(0.0) == (0.0, 0.0)
    assert min_jerk(1.0) == (1.0, 0.0)
    h = 1e-6
    for tau in (0.0, 1.0):  # acceleration d2s/dtau2 vanishes at both ends
        acc = (min_jerk(tau + h)[1] - min_jerk(tau - h)[1]) / (2 * h)
        # truncation h² |d⁴s/dτ⁴| / 6 = 60 h² (d⁴s = 360 at the ends); ds's rounding: 120 eps
        # (the bracket 1 − 2τ + τ² cancels at τ = 1), twice, over 2h
        assert acc == pytest.approx(0.0, abs=60 * h ** 2 + 2 * 120 * EPS / (2 * h))


def test_velocity_is_the_derivative_and_continuous_at_boundaries():
    trajectory = table_i()
    h = 1e-6
    times = np.linspace(0.01, 5 * T_SEG - 0.01, 997)
    for t in times:
        numeric = (trajectory.sample(t + h).position - trajectory.sample(t - h).position) / (2 * h)
        np.testing.assert_allclose(trajectory.sample(t).velocity, numeric, rtol=0,
                                   atol=finite_difference_bound(t, h) + velocity_bound(t))
    # no jump across any boundary: one-sided finite differences agree (both ~ 0)
    for k in range(1, 6):
        t = k * T_SEG
        left = (trajectory.sample(t).position - trajectory.sample(t - h).position) / h
        right = (trajectory.sample(t + h).position - trajectory.sample(t).position) / h
        one_sided = finite_difference_bound(t, h, one_sided=True)
        np.testing.assert_allclose(left, right, rtol=0, atol=2 * one_sided)
        np.testing.assert_allclose(left, np.zeros(3), rtol=0, atol=one_sided)
        # both ~ 0: |ẋ(t ± h)| <= 30 (h/T)² |b − a| / T (ds/dτ = 30 τ² near a waypoint), + rounding
        near_rest = 30 * (h / T_SEG) ** 2 * STEP / T_SEG + velocity_bound(t + h)
        np.testing.assert_allclose(trajectory.sample(t - h).velocity,
                                   trajectory.sample(t + h).velocity, rtol=0, atol=2 * near_rest)
    # sampled at 1 kHz the velocity never jumps by more than max|acceleration| * dt
    dt = 1e-3
    velocities = np.array([trajectory.sample(t).velocity for t in np.arange(0.0, 8 * T_SEG, dt)])
    max_step = max(np.linalg.norm(b - a) for a, b in [(S, P1), (P1, P2), (P2, P3), (P3, P1)])
    max_acc = 10.0 / np.sqrt(3.0) * max_step / T_SEG ** 2  # peak of |d2s/dtau2| is 10/sqrt(3)
    assert np.abs(np.diff(velocities, axis=0)).max() <= max_acc * dt * 1.01


def test_cycles_are_honoured_then_the_last_point_is_held():
    trajectory = table_i(cycles=2)
    assert trajectory.segment_count == 1 + 2 * 3
    assert trajectory.duration == pytest.approx(7 * T_SEG, rel=EPS)      # count × duration: 1 rounding
    assert not trajectory.is_done(7 * T_SEG - 1e-9)
    np.testing.assert_allclose(trajectory.sample(6 * T_SEG).position, P3, rtol=0, atol=position_bound(6 * T_SEG))
    assert np.linalg.norm(trajectory.sample(6.5 * T_SEG).velocity) > 0.0
    for t in (7 * T_SEG, 7 * T_SEG + 0.3, 100.0, 1e6):
        assert trajectory.is_done(t)
        position, quaternion, velocity = trajectory.sample(t)
        np.testing.assert_array_equal(position, P1)  # a cycle ends at 1: the waypoint held, copied
        np.testing.assert_array_equal(velocity, np.zeros(3))
    forever = table_i(cycles=0)
    assert forever.duration == math.inf and not forever.is_done(1e9)
    t = 3000 * 3 * T_SEG + T_SEG                    # τ carries eps t/T = 2e-12 here
    np.testing.assert_allclose(forever.sample(t).position, P1, rtol=0, atol=position_bound(t))


def test_before_start_holds_s():
    position, quaternion, velocity = table_i().sample(-1.0)
    np.testing.assert_array_equal(position, S)
    np.testing.assert_array_equal(velocity, np.zeros(3))


def test_two_waypoints_hold_the_second_after_the_approach():
    trajectory = CyclicTrajectory([0, 0, 0, 1, 0, 0], 1.0, cycles=2)
    np.testing.assert_array_equal(trajectory.sample(1.0).position, [1, 0, 0])   # τ = 0 of the hold: exact
    np.testing.assert_array_equal(trajectory.sample(1.5).position, [1, 0, 0])
    assert trajectory.duration == 3.0


def test_constant_orientation_and_normalisation():
    for scale in (2.0, 1e300):       # normalised (1e300: its norm overflows, was the zero quaternion)
        trajectory = table_i(orientation=[0.0, 0.0, scale, 0.0])
        for t in np.linspace(0, 10, 23):
            # normalised once (scaled by its largest component, then divided by its norm): 7 eps
            np.testing.assert_allclose(trajectory.sample(t).quaternion, [0, 0, 1, 0], rtol=0, atol=7 * EPS)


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
    # slerp (20 eps on q, test_spatial) and R(q) (quadratic in q: 2 × that, + 16 eps), on both sides
    R_BOUND = 2 * (2 * 20 * EPS + 16 * EPS)
    for k, q in enumerate([q_identity, q_z90, q_identity, q_z90, q_z90]):
        np.testing.assert_allclose(R_at(k * T_SEG), spatial.quaternion_to_matrix(q), rtol=0, atol=R_BOUND)
    # log3 of R (sensitivity ~ 3 / sin θ <= 3 √2 for θ <= 90°), s(τ) (8 eps) times π/2 on the right
    LOG_BOUND = 3 * np.sqrt(2) * R_BOUND + 8 * EPS * np.pi / 2 + 8 * EPS
    # mid segment S -> 1 the rotation is half way (45 deg about z), at tau the angle follows s(tau)
    np.testing.assert_allclose(spatial.log3(R_at(0.5 * T_SEG)), [0, 0, np.pi / 4], rtol=0, atol=LOG_BOUND)
    for tau in (0.1, 0.3, 0.8):
        np.testing.assert_allclose(spatial.log3(R_at(tau * T_SEG)),
                                   [0, 0, min_jerk(tau)[0] * np.pi / 2], rtol=0, atol=LOG_BOUND)
    # segment 3 -> 1 has the same orientation at both ends: constant
    np.testing.assert_allclose(R_at(3.5 * T_SEG), spatial.quaternion_to_matrix(q_z90), rtol=0, atol=R_BOUND)
    flat = table_i(orientation=np.ravel(orientations))
    np.testing.assert_array_equal(flat.sample(0.7).quaternion, trajectory.sample(0.7).quaternion)   # same numbers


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
