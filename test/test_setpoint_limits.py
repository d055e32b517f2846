"""The setpoint's leash (lwr_hybrid_control/setpoint_limits.py): core, then goals out of reach
closed loop through the nodes (lock-step).

Closed loop: from S (tool orientations of the motion and the force experiments) goals inside the
node's reach check (1.35 m) but outside the arm's workspace. Unleashed (setpoint_leash 10 m, as
before) the TCP peaked at 4.2 m/s with max_linear_speed 0.6, the elbow swung ±2.25 rad/s after
5 s and nothing was logged; leashed but without the workspace limit (min_elbow_angle), the press
orientation flipped the elbow through straight and ended at 12 m/s.
"""

import numpy as np
import pinocchio as pin
import pytest
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from support import START, LogSpy

from lwr_hybrid_control import experiment as ex
from lwr_hybrid_control import spatial
from lwr_hybrid_control.harness import System
from lwr_hybrid_control.messages import pose_values
from lwr_hybrid_control.robot import RobotModel
from lwr_hybrid_control.setpoint_limits import (OUT_OF_REACH_TIME, RELAX_TIME, RESTING_LEAD, SetpointLeash,
                                                 TrackingLag, catch_up_speed_limit)
from lwr_hybrid_control.workspace import ElbowWorkspace

MOTION = np.ones(6, dtype=bool)
WALL_TIMEOUT = 300.0


def _apply(leash, new, previous, R_c=None, R=np.eye(3), R_previous=None, tcp=np.zeros(3), **limits):
    return leash.apply(new, R, previous, R if R_previous is None else R_previous, tcp, np.eye(3), R_c, 0.001,
                       **limits)


def test_the_lead_along_motion_axes_is_bounded_and_force_axes_are_free():
    leash = SetpointLeash(0.05, 0.2)
    p, _ = _apply(leash, np.array([0.3, 0.4, 0.0]), np.zeros(3))
    np.testing.assert_allclose(p, [0.03, 0.04, 0.0], atol=1e-15)      # on the sphere, same direction
    assert leash.holding and not leash.out_of_reach
    z_force = np.array([0, 0, 1, 0, 0, 0], dtype=bool)
    leash.set_motion_axes(~z_force)
    p, _ = _apply(leash, np.array([0.3, 0.0, -0.4]), np.zeros(3))
    np.testing.assert_allclose(p, [0.05, 0.0, -0.4], atol=1e-15)      # z (force axis) untouched
    R_c = pin.exp3(np.array([np.pi / 2, 0.0, 0.0]))                   # Σ_c's z = base −y
    p, _ = _apply(leash, np.array([0.3, -0.4, 0.0]), np.zeros(3), R_c=R_c)
    np.testing.assert_allclose(p, [0.05, -0.4, 0.0], atol=1e-15)     # base y (Σ_c's force z) free
    leash.set_motion_axes(MOTION)
    slack = np.array([0.01, 0.02, 0.03])
    p, R_out = _apply(leash, slack, np.zeros(3))
    assert p is slack and not leash.holding


def test_a_lead_longer_than_the_leash_is_not_pulled_in_only_kept_from_growing():
    """An axis turned from force to motion control 0.2 m from x_d (after a contact loss): the
    leash does not step the spring force by pulling x_d in; the rate limiter takes it in."""
    leash = SetpointLeash(0.05, 0.2)
    at = np.array([0.0, 0.0, 0.2])
    p, _ = _apply(leash, at, at)
    assert p is at and not leash.holding
    p, _ = _apply(leash, np.array([0.0, 0.0, 0.2005]), at)
    np.testing.assert_allclose(p, at, atol=1e-15)
    p, _ = _apply(leash, np.array([0.0, 0.0, 0.1994]), at)            # towards the TCP: free
    assert p[2] == 0.1994


def test_the_angular_lead_is_bounded_too():
    leash = SetpointLeash(0.05, 0.2)
    _, R = _apply(leash, np.zeros(3), np.zeros(3), R=pin.exp3(np.array([0.0, 0.0, 0.8])), R_previous=np.eye(3))
    np.testing.assert_allclose(pin.log3(R), [0.0, 0.0, 0.2], atol=1e-12)


