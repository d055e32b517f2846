"""Streamed goals (lwr_hybrid_control/goal_stream.py): the core, then closed loop along Table I.

Core: goals at 100 Hz (evenly spaced or with jitter) give a target whose velocity is continuous
at 1 kHz and whose acceleration is the goals' second difference; a jump, a pause and the end of a
stream are taken as before (a target at once, rate-limited by the setpoint). Closed loop: the
acceptance rows of issue 17, point 7 (see the section below).
"""
import dataclasses

import numpy as np
import pytest

from lwr_hybrid_control import experiment as runner
from lwr_hybrid_control.goal_stream import GoalStream
from lwr_hybrid_control.hybrid_controller import ControllerConfig, HybridController
from lwr_hybrid_control.robot import RobotModel

DT = 0.001
R = np.eye(3)


def _play(stream, goal, times, t_end):
    """Feed goal(t) at ``times`` into ``stream``; evaluate every DT up to t_end."""
    times = list(times)
    positions, velocities = [], []
    for k in range(int(round(t_end / DT))):
        t = k * DT
        while times and times[0] <= t + 1e-12:
            stream.add(goal(times[0]), R, t)
            times.pop(0)
        stream.evaluate(t)
        positions.append(stream.position.copy())
        velocities.append(stream.velocity.copy())
    return np.array(positions), np.array(velocities)


def test_evenly_spaced_goals_give_the_quadratic_b_spline():
    """x = a t²/2 at 100 Hz: after the first goals the target's acceleration is a (the second
    difference, exact for a quadratic), its velocity continuous, its lag 1.5 intervals."""
    a, T = 2.0, 0.01
    stream = GoalStream(0.15, 10.0, 10.0)
    goal = lambda t: np.array([0.5 * a * t * t, 0.0, 0.0])          # noqa: E731
    p, v = _play(stream, goal, np.arange(0.0, 1.0, T), 0.9)
    steady = slice(100, None)
    acceleration = np.diff(v[:, 0]) / DT
    assert acceleration[steady] == pytest.approx(a, abs=1e-6 * a / DT)        # rounding of DT steps
    t = np.arange(len(p)) * DT
    # quadratic B-spline of x(t_k): x(t − 1.5 T) + a T² / 8
    expected = 0.5 * a * (t - 1.5 * T) ** 2 + a * T * T / 8
    assert np.abs(p[steady, 0] - expected[steady]).max() < 1e-9


@pytest.mark.parametrize('jitter', [0.001, 0.003])
def test_jittered_goals_keep_the_velocity_continuous(jitter):
    """Goals 10 ms ± jitter apart, each sampled when sent, along a 0.3 m/s sine (0.9 m/s²):
    the velocity is continuous; the acceleration stays below that of a Hermite segment absorbing
    a timing error of v·jitter in a position, 6 v j / T² (18 m/s² per ms of jitter). Without
    interpolation the target steps by up to 3.9 mm per goal: 'velocity' 3.9 m/s for one period."""
    rng = np.random.default_rng(1)
    arrivals = np.cumsum(0.01 + rng.uniform(-jitter, jitter, 150))
    arrivals = np.round(arrivals / DT) * DT                            # received at a period
    v_max, T = 0.3, 0.01
    goal = lambda t: np.array([0.1 * np.sin(3.0 * t), 0.0, 0.0])     # noqa: E731
    stream = GoalStream(0.15, 10.0, 10.0)
    p, v = _play(stream, goal, arrivals, 1.4)
    acceleration = np.abs(np.diff(v[50:, 0])) / DT
    assert acceleration.max() < 6.0 * v_max * jitter / T ** 2
    assert np.abs(np.diff(p[50:, 0])).max() / DT < 1.2 * v_max        # no position steps