def test_restrained_or_stalled_short_for_half_a_second_the_goal_is_out_of_reach():
    """Reported after OUT_OF_REACH_TIME of the leash holding, or of a stalled TCP 3 cm short of
    x_d; then the leash shortens to RESTING_LEAD (1 cm) over RELAX_TIME, drawing x_d in at most
    max_step per period; the report holds until a goal farther than the leash arrives."""
    periods = int(round(OUT_OF_REACH_TIME / 0.001))
    for lead in (1.0, 0.03):                 # the leash holding / slack but 3 cm short
        leash = SetpointLeash(0.05, 0.2)
        leash.new_goal(np.array([lead, 0.0, 0.0]))
        p = np.zeros(3)
        for k in range(periods + 1):         # (the first period: no TCP speed known yet)
            assert k >= periods - 1 or not leash.out_of_reach, k
            p, _ = _apply(leash, np.array([lead, 0.0, 0.0]), p)
        assert leash.out_of_reach
        for _ in range(int(round(RELAX_TIME / 0.001)) + 1):
            p, _ = _apply(leash, p, p, max_step=0.0006)
        np.testing.assert_allclose(p, [RESTING_LEAD * 0.05, 0.0, 0.0], atol=1e-12)
        assert leash.out_of_reach                                   # held, though now 1 cm
        leash.new_goal(np.array([lead, 0.04, 0.0]))                 # 4 cm away: the same goal
        assert leash.out_of_reach
        leash.new_goal(np.array([lead, 0.06, 0.0]))                 # 6 cm away: a new one
        assert not leash.out_of_reach
    moving = SetpointLeash(0.05, 0.2)                                # 3 cm short, the TCP moving
    for k in range(2 * periods):
        tcp = np.array([0.0002 * k, 0.0, 0.0])                       # 0.2 m/s
        moving.apply(tcp + [0.03, 0, 0], np.eye(3), tcp + [0.03, 0, 0], np.eye(3), tcp, np.eye(3), None, 0.001)
    assert not moving.out_of_reach


def test_a_tcp_stalled_by_a_surface_it_presses_on_is_not_out_of_reach():
    """x_d 3 cm behind a surface the TCP rests on (a motion goal into a plate: how an impedance
    controller presses): with the surface pushing back along the lead by at least contact_force
    (1 N) the stall is a press, never reported, for any time; without the push back (or a push
    across the lead, or below the threshold) it is out of reach after OUT_OF_REACH_TIME as
    before. On the old code a 3 cm press was cut to 1 cm (K_z x 1 cm) after 0.5 s."""
    periods = int(round(OUT_OF_REACH_TIME / 0.001))
    goal = np.array([0.0, 0.0, -0.03])
    cases = [([0.0, 0.0, 15.0], False), ([0.0, 0.0, 1.0], False), ([0.0, 0.0, 0.9], True),
             ([15.0, 0.0, 0.0], True), (None, True)]
    for force, reported in cases:
        leash = SetpointLeash(0.05, 0.2)
        leash.new_goal(goal)
        measured = None if force is None else np.array(force)
        for _ in range(3 * periods):
            leash.apply(goal, np.eye(3), goal, np.eye(3), np.zeros(3), np.eye(3), None, 0.001,
                        measured_force=measured)
        assert leash.out_of_reach == reported, force


@pytest.mark.parametrize('zeta', [0.0, 0.1, 0.3, 0.7, 1.0, 2.0, 5.0])
def test_the_catch_up_bound_holds_for_an_impedance_released_from_a_lag(zeta):
    """λ ë + d ė + k e = 0 from a lag e0 at rest (the TCP behind a setpoint that stopped
    accelerating), stepped by its exact transition matrix: the fastest closing speed is the closed
    form ω e0 exp(−ζ arccos ζ / √(1 − ζ²)) and never above what catch_up_speed_limit takes off the
    speed limit, min(ω, k/d) e0."""
    k, lam, e0, v_max = 1500.0, 9.0, 0.02, 0.6
    omega = np.sqrt(k / lam)
    d = 2.0 * zeta * np.sqrt(k * lam)
    span = 4.0 / omega * max(1.0, 2.0 * zeta)            # past the fastest closing
    n = 40000
    A = np.array([[0.0, 1.0], [-k / lam, -d / lam]]) * (span / n)
    step, term = np.eye(2), np.eye(2)
    for j in range(1, 25):                               # exp(A h) by its series: |A h| < 0.01
        term = term.dot(A) / j
        step = step + term
    (a, b), (c, f) = step.tolist()
    e, v, fastest = e0, 0.0, 0.0
    for _ in range(n):
        e, v = a * e + b * v, c * e + f * v
        fastest = max(fastest, -v)
    taken = v_max - catch_up_speed_limit(v_max, e0, k, d, lam)
    if zeta < 1.0:
        closed_form = omega * e0 * np.exp(-zeta * np.arccos(zeta) / np.sqrt(1.0 - zeta ** 2))
        np.testing.assert_allclose(fastest, closed_form, rtol=1e-6)   # the grid's sampling of the peak
    assert fastest <= taken
    np.testing.assert_allclose(taken, e0 * min(omega, k / d) if d > 0 else e0 * omega, rtol=1e-12)