@pytest.mark.parametrize('case', ['jump', 'pause', 'first'])
def test_a_goal_outside_a_stream_is_the_target_at_once(case):
    stream = GoalStream(0.15, 0.6, 0.5)
    stream.add(np.zeros(3), R, 0.0)
    stream.add(np.array([0.001, 0, 0]), R, 0.01)
    far = np.array([0.1, 0.0, 0.0])
    if case == 'jump':          # 0.1 m in 10 ms: 10 m/s beyond the rate limit
        streamed = stream.add(far, R, 0.02)
    elif case == 'pause':       # 0.5 s after the last goal
        streamed = stream.add(far, R, 0.51)
    else:
        stream = GoalStream(0.15, 0.6, 0.5)
        streamed = stream.add(far, R, 0.0)
    stream.evaluate(0.6)
    assert not streamed and not stream.moving
    assert stream.position.tolist() == far.tolist() and not np.any(stream.velocity)


def test_a_stream_that_ends_stops_at_its_last_goal():
    stream = GoalStream(0.15, 10.0, 10.0)
    for k in range(20):                                            # 0.2 m/s, then nothing
        stream.add(np.array([0.002 * k, 0, 0]), R, 0.01 * k)
    passed = []
    for t in np.arange(0.19, 0.3, DT):
        stream.evaluate(t)
        passed.append(stream.position[0])
    assert max(passed) <= 0.038 + 0.002                           # passed by less than a step
    stream.evaluate(0.3)
    assert not stream.moving and stream.position[0] == pytest.approx(0.038, abs=1e-15)
    assert not np.any(stream.velocity)


def test_rotations_are_interpolated_too():
    stream = GoalStream(0.15, 10.0, 10.0)
    import pinocchio as pin
    angles = []
    for k in range(30):
        stream.add(np.zeros(3), pin.exp3(np.array([0, 0, 0.002 * k])), 0.01 * k)
        for j in range(10):
            stream.evaluate(0.01 * k + 0.001 * j)
            angles.append(pin.log3(stream.rotation)[2])
    rates = np.diff(angles)[100:] / DT
    assert rates == pytest.approx(0.2, abs=1e-6)                   # 0.2 rad/s, smooth


def test_stamped_goals_are_dated_by_their_stamp_not_their_jittered_arrival():
    """Goals sampled every 10 ms along x at 0.2 m/s (the trajectory node samples its path at the
    stamp) but delivered 0-3 ms late at random (a loaded executor): dated by their stamps the
    setpoint moves at the path's 0.2 m/s (to rounding, 1e-9 m/s); dated by arrival - no stamp,
    or a stamp on another clock (1.7e9 s, wall time against a 10 s simulated one) - its speed
    swings with the jitter. A stamp must lie on the loop's clock: within goal_stream_max_interval
    before the latest step and GOAL_STAMP_LEAD_MAX after it."""
    from lwr_hybrid_control.hybrid_controller import GOAL_STAMP_LEAD_MAX
    assert GOAL_STAMP_LEAD_MAX < 0.15
    robot = RobotModel()
    posture = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
    theta = posture + robot.gravity(posture) / robot.K
    delays = np.random.default_rng(3).integers(0, 4, size=200)
    speeds = {}
    for dating in ('stamp', 'none', 'other clock'):
        controller = HybridController(robot, ControllerConfig(   # θ fixed: the leash slack
            goal_stream_max_interval=0.15, setpoint_leash=10.0, max_linear_acceleration=1e6))
        t0 = 10.0
        controller.step(theta, np.zeros(7), t0)
        p0, q = controller.tcp_pose
        due = {}                                   # period of arrival -> goal sample time
        for k in range(150):
            due[10 * k + int(delays[k])] = 0.01 * k
        twist = []
        for n in range(1, 1500):
            t = t0 + n * DT
            if n in due:
                sampled = due[n]
                stamp = {'stamp': t0 + sampled, 'none': None, 'other clock': 1.7e9 + sampled}[dating]
                controller.set_goal_pose(p0 + np.array([0.2 * sampled, 0.0, 0.0]), q, stamp=stamp)
            controller.step(theta, np.zeros(7), t)
            twist.append(controller.setpoint_twist[0])
        speeds[dating] = np.array(twist[300:])
    assert speeds['stamp'] == pytest.approx(0.2, abs=1e-9)
    for dating in ('none', 'other clock'):
        assert np.abs(speeds[dating] - 0.2).max() > 0.01, dating


def _stream_along_x(periods, copies=1, stamped=False, **config):
    """HybridController, θ fixed (the leash slack), goals at 100 Hz along x at 0.2 m/s, each sent
    ``copies`` times (with its stamp if ``stamped``): (controller, start pose (p, q), the
    setpoint's x twist and its position per period)."""
    robot = RobotModel()
    posture = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
    theta = posture + robot.gravity(posture) / robot.K
    controller = HybridController(robot, ControllerConfig(setpoint_leash=10.0, max_linear_acceleration=1e6,
                                                          **config))
    controller.step(theta, np.zeros(7), 0.0)
    p0, q = controller.tcp_pose
    twist, setpoints = [], []
    for k in range(1, periods):
        t = k * DT
        if k % 10 == 0:
            for _ in range(copies):
                controller.set_goal_pose(p0 + np.array([0.2 * t, 0.0, 0.0]), q, stamp=t if stamped else None)
        controller.step(theta, np.zeros(7), t)
        twist.append(controller.setpoint_twist[0])
        setpoints.append(controller.setpoint_position.copy())
    return controller, (p0, q), np.array(twist), np.array(setpoints)


def test_the_controller_setpoint_moves_smoothly_with_goals_at_100_hz():
    """Through HybridController: goals at 100 Hz along x at 0.2 m/s; the setpoint's twist is the
    stream's velocity (no 10 ms bursts at max_linear_speed). Off (max_interval 0): bursts."""
    speeds = {interval: _stream_along_x(400, goal_stream_max_interval=interval)[2][200:]
              for interval in (0.15, 0.0)}
    assert speeds[0.15] == pytest.approx(0.2, abs=1e-6)
    assert speeds[0.0].max() == pytest.approx(0.6)                  # max_linear_speed bursts


def test_the_same_stamped_goal_again_changes_nothing():
    """Every goal of a 100 Hz stream sent twice with its stamp (a sender's timer catching up on a
    clock step, a relay): the setpoint moves bit for bit as with each goal once; without the rule
    each copy was a sample of a stopped path for the stream (its step 0). An
    unstamped goal (stamp None, as `ros2 topic pub` sends) is still taken every time."""
    paths = {}
    for copies in (1, 2):
        controller, (p0, q), _, paths[copies] = _stream_along_x(300, copies, stamped=True)
    assert np.array_equal(paths[1], paths[2])
    assert paths[1][-1, 0] - paths[1][99, 0] == pytest.approx(0.2 * 0.199, abs=1e-3)   # it moves
    controller.set_goal_pose(p0, q)                     # unstamped: taken, again and again
    controller.set_goal_pose(p0, q)
    assert np.array_equal(controller.goal_position, p0)


# ------------------------------------------------------------------ closed loop along Table I
# The experiment runner's set-ups (lock-step, the trajectory node playing the Table I path on
# simulated time), goals at 100 Hz (clock_period 10 ms, the default), 20 Hz, and at the control
# rate (clock_period 0, rate 1 kHz: the reference). Force runs: the unbounded approach and the path
# from 2.5 s as in Sec. V-C (the approach is not under test here), ending before the push: the
# force's rms error is taken over [3.5, 8] s, the experiment's window. Before the interpolation:
# force-z 1.06 N at 100 Hz against 0.73 N at 1 kHz; the TCP acceleration's power at 100 Hz was
# 65000 (force-z) and 279000 (free motion) times its neighbourhood's median.
RATES = {'1 kHz': ({'clock_period': 0.0}, {'rate': 1000.0}),
         '100 Hz': ({}, {}),
         '20 Hz': ({}, {'rate': 20.0})}
# a peak at the goal rate 'above the noise floor': its power (Hann-windowed periodogram, ±1 Hz)
# more than 10 times the median of the spectrum 3-15 Hz beside it (the control-rate reference
# runs show 1.5-3.5 there: the floor's own scatter)
PEAK_OVER_FLOOR_MAX = 10.0