def test_the_catch_up_limit_leaves_a_tcp_that_keeps_up_and_never_goes_below_zero():
    assert catch_up_speed_limit(0.6, 0.0, 1500.0, 160.0, 9.0) == 0.6          # no lag
    assert catch_up_speed_limit(0.6, -0.01, 1500.0, 160.0, 9.0) == 0.6        # the TCP ahead
    assert catch_up_speed_limit(0.6, 0.01, 0.0, 160.0, 9.0) == 0.6            # no spring along it
    assert catch_up_speed_limit(0.6, 1.0, 1500.0, 160.0, 9.0) == 0.0          # 1 m behind: stop
    # 2 mm behind: 0.6 - 9.375 x 0.002 m/s (k/d 9.375 < ω 12.9)
    assert catch_up_speed_limit(0.6, 0.002, 1500.0, 160.0, 9.0) == pytest.approx(0.58125, abs=1e-12)
    # ζ = 0.1: ω = 12.9 < k/d = 64.5 bounds it
    d = 0.2 * np.sqrt(1500.0 * 9.0)
    assert catch_up_speed_limit(0.6, 0.002, 1500.0, d, 9.0) == pytest.approx(0.6 - np.sqrt(1500.0 / 9.0) * 0.002,
                                                                              abs=1e-12)


def test_the_tracking_lag_is_the_impedance_driven_by_the_setpoint_alone():
    """The model's lag along a setpoint that accelerates at a (the damper fed with its velocity):
    λ a / k while it accelerates (the steady state of the backward-Euler recursion, exact to
    rounding), back to zero at constant speed, then idle at rest; with the damper on the absolute
    velocity (Eq. 5 as printed: fed = 0) the lag at constant speed v is d v / k."""
    k, d, lam, dt, a = 1500.0, 160.0, 9.0, 0.001, 2.0
    x = (1.0, 0.0, 0.0)
    for fed_by in ('twist', 'nothing'):
        lag = TrackingLag()
        v = 0.0
        for _ in range(4000):                         # 4 s at 2 m/s² (linear: no limit; e^-ζωt 2e-16)
            v += a * dt
            lag.step((v, 0.0, 0.0), (v, 0.0, 0.0) if fed_by == 'twist' else (0.0, 0.0, 0.0), k, d, lam, dt)
        steady = lam * a / k + (d * v / k if fed_by == 'nothing' else 0.0)
        if fed_by == 'twist':
            assert lag.along(x) == pytest.approx(steady, rel=1e-9)
        for _ in range(3000):                         # 3 s at constant speed
            lag.step((v, 0.0, 0.0), (v, 0.0, 0.0) if fed_by == 'twist' else (0.0, 0.0, 0.0), k, d, lam, dt)
        assert lag.along(x) == pytest.approx(0.0 if fed_by == 'twist' else d * v / k, abs=1e-9)
        assert lag.lag[1:] == [0.0, 0.0] and not lag.idle
    lag = TrackingLag()
    lag.step((0.1, 0.0, 0.0), (0.1, 0.0, 0.0), k, d, lam, dt)
    for _ in range(5000):
        lag.step((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), k, d, lam, dt)
    assert lag.idle


# ------------------------------------------------------------------ closed loop, through the nodes
GOAL_TIME = 0.2
V_MAX = 0.6                      # max_linear_speed, config/controller.yaml
MIN_ELBOW_ANGLE = 0.5            # min_elbow_angle, config/controller.yaml


def _unreachable_run(context, goal, t_end, quaternion):
    rpy = [float(v) for v in spatial.matrix_to_rpy(spatial.quaternion_to_matrix(quaternion))]
    system = System(context, sim={'initial_tcp_pose': [float(v) for v in START] + rpy},
                    record={'/lwr_sim/tcp_pose': PoseStamped, '/lwr_sim/link_state': JointState,
                            '/controller/setpoint': PoseStamped})
    spy = LogSpy(system.controller)
    try:
        system.run_until(t_end, [(GOAL_TIME, lambda: system.publish_goal_pose(goal, quaternion))],
                         wall_timeout=WALL_TIMEOUT)
        series = {}
        for topic in ('/lwr_sim/tcp_pose', '/controller/setpoint'):
            messages = system.messages(topic)
            t = np.array([m[0] for m in messages])
            t, index = np.unique(t, return_index=True)
            series[topic] = t, np.array([pose_values(messages[i][1])[0] for i in index])
        link = system.messages('/lwr_sim/link_state')
        series['joints'] = (np.array([m[0] for m in link]), np.array([m[1].position for m in link]),
                            np.array([m[1].velocity for m in link]))
        return series, spy.texts('warning')
    finally:
        system.close()


# Both orientations of the experiments, the two goals and two more beyond the workspace
# (far to the side; straight up above the base). What stops the TCP: the workspace's boundary
# (min_elbow_angle, lwr_hybrid_control/workspace.py: it rests at the nearest pose within, at the
# goal's orientation), joint limits before that (the leash reports the stall), or nothing (the
# goal is reachable with that orientation). From S with ORIENTATION_PRESS, before the workspace
# limit, (-1.0, 0.5, 0.5) flipped the elbow (J4 -0.98 -> +0.2 rad) and ended at 12 m/s.
BOUNDARY, LIMITS, REACHED = 'boundary', 'joint limits', 'reached'
CASES = [('motion', (-1.0, 0.5, 0.5), LIMITS), ('motion', (-0.4, 0.4, 0.5), LIMITS),
         ('motion', (-0.3, -0.9, 0.6), BOUNDARY), ('motion', (0.0, 0.0, 1.3), BOUNDARY),

         ('press', (-1.0, 0.5, 0.5), BOUNDARY), ('press', (-0.4, 0.4, 0.5), REACHED),
         ('press', (-0.3, -0.9, 0.6), BOUNDARY), ('press', (0.0, 0.0, 1.3), LIMITS)]
ORIENTATIONS = {'motion': ex.ORIENTATION_MOTION, 'press': ex.ORIENTATION_PRESS}
# At rest the TCP sits 4-6 mm from the setpoint at the boundary (the spring's share of the
# gravity and nullspace torques the model does not cancel exactly, 1500 N/m): 1 cm
REST_TOLERANCE = 0.01                         # m
# The elbow is kept bent by min_elbow_angle (0.5 rad) at the setpoint; the TCP overshoots the
# stopped setpoint by ~1 cm along the stretched arm (measured |J4| >= 0.24 rad): well off straight
ELBOW_BENT = 0.15                             # rad


def _assert_rests_unflipped(series, speed):
    """The setpoint stops, and within 3 s of that the TCP is at rest (< 1 mm/s, joints < 0.01
    rad/s) with the elbow bent on the side it started (J4 never changes sign)."""
    t = series['/lwr_sim/tcp_pose'][0]
    ts, setpoint = series['/controller/setpoint']
    # held at the leash, the setpoint sits on the measured TCP: with the sensor model (encoder
    # counts) it moves in steps of ~3.4 um here, 3.4 mm/s over one period, while the arm at the
    # workspace's end creeps by < 0.4 mm/s. 'Moving' is therefore its travel over 0.1 s.
    window = 100
    setpoint_speed = (np.linalg.norm(setpoint[window:] - setpoint[:-window], axis=1)
                      / (ts[window:] - ts[:-window]))
    moving = np.flatnonzero(setpoint_speed > 1e-3)
    t_stop = ts[moving[-1] + window]
    assert t_stop + 3.0 <= t[-1], f'the setpoint still moved at {t_stop:.2f} s'
    at_rest = t[1:] >= t_stop + 3.0
    assert speed[at_rest].max() < 1e-3
    tq, q, q_dot = series['joints']
    assert np.abs(q_dot[tq >= t_stop + 3.0]).max() < 0.01
    elbow = q[:, 3] * np.sign(q[0, 3])                 # J4: +0.99 (motion) / -0.98 (press) rad at S
    assert elbow.min() > ELBOW_BENT, elbow.min()