def _peak_over_floor(t, p, rate, start, end):
    t, index = np.unique(t, return_index=True)
    p = p[index]
    v = np.diff(p, axis=0) / np.diff(t)[:, None]
    a = np.diff(v, axis=0) / np.diff(t)[1:, None]
    window = (t[1:-1] >= start) & (t[1:-1] < end)
    a = a[window] - a[window].mean(axis=0)
    power = sum(np.abs(np.fft.rfft(a[:, k] * np.hanning(len(a)))) ** 2 for k in range(3))
    f = np.fft.rfftfreq(len(a), 0.001)                          # the recording: one pose per period
    peak = power[(f > rate - 1.0) & (f < rate + 1.0)].max()
    beside = ((f > rate - 15.0) & (f < rate - 3.0)) | ((f > rate + 3.0) & (f < rate + 15.0))
    return peak / np.median(power[beside])


def _run(context, name, rate_name, tmp_path):
    sim, trajectory = RATES[rate_name]
    experiment = runner.EXPERIMENTS[name]
    overrides = {'sim': sim, 'trajectory': trajectory}
    if experiment.is_force:
        experiment = dataclasses.replace(experiment, start_delay=2.5, duration=8.2, t_push=8.0,
                                         t_release=8.2, t_contact_loss=8.2)      # the push: after
        overrides['controller'] = {'max_approach_speed': 0.0}
    else:
        experiment = dataclasses.replace(experiment, duration=6.5)
    data = {}
    metrics, _ = runner.run(experiment, context, progress=False, overrides=overrides, data=data)
    return experiment, metrics, data


@pytest.mark.parametrize('name', ['force-z', 'force-x'])
def test_streamed_goals_track_the_force_as_goals_at_the_control_rate(ros_context, tmp_path, name):
    """Force rms error while the path moves within 0.1 N of the control-rate run, at 100 and 20 Hz;
    no peak at the goal rate in the TCP acceleration."""
    results = {rate: _run(ros_context, name, rate, tmp_path) for rate in RATES}
    reference = results['1 kHz'][1]['force_rms_error_during_motion_N']
    for rate_name, hz in (('100 Hz', 100.0), ('20 Hz', 20.0)):
        experiment, metrics, data = results[rate_name]
        error = metrics['force_rms_error_during_motion_N']
        assert abs(error - reference) <= 0.1, f'{name} {rate_name}: {error:.3f} N against {reference:.3f} N'
        ratio = _peak_over_floor(data['actual_t'], data['actual'], hz, experiment.start_delay + 1.0,
                                 experiment.t_push)
        print(f'{name} {rate_name}: force rms error {error:.3f} N (goals at 1 kHz: {reference:.3f} N), '
              f'peak at the goal rate {ratio:.2f} x the floor')
        assert ratio <= PEAK_OVER_FLOOR_MAX, f'{name} {rate_name}: peak {ratio:.1f} x the floor'


@pytest.mark.parametrize('rate_name, hz', [('100 Hz', 100.0), ('20 Hz', 20.0)])
def test_streamed_goals_leave_no_peak_at_the_goal_rate_in_free_motion(ros_context, tmp_path, rate_name, hz):
    experiment, metrics, data = _run(ros_context, 'free-motion', rate_name, tmp_path)
    ratio = _peak_over_floor(data['actual_t'], data['actual'], hz, experiment.start_delay + 1.0,
                             experiment.duration)
    assert ratio <= PEAK_OVER_FLOOR_MAX, f'{rate_name}: peak {ratio:.1f} x the floor'
    assert metrics['tracking_rmse_m'] < runner.TRACKING_RMSE_MAX


def test_a_task_change_holds_the_new_consistent_goal_and_keeps_the_stream():
    """The consistent goal changes without a new goal (selection vector, frame): held at once;
    the next goal still continues the stream, its step taken from the held pose."""
    stream = GoalStream(0.15, 10.0, 10.0)
    for k in range(5):
        stream.add(np.array([0.002 * k, 0.0, 0.0]), R, 0.01 * k)
    stream.reset(np.array([0.01, 0.0, 0.5]), R, keep_stream=True)
    assert stream.position.tolist() == [0.01, 0.0, 0.5] and not stream.moving
    assert stream.add(np.array([0.012, 0.0, 0.5]), R, 0.05)          # streamed: 0.2 m/s
    stream.evaluate(0.05 + 0.01)
    np.testing.assert_allclose(stream.velocity, [0.2, 0.0, 0.0], atol=1e-12)