@pytest.mark.parametrize('orientation, goal, stop', CASES)
def test_a_goal_out_of_reach_stops_the_arm_gently_and_is_reported(ros_context, orientation, goal, stop):
    """TCP speed <= 1.2 max_linear_speed throughout; the setpoint stops and within 3 s of that
    the arm is at rest (< 1 mm/s, joints < 0.01 rad/s) with the elbow bent on the side it started
    (J4 never changes sign: no flip through the straight-elbow singularity); at the workspace's
    boundary it rests at the nearest pose within; a warning names a goal out of reach."""
    quaternion = ORIENTATIONS[orientation]
    series, warnings = _unreachable_run(ros_context, list(goal), 7.0, quaternion)
    t, p = series['/lwr_sim/tcp_pose']
    assert np.isfinite(p).all()
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    assert speed.max() <= 1.2 * V_MAX
    _assert_rests_unflipped(series, speed)
    named = f'({goal[0]:.4g}, {goal[1]:.4g}, {goal[2]:.4g})'
    warned = any('out of reach' in text and named in text for text in warnings)
    if stop == REACHED:
        assert np.linalg.norm(p[-1] - goal) < REST_TOLERANCE and not warned, (p[-1], warnings)
        return
    assert warned, warnings
    workspace = ElbowWorkspace(RobotModel(), MIN_ELBOW_ANGLE)
    nearest = workspace.limit_goal(np.array(goal), spatial.quaternion_to_matrix(quaternion))
    assert workspace.goal_limited                      # every goal here lies beyond the workspace
    if stop == BOUNDARY:
        assert np.linalg.norm(p[-1] - nearest) < REST_TOLERANCE, (p[-1], nearest)
    else:                                              # stopped short of the boundary
        assert np.linalg.norm(p[-1] - nearest) > 2 * REST_TOLERANCE, (p[-1], nearest)


# Behind the base, (0.8, 0, 0.5), from S: the straight way runs over the base and the arm folds
# against J4's limit (2.09 rad) halfway; the goal itself may be reachable the other way round.
BEHIND_THE_BASE = (0.8, 0.0, 0.5)


@pytest.fixture(scope='module')
def behind_the_base():
    import os

    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    try:
        series, warnings = _unreachable_run(context, list(BEHIND_THE_BASE), 7.0, ex.ORIENTATION_MOTION)
    finally:
        rclpy.shutdown(context=context)
    t, p = series['/lwr_sim/tcp_pose']
    return series, warnings, np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)


def test_a_goal_behind_the_base_folds_the_arm_against_its_limit_and_it_rests(behind_the_base):
    """Reported out of reach (the TCP stalls short of the setpoint), the setpoint is held where it
    is: the arm comes to rest folded against J4's limit. Pulled on towards the goal at a fifth of
    the leash from wherever the TCP got (the old code), it slid along the limit at 4 mm/s for good,
    the setpoint with it (this test failed: 'the setpoint still moved at 7.00 s')."""
    series, warnings, speed = behind_the_base
    assert np.isfinite(series['/lwr_sim/tcp_pose'][1]).all()
    _assert_rests_unflipped(series, speed)
    assert any('out of reach' in text and '(0.8, 0, 0.5)' in text for text in warnings), warnings


def test_a_goal_behind_the_base_keeps_the_tcp_speed_bound(behind_the_base):
    """While the TCP is still on its way (0.9 s after the goal, 20 cm from S) the elbow folds and
    the TCP lags the accelerating setpoint by ~2 cm; closing that lag it ran at 0.73 m/s, 1.22 x
    max_linear_speed (the old code; a strict xfail). The setpoint now slows by the catch-up speed
    of the lag its acceleration makes (setpoint_limits.TrackingLag, catch_up_speed_limit): 0.66 m/s."""
    assert behind_the_base[2].max() <= 1.2 * V_MAX
